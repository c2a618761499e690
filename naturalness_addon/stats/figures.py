"""PNG figures of chapter 4 drawn with NumPy alone (no matplotlib): colour-mapped arrays and line plots.

There is no text in these images; the report names what each axis and colour means.
"""
from __future__ import annotations

import numpy as np

#: A "jet"-like colour map (the thesis's figures use one): dark blue, blue, cyan, yellow, red, dark red.
_JET = np.array([[0, 0, 128], [0, 0, 255], [0, 255, 255], [255, 255, 0], [255, 0, 0], [128, 0, 0]], float)
#: Distinct colours for groups (normalized-cut labels) and curves.
PALETTE = np.array([[228, 26, 28], [55, 126, 184], [77, 175, 74], [152, 78, 163], [255, 127, 0],
                    [255, 255, 51], [166, 86, 40], [247, 129, 191], [153, 153, 153], [0, 0, 0]], np.uint8)


def colormap(values) -> np.ndarray:
    """uint8 RGB (..., 3) of ``values`` in [0, 1] (clipped) through the jet-like map."""
    v = np.clip(np.nan_to_num(np.asarray(values, dtype=np.float64)), 0, 1) * (len(_JET) - 1)
    i = np.minimum(v.astype(int), len(_JET) - 2)
    t = (v - i)[..., None]
    return np.round(_JET[i] * (1 - t) + _JET[i + 1] * t).astype(np.uint8)


def log_intensity(counts) -> np.ndarray:
    """log(1 + counts) scaled to [0, 1] by its maximum (the thesis's "proportional to the log")."""
    c = np.log1p(np.maximum(np.asarray(counts, dtype=np.float64), 0))
    top = c.max() if c.size else 0.0
    return c / top if top > 0 else c


def enlarge(image: np.ndarray, sy: int, sx: int) -> np.ndarray:
    return np.repeat(np.repeat(image, sy, axis=0), sx, axis=1)


def log_density_columns(counts: np.ndarray, column_width: int = 8, gap: int = 1) -> np.ndarray:
    """Fig. 4.2/4.3 style: one column per DOF (counts (bins, dofs)), value up, log-density colour."""
    rgb = colormap(log_intensity(counts))[::-1]  # highest bin at the top
    bins, dofs = counts.shape
    out = np.full((bins, dofs * (column_width + gap) + gap, 3), 255, np.uint8)
    for j in range(dofs):
        x0 = gap + j * (column_width + gap)
        out[:, x0:x0 + column_width] = rgb[:, j:j + 1]
    return out


def tile(images: list[np.ndarray], columns: int, gap: int = 4) -> np.ndarray:
    """Images (same size) in a grid with white gaps, row-major."""
    h, w = images[0].shape[:2]
    rows = -(-len(images) // columns)
    out = np.full((rows * (h + gap) + gap, columns * (w + gap) + gap, 3), 255, np.uint8)
    for k, im in enumerate(images):
        r, c = divmod(k, columns)
        out[gap + r * (h + gap):gap + r * (h + gap) + h, gap + c * (w + gap):gap + c * (w + gap) + w] = im
    return out


def swing_image(counts: np.ndarray, scale: int = 2) -> np.ndarray:
    """A 2-D swing histogram (e1 bins, e2 bins): e1 to the right, e2 up, log-density colour."""
    return enlarge(colormap(log_intensity(counts.T[::-1])), scale, scale)


def matrix_image(matrix: np.ndarray, labels=None, cell: int = 10, bar: int = 12) -> np.ndarray:
    """Fig. 4.12 style: the matrix (diagonal painted at the maximum) and a group colour bar underneath."""
    m = np.array(matrix, dtype=np.float64)
    off = m[~np.eye(m.shape[0], dtype=bool)]
    top = off.max() if off.size and off.max() > 0 else 1.0
    np.fill_diagonal(m, top)
    image = enlarge(colormap(m / top), cell, cell)
    if labels is None:
        return image
    strip = enlarge(PALETTE[np.asarray(labels) % len(PALETTE)][None, :, :], bar, cell)
    return np.concatenate([image, np.full((4, image.shape[1], 3), 255, np.uint8), strip], axis=0)


def line_plot(series: list[np.ndarray], width: int = 640, height: int = 400, ymin=None, ymax=None,
              margin: int = 20) -> np.ndarray:
    """Curves y(x = 1..n) in PALETTE order on a white canvas with a grey frame; y is linear."""
    ys = [np.asarray(s, dtype=np.float64) for s in series]
    finite = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.zeros(1)
    lo = float(finite.min()) if ymin is None else ymin
    hi = float(finite.max()) if ymax is None else ymax
    hi = hi if hi > lo else lo + 1.0
    n = max(len(y) for y in ys)
    out = np.full((height, width, 3), 255, np.uint8)
    out[margin - 1, margin - 1:width - margin + 1] = out[height - margin, margin - 1:width - margin + 1] = 160
    out[margin - 1:height - margin + 1, margin - 1] = out[margin - 1:height - margin + 1, width - margin] = 160
    for k, y in enumerate(ys):
        px = margin + (np.arange(len(y)) / max(n - 1, 1)) * (width - 2 * margin - 1)
        py = height - margin - 1 - (y - lo) / (hi - lo) * (height - 2 * margin - 1)
        colour = PALETTE[k % len(PALETTE)]
        for a in range(len(y) - 1):
            if not (np.isfinite(py[a]) and np.isfinite(py[a + 1])):
                continue
            steps = int(max(abs(px[a + 1] - px[a]), abs(py[a + 1] - py[a]))) + 2
            xs = np.round(np.linspace(px[a], px[a + 1], steps)).astype(int)
            yy = np.round(np.clip(np.linspace(py[a], py[a + 1], steps), margin, height - margin - 1)).astype(int)
            for dy in (0, 1):
                out[np.clip(yy + dy, 0, height - 1), xs] = colour
    return out
