"""Rasterised figures of the accuracy report in pure NumPy: ROC curves (Fig. 3.2/3.3) and the per-model
heat map (Fig. 3.4), as (height, width, 3) uint8 RGB arrays for ``stats.png.write_png``.

A small canvas with thick lines, dots, boxes and a 5x7 bitmap font (upper case, digits, a little
punctuation) is all the figures need; no plotting library is involved, so the report runs anywhere NumPy does.
"""
from __future__ import annotations

import numpy as np

WHITE, BLACK, GREY, LIGHT = (255, 255, 255), (0, 0, 0), (128, 128, 128), (225, 225, 225)
#: Distinct line colours for up to ten methods (then they repeat).
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))

# 5x7 glyphs, one 5-bit row per entry (the HD44780 character set's shapes).
_GLYPHS = {
    "0": "0E 11 13 15 19 11 0E", "1": "04 0C 04 04 04 04 0E", "2": "0E 11 01 02 04 08 1F",
    "3": "1F 02 04 02 01 11 0E", "4": "02 06 0A 12 1F 02 02", "5": "1F 10 1E 01 01 11 0E",
    "6": "06 08 10 1E 11 11 0E", "7": "1F 01 02 04 08 08 08", "8": "0E 11 11 0E 11 11 0E",
    "9": "0E 11 11 0F 01 02 0C", "A": "0E 11 11 11 1F 11 11", "B": "1E 11 11 1E 11 11 1E",
    "C": "0E 11 10 10 10 11 0E", "D": "1C 12 11 11 11 12 1C", "E": "1F 10 10 1E 10 10 1F",
    "F": "1F 10 10 1E 10 10 10", "G": "0E 11 10 17 11 11 0F", "H": "11 11 11 1F 11 11 11",
    "I": "0E 04 04 04 04 04 0E", "J": "07 02 02 02 02 12 0C", "K": "11 12 14 18 14 12 11",
    "L": "10 10 10 10 10 10 1F", "M": "11 1B 15 15 11 11 11", "N": "11 11 19 15 13 11 11",
    "O": "0E 11 11 11 11 11 0E", "P": "1E 11 11 1E 10 10 10", "Q": "0E 11 11 11 15 12 0D",
    "R": "1E 11 11 1E 14 12 11", "S": "0F 10 10 0E 01 01 1E", "T": "1F 04 04 04 04 04 04",
    "U": "11 11 11 11 11 11 0E", "V": "11 11 11 11 11 0A 04", "W": "11 11 11 15 15 15 0A",
    "X": "11 11 0A 04 0A 11 11", "Y": "11 11 11 0A 04 04 04", "Z": "1F 01 02 04 08 10 1F",
    ".": "00 00 00 00 00 0C 0C", ",": "00 00 00 00 0C 04 08", "-": "00 00 00 1F 00 00 00",
    "(": "02 04 08 08 08 04 02", ")": "08 04 02 02 02 04 08", ":": "00 0C 0C 00 0C 0C 00",
    "%": "18 19 02 04 08 13 03", "/": "00 01 02 04 08 10 00", "_": "00 00 00 00 00 00 1F",
    "=": "00 00 1F 00 1F 00 00", "+": "00 04 04 1F 04 04 00", " ": "00 00 00 00 00 00 00",
    ">": "08 04 02 01 02 04 08", "<": "02 04 08 10 08 04 02", "?": "0E 11 01 02 04 00 04",
    ";": "00 0C 0C 00 0C 04 08", "[": "0E 08 08 08 08 08 0E", "]": "0E 02 02 02 02 02 0E",
}
GLYPHS = {ch: np.array([[(int(row, 16) >> (4 - c)) & 1 for c in range(5)] for row in rows.split()], dtype=bool)
          for ch, rows in _GLYPHS.items()}


class Canvas:
    """An RGB image with drawing in pixel coordinates (x right, y down)."""

    def __init__(self, width: int, height: int, background=WHITE):
        self.image = np.empty((int(height), int(width), 3), dtype=np.uint8)
        self.image[...] = background

    @property
    def height(self) -> int:
        return self.image.shape[0]

    @property
    def width(self) -> int:
        return self.image.shape[1]

    def rect(self, x0, y0, x1, y1, color) -> None:
        """Fill the box [x0, x1) x [y0, y1) (clipped to the canvas)."""
        xa, xb = sorted((int(round(x0)), int(round(x1))))
        ya, yb = sorted((int(round(y0)), int(round(y1))))
        xa, ya = max(xa, 0), max(ya, 0)
        xb, yb = min(xb, self.width), min(yb, self.height)
        if xa < xb and ya < yb:
            self.image[ya:yb, xa:xb] = color

    def dot(self, x, y, radius, color) -> None:
        r = max(float(radius), 0.5)
        ys, xs = np.mgrid[int(np.floor(y - r)):int(np.ceil(y + r)) + 1, int(np.floor(x - r)):int(np.ceil(x + r)) + 1]
        inside = (xs - x) ** 2 + (ys - y) ** 2 <= r * r
        ok = inside & (xs >= 0) & (ys >= 0) & (xs < self.width) & (ys < self.height)
        self.image[ys[ok], xs[ok]] = color

    def ring(self, x, y, radius, color, width: float = 2.0) -> None:
        angles = np.linspace(0, 2 * np.pi, max(16, int(8 * radius)), endpoint=True)
        self.polyline(x + radius * np.cos(angles), y + radius * np.sin(angles), color, width)

    def polyline(self, xs, ys, color, width: float = 2.0) -> None:
        """Connected segments through the points (NaN points break the line)."""
        xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
        half = max(width / 2.0, 0.5)
        for i in range(len(xs) - 1):
            a, b = (xs[i], ys[i]), (xs[i + 1], ys[i + 1])
            if not np.all(np.isfinite(a + b)):
                continue
            steps = int(np.ceil(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2)) + 1
            for t in np.linspace(0.0, 1.0, steps):
                self._stamp(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), half, color)

    def _stamp(self, x, y, half, color):
        xa, xb = int(np.floor(x - half + 0.5)), int(np.floor(x + half + 0.5))
        ya, yb = int(np.floor(y - half + 0.5)), int(np.floor(y + half + 0.5))
        self.rect(xa, ya, max(xb, xa + 1), max(yb, ya + 1), color)

    def text(self, x, y, text: str, color=BLACK, scale: int = 2, anchor: str = "left") -> int:
        """Draw ``text`` with its top at ``y``; returns its width in pixels. Unknown characters draw as '?'."""
        text = str(text).upper()
        width = text_width(text, scale)
        if anchor == "right":
            x -= width
        elif anchor == "centre":
            x -= width // 2
        x, y = int(round(x)), int(round(y))
        for i, ch in enumerate(text):
            glyph = GLYPHS.get(ch, GLYPHS["?"])
            big = np.kron(glyph, np.ones((scale, scale), dtype=bool))
            gx = x + i * 6 * scale
            ys, xs = np.nonzero(big)
            ys, xs = ys + y, xs + gx
            ok = (xs >= 0) & (ys >= 0) & (xs < self.width) & (ys < self.height)
            self.image[ys[ok], xs[ok]] = color
        return width

    def vertical_text(self, x, y, text: str, color=BLACK, scale: int = 2) -> None:
        """Text read bottom to top, its left end at (x, y): drawn on a small canvas and turned."""
        width = max(text_width(text, scale), 1)
        tmp = Canvas(width, 7 * scale, background=(1, 2, 3))
        tmp.text(0, 0, text, color, scale)
        turned = np.rot90(tmp.image)
        mask = ~np.all(turned == (1, 2, 3), axis=-1)
        h, w = mask.shape
        x0, y0 = int(x), int(y) - h
        ys, xs = np.nonzero(mask)
        ok = (xs + x0 >= 0) & (ys + y0 >= 0) & (xs + x0 < self.width) & (ys + y0 < self.height)
        self.image[ys[ok] + y0, xs[ok] + x0] = turned[ys[ok], xs[ok]]


def text_width(text: str, scale: int = 2) -> int:
    return max(0, len(text) * 6 * scale - scale)


# ------------------------------------------------------------------------------------------ ROC figure
def roc_figure(curves, *, title: str = "ROC", width: int = 720, height: int = 720) -> np.ndarray:
    """ROC curves as an RGB image. ``curves``: list of dicts with ``label``, ``fpr``, ``tpr`` and optional
    ``eer`` (fpr, tpr) marked with a circle, as in Fig. 3.2 (false-positive rate across, true up)."""
    canvas = Canvas(width, height)
    left, top, right = 80, 50, 20
    legend_rows = sum(1 for c in curves if c.get("label"))
    bottom = 60 + 22 * legend_rows
    size = min(width - left - right, height - top - bottom)
    x0, y0 = left, top + size  # the plot's origin (fpr 0, tpr 0) in pixels

    def px(fpr, tpr):
        return x0 + np.asarray(fpr) * size, y0 - np.asarray(tpr) * size

    canvas.text(width // 2, 14, title, scale=2, anchor="centre")
    for v in np.linspace(0, 1, 6):
        gx, gy = px(v, v)
        canvas.polyline([gx, gx], [y0, y0 - size], LIGHT, 1)
        canvas.polyline([x0, x0 + size], [gy, gy], LIGHT, 1)
        canvas.text(gx, y0 + 8, f"{v:.1f}", scale=2, anchor="centre")
        canvas.text(x0 - 8, gy - 7, f"{v:.1f}", scale=2, anchor="right")
    canvas.polyline([x0, x0 + size], [y0, y0 - size], GREY, 1)  # chance
    canvas.polyline([x0, x0 + size, x0 + size, x0, x0], [y0, y0, y0 - size, y0 - size, y0], BLACK, 2)
    canvas.text(x0 + size / 2, y0 + 30, "FALSE POSITIVE RATE", scale=2, anchor="centre")
    canvas.vertical_text(14, y0 - size / 2 + text_width("TRUE POSITIVE RATE") / 2, "TRUE POSITIVE RATE")
    row = 0
    for i, curve in enumerate(curves):
        color = curve.get("color") or PALETTE[i % len(PALETTE)]
        xs, ys = px(curve["fpr"], curve["tpr"])
        canvas.polyline(xs, ys, color, curve.get("width", 3))
        if curve.get("eer") is not None:
            ex, ey = px(*curve["eer"])
            canvas.ring(float(ex), float(ey), 7, color, 2)
        if curve.get("label"):
            ly = y0 + 58 + 22 * row
            canvas.rect(x0, ly + 4, x0 + 30, ly + 10, color)
            canvas.text(x0 + 40, ly, curve["label"], scale=2)
            row += 1
    return canvas.image


# --------------------------------------------------------------------------------------- heat map figure
def heat_colour(z: np.ndarray, threshold: float, worst: float) -> np.ndarray:
    """Fig. 3.4's colours: black at or above ``threshold`` (natural), red just below it to yellow at
    ``worst`` and below (most unnatural). Returns (..., 3) uint8."""
    z = np.asarray(z, dtype=np.float64)
    span = max(threshold - worst, 1e-9)
    t = np.clip((threshold - z) / span, 0.0, 1.0)
    rgb = np.stack([np.full_like(t, 255.0), 255.0 * t, np.zeros_like(t)], axis=-1)
    rgb = np.where((z >= threshold)[..., None], 0.0, rgb)
    rgb = np.where(np.isnan(z)[..., None], 90.0, rgb)
    return rgb.astype(np.uint8)


def heat_map_figure(matrix, row_labels, column_labels, column_groups, threshold: float, *, title: str = "",
                    worst: float | None = None, cell: int = 18) -> np.ndarray:
    """Rows = clips, columns = models (Fig. 3.4). ``column_groups``: list of (name, first, count) bands
    drawn under the columns (A joints, B limbs, C full body). NaN cells are grey."""
    z = np.asarray(matrix, dtype=np.float64)
    rows, cols = z.shape
    finite = z[np.isfinite(z)]
    if worst is None:
        worst = float(np.percentile(finite, 5)) if finite.size else threshold - 1.0
        worst = min(worst, threshold - 1.0)
    label_w = max([text_width(r, 1) for r in row_labels] + [40]) + 12
    head = 30 + max([text_width(c, 1) for c in column_labels] + [0]) + 6
    width = label_w + cols * cell + 20
    height = head + rows * cell + 60
    canvas = Canvas(width, height)
    canvas.text(8, 8, title, scale=2)
    colours = heat_colour(z, threshold, worst)
    for r in range(rows):
        y = head + r * cell
        canvas.text(label_w - 6, y + (cell - 7) // 2, row_labels[r], scale=1, anchor="right")
        for c in range(cols):
            x = label_w + c * cell
            canvas.rect(x, y, x + cell - 1, y + cell - 1, tuple(int(v) for v in colours[r, c]))
    for c, name in enumerate(column_labels):
        canvas.vertical_text(label_w + c * cell + (cell - 7) // 2, head - 4, name, scale=1)
    base = head + rows * cell + 6
    for name, first, count in column_groups:
        x_a, x_b = label_w + first * cell, label_w + (first + count) * cell - 2
        canvas.rect(x_a, base, x_b, base + 3, BLACK)
        canvas.text((x_a + x_b) / 2, base + 8, name, scale=2, anchor="centre")
    # a colour key: natural, threshold, worst
    key_y = base + 30
    canvas.rect(label_w, key_y, label_w + 12, key_y + 12, BLACK)
    canvas.text(label_w + 16, key_y + 3, f">= {threshold:.2f}", scale=1)
    ramp = heat_colour(np.linspace(threshold - 1e-9, worst, 60), threshold, worst)
    for i, colour in enumerate(ramp):
        canvas.rect(label_w + 80 + i, key_y, label_w + 81 + i, key_y + 12, tuple(int(v) for v in colour))
    canvas.text(label_w + 146, key_y + 3, f"<= {worst:.2f}", scale=1)
    return canvas.image
