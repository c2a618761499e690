"""A jump bridged in the animator's keys: a bone's rotation inside a jump's frames replaced by the way from
its rotation just before the jump to the one just after it.

It is the repair ``pinpoint`` asks the models about (a row interpolated between its neighbours), done on the
keys or channels themselves, so that "fix those frames and it passes" is one click in Blender
(``blender/smooth_jumps.py``) or one command (``python -m naturalness_addon smooth``). The way is taken in
rotation space (spherical interpolation), not channel by channel: across an Euler flip the two sides hold the
same rotation in two different triples (rx + 180, 180 - ry, rz + 180), and a straight line between the
triples would whirl through unrelated poses. A three-axis Euler result is written in the triple nearest the
key before it, so the curves stay continuous up to the jump's end. Pure NumPy, no bpy.
"""
from __future__ import annotations

import numpy as np

from .core import rotations as rot
from .core.errors import NaturalnessError

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


class KeyRepairError(NaturalnessError):
    pass


def repair_margin(frame_rate: float) -> int:
    """Frames bridged either side of a jump's frames as reported: half a 30 Hz feature row (2 at 120 Hz, none
    at 30 Hz). A jump is found in the feature rows, and a glitch of a few capture frames may straddle two of
    them (an Euler flip's filtered frames): the row it lands in is reported, its neighbour's frames are not."""
    return int(float(frame_rate) // 60.0)


def _slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    q1 = q1 if q0 @ q1 >= 0 else -q1  # the short way, in the sign of the key before
    angle = float(np.arccos(np.clip(q0 @ q1, -1.0, 1.0)))
    if angle < 1e-9:
        return np.tile(q0, (len(t), 1))
    return (np.sin((1 - t) * angle)[:, None] * q0 + np.sin(t * angle)[:, None] * q1) / np.sin(angle)


def _nearest_triple(e: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Of the Euler triples of one rotation (``e`` and its twin, each angle give or take full turns), the one
    nearest ``previous`` (radians)."""
    twin = np.array([e[0] + np.pi, np.pi - e[1], e[2] + np.pi])
    best = None
    for c in (e, twin):
        c = c + 2 * np.pi * np.round((previous - c) / (2 * np.pi))
        if best is None or np.abs(c - previous).sum() < np.abs(best - previous).sum():
            best = c
    return best


def euler_way(before, after, t, order: str) -> np.ndarray:
    """(len(t), 3) Euler angles (radians, ``order`` as in ``core.rotations``: the axes in the order applied)
    a fraction ``t`` of the way, in rotation space, from ``before`` to ``after``; each row in the triple
    nearest the row before it (the first nearest ``before``)."""
    q = _slerp(rot.euler_to_quat(before, order), rot.euler_to_quat(after, order), np.asarray(t, dtype=np.float64))
    out, previous = np.empty((len(q), 3)), np.asarray(before, dtype=np.float64)
    for i, e in enumerate(rot.matrix_to_euler(rot.quat_to_matrix(q), order)):
        out[i] = previous = _nearest_triple(e, previous)
    return out


def bridged(frames, first: float, last: float, before, after, mode: str) -> np.ndarray:
    """(len(frames), k) rotation values at ``frames`` (each within ``first``..``last``) on the way from
    ``before`` (the bone's rotation at ``first - 1``) to ``after`` (at ``last + 1``): for ``mode``
    "QUATERNION" unit quaternions (k = 4, w first, in the sign of ``before``), for an Euler order ("XYZ"...,
    Blender's and ``core.rotations``' convention) angles in radians (k = 3)."""
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    before, after = np.asarray(before, dtype=np.float64), np.asarray(after, dtype=np.float64)
    k = 4 if mode == "QUATERNION" else 3 if mode in EULER_ORDERS else None
    if k is None:
        raise KeyRepairError(f"expected a rotation mode QUATERNION or one of {', '.join(EULER_ORDERS)}, found {mode!r}")
    if before.shape != (k,) or after.shape != (k,) or not (np.isfinite(before).all() and np.isfinite(after).all()):
        raise KeyRepairError(f"expected the rotations before and after the jump as {k} finite numbers each "
                             f"({mode}), found shapes {before.shape} and {after.shape}")
    if not first <= last or (frames.size and (frames.min() < first or frames.max() > last)):
        raise KeyRepairError(f"expected key frames within the jump's frames {first:g}-{last:g}, found "
                             f"{frames.min() if frames.size else '-'}-{frames.max() if frames.size else '-'}")
    order = np.argsort(frames, kind="stable")  # the nearest triple follows the frames in time
    t = (frames[order] - (first - 1)) / ((last + 1) - (first - 1))
    out = np.empty((len(frames), k))
    if k == 3:
        out[order] = euler_way(before, after, t, mode)
    else:
        out[order] = _slerp(before / np.linalg.norm(before), after / np.linalg.norm(after), t)
    return out


def smoothed_motion(motion, jumps, margin: int = 0):
    """A copy of ``motion`` (a ``core.amc.Motion``) with each jump (bone, first frame, last frame; the clip's
    own frame numbers), widened by ``margin`` frames either side within the clip (``repair_margin``), bridged
    from the frame before to the frame after: three rotation dofs in rotation space (their dof order is the
    Euler order), fewer channel by channel the short way round. Translations are left as they are."""
    if motion.angle_unit not in ("deg", "rad"):
        raise KeyRepairError(f"expected motion angles in 'deg' or 'rad', found {motion.angle_unit!r}")
    scale = np.pi / 180.0 if motion.angle_unit == "deg" else 1.0
    turn = 2 * np.pi / scale
    out = motion.copy()
    frames = np.asarray(motion.frame_numbers)
    row = {int(f): i for i, f in enumerate(frames)}
    for bone, first, last in jumps:
        if margin and len(frames) > 2:  # the frames either side stay the clip's
            first, last = max(int(first) - margin, int(frames[1])), min(int(last) + margin, int(frames[-2]))
        if bone not in motion.channels:
            raise KeyRepairError(f"expected a jump on a bone of the clip ({', '.join(motion.channels)}), found {bone!r}")
        a, b = row.get(int(first) - 1), row.get(int(last) + 1)
        if a is None or b is None or b - a < 2:
            raise KeyRepairError(f"expected the frames before and after the jump at {bone} {first}-{last} in the clip "
                                 f"(frames {frames[0]}-{frames[-1]}), found none")
        cols = motion.rotation_columns(bone)
        if not cols:
            continue
        values = out.channels[bone]
        t = (np.arange(a + 1, b) - a) / (b - a)
        if len(cols) == 3:
            order = "".join(motion.dofs[bone][c][1].upper() for c in cols)
            values[a + 1:b, cols] = euler_way(values[a, cols] * scale, values[b, cols] * scale, t, order) / scale
        else:
            way = (values[b, cols] - values[a, cols] + turn / 2) % turn - turn / 2  # the short way round
            values[a + 1:b, cols] = values[a, cols] + t[:, None] * way
    return out
