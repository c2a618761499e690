"""Flagged frame ranges as timeline markers, and the per-frame naturalness curve as an animated property.

Markers: ``NAT> start-end why: bones`` at the first frame of each flagged range (what gives it away, then the
bones it names; Blender cuts a marker's name at 63 characters) and ``NAT< start-end`` at its last
(markers have no custom properties, so the prefix is what marks ours). The curve is the armature's custom
property ``naturalness`` keyed on every scored frame in the scored action itself, so the Graph Editor
shows it beside the bones' curves and it stays with the action.
"""
from __future__ import annotations

import math

import numpy as np

from .channels import channelbag

START, END = "NAT> ", "NAT< "
CURVE_PROPERTY = "naturalness"
CURVE_PATH = f'["{CURVE_PROPERTY}"]'
LINEAR = 1  # Keyframe.interpolation 'LINEAR'


def is_ours(marker) -> bool:
    return marker.name.startswith((START, END))


def remove_markers(scene) -> int:
    ours = [m for m in scene.timeline_markers if is_ours(m)]
    for marker in ours:
        scene.timeline_markers.remove(marker)
    return len(ours)


def add_markers(scene, ranges) -> list:
    """One start and one end marker per range ({start, end, bones} and, from a scoring result, why); earlier
    ones of ours are removed."""
    remove_markers(scene)
    made = []
    for r in ranges:
        start, end = int(r["start"]), int(r["end"])
        bones = r["bones"] if isinstance(r["bones"], str) else ",".join(r["bones"])
        label = f"{r['why']}: {bones}" if r.get("why") else bones
        made.append(scene.timeline_markers.new(f"{START}{start}-{end} {label}"[:63], frame=start))
        if end != start:
            made.append(scene.timeline_markers.new(f"{END}{start}-{end}", frame=end))
    return made


def flagged_frames(scene) -> list[tuple[int, int]]:
    """(start, end) of every range our markers show, sorted."""
    out = []
    for m in scene.timeline_markers:
        if m.name.startswith(START):
            span = m.name[len(START):].split(" ")[0]
            a, _, b = span.partition("-")
            out.append((int(a), int(b)))
    return sorted(out)


def next_range_start(ranges, current: int) -> int | None:
    """The first range start after ``current`` (wrapping to the first one); None without ranges."""
    starts = sorted(int(r.start if hasattr(r, "start") else r["start"]) for r in ranges)
    if not starts:
        return None
    later = [s for s in starts if s > current]
    return later[0] if later else starts[0]


# ------------------------------------------------------------------------------------------ curve
def remove_curve(obj, action) -> bool:
    bag = channelbag(obj, action, create=True)
    curve = bag.fcurves.find(CURVE_PATH)
    if curve is not None:
        bag.fcurves.remove(curve)
    return curve is not None


def key_curve(obj, action, frames, values, *, threshold: float | None = None):
    """Key ``obj[CURVE_PROPERTY]`` at ``frames`` with ``values`` (NaN frames, not covered by any window,
    are left out) in ``action``; an earlier curve is replaced. Returns the F-curve."""
    frames = np.asarray(frames, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    keep = np.isfinite(values)
    if CURVE_PROPERTY not in obj:
        obj[CURVE_PROPERTY] = 0.0
    ui = obj.id_properties_ui(CURVE_PROPERTY)
    ui.update(description="Naturalness per frame (lower is less natural; below the window threshold is flagged)"
              + (f", threshold {threshold:.2f}" if threshold is not None and math.isfinite(threshold) else ""))
    remove_curve(obj, action)
    bag = channelbag(obj, action, create=True)
    curve = bag.fcurves.new(CURVE_PATH, index=0, group_name="Naturalness")
    n = int(keep.sum())
    curve.keyframe_points.add(n)
    co = np.empty((n, 2), dtype=np.float32)
    co[:, 0] = frames[keep]
    co[:, 1] = np.clip(values[keep], -1e6, 1e6)
    curve.keyframe_points.foreach_set("co", co.ravel())
    curve.keyframe_points.foreach_set("interpolation", np.full(n, LINEAR, dtype=np.int8))
    curve.update()
    return curve


def curve_values(obj, action, frames) -> np.ndarray:
    """The keyed curve evaluated at ``frames`` (NaN where there is no curve)."""
    bag = channelbag(obj, action, create=True)
    curve = bag.fcurves.find(CURVE_PATH)
    if curve is None:
        return np.full(len(frames), np.nan)
    return np.array([curve.evaluate(float(f)) for f in frames])
