"""While posing: where each selected joint's current rotation sits in its natural distribution (§4.2).

For a pose bone of an imported armature the dof rotation is ``M = K^-1 P K`` (``core.armature``: ``P`` the
pose bone's rotation, ``K = B^-1 A``); ``limit_widgets.locate`` gives the twist z-score, the swing's
Mahalanobis distance and their percentiles. The skeleton is parsed once per armature and cached.
"""
from __future__ import annotations

import numpy as np

_REST_CACHE: dict = {}
_LIMITS_CACHE: dict = {}


def rest_of(obj):
    """The ``core.armature.RestPose`` of an imported armature (cached on the stored ASF text)."""
    from .export_amc import armature_skeleton
    from .import_asf_amc import PROP_ASF, PROP_SCALE

    key = (obj.name, hash(str(obj.data[PROP_ASF])), float(obj.data.get(PROP_SCALE, 1.0)))
    if key not in _REST_CACHE:
        _REST_CACHE.clear()
        _REST_CACHE[key] = armature_skeleton(obj)[1]
    return _REST_CACHE[key]


def cached_limits(path):
    """``limit_widgets.load_limits(path)``, re-read only when the file changes; None if there is none."""
    from ..limit_widgets import load_limits

    try:
        stamp = path.stat().st_mtime
    except OSError:
        return None
    key = (str(path), stamp)
    if key not in _LIMITS_CACHE:
        _LIMITS_CACHE.clear()
        _LIMITS_CACHE[key] = load_limits(path)
    return _LIMITS_CACHE[key]


def dof_rotation(rest, pose_bone) -> np.ndarray:
    """(w, x, y, z) of the bone's AMC dof rotation at its current (unkeyed, too) pose."""
    from ..core.rotations import matrix_to_quat

    k = rest.bones[pose_bone.name].conversion
    p = np.array(pose_bone.matrix_basis.to_3x3(), dtype=np.float64)
    return matrix_to_quat(k.T @ p @ k)


def readout(obj, limits: dict, names) -> list[dict]:
    """Per joint in ``names`` with statistics: {bone, twist_z, twist_percentile, swing_distance,
    swing_percentile, outside_2_sigma} for its current pose."""
    from ..limit_widgets import joint_kind, locate

    rest = rest_of(obj)
    joints = limits["range_of_motion"]["joints"]
    out = []
    for name in names:
        if name not in joints or name not in rest.bones or name not in obj.pose.bones:
            continue
        where = locate(joints[name], dof_rotation(rest, obj.pose.bones[name]))
        where["bone"] = name
        where["kind"] = joint_kind(joints[name])
        out.append(where)
    return out


def selected_joints(obj) -> list[str]:
    if obj.mode != "POSE":
        active = obj.data.bones.active
        return [active.name] if active is not None else []
    return [pb.name for pb in obj.pose.bones if pb.select]
