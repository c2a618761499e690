"""A tiny PNG writer in pure NumPy + zlib (8-bit grey or RGB, no interlace, filter 0 on every row)."""
from __future__ import annotations

import struct
import zlib

import numpy as np

from ..core.errors import NaturalnessError
from ..core.fileio import atomic_write_bytes

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class PNGError(NaturalnessError, ValueError):
    """An image array that cannot be written as an 8-bit PNG."""


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def encode_png(image) -> bytes:
    """PNG bytes of a (height, width) grey or (height, width, 3) RGB uint8 array."""
    a = np.asarray(image)
    if a.dtype != np.uint8:
        raise PNGError(f"expected a uint8 image, found dtype {a.dtype}")
    if a.ndim == 2:
        colour = 0
    elif a.ndim == 3 and a.shape[2] == 3:
        colour = 2
    else:
        raise PNGError(f"expected shape (h, w) or (h, w, 3), found {a.shape}")
    h, w = a.shape[:2]
    if h == 0 or w == 0:
        raise PNGError(f"expected a non-empty image, found shape {a.shape}")
    rows = np.ascontiguousarray(a).reshape(h, -1)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows], axis=1).tobytes()  # filter type 0 per row
    header = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    return _SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw, 6)) + _chunk(b"IEND", b"")


def write_png(path, image) -> None:
    atomic_write_bytes(path, encode_png(image))
