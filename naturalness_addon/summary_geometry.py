"""Geometry for summary images rendered by Blender (thesis §4.5): posed capsule figures, one mesh per batch.

Pure NumPy. Poses come from :func:`stats.summary_images.posed_segments` (root at the origin, yaw undone)
and are laid out for an orthographic camera in *pixel units* of the summary frame: x = image column,
y = image row (down), z = depth. Each pose and view becomes a capsule figure (one closed capsule per bone,
constant radius, as the NumPy rasteriser uses) placed in its own cell of an atlas, shifted by a whole
number of pixels. An orthographic render samples pixel centres, so a shift by whole pixels moves the
silhouette without changing it: each cell is an exact binary silhouette of one pose, and summing the
cells back at their places counts, per pixel, how many poses cover it (not an approximation by blending).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .core.errors import NaturalnessError
from .stats.summary_images import VIEWS, Frame

#: Pixels of empty border around each cell, so neighbouring silhouettes never touch.
CELL_MARGIN = 2


class SummaryGeometryError(NaturalnessError, ValueError):
    """Arguments the summary geometry cannot use (sizes, views, shapes)."""


@dataclass(frozen=True)
class CapsuleTemplate:
    """A closed capsule along an axis as vertex recipes: position = start + axis * (along * length +
    cap * radius) + radius * (radial[0] * u + radial[1] * w), (u, w) perpendicular to the axis."""

    along: np.ndarray  # (V,) 0 at the start ring/cap, 1 at the end's
    cap: np.ndarray  # (V,) extra distance along the axis, in radii (hemispherical caps)
    radial: np.ndarray  # (V, 2) cosine and sine parts, in radii
    triangles: np.ndarray  # (T, 3) vertex indices

    @property
    def n_vertices(self) -> int:
        return int(self.along.size)


def capsule_template(segments: int = 12, rings: int = 3) -> CapsuleTemplate:
    """Capsule with ``segments`` around and ``rings`` per hemisphere. The radius is scaled so a ring's
    polygon has the mean width (perimeter / pi) of its circle: seen from any side, the polygonal tube is
    then as wide as the true capsule on average (an inscribed polygon would be narrower by up to
    1 - cos(pi/segments), 3.4% for 12 segments)."""
    if segments < 3 or rings < 1:
        raise SummaryGeometryError(f"expected segments >= 3 and rings >= 1, found {segments} and {rings}")
    width_scale = np.pi / (segments * np.sin(np.pi / segments))
    theta = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    along, cap, radial = [0.0], [-1.0], [(0.0, 0.0)]
    profile = [(0.0, -np.cos(np.pi / 2 * k / rings), np.sin(np.pi / 2 * k / rings)) for k in range(1, rings + 1)]
    profile += [(1.0, np.sin(np.pi / 2 * k / rings), np.cos(np.pi / 2 * k / rings)) for k in range(rings)]
    for a, c, s in profile:
        along += [a] * segments
        cap += [c] * segments
        radial += list(zip(s * width_scale * np.cos(theta), s * width_scale * np.sin(theta)))
    along.append(1.0)
    cap.append(1.0)
    radial.append((0.0, 0.0))
    top, n_rings = len(along) - 1, len(profile)
    tris = [(0, 1 + (j + 1) % segments, 1 + j) for j in range(segments)]
    for i in range(n_rings - 1):
        for j in range(segments):
            a, b = 1 + i * segments + j, 1 + i * segments + (j + 1) % segments
            tris += [(a, b, b + segments), (a, b + segments, a + segments)]
    last = 1 + (n_rings - 1) * segments
    tris += [(last + j, last + (j + 1) % segments, top) for j in range(segments)]
    return CapsuleTemplate(np.array(along), np.array(cap), np.array(radial, float), np.array(tris, np.int64))


def view_points(points: np.ndarray, view: str, frame: Frame) -> np.ndarray:
    """(..., 3) metres about the root -> (..., 3) pixels of ``frame``: (column, row, depth).

    Columns and rows match :mod:`stats.summary_images` (pixel centres at +0.5); depth is the remaining
    axis in pixels, its sign chosen so (column, row, depth) stays right-handed."""
    if view not in VIEWS:
        raise SummaryGeometryError(f"expected a view among {', '.join(VIEWS)}, found {view!r}")
    right, up, sign = VIEWS[view]
    scale = frame.size / frame.span
    col = (sign * points[..., right] - frame.centre[0]) * scale + frame.size / 2
    row = (frame.centre[1] - points[..., up]) * scale + frame.size / 2
    basis = np.eye(3)
    depth_direction = np.cross(sign * basis[right], -basis[up])  # column x row
    depth = points @ depth_direction * scale
    return np.stack([col, row, depth], axis=-1)


def capsule_vertices(starts: np.ndarray, ends: np.ndarray, radii: np.ndarray,
                     template: CapsuleTemplate) -> np.ndarray:
    """(N, B, V, 3) vertices of N figures of B capsules from ``starts``/``ends`` (N, B, 3), ``radii`` (B,)
    or (N, B)."""
    axis = ends - starts
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    direction = np.where(length > 1e-12, axis / np.where(length > 1e-12, length, 1.0), [0.0, 0.0, 1.0])
    # a perpendicular u: cross with the coordinate axis least aligned with the direction
    helper = np.zeros_like(direction)
    helper[np.arange(direction.shape[0])[:, None], np.arange(direction.shape[1])[None, :],
           np.argmin(np.abs(direction), axis=-1)] = 1.0
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = np.cross(direction, u)
    r = np.broadcast_to(np.asarray(radii, float), starts.shape[:2])[..., None, None]
    offset = (template.along[:, None] * length[..., None, :]
              + template.cap[:, None] * r) * direction[..., None, :]  # (N, B, V, 3)
    offset = offset + r * (template.radial[:, 0, None] * u[..., None, :] + template.radial[:, 1, None] * w[..., None, :])
    return starts[..., None, :] + offset


def stadium_vertices(starts: np.ndarray, ends: np.ndarray, radii: np.ndarray, arc: int = 8) -> np.ndarray:
    """(N, B, 2 * arc + 2, 3) outlines of the 2-D capsules ("stadiums") from ``starts`` to ``ends``
    ((N, B, 3) pixels; the depth is kept from the start), ``radii`` (B,) or (N, B).

    In an orthographic view a capsule's silhouette is exactly a stadium, so one flat convex polygon per
    bone (its vertices in order) draws the same silhouette as a tessellated 3-D capsule with a tenth of
    the triangles. Each end is
    a half circle of ``arc`` edges; the radius is scaled so the whole outline (2 * arc edges) has the
    circle's perimeter, neither inside nor outside it on average."""
    a, b = starts[..., :2], ends[..., :2]
    axis = b - a
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    direction = np.where(length > 1e-9, axis / np.where(length > 1e-9, length, 1.0), [1.0, 0.0])
    normal = np.stack([-direction[..., 1], direction[..., 0]], axis=-1)
    n = 2 * arc
    r = np.broadcast_to(np.asarray(radii, float), starts.shape[:2])[..., None, None] * (np.pi / (n * np.sin(np.pi / n)))
    angles = np.linspace(-np.pi / 2, np.pi / 2, arc + 1)  # about the end, from -normal through +direction
    cos, sin = np.cos(angles)[:, None], np.sin(angles)[:, None]
    around_b = b[..., None, :] + r * (cos * direction[..., None, :] + sin * normal[..., None, :])
    around_a = a[..., None, :] - r * (cos * direction[..., None, :] + sin * normal[..., None, :])
    outline = np.concatenate([around_b, around_a], axis=-2)  # counter-clockwise, convex
    depth = np.broadcast_to(starts[..., None, 2:3], outline.shape[:-1] + (1,))
    return np.concatenate([outline, depth], axis=-1)


def figure_triangles(n_figures: int, n_bones: int, template: CapsuleTemplate) -> np.ndarray:
    """(n_figures * n_bones * T, 3) triangle indices of as many capsules, vertex blocks in order."""
    base = np.arange(n_figures * n_bones)[:, None, None] * template.n_vertices
    return (base + template.triangles[None]).reshape(-1, 3)


def cell_boxes(starts_px: np.ndarray, ends_px: np.ndarray, radii_px: np.ndarray,
               margin: int = CELL_MARGIN) -> np.ndarray:
    """(N, 4) integer (col0, row0, col1, row1) pixel boxes, end exclusive, holding each figure's silhouette
    with ``margin`` pixels to spare (radii (B,) or (N, B), padded for the template's area scaling)."""
    pad = np.broadcast_to(np.asarray(radii_px, float), starts_px.shape[:2])[..., None] * 1.1
    lo = np.minimum(starts_px[..., :2], ends_px[..., :2]) - pad
    hi = np.maximum(starts_px[..., :2], ends_px[..., :2]) + pad
    lo = np.floor(lo.min(axis=1)).astype(np.int64) - margin
    hi = np.ceil(hi.max(axis=1)).astype(np.int64) + margin
    return np.concatenate([lo, hi], axis=1)


@dataclass(frozen=True)
class Placement:
    """Where one figure's box goes in an atlas: atlas index and the box's top-left corner there."""

    atlas: int
    col: int
    row: int


def pack_boxes(sizes: np.ndarray, width: int, height: int) -> list[Placement]:
    """Shelf packing of (N, 2) (width, height) boxes, in the order given, into atlases of width x height.

    Rows ("shelves") are filled left to right; a box too wide for the rest of a shelf opens the next shelf,
    a shelf that does not fit opens the next atlas. Boxes larger than an atlas are an error."""
    sizes = np.asarray(sizes, np.int64)
    too_big = np.flatnonzero((sizes[:, 0] > width) | (sizes[:, 1] > height))
    if too_big.size:
        w, h = sizes[too_big[0]]
        raise SummaryGeometryError(f"expected boxes within the {width}x{height} atlas, found one of {w}x{h}")
    out, atlas, x, y, shelf = [], 0, 0, 0, 0
    for w, h in sizes:
        if x + w > width:
            x, y, shelf = 0, y + shelf, 0
        if y + h > height:
            atlas, x, y, shelf = atlas + 1, 0, 0, 0
        out.append(Placement(atlas, int(x), int(y)))
        x += w
        shelf = max(shelf, h)
    return out


def add_cells(counts: np.ndarray, mask: np.ndarray, boxes: np.ndarray, placements, atlas: int) -> int:
    """Add each figure's cell of binary ``mask`` (an atlas, rows from the top) back into ``counts`` at its
    box; cells outside the frame are clipped. Returns how many figures were added."""
    size_r, size_c = counts.shape
    added = 0
    for (c0, r0, c1, r1), p in zip(boxes, placements):
        if p.atlas != atlas:
            continue
        fc0, fr0, fc1, fr1 = max(c0, 0), max(r0, 0), min(c1, size_c), min(r1, size_r)
        added += 1
        if fc1 <= fc0 or fr1 <= fr0:
            continue
        counts[fr0:fr1, fc0:fc1] += mask[p.row + fr0 - r0:p.row + fr1 - r0, p.col + fc0 - c0:p.col + fc1 - c0]
    return added
