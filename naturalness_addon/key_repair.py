"""A jump bridged in the animator's keys: the rotation keys of a bone inside a jump's frames replaced by the
way from the rotation just before the jump to the one just after it.

It is the repair ``pinpoint`` asks the models about (a row interpolated between its neighbours), done on the
keys themselves, so that "fix those frames and it passes" is one click in Blender
(``blender/smooth_jumps.py``). A quaternion is bridged by spherical interpolation, Euler angles channel by
channel (a jump of a few frames lies well inside half a turn of its neighbours). Pure NumPy, no bpy.
"""
from __future__ import annotations

import numpy as np

from .core.errors import NaturalnessError

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


class KeyRepairError(NaturalnessError):
    pass


def _slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    q1 = q1 if q0 @ q1 >= 0 else -q1  # the short way, in the sign of the key before
    angle = float(np.arccos(np.clip(q0 @ q1, -1.0, 1.0)))
    if angle < 1e-9:
        return np.tile(q0, (len(t), 1))
    return (np.sin((1 - t) * angle)[:, None] * q0 + np.sin(t * angle)[:, None] * q1) / np.sin(angle)


def bridged(frames, first: float, last: float, before, after, mode: str) -> np.ndarray:
    """(len(frames), k) rotation values at ``frames`` (each within ``first``..``last``) on the way from
    ``before`` (the bone's rotation at ``first - 1``) to ``after`` (at ``last + 1``): for ``mode``
    "QUATERNION" unit quaternions (k = 4, w first), for an Euler order ("XYZ"...) angles in radians (k = 3)."""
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
    t = (frames - (first - 1)) / ((last + 1) - (first - 1))
    if k == 3:
        return (1 - t)[:, None] * before + t[:, None] * after
    q0, q1 = before / np.linalg.norm(before), after / np.linalg.norm(after)
    return _slerp(q0, q1, t)
