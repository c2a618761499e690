"""Errors raised by the pure core.

Every error says which file and line, what was expected and what was found, so that an operator can
report it verbatim and a pipeline log is enough to fix the input.
"""
from __future__ import annotations


class NaturalnessError(Exception):
    """Base class of every error this add-on raises on purpose."""


def naming(path, exc) -> str:
    """An error's message with ``path`` named once (most of the project's errors name their file already)."""
    return str(exc) if str(path) in str(exc) else f"{path}: {exc}"


class ParseError(NaturalnessError, ValueError):
    """A file could not be read as the format it claims to be.

    The message reads ``FILE:LINE: expected EXPECTED, found FOUND`` (``FILE: ...`` where no line applies).
    """

    def __init__(self, path, line, expected: str, found: str):
        self.path = str(path) if path is not None else "<data>"
        self.line = line
        self.expected = expected
        self.found = found
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: expected {expected}, found {found}")

    def __reduce__(self):
        # the default reduce calls cls(message), which does not fit __init__: keep the fields instead,
        # so the error survives a trip through multiprocessing
        return (type(self), (self.path, self.line, self.expected, self.found))


class SkeletonMismatchError(NaturalnessError, ValueError):
    """A motion does not fit the skeleton it is paired with, or the skeleton is not the expected one."""


class InvalidDataError(NaturalnessError, ValueError):
    """In-memory data cannot be written as the format asked for (a NaN, a name with a space, ...)."""


def shorten(text, limit: int = 60) -> str:
    """Quote a piece of input for an error message without flooding the log."""
    if isinstance(text, (bytes, bytearray)):
        text = bytes(text).decode("utf-8", "backslashreplace")
    text = str(text)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    # repr escapes control characters (\r, \x00, ...) so that the message stays on one line
    return repr(text)
