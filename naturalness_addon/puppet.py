"""Mesh geometry of a simple human-like figure: one tapered capsule per bone, in the bone's own frame.

Armatures do not show up in final renders, so renders (flagged clips, summary images) skin the skeleton
with these capsules, each parented to its bone. Pure NumPy; the Blender layer only turns the arrays into
meshes.
"""
from __future__ import annotations

import numpy as np

#: Relative thickness of the figure's segments (radius as a fraction of stature, at the bone's head).
SEGMENT_RADIUS = {
    "lowerback": 0.075, "upperback": 0.08, "thorax": 0.085, "lowerneck": 0.03, "upperneck": 0.03, "head": 0.055,
    "lfemur": 0.045, "rfemur": 0.045, "ltibia": 0.035, "rtibia": 0.035, "lfoot": 0.022, "rfoot": 0.022,
    "ltoes": 0.018, "rtoes": 0.018, "lhipjoint": 0.045, "rhipjoint": 0.045,
    "lclavicle": 0.03, "rclavicle": 0.03, "lhumerus": 0.03, "rhumerus": 0.03, "lradius": 0.025, "rradius": 0.025,
    "lwrist": 0.02, "rwrist": 0.02, "lhand": 0.02, "rhand": 0.02, "lfingers": 0.012, "rfingers": 0.012,
    "lthumb": 0.01, "rthumb": 0.01,
}


def capsule(length: float, radius_head: float, radius_tail: float | None = None, *,
            segments: int = 12, rings: int = 4) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """A closed capsule along +Y from 0 to ``length`` (Blender's bone axis), as (vertices (N,3), faces).

    Hemispherical caps of the end radii; ``faces`` is a list of index tuples (triangles at the two poles,
    quads elsewhere) with outward winding."""
    if not (length >= 0 and radius_head > 0) or segments < 3 or rings < 1:
        raise ValueError(f"expected length >= 0, radius > 0, segments >= 3, rings >= 1; found length={length}, "
                         f"radius={radius_head}, segments={segments}, rings={rings}")
    radius_tail = radius_head if radius_tail is None else radius_tail
    angles = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    profile = []  # (y, r) of the rings between the poles, head to tail
    for k in range(1, rings + 1):
        a = -np.pi / 2 + (np.pi / 2) * k / rings
        profile.append((radius_head * np.sin(a), radius_head * np.cos(a)))
    for k in range(0, rings):
        a = (np.pi / 2) * k / rings
        profile.append((length + radius_tail * np.sin(a), radius_tail * np.cos(a)))
    rings_v = [np.stack([r * np.cos(angles), np.full(segments, y), r * np.sin(angles)], axis=1) for y, r in profile]
    verts = np.concatenate([[[0.0, -radius_head, 0.0]], *rings_v, [[0.0, length + radius_tail, 0.0]]])
    n_rings, top = len(profile), len(verts) - 1
    faces = []
    for j in range(segments):
        faces.append((0, 1 + j, 1 + (j + 1) % segments))
    for i in range(n_rings - 1):
        for j in range(segments):
            a, b = 1 + i * segments + j, 1 + i * segments + (j + 1) % segments
            faces.append((a, a + segments, b + segments, b))
    last = 1 + (n_rings - 1) * segments
    for j in range(segments):
        faces.append((last + j, top, last + (j + 1) % segments))
    return verts, faces


def figure_radius(bone: str, stature: float) -> float:
    return SEGMENT_RADIUS.get(bone, 0.02) * stature
