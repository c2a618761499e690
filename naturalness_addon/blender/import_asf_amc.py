"""Import an ASF skeleton and its AMC clips as one armature with one action per clip.

Callable from scripts and ``blender -b`` like io_anim_bvh's ``load``::

    from naturalness_addon.blender import import_asf_amc
    result = import_asf_amc.load(asf_path="02.asf", amc_paths=["02_01.amc", "02_02.amc"])
    result.armature, result.actions

Everything is parsed and converted first; only then is Blender touched. If building fails, the
armature, its data and every action made so far are removed again: the file is as it was before.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import bpy
import numpy as np
from bpy_extras import anim_utils
from mathutils import Matrix

from ..core import armature as arm
from ..core.amc import Motion, check_motion_fits, parse_amc
from ..core.asf import Skeleton, format_asf, parse_asf
from ..core.errors import NaturalnessError
from .operators_io import FRAME_RATE_ITEMS as FRAME_RATE_MODES  # (identifier, name, description)

AMC_SUFFIXES = (".amc", ".amc.gz", ".amc.xz")
#: Custom properties the exporter reads back (armature data, bones, actions).
PROP_ASF = "naturalness_asf"
PROP_SCALE = "naturalness_scale"
PROP_SOURCE = "naturalness_source"
LINEAR = 1  # Keyframe.interpolation enum value of 'LINEAR'


class ImportFailed(NaturalnessError):
    """The files cannot be imported as asked (paths, frame rates); parse errors keep their own class."""


class ImportResult(NamedTuple):
    armature: "bpy.types.Object"
    actions: list  # bpy.types.Action, one per clip, in the order given


class _Clip(NamedTuple):
    path: Path
    name: str
    motion: Motion  # already subsampled
    pose: arm.BlenderPose  # as float32 keys will hold it
    anchors: dict
    step: int


# ------------------------------------------------------------------------------------------ paths
def clip_name(path) -> str:
    """'02_01.amc.xz' -> '02_01'."""
    name = Path(path).name
    for suffix in sorted(AMC_SUFFIXES, key=len, reverse=True):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return Path(path).stem


def is_amc(path) -> bool:
    return str(path).lower().endswith(AMC_SUFFIXES)


def folder_contents(folder) -> tuple[Path, list[Path]]:
    """The one ASF in ``folder`` and every AMC beside it (sorted)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ImportFailed(f"expected a folder with an ASF and AMC files, found no folder at {folder}")
    asfs = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".asf")
    if len(asfs) != 1:
        raise ImportFailed(f"expected exactly one .asf file in {folder}, found {len(asfs)}"
                           + (f": {', '.join(p.name for p in asfs[:5])}" if asfs else ""))
    return asfs[0], amc_files_beside(asfs[0])


def amc_files_beside(asf_path) -> list[Path]:
    folder = Path(asf_path).parent
    return sorted(p for p in folder.iterdir() if p.is_file() and is_amc(p))


# ------------------------------------------------------------------------------------ parse first
def _scene_fps(scene) -> float:
    return scene.render.fps / scene.render.fps_base


def _frame_step(source_rate: float, scene_fps: float, mode: str) -> int:
    if mode == "SET_SCENE_FPS":
        return 1
    if mode != "SUBSAMPLE":
        raise ImportFailed(f"expected a frame rate mode among {', '.join(m[0] for m in FRAME_RATE_MODES)}, found {mode!r}")
    ratio = source_rate / scene_fps
    step = round(ratio)
    if step < 1 or abs(ratio - step) > 1e-6:
        raise ImportFailed(f"expected a scene frame rate that divides the clip's {source_rate:g} Hz (for example "
                           f"{source_rate / 4:g}, {source_rate / 5:g} or {source_rate:g} fps), found {scene_fps:g} fps; "
                           "set the scene's frame rate or import with 'Set Scene Frame Rate'")
    return int(step)


def _quantise(pose: arm.BlenderPose) -> arm.BlenderPose:
    """The pose as Blender's float32 keyframes will hold it (so the export anchors match what is read back)."""
    f32 = lambda table: {k: np.asarray(v, np.float32).astype(np.float64) for k, v in table.items()}  # noqa: E731
    loc = None if pose.root_location is None else np.asarray(pose.root_location, np.float32).astype(np.float64)
    return arm.BlenderPose(f32(pose.rotations), loc, f32(pose.eulers), dict(pose.euler_orders), dict(pose.turns))


def prepare(asf_path, amc_paths, *, scene_fps: float, frame_rate_mode: str, scale: float, use_euler: bool = True):
    """Parse and convert everything (no bpy data touched): (skeleton, rest pose, clips)."""
    skeleton = parse_asf(asf_path)
    rest = arm.rest_pose(skeleton, scale=scale)
    clips = []
    for path in amc_paths:
        path = Path(path)
        motion = parse_amc(path, skeleton)
        check_motion_fits(motion, skeleton)
        step = _frame_step(motion.frame_rate, scene_fps, frame_rate_mode)
        if step > 1:
            motion = motion.take(slice(0, None, step), frame_rate=motion.frame_rate / step)
        pose = _quantise(arm.motion_to_pose(skeleton, motion, rest, use_euler=use_euler))
        anchors = arm.export_anchors(skeleton, motion, pose, rest)
        clips.append(_Clip(path, clip_name(path), motion, pose, anchors, step))
    return skeleton, rest, clips


# ------------------------------------------------------------------------------------------ build
def _matrix4(rotation: np.ndarray, head: np.ndarray) -> Matrix:
    m = Matrix.Identity(4)
    for r in range(3):
        for c in range(3):
            m[r][c] = float(rotation[r, c])
        m[r][3] = float(head[r])
    return m


def _build_armature(context, name: str, skeleton: Skeleton, rest: arm.RestPose, use_euler: bool):
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    created = [obj, data]
    collection = context.collection or context.scene.collection
    collection.objects.link(obj)
    for other in context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        for bone_name, bone in rest.bones.items():
            edit = data.edit_bones.new(bone_name)
            edit.head = bone.head.tolist()
            edit.tail = bone.tail.tolist()
            edit.matrix = _matrix4(bone.matrix, bone.head)  # head, direction and roll; keeps the length
            if bone.parent is not None:
                edit.parent = data.edit_bones[bone.parent]
                edit.use_connect = bone_name in rest.connected
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    data[PROP_ASF] = format_asf(skeleton)
    data[PROP_SCALE] = float(rest.scale)
    data[PROP_SOURCE] = str(skeleton.path or "")
    for bone_name, bone in rest.bones.items():
        asf = skeleton.bones.get(bone_name)
        target = data.bones[bone_name]
        target["asf_dofs"] = " ".join(skeleton.dofs(bone_name))
        if asf is not None:
            target["asf_axis"] = list(asf.axis)
            target["asf_axis_order"] = asf.axis_order
            target["asf_limits"] = [float(x) for pair in asf.limits for x in pair]
        pose_bone = obj.pose.bones[bone_name]
        mapping = arm.euler_mapping(bone) if use_euler else None
        if mapping is not None:
            pose_bone.rotation_mode = mapping.order
            pose_bone.lock_rotation = [axis not in mapping.axes for axis in range(3)]
        else:
            pose_bone.rotation_mode = "QUATERNION"
        if bone.parent is not None or not bone.translation_dofs:
            pose_bone.lock_location = (True, True, True)
    return obj, created


def _add_curve(channelbag, data_path: str, index: int, group: str, times: np.ndarray, values: np.ndarray):
    curve = channelbag.fcurves.new(data_path, index=index, group_name=group)
    keys = curve.keyframe_points
    n = times.shape[0]
    keys.add(n)
    co = np.empty((n, 2), dtype=np.float32)
    co[:, 0] = times
    co[:, 1] = values
    keys.foreach_set("co", co.ravel())
    keys.foreach_set("interpolation", np.full(n, LINEAR, dtype=np.int8))
    curve.update()


def _build_action(obj, clip: _Clip, rest: arm.RestPose, frame_start: int):
    from bpy.utils import escape_identifier

    action = bpy.data.actions.new(clip.name)
    action.use_fake_user = True  # several clips share one armature: keep the ones not assigned
    slot = action.slots.new(id_type="OBJECT", name=obj.name)
    channelbag = anim_utils.action_ensure_channelbag_for_slot(action, slot)
    n = clip.motion.n_frames
    times = frame_start + np.arange(n, dtype=np.float64)
    pose = clip.pose
    for bone_name, bone in rest.bones.items():
        path = f'pose.bones["{escape_identifier(bone_name)}"]'
        if bone.parent is None and pose.root_location is not None:
            for i in range(3):
                _add_curve(channelbag, path + ".location", i, bone_name, times, pose.root_location[:, i])
        if bone_name in pose.eulers:
            mapping = arm.euler_mapping(bone)
            for axis in sorted(mapping.axes):  # only the dofs: the other axes are locked at zero
                _add_curve(channelbag, path + ".rotation_euler", axis, bone_name, times, pose.eulers[bone_name][:, axis])
        elif bone_name in pose.rotations:
            for i in range(4):
                _add_curve(channelbag, path + ".rotation_quaternion", i, bone_name, times, pose.rotations[bone_name][:, i])
    motion = clip.motion
    action["naturalness_amc"] = str(clip.path)
    action["naturalness_frame_start"] = int(frame_start)
    action["naturalness_frame_count"] = int(n)
    action["naturalness_frame_step"] = int(clip.step)
    action["naturalness_frame_rate"] = float(motion.frame_rate)
    action["naturalness_first_frame_number"] = int(motion.frame_numbers[0]) if n else 1
    action["naturalness_angle_unit"] = motion.angle_unit
    action["naturalness_bone_order"] = " ".join(motion.channels)
    action["naturalness_comments"] = "\n".join(motion.comments)
    action["naturalness_turns"] = json.dumps({b: list(t) for b, t in pose.turns.items()})
    action["naturalness_anchors"] = json.dumps({b: {str(f): v for f, v in a.items()} for b, a in clip.anchors.items()})
    return action, slot


class _Progress:
    """window_manager's progress bar, silent in background mode."""

    def __init__(self, context, total: int):
        self.wm = None if bpy.app.background else getattr(context, "window_manager", None)
        if self.wm is not None:
            self.wm.progress_begin(0, max(total, 1))

    def update(self, value: int):
        if self.wm is not None:
            self.wm.progress_update(value)

    def end(self):
        if self.wm is not None:
            self.wm.progress_end()


def load(context=None, *, asf_path=None, amc_paths=(), folder=None, frame_rate_mode: str = "SUBSAMPLE",
         scale: float = 1.0, frame_start: int = 1, update_scene_duration: bool = True, use_euler: bool = True,
         name: str | None = None, report=None) -> ImportResult:
    """Import ``asf_path`` with its ``amc_paths`` (or the ASF and every AMC in ``folder``): one armature,
    one action per clip (named after the file), the first one assigned.

    ``frame_rate_mode``: 'SUBSAMPLE' (every n-th frame to the scene's rate) or 'SET_SCENE_FPS' (every
    frame; the scene's rate becomes the clip's). ``scale`` multiplies metres. ``use_euler`` keys bones
    whose dof axes line up with the Blender bone's as Euler angles (exact, one curve per dof); False
    keys quaternions throughout. Raises a :class:`NaturalnessError` on bad input, with nothing created.
    """
    context = bpy.context if context is None else context
    if folder is not None:
        found_asf, found_amcs = folder_contents(folder)
        asf_path = asf_path or found_asf
        amc_paths = list(amc_paths) or found_amcs
    if asf_path is None:
        raise ImportFailed("expected an ASF file (asf_path) or a folder holding one, found neither")
    asf_path = Path(asf_path)
    if not asf_path.is_file():
        raise ImportFailed(f"expected an ASF file, found no file at {asf_path}")
    scene = context.scene
    fps = _scene_fps(scene)
    skeleton, rest, clips = prepare(asf_path, amc_paths, scene_fps=fps, frame_rate_mode=frame_rate_mode,
                                    scale=scale, use_euler=use_euler)

    if context.mode != "OBJECT" and context.view_layer.objects.active is not None:
        bpy.ops.object.mode_set(mode="OBJECT")
    before_active = getattr(context.view_layer.objects.active, "name", None)
    before_selected = {o.name for o in context.view_layer.objects if o.select_get()}
    created_ids = []
    actions = []
    progress = _Progress(context, len(clips) + 1)
    try:
        obj, created_ids = _build_armature(context, name or asf_path.stem, skeleton, rest, use_euler)
        progress.update(1)
        for i, clip in enumerate(clips):
            action, slot = _build_action(obj, clip, rest, frame_start)
            actions.append(action)
            progress.update(i + 2)
        if actions:
            adt = obj.animation_data_create()
            adt.action = actions[0]
            adt.action_slot = actions[0].slots[0]
    except BaseException:
        _remove(created_ids, actions)
        _restore_selection(context, before_active, before_selected)
        raise
    finally:
        progress.end()
    # the scene last: nothing above can fail half-way through these
    if clips and frame_rate_mode == "SET_SCENE_FPS":
        rate = clips[0].motion.frame_rate
        scene.render.fps = int(round(rate))
        scene.render.fps_base = scene.render.fps / rate
    if clips and update_scene_duration:
        last = frame_start + max(c.motion.n_frames for c in clips) - 1
        if scene.frame_end < last:
            scene.frame_end = last
        if scene.frame_start > frame_start:
            scene.frame_start = frame_start
    if report is not None:
        frames = sum(c.motion.n_frames for c in clips)
        report({"INFO"}, f"Imported {obj.name}: {len(rest.bones)} bones, {len(clips)} clip(s), {frames} frames")
    return ImportResult(obj, actions)


def _remove(ids, actions):
    for action in actions:
        if action.name in bpy.data.actions:
            bpy.data.actions.remove(action)
    for block in ids:
        try:
            if isinstance(block, bpy.types.Object):
                bpy.data.objects.remove(block)
            elif isinstance(block, bpy.types.Armature):
                bpy.data.armatures.remove(block)
        except ReferenceError:
            pass  # already gone with its owner


def _restore_selection(context, active, selected):
    context.view_layer.update()  # forget the objects just removed
    for obj in context.view_layer.objects:
        if obj is not None:
            obj.select_set(obj.name in selected)
    context.view_layer.objects.active = bpy.data.objects.get(active) if active else None


def split_selection(paths) -> tuple[Path | None, list[Path]]:
    """Files picked in the file browser: (the ASF, the AMCs); an ASF missing from the pick is looked
    for beside the AMCs."""
    paths = [Path(p) for p in paths]
    asfs = [p for p in paths if p.suffix.lower() == ".asf"]
    amcs = [p for p in paths if is_amc(p)]
    others = [p for p in paths if p not in asfs and p not in amcs]
    if others:
        raise ImportFailed(f"expected .asf and .amc (.amc.gz, .amc.xz) files, found {others[0].name}")
    if len(asfs) > 1:
        raise ImportFailed(f"expected one ASF skeleton, found {len(asfs)}: {', '.join(p.name for p in asfs)}")
    if asfs:
        return asfs[0], amcs
    if not amcs:
        return None, []
    folders = {p.parent for p in amcs}
    beside = sorted(q for f in folders for q in f.iterdir() if q.suffix.lower() == ".asf")
    if len(beside) != 1:
        raise ImportFailed(f"expected the AMC files' ASF skeleton to be selected or to sit alone beside them, "
                           f"found {len(beside)} .asf files there")
    return beside[0], amcs

