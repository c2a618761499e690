"""Summary images (thesis §4.5) by a pure NumPy software rasteriser: the reference the Blender renders
are compared with.

Every pose is taken without global translation and yaw: forward kinematics (``core.kinematics``), the
root's position subtracted, and the root's heading (the twist of its world rotation about the world
vertical Y, from :func:`.twist_swing.swing_twist`) undone, so every frame faces the rest heading. The
figure is one capsule per bone (from its start to its end, radius ``puppet.figure_radius(bone,
stature)``, the same proportions as the add-on's render puppet, ``stature`` the rest pose's height).

Projection is orthographic: ``front`` looks along the root's rest Z axis (image right = +X, the
subject's left, up = +Y); ``side`` looks along -X (image right = -Z). The orthographic image of a
capsule is exactly a 2-D capsule (a disc swept along the projected segment), so each frame's
silhouette is the union of those, tested at pixel centres. The summary is the per-pixel mean of the
silhouettes over frames, shown as log(mean) mapped linearly from the smallest non-zero mean (blue) to 1
(dark red), background white.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.amc import Motion
from ..core.asf import Skeleton
from ..core.kinematics import forward_kinematics
from ..core.rotations import matrix_to_quat, quat_conj, quat_to_matrix
from ..puppet import figure_radius
from .corpus import CorpusError
from .figures import colormap
from .twist_swing import swing_twist

VIEWS = {"front": (0, 1, 1.0), "side": (2, 1, -1.0)}  # view -> (world axis to image right, up, sign of right)


@dataclass(frozen=True)
class Frame:
    """The square of world space (metres, about the root) that the image covers."""

    size: int = 256  # pixels per side
    centre: tuple[float, float] = (0.0, -0.1)  # (right, up) at the image centre
    span: float = 2.6  # metres across


def rest_stature(skeleton: Skeleton) -> float:
    """Height (m) of the rest pose: the vertical extent of the joint positions at zero angles."""
    zero = Motion({b: np.zeros((1, len(d))) for b, d in skeleton.channel_layout()},
                  dict(skeleton.channel_layout()), np.array([1]))
    y = forward_kinematics(skeleton, zero).ends[0, :, 1]
    return float(y.max() - y.min())


def posed_segments(skeleton: Skeleton, motion: Motion, step: int = 1):
    """(starts (F, B, 3), ends (F, B, 3), radii (B,), names): root at the origin, heading removed."""
    fk = forward_kinematics(skeleton, motion.take(slice(None, None, step)))
    root = fk.ends[:, :1, :]
    _, heading = swing_twist(quat_conj(matrix_to_quat(fk.rotations[:, 0])), (0.0, 1.0, 0.0))
    undo = quat_to_matrix(heading)  # conj(q) = swing * heading  =>  q = heading^-1 * ..., so apply heading
    starts = np.einsum("fij,fbj->fbi", undo, fk.starts[:, 1:] - root)
    ends = np.einsum("fij,fbj->fbi", undo, fk.ends[:, 1:] - root)
    stature = rest_stature(skeleton)
    names = fk.names[1:]
    return starts, ends, np.array([figure_radius(b, stature) for b in names]), names


def _pixel_coordinates(points: np.ndarray, view: str, frame: Frame) -> np.ndarray:
    right, up, sign = VIEWS[view]
    scale = frame.size / frame.span
    col = (sign * points[..., right] - frame.centre[0]) * scale + frame.size / 2
    row = (frame.centre[1] - points[..., up]) * scale + frame.size / 2
    return np.stack([col, row], axis=-1)


def silhouette(a: np.ndarray, b: np.ndarray, radii: np.ndarray, size: int) -> np.ndarray:
    """(size, size) bool: union of 2-D capsules from a[k] to b[k] (pixels, (col, row)) of radius radii[k]."""
    mask = np.zeros((size, size), bool)
    lo = np.floor(np.minimum(a, b) - radii[:, None]).astype(int)
    hi = np.ceil(np.maximum(a, b) + radii[:, None]).astype(int)
    c0, r0 = np.clip(lo.min(0), 0, size)
    c1, r1 = np.clip(hi.max(0) + 1, 0, size)
    if c1 <= c0 or r1 <= r0:
        return mask
    cols = np.arange(c0, c1) + 0.5
    rows = np.arange(r0, r1) + 0.5
    px, py = cols[None, None, :], rows[None, :, None]
    ax, ay = a[:, 0, None, None], a[:, 1, None, None]
    dx, dy = (b[:, 0] - a[:, 0])[:, None, None], (b[:, 1] - a[:, 1])[:, None, None]
    length2 = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    ex, ey = px - ax - t * dx, py - ay - t * dy
    inside = (ex * ex + ey * ey <= (radii * radii)[:, None, None]).any(axis=0)
    mask[r0:r1, c0:c1] = inside
    return mask


def silhouette_counts(a: np.ndarray, b: np.ndarray, radii: np.ndarray, size: int, chunk: int = 128) -> np.ndarray:
    """(size, size) int: in how many frames each pixel is inside the union of the frame's capsules.

    ``a``, ``b``: (F, B, 2) pixel endpoints. Vectorised over frames: each bone is evaluated in a window of
    fixed size (its largest extent over the frames) placed per frame on a padded canvas, and the windows
    are OR-ed in, so each frame's union counts once. Equals summing :func:`silhouette` over frames.
    """
    n, bones = a.shape[:2]
    lo = np.floor(np.minimum(a, b) - radii[None, :, None]).astype(int)  # (F, B, 2)
    extent = (np.ceil(np.maximum(a, b) + radii[None, :, None]).astype(int) - lo + 1).max(axis=0)  # (B, 2)
    pad = int(extent.max()) + 1
    counts = np.zeros((size, size), np.int64)
    for f0 in range(0, n, chunk):
        f1 = min(n, f0 + chunk)
        m = f1 - f0
        canvas = np.zeros((m, size + 2 * pad, size + 2 * pad), bool)
        for k in range(bones):
            wc, wr = extent[k]
            c0 = np.clip(lo[f0:f1, k, 0], -pad, size)  # (m,)
            r0 = np.clip(lo[f0:f1, k, 1], -pad, size)
            px = (c0[:, None] + np.arange(wc)[None, :] + 0.5)[:, None, :]  # (m, 1, wc)
            py = (r0[:, None] + np.arange(wr)[None, :] + 0.5)[:, :, None]  # (m, wr, 1)
            ax, ay = a[f0:f1, k, 0, None, None], a[f0:f1, k, 1, None, None]
            dx = (b[f0:f1, k, 0] - a[f0:f1, k, 0])[:, None, None]
            dy = (b[f0:f1, k, 1] - a[f0:f1, k, 1])[:, None, None]
            length2 = dx * dx + dy * dy
            t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
            ex, ey = px - ax - t * dx, py - ay - t * dy
            inside = ex * ex + ey * ey <= radii[k] * radii[k]  # (m, wr, wc)
            rows = (r0 + pad)[:, None, None] + np.arange(wr)[None, :, None]
            cols = (c0 + pad)[:, None, None] + np.arange(wc)[None, None, :]
            frames = np.arange(m)[:, None, None]
            canvas[frames, rows, cols] |= inside
        counts += canvas[:, pad:pad + size, pad:pad + size].sum(axis=0)
    return counts


class SummaryAccumulator:
    """Silhouette counts per view, added clip by clip; ``image(view)`` gives the colour summary."""

    def __init__(self, frame: Frame = Frame(), views=tuple(VIEWS)):
        unknown = [v for v in views if v not in VIEWS]
        if unknown:
            raise CorpusError(f"expected views among {', '.join(VIEWS)}, found {', '.join(unknown)}")
        self.frame, self.views = frame, tuple(views)
        self.counts = {v: np.zeros((frame.size, frame.size), np.int64) for v in self.views}
        self.frames = 0

    def add(self, skeleton: Skeleton, motion: Motion, step: int = 1) -> None:
        starts, ends, radii, _ = posed_segments(skeleton, motion, step)
        scale = self.frame.size / self.frame.span
        for v in self.views:
            a, b = _pixel_coordinates(starts, v, self.frame), _pixel_coordinates(ends, v, self.frame)
            self.counts[v] += silhouette_counts(a, b, radii * scale, self.frame.size)
        self.frames += starts.shape[0]

    def mean(self, view: str) -> np.ndarray:
        if self.frames == 0:
            raise CorpusError("expected at least one frame, found none")
        return self.counts[view] / self.frames

    def image(self, view: str) -> np.ndarray:
        return log_intensity_image(self.mean(view))


def log_intensity_image(mean: np.ndarray) -> np.ndarray:
    """RGB uint8: log(mean) mapped linearly from the smallest non-zero mean (0) to 1 (1); zeros white."""
    out = np.full(mean.shape + (3,), 255, np.uint8)
    lit = mean > 0
    if not lit.any():
        return out
    low = np.log(mean[lit].min())
    value = (np.log(mean[lit]) - low) / (0.0 - low) if low < 0 else np.ones(int(lit.sum()))
    out[lit] = colormap(value)
    return out
