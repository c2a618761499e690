"""Errors raised by the pure core.

Every error says which file and line, what was expected and what was found, so that an operator can
report it verbatim and a pipeline log is enough to fix the input.
"""
from __future__ import annotations


class NaturalnessError(Exception):
    """Base class of every error this add-on raises on purpose."""


class ParseError(NaturalnessError, ValueError):
    """A file could not be read as the format it claims to be."""

    def __init__(self, path, line, expected: str, found: str):
        self.path = str(path) if path is not None else "<data>"
        self.line = line
        self.expected = expected
        self.found = found
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: expected {expected}, found {found}")


class SkeletonMismatchError(NaturalnessError, ValueError):
    """A motion does not fit the skeleton it is paired with, or the skeleton is not the expected one."""


def shorten(text: str, limit: int = 60) -> str:
    """Quote a piece of input for an error message without flooding the log."""
    text = text.replace("\r", "\\r").replace("\x00", "\\x00")
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return repr(text)
