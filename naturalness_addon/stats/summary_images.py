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
silhouette is the union of those, tested at pixel centres (``silhouette`` tests every pixel, the
reference; ``silhouette_counts`` finds the same pixels row by row, the fast path). The summary is the
per-pixel mean of the silhouettes over frames, shown as log(mean) mapped linearly from the smallest
non-zero mean (blue) to 1 (dark red), background white.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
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


TINY = 1e-9  # pixels: the tilt given to horizontal bones and points (then no row needs a case of its own)
MIN_FRAMES_PER_THREAD = 32  # fewer frames are not worth a thread


def silhouette_counts(a: np.ndarray, b: np.ndarray, radii: np.ndarray, size: int,
                      chunk_spans: int = 2_000_000, threads: int | None = None) -> np.ndarray:
    """(size, size) int64: in how many frames each pixel centre is inside the union of the frame's capsules.

    ``a``, ``b``: (F, B, 2) pixel endpoints (col, row); ``radii``: (B,) or (F, B) pixels. Equals summing
    :func:`silhouette` over frames (the same test, dist(centre, segment) <= r, tested against it), by scan
    lines instead of pixels: a capsule meets a pixel row in one run of pixels, found in closed form (a
    capsule is convex: the run spans those of its two end discs and its band); each frame's runs on a row are
    merged (sorted, overlaps joined) so its union counts once; every merged run adds +1 at its first pixel
    and -1 past its last into a difference image, summed along rows at the end. The work goes with the
    figures' rows, not their pixels. ``chunk_spans`` bounds the memory (about 100 bytes a run, per thread).
    ``threads`` (default: the machine's cores, at most 4) share the frames: NumPy releases the GIL in
    the work that counts, so two threads take about half the time on two cores.
    """
    n = a.shape[0]
    threads = min(os.cpu_count() or 1, 4) if threads is None else int(threads)
    parts = [p for p in np.array_split(np.arange(n), max(1, min(threads, n // MIN_FRAMES_PER_THREAD))) if p.size]
    if len(parts) <= 1:
        return _silhouette_counts(a, b, radii, size, chunk_spans)
    radii = np.asarray(radii, float)
    with ThreadPoolExecutor(len(parts)) as pool:
        counts = pool.map(lambda p: _silhouette_counts(a[p], b[p], radii[p] if radii.ndim == 2 else radii, size,
                                                       chunk_spans), parts)
        return sum(counts)


def _silhouette_counts(a, b, radii, size: int, chunk_spans: int) -> np.ndarray:
    n, bones = a.shape[:2]
    if n == 0:
        return np.zeros((size, size), np.int64)
    rad = np.broadcast_to(np.asarray(radii, float), (n, bones)).ravel()
    a, b = a.reshape(-1, 2), b.reshape(-1, 2)
    down = (b[:, 1] >= a[:, 1])[:, None]  # each capsule from its upper end (a capsule is symmetric)
    top, bottom = np.where(down, a, b), np.where(down, b, a)
    ax, ay = top[:, 0], top[:, 1]
    dx, dy = bottom[:, 0] - ax, np.maximum(bottom[:, 1] - ay, TINY)  # horizontal bones, points: tilted by TINY
    # rows whose centre (row + 0.5) may meet each capsule (from ay - r down to ay + dy + r), clipped to the image
    first = np.clip(np.ceil(ay - rad - 0.5), 0, size).astype(np.int64)
    last = np.clip(np.floor(ay + dy + rad - 0.5), -1, size - 1).astype(np.int64)
    rows_of = np.maximum(last - first + 1, 0)
    frame_end = np.cumsum(rows_of.reshape(n, bones).sum(axis=1))
    bits = int(size).bit_length()  # a column 0..size fits in ``bits`` bits
    diff = np.zeros(size * (size + 1), np.int64)
    f0 = 0
    while f0 < n:  # whole frames, about chunk_spans runs at a time
        done = int(frame_end[f0 - 1]) if f0 else 0
        f1 = max(f0 + 1, int(np.searchsorted(frame_end, done + chunk_spans, side="right")))
        capsules = np.arange(f0 * bones, f1 * bones)
        count = rows_of[capsules]
        idx = np.repeat(capsules, count)
        if idx.size:
            offset = np.arange(idx.size) - np.repeat(np.cumsum(count) - count, count)
            row = first[idx] + offset
            lo, hi = _capsule_runs(ax[idx], (row + 0.5) - ay[idx], dx[idx], dy[idx], rad[idx])
            c_lo = np.clip(np.ceil(lo - 0.5), 0, size).astype(np.int64)
            c_end = np.clip(np.floor(hi - 0.5) + 1, 0, size).astype(np.int64)  # exclusive
            keep = c_end > c_lo
            group = (idx[keep] // bones - f0) * size + row[keep]  # (frame in the chunk, row)
            key = np.sort((group << (2 * bits)) | (c_lo[keep] << bits) | c_end[keep])  # by group, then start
            group, start, end = key >> (2 * bits), (key >> bits) & ((1 << bits) - 1), key & ((1 << bits) - 1)
            # the farthest end so far within the group (group ascending: the running max restarts with it)
            reach = np.maximum.accumulate((group << bits) | end) & ((1 << bits) - 1)
            new = np.ones(key.size, bool)
            new[1:] = (group[1:] != group[:-1]) | (start[1:] >= reach[:-1])
            heads = np.flatnonzero(new)
            tails = np.append(heads[1:], key.size) - 1
            rows = group[heads] % size
            diff += np.bincount(rows * (size + 1) + start[heads], minlength=diff.size)
            diff -= np.bincount(rows * (size + 1) + reach[tails], minlength=diff.size)
        f0 = f1
    return np.cumsum(diff.reshape(size, size + 1), axis=1)[:, :size]


def _capsule_runs(ax, y, dx, dy, r):
    """(lo, hi) x-extent of {x : dist((x, y), segment) <= r} for capsules from (ax, 0) to (ax + dx, dy),
    dy > 0, on the line at height ``y`` (relative to the capsule's start) within the capsule's height.

    The right end is the largest x + sqrt(r^2 - (y - t dy)^2) over the discs at t in [0, 1] that meet the
    line: a concave function of t, so its maximum is its stationary point (where the outline's normal is
    horizontal, y - t dy = -dx r / L) clipped to those t; the left end likewise (+dx r / L)."""
    inv = 1.0 / dy
    first, last = np.maximum((y - r) * inv, 0.0), np.minimum((y + r) * inv, 1.0)  # the discs meeting the line
    tangent = dx * r / np.sqrt(dx * dx + dy * dy)
    ends = []
    for w, side in ((tangent, -1.0), (-tangent, 1.0)):
        t = np.minimum(np.maximum((y - w) * inv, first), last)
        off = y - t * dy
        ends.append(ax + t * dx + side * np.sqrt(np.maximum(r * r - off * off, 0.0)))
    return ends[0], ends[1]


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
