"""Reading possibly compressed text files and writing files atomically."""
from __future__ import annotations

import gzip
import lzma
import os
import tempfile
import zlib
from pathlib import Path

from .errors import ParseError

#: Larger inputs are refused before they are read: a one-hour 120 Hz CMU clip is about 60 MB.
MAX_MOTION_BYTES = 512 * 1024 * 1024

GZIP_MAGIC = b"\x1f\x8b"
XZ_MAGIC = b"\xfd7zXZ\x00"


def read_maybe_compressed(path, *, max_bytes: int = MAX_MOTION_BYTES) -> bytes:
    """Bytes of ``path``, decompressing ``.gz``/``.xz`` (recognised by content, not only by name).

    Raises :class:`ParseError` for a missing or unreadable file, a damaged compressed stream, a name that
    promises compression the content does not have, and anything larger than ``max_bytes`` (before or
    after decompression).
    """
    path = Path(path)
    limit = f"under {max_bytes // 2**20} MB" if max_bytes >= 2**20 else f"of at most {max_bytes} bytes"
    try:
        if not path.is_file():
            found = "a folder" if path.is_dir() else "not a regular file" if path.exists() else "no such file"
            raise ParseError(path, None, "an existing file", found)
        size = path.stat().st_size
        if size > max_bytes:
            raise ParseError(path, None, f"a file {limit}", f"{size} bytes")
        with open(path, "rb") as fh:
            head = fh.read(6)
            if head.startswith(GZIP_MAGIC):
                opener = gzip.open
            elif head.startswith(XZ_MAGIC):
                opener = lzma.open
            else:
                fh.seek(0)
                if path.suffix.lower() in (".gz", ".xz"):
                    raise ParseError(path, None, f"{path.suffix} compressed data",
                                     "data without that format's signature (not compressed?)")
                data = fh.read(max_bytes + 1)  # bounded even if the file grew since stat()
                if len(data) > max_bytes:
                    raise ParseError(path, None, f"a file {limit}", "more (it is growing)")
                return data
    except ParseError:
        raise
    except OSError as exc:  # permissions, a name too long, an I/O error
        raise ParseError(path, None, "a readable file", f"{type(exc).__name__}: {exc.strerror or exc}") from None
    try:
        with opener(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except (OSError, EOFError, lzma.LZMAError, zlib.error) as exc:
        # gzip reports a bad CRC as OSError and a damaged deflate stream as zlib.error; lzma truncation is EOFError
        raise ParseError(path, None, "a complete, undamaged compressed stream", f"a damaged one ({exc})") from None
    if len(data) > max_bytes:
        raise ParseError(path, None, f"decompressed data {limit}", "more")
    return data


def line_of_offset(data: bytes, offset: int) -> int:
    """1-based line of byte ``offset``, counting \\n, \\r\\n and \\r as ``bytes.splitlines`` does."""
    head = data[:offset]
    return head.count(b"\n") + head.count(b"\r") - head.count(b"\r\n") + 1


def atomic_write_bytes(path, data: bytes) -> None:
    """Write to a temporary file beside ``path`` and rename it over: never a half-written file.

    A failure (full disk, an exception, Ctrl-C) leaves any previous file at ``path`` untouched and no
    temporary file behind. The new file gets the usual permissions (0666 less the umask), not mkstemp's 0600.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)  # no fsync: it costs ~10 ms a file here, and ext4 orders replace-by-rename
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    """UTF-8 text, gzip- or xz-compressed when ``path`` ends in ``.gz``/``.xz``; written atomically."""
    atomic_write_bytes(path, compress_for(path, text.encode("utf-8")))


def without_compression(name: str) -> str:
    """A file name without the ``.gz``/``.xz`` suffix it is read through (``02_01.amc.xz`` -> ``02_01.amc``)."""
    for suffix in (".gz", ".xz"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    return name


def compress_for(path, data: bytes) -> bytes:
    """``data`` compressed as ``path``'s suffix asks (``.gz``, ``.xz``), unchanged otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix == ".gz":
        return gzip.compress(data, mtime=0)  # mtime 0: the same input gives the same bytes
    if suffix == ".xz":
        return lzma.compress(data)
    return data


def _read_umask() -> int:
    mask = os.umask(0)  # the only way to read it; done once, at import, not while other threads write
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def source_bytes(source, path=None, *, kind: str, max_bytes: int = MAX_MOTION_BYTES):
    """(bytes, path) of a parser's input: a path (``.gz``/``.xz`` decompressed), text (a str holding a newline)
    or bytes. ``kind`` names the format in the error for anything else (e.g. "AMC")."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source), path
    if isinstance(source, str) and ("\n" in source or "\r" in source):
        return source.encode("utf-8"), path
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        return read_maybe_compressed(path, max_bytes=max_bytes), path
    raise TypeError(f"expected a path, {kind} text or bytes, found {type(source).__name__}")
