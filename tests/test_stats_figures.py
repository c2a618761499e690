"""The pure PNG writer (decoded back by hand) and the colour-mapped figures."""
import struct
import zlib

import numpy as np
import pytest

from naturalness_addon.stats import figures, png


def decode_png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        chunks[kind] = chunks.get(kind, b"") + body
        pos += 12 + length
    w, h, depth, colour = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    channels = {0: 1, 2: 3}[colour]
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(h, 1 + w * channels)
    assert depth == 8 and np.all(raw[:, 0] == 0)
    return raw[:, 1:].reshape((h, w, 3) if channels == 3 else (h, w))


def test_png_round_trip(tmp_path):
    rng = np.random.default_rng(13)
    rgb = rng.integers(0, 256, (17, 23, 3), dtype=np.uint8)
    grey = rng.integers(0, 256, (5, 4), dtype=np.uint8)
    np.testing.assert_array_equal(decode_png(png.encode_png(rgb)), rgb)
    np.testing.assert_array_equal(decode_png(png.encode_png(grey)), grey)
    png.write_png(tmp_path / "a.png", rgb)
    np.testing.assert_array_equal(decode_png((tmp_path / "a.png").read_bytes()), rgb)
    with pytest.raises(png.PNGError, match="uint8"):
        png.encode_png(rgb.astype(float))
    with pytest.raises(png.PNGError, match="shape"):
        png.encode_png(np.zeros((2, 2, 4), np.uint8))


def test_colormap_ends_and_log_density_columns():
    np.testing.assert_array_equal(figures.colormap([0.0, 1.0, 2.0]), [[0, 0, 128], [128, 0, 0], [128, 0, 0]])
    counts = np.zeros((10, 3), int)
    counts[9, 0], counts[0, 2] = 1000, 1
    image = figures.log_density_columns(counts, column_width=2, gap=1)
    assert image.shape == (10, 10, 3)
    np.testing.assert_array_equal(image[0, 1], [128, 0, 0])  # top row is the highest bin: the full column
    assert tuple(image[5, 4]) == (0, 0, 128)  # an empty bin
    assert figures.log_intensity(counts)[0, 2] == pytest.approx(np.log(2) / np.log(1001))


def test_matrix_image_has_group_bar_and_line_plot_draws():
    m = np.array([[0, 1.0, 0.5], [1.0, 0, 0.2], [0.5, 0.2, 0]])
    image = figures.matrix_image(m, labels=[0, 0, 1], cell=4, bar=3)
    assert image.shape == (12 + 4 + 3, 12, 3)
    np.testing.assert_array_equal(image[-1, 0], figures.PALETTE[0])
    np.testing.assert_array_equal(image[-1, 11], figures.PALETTE[1])
    plot = figures.line_plot([np.array([0.0, 1.0, 0.5])], width=100, height=60)
    assert np.any(np.all(plot == figures.PALETTE[0], axis=-1))
