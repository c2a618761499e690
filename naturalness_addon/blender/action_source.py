"""What the scorer needs from an armature and an action: the CMU skeleton, the motion, and which Blender
bone and frame each of its bones and frames is.

Two kinds of armature are accepted:

- armatures this add-on imported (the ASF stored on the data): read back exactly with
  ``export_amc.action_to_motion``;
- armatures from other importers that use CMU's bone names, either the ASF names (``lfemur``) or those of
  the common BVH conversions of the CMU database (``LeftUpLeg``), in CMU's rest pose (the ASF zero pose:
  arms out to the sides). Their bones' local rotations are re-expressed in CMU's dof axes (the axis
  conventions of every CMU ASF, as in ``synth.demo_skeleton``), so ``core.armature.pose_to_motion`` turns
  them into AMC values. Anything else is refused with a message naming what is missing or wrong.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import armature as arm
from ..core.amc import Motion
from ..core.asf import Bone, Skeleton
from ..core.cmu import HINGE_PARENTS, JOINTS
from ..core.errors import NaturalnessError
from ..core.rotations import euler_to_matrix, euler_to_quat

#: The CMU BVH conversions' joint names (cgspeed / Hahne release) -> ASF bone names.
BVH_NAMES = {
    "hips": "root", "lhipjoint": "lhipjoint", "leftupleg": "lfemur", "leftleg": "ltibia", "leftfoot": "lfoot",
    "lefttoebase": "ltoes", "rhipjoint": "rhipjoint", "rightupleg": "rfemur", "rightleg": "rtibia",
    "rightfoot": "rfoot", "righttoebase": "rtoes", "lowerback": "lowerback", "spine": "upperback",
    "spine1": "thorax", "neck": "lowerneck", "neck1": "upperneck", "head": "head", "leftshoulder": "lclavicle",
    "leftarm": "lhumerus", "leftforearm": "lradius", "lefthand": "lwrist", "leftfingerbase": "lhand",
    "lefthandindex1": "lfingers", "lthumb": "lthumb", "rightshoulder": "rclavicle", "rightarm": "rhumerus",
    "rightforearm": "rradius", "righthand": "rwrist", "rightfingerbase": "rhand", "righthandindex1": "rfingers",
    "rthumb": "rthumb",
}
#: How far (degrees) a foreign bone may point away from CMU's rest direction before the mapping is refused.
REST_TOLERANCE = 25.0
SCORED = ("root",) + JOINTS


class SourceError(NaturalnessError, ValueError):
    """The armature or action cannot be scored as CMU motion."""


@dataclass
class Source:
    """An action ready to score: its motion's frame numbers ARE the Blender frames it was sampled at."""

    skeleton: Skeleton
    motion: Motion
    bones: dict[str, str]  # ASF bone name -> Blender bone name
    kind: str  # "imported" or "mapped"
    notes: list[str] = field(default_factory=list)

    def blender_bone(self, asf_bone: str) -> str | None:
        return self.bones.get(asf_bone)


def _canonical(name: str) -> str:
    return name.split(":")[-1].replace("_", "").replace(" ", "").lower()


def bone_map(obj) -> dict[str, str]:
    """ASF bone name -> Blender bone name for every bone named like CMU (ASF or BVH spelling)."""
    from ..core.cmu import CMU_BONES

    asf_names = {b.lower(): b for b in CMU_BONES + ("root",)}
    out: dict[str, str] = {}
    for bone in obj.data.bones:
        key = _canonical(bone.name)
        cmu = asf_names.get(key) or BVH_NAMES.get(key)
        if cmu is not None and cmu not in out:
            out[cmu] = bone.name
    return out


def active_action(obj):
    adt = obj.animation_data
    return adt.action if adt is not None else None


def check_armature(obj) -> None:
    if obj is None or getattr(obj, "type", None) != "ARMATURE":
        raise SourceError(f"expected an armature object, found {getattr(obj, 'type', 'nothing')!r}")


def is_imported(obj) -> bool:
    from .import_asf_amc import PROP_ASF

    return obj is not None and obj.type == "ARMATURE" and PROP_ASF in obj.data


def action_source(obj, action=None) -> Source:
    """The :class:`Source` of ``action`` (default: the active one) on armature ``obj``."""
    check_armature(obj)
    action = action or active_action(obj)
    if action is None:
        raise SourceError(f"expected armature {obj.name!r} to have an active action, found none")
    if is_imported(obj):
        return _imported(obj, action)
    return _mapped(obj, action)


def _imported(obj, action) -> Source:
    from . import export_amc

    skeleton, motion = export_amc.action_to_motion(obj, action)
    frames = export_amc.sampled_frames(obj, action).astype(np.int64)
    if frames.shape[0] != motion.n_frames:
        raise SourceError(f"expected {motion.n_frames} sampled frames of action {action.name!r}, found {frames.shape[0]}")
    motion.frame_numbers = frames
    motion.path = action.name
    names = {b.name for b in obj.data.bones}
    return Source(skeleton, motion, {b: b for b in ("root", *skeleton.bones) if b in names}, "imported")


# ---------------------------------------------------------------------------------- foreign armatures
def _armature_vector(bone) -> np.ndarray:
    """Head to tail in armature space (``Bone.vector`` is in the parent's frame)."""
    return np.array(bone.tail_local, dtype=np.float64) - np.array(bone.head_local, dtype=np.float64)


def _kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rotation Q minimising sum |Q s_i - t_i|^2 (rows are vectors)."""
    u, _, vt = np.linalg.svd(target.T @ source)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _mapped(obj, action) -> Source:
    from ..synth import demo_skeleton
    from . import export_amc

    names = bone_map(obj)
    missing = [b for b in SCORED if b not in names]
    if missing:
        raise SourceError(
            f"armature {obj.name!r} was not imported by this add-on and names no bone for the CMU joints "
            f"{', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''}: expected CMU's ASF bone names (lfemur, "
            "ltibia, ...) or the CMU BVH names (Hips, LeftUpLeg, LeftLeg, ...); import the ASF/AMC instead")
    template = demo_skeleton()
    data_bones = obj.data.bones
    # parents must correspond for the scored joints: a local rotation is relative to the parent
    for cmu in JOINTS:
        parent = data_bones[names[cmu]].parent
        want = template.parent[cmu]
        while want != "root" and want not in names:
            want = template.parent[want]
        if parent is None or names.get(want) != parent.name:
            raise SourceError(f"armature {obj.name!r}: expected bone {names[cmu]!r} (CMU {cmu}) to hang from "
                              f"{names.get(want, want)!r}, found {parent.name if parent else 'no parent'}")
    g = arm.Y_UP_TO_Z_UP
    blender_dirs, cmu_dirs, mapped = [], [], []
    for cmu in JOINTS:
        vec = _armature_vector(data_bones[names[cmu]])
        if np.linalg.norm(vec) < 1e-9:
            continue
        blender_dirs.append(vec / np.linalg.norm(vec))
        cmu_dirs.append(g @ np.asarray(template.bones[cmu].direction, dtype=np.float64))
        mapped.append(cmu)
    q = _kabsch(np.asarray(cmu_dirs), np.asarray(blender_dirs))
    worst = None
    for cmu, b_dir, c_dir in zip(mapped, blender_dirs, cmu_dirs):
        angle = math.degrees(math.acos(float(np.clip(b_dir @ (q @ c_dir), -1.0, 1.0))))
        if worst is None or angle > worst[1]:
            worst = (cmu, angle)
    if worst is not None and worst[1] > REST_TOLERANCE:
        cmu, angle = worst
        raise SourceError(f"armature {obj.name!r}: expected CMU's rest pose (the ASF zero pose, arms out to the "
                          f"sides), found bone {names[cmu]!r} (CMU {cmu}) {angle:.0f} degrees away from it; "
                          f"mapping needs at most {REST_TOLERANCE:.0f}")
    frame = q @ g  # CMU world -> this armature's space
    # a stature estimate sets the scale of the root's translation (the features use its velocity)
    leg = sum(data_bones[names[b]].length for b in ("lfemur", "ltibia"))
    template_leg = sum(template.bones[b].length for b in ("lfemur", "ltibia")) * template.units.to_metres
    metres_per_unit = template_leg / leg if leg > 0 else 1.0

    skeleton = _skeleton_like(template, obj, names, frame)
    rest_bones = {}
    for name in ["root", *skeleton.topological_order()]:
        t_axis = (template.root.orientation, template.root.axis_order) if name == "root" else \
                 (template.bones[name].axis, template.bones[name].axis_order)
        axis = frame @ euler_to_matrix(np.radians(t_axis[0]), t_axis[1])
        if name in names:
            local = np.array(data_bones[names[name]].matrix_local, dtype=np.float64)
            matrix, head = local[:3, :3], local[:3, 3]
        else:
            matrix, head = axis, np.zeros(3)
        dofs = template.root.order if name == "root" else template.bones[name].dofs
        rest_bones[name] = arm.RestBone(
            name=name, parent=None if name == "root" else skeleton.parent[name], head=head, tail=head, end=head,
            matrix=matrix, axis=axis, rotation_dofs=tuple(d for d in dofs if d.startswith("r")),
            translation_dofs=tuple(d for d in dofs if d.startswith("t")))
    rest = arm.RestPose(bones=rest_bones, metres_per_unit=1.0)

    pose, times = export_amc.read_pose(obj, action)
    by_blender = {v: k for k, v in names.items()}
    rotations = {by_blender[b]: v for b, v in pose.rotations.items() if b in by_blender}
    eulers = {by_blender[b]: v for b, v in pose.eulers.items() if b in by_blender}
    orders = {by_blender[b]: v for b, v in pose.euler_orders.items() if b in by_blender}
    # Euler-keyed bones go through quaternions: their axes are the foreign bone's, not a dof mapping
    for b, e in eulers.items():
        order = orders[b]
        rotations[b] = euler_to_quat(e[:, ["XYZ".index(a) for a in order]], order)
    local_pose = arm.BlenderPose(rotations=rotations, root_location=None)
    motion = arm.pose_to_motion(skeleton, local_pose, rest, angle_unit="deg", frame_numbers=times.astype(np.int64))
    # the root's translation: its head in armature space, in CMU's world, in ASF length units
    root_rest = rest_bones["root"]
    location = np.zeros((times.shape[0], 3)) if pose.root_location is None else pose.root_location
    head = root_rest.head + location @ root_rest.matrix.T
    translation = head @ frame * metres_per_unit / skeleton.units.to_metres
    layout = dict(skeleton.channel_layout())
    for k, d in enumerate(layout["root"]):
        if d.startswith("t"):
            motion.channels["root"][:, k] = translation[:, "xyz".index(d[1])]
    scene = bpy.context.scene
    motion.frame_rate = float(scene.render.fps / scene.render.fps_base)
    motion.path = action.name
    notes = [f"mapped {len(names)} CMU-named bones of {obj.name!r} (rest pose within {worst[1]:.0f} degrees of CMU's)"]
    bent = _add_rest_bends(motion, template, rest_bones, data_bones, names, frame)
    if bent:
        notes.append("rest pose bends " + ", ".join(f"{names[b]} {d:+.0f}" for b, d in bent.items())
                     + " degrees from CMU's straight limbs: added to those hinges' angles")
    return Source(skeleton, motion, names, "mapped", notes)


def _add_rest_bends(motion, template, rest_bones, data_bones, names, frame, *,
                    tolerance: float = 0.5) -> dict[str, float]:
    """A rig's knee or elbow bent at rest (an IK-ready rig) poses relative to that bend, and CMU's knees and
    elbows are straight at rest: without the bend a straight knee reads as bent backwards. Adds each mapped
    hinge's rest bend, measured about CMU's hinge axis, to its rx channel; returns the bends added (degrees)."""
    added = {}
    for hinge, parent in HINGE_PARENTS.items():
        if hinge not in names or parent not in names or "rx" not in template.bones[hinge].dofs:
            continue
        axis = rest_bones[hinge].axis[:, 0]  # CMU's rx axis in this armature's space
        rig = [_armature_vector(data_bones[names[b]]) for b in (parent, hinge)]
        cmu = [frame @ np.asarray(template.bones[b].direction, dtype=np.float64) for b in (parent, hinge)]
        bend = arm.hinge_bend(*rig, axis) - arm.hinge_bend(*cmu, axis)
        if abs(bend) > tolerance:
            motion.channels[hinge][:, list(motion.dofs[hinge]).index("rx")] += bend
            added[hinge] = bend
    return added


def _skeleton_like(template: Skeleton, obj, names, frame) -> Skeleton:
    """The template's bones (CMU dofs and axes) with this armature's rest directions and lengths."""
    bones = {}
    units = template.units
    for name, bone in template.bones.items():
        direction, length = bone.direction, bone.length
        if name in names:
            b = obj.data.bones[names[name]]
            vec = _armature_vector(b)
            if np.linalg.norm(vec) > 1e-9:
                d = frame.T @ (vec / np.linalg.norm(vec))
                direction, length = tuple(float(x) for x in d), bone.length
        bones[name] = Bone(id=bone.id, name=name, direction=direction, length=length, axis=bone.axis,
                           axis_order=bone.axis_order, dofs=bone.dofs, limits=bone.limits, line=bone.line)
    return Skeleton(name=f"{obj.name} (mapped to CMU)", units=units, root=template.root, bones=bones,
                    parent=dict(template.parent), documentation="")
