"""Reading possibly compressed text files and writing files atomically."""
from __future__ import annotations

import gzip
import lzma
import os
import tempfile
from pathlib import Path

from .errors import ParseError

#: Larger inputs are refused before they are read: a one-hour 120 Hz CMU clip is about 60 MB.
MAX_MOTION_BYTES = 512 * 1024 * 1024


def read_maybe_compressed(path) -> bytes:
    """Bytes of ``path``, decompressing ``.gz``/``.xz`` (recognised by content, not only by name)."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ParseError(path, None, "an existing file", "no such file") from None
    if size > MAX_MOTION_BYTES:
        raise ParseError(path, None, f"a file under {MAX_MOTION_BYTES // 2**20} MB", f"{size} bytes")
    with open(path, "rb") as fh:
        head = fh.read(6)
    try:
        if head.startswith(b"\x1f\x8b"):
            with gzip.open(path, "rb") as fh:
                return _bounded(fh, path)
        if head.startswith(b"\xfd7zXZ\x00"):
            with lzma.open(path, "rb") as fh:
                return _bounded(fh, path)
    except (OSError, EOFError, lzma.LZMAError) as exc:
        raise ParseError(path, None, "a complete compressed stream", f"a damaged one ({exc})") from None
    if path.suffix.lower() in (".gz", ".xz"):
        raise ParseError(path, None, f"{path.suffix} compressed data", "data without that format's signature")
    return path.read_bytes()


def _bounded(fh, path) -> bytes:
    data = fh.read(MAX_MOTION_BYTES + 1)
    if len(data) > MAX_MOTION_BYTES:
        raise ParseError(path, None, f"decompressed data under {MAX_MOTION_BYTES // 2**20} MB", "more")
    return data


def atomic_write_bytes(path, data: bytes) -> None:
    """Write to a temporary file beside ``path`` and rename it over: never a half-written file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    path = Path(path)
    data = text.encode("utf-8")
    if path.suffix.lower() == ".gz":
        data = gzip.compress(data)
    elif path.suffix.lower() == ".xz":
        data = lzma.compress(data)
    atomic_write_bytes(path, data)
