"""Export an action of an imported armature back to AMC, and read any action as a ``Motion``.

The ASF the armature came from is stored on its data (``naturalness_asf``), so the bone math of the
import (``core.armature``) runs backwards exactly. ``action_to_motion`` is the entry point for code that
wants to score or analyse what the animator has in Blender.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import bpy
import numpy as np

from ..core import armature as arm
from ..core.amc import Motion, write_amc
from ..core.asf import Skeleton, parse_asf
from ..core.errors import NaturalnessError
from . import channels
from .import_asf_amc import PROP_ASF, PROP_SCALE


class ExportFailed(NaturalnessError):
    """The armature or action cannot be written as AMC (not imported by this add-on, no animation...)."""


def is_asf_armature(obj) -> bool:
    return obj is not None and obj.type == "ARMATURE" and PROP_ASF in obj.data


def armature_skeleton(obj) -> tuple[Skeleton, arm.RestPose]:
    """The ASF skeleton stored on an imported armature, and its rest pose at the import's scale."""
    if obj is None or obj.type != "ARMATURE":
        raise ExportFailed(f"expected an armature object, found {getattr(obj, 'type', 'nothing')!r}")
    if PROP_ASF not in obj.data:
        raise ExportFailed(f"expected an armature imported from ASF/AMC (with its '{PROP_ASF}' property), "
                           f"found {obj.name!r} without one")
    skeleton = parse_asf(str(obj.data[PROP_ASF]))
    return skeleton, arm.rest_pose(skeleton, scale=float(obj.data.get(PROP_SCALE, 1.0)))


def _channelbag(obj, action):
    bag = channels.channelbag(obj, action)
    if bag is None:
        raise ExportFailed(f"expected action {action.name!r} to animate an object, found no channels for one")
    return bag


def _frames(action, curves) -> np.ndarray:
    """Integer frames to sample: the import's range, widened to every key the action now has."""
    start = action.get("naturalness_frame_start")
    count = action.get("naturalness_frame_count")
    lo, hi = math.inf, -math.inf
    if start is not None and count:
        lo, hi = int(start), int(start) + int(count) - 1
    for curve in curves:
        if len(curve.keyframe_points):
            a, b = curve.range()
            lo, hi = min(lo, math.ceil(a - 1e-6)), max(hi, math.floor(b + 1e-6))
    if not math.isfinite(lo) or hi < lo:
        raise ExportFailed(f"expected action {action.name!r} to hold keyframes, found none")
    return np.arange(lo, hi + 1, dtype=np.float64)


def sampled_frames(obj, action) -> np.ndarray:
    """The integer Blender frames ``read_pose`` and ``action_to_motion`` sample ``action`` at (float64)."""
    return _frames(action, _channelbag(obj, action).fcurves)


def _sample(curve, times: np.ndarray) -> np.ndarray:
    keys = curve.keyframe_points
    n = len(keys)
    if n == times.shape[0]:
        co = np.empty(2 * n, dtype=np.float32)
        keys.foreach_get("co", co)
        co = co.reshape(n, 2).astype(np.float64)
        if np.array_equal(co[:, 0], times):
            return co[:, 1]  # a key on every frame: the stored values themselves
    return np.array([curve.evaluate(float(t)) for t in times])


def read_pose(obj, action) -> tuple[arm.BlenderPose, np.ndarray]:
    """The action's pose-bone channels on every integer frame it spans, as ``core.armature`` expects them."""
    bag = _channelbag(obj, action)
    curves = {(c.data_path, c.array_index): c for c in bag.fcurves}
    times = _frames(action, bag.fcurves)
    n = times.shape[0]

    def channel(bone, prop, size, static):
        path = f'pose.bones["{bpy.utils.escape_identifier(bone)}"].{prop}'
        out = np.empty((n, size))
        for i in range(size):
            curve = curves.get((path, i))
            out[:, i] = _sample(curve, times) if curve is not None else static[i]
        return out

    rotations, eulers, orders = {}, {}, {}
    location = None
    for pose_bone in obj.pose.bones:
        name = pose_bone.name
        mode = pose_bone.rotation_mode
        if mode == "QUATERNION":
            rotations[name] = channel(name, "rotation_quaternion", 4, pose_bone.rotation_quaternion)
        elif mode == "AXIS_ANGLE":
            aa = channel(name, "rotation_axis_angle", 4, pose_bone.rotation_axis_angle)
            axis = aa[:, 1:] / np.maximum(np.linalg.norm(aa[:, 1:], axis=1, keepdims=True), 1e-300)
            rotations[name] = np.concatenate([np.cos(aa[:, :1] / 2), axis * np.sin(aa[:, :1] / 2)], axis=1)
        else:
            eulers[name] = channel(name, "rotation_euler", 3, pose_bone.rotation_euler)
            orders[name] = mode
        if pose_bone.parent is None:
            location = channel(name, "location", 3, pose_bone.location)
    turns = {b: tuple(int(k) for k in t) for b, t in json.loads(action.get("naturalness_turns", "{}")).items()}
    return arm.BlenderPose(rotations, location, eulers, orders, turns), times


def action_to_motion(obj, action=None) -> tuple[Skeleton, Motion]:
    """(skeleton, motion) of ``action`` (default: the armature's active one) in the ASF's own units."""
    skeleton, rest = armature_skeleton(obj)
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
    if action is None:
        raise ExportFailed(f"expected armature {obj.name!r} to have an active action, found none")
    pose, times = read_pose(obj, action)
    anchors = {b: {int(f): v for f, v in a.items()}
               for b, a in json.loads(action.get("naturalness_anchors", "{}")).items()}
    start = action.get("naturalness_frame_start")
    if start is not None:  # anchors count from the import's first frame
        shift = int(times[0]) - int(start)
        anchors = {b: {f - shift: v for f, v in a.items()} for b, a in anchors.items()}
    layout = dict(skeleton.channel_layout())
    order = str(action.get("naturalness_bone_order", "")).split()
    if sorted(order) != sorted(b for b, d in layout.items() if d):
        order = None  # not from this skeleton's import: the ASF's order
    first = int(action.get("naturalness_first_frame_number", 1))
    comments = [line for line in str(action.get("naturalness_comments", "")).splitlines() if line]
    motion = arm.pose_to_motion(skeleton, pose, rest, angle_unit=str(action.get("naturalness_angle_unit", "deg")),
                                frame_numbers=first + np.arange(times.shape[0]), comments=comments,
                                anchors=anchors, bone_order=order)
    motion.frame_rate = float(action.get("naturalness_frame_rate", bpy.context.scene.render.fps))
    return skeleton, motion


def save(context=None, *, filepath, armature=None, action=None, report=None) -> Path:
    """Write ``action`` (default: the active one) of ``armature`` (default: the active object) to ``filepath``."""
    context = bpy.context if context is None else context
    obj = armature if armature is not None else context.active_object
    _, motion = action_to_motion(obj, action)
    path = Path(filepath)
    if not path.parent.is_dir():
        raise ExportFailed(f"expected an existing folder to write {path.name} into, found none at {path.parent}")
    write_amc(path, motion)
    if report is not None:
        report({"INFO"}, f"Wrote {motion.n_frames} frames to {path}")
    return path
