"""What the scorer needs from an armature and an action: the CMU skeleton, the motion, and which Blender
bone and frame each of its bones and frames is.

Two kinds of armature are accepted:

- armatures this add-on imported (the ASF stored on the data): read back exactly with
  ``export_amc.action_to_motion``;
- armatures from other importers that use CMU's bone names, either the ASF names (``lfemur``) or those of
  the common BVH conversions of the CMU database (``LeftUpLeg``), with every bone at rest within
  ``REST_TOLERANCE`` of CMU's rest pose (the ASF zero pose: arms out to the sides). A rest pose that is
  itself posed (arms hanging in an A-pose, knees bent for IK) is taken out first: each bone's rotations
  are re-expressed as if its rest were CMU's (``core.armature.retarget_rest_offsets``), so the mapped
  motion puts every bone where Blender shows it. Their local rotations are then expressed in CMU's dof
  axes (the axis conventions of every CMU ASF, as in ``synth.demo_skeleton``), so
  ``core.armature.pose_to_motion`` turns them into AMC values. Anything else is refused with a message
  naming what is missing or wrong.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import armature as arm
from ..core.amc import Motion
from ..core.asf import Skeleton
from ..core.cmu import JOINTS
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
#: How far (degrees) a foreign bone may point away from CMU's rest direction before the mapping is refused
#: (an A-pose's arms hang 45 degrees below CMU's).
REST_TOLERANCE = 60.0
#: The bones whose direction in the ASF zero pose is the same for every CMU subject (arms straight out to
#: the sides, legs straight down: the corpus's 20 ASF files agree within 0.1 degree), so that a rig's rest
#: turned away from it is a posed rest (an A-pose, knees bent for IK) and is taken out of its keys. The
#: other bones' zero-pose directions are each subject's own build (spine, neck, clavicles, hips and feet lie
#: 5-22 degrees apart across the corpus): a rig's rest is taken for its zero pose there, as CMU's are.
CANONICAL_REST = ("lhumerus", "rhumerus", "lradius", "rradius", "lwrist", "rwrist",
                  "lfemur", "rfemur", "ltibia", "rtibia")
#: The rig's frame is fitted to its bones' rest directions with the canonical bones at full weight and the
#: others at ``BUILD_WEIGHT`` (they settle only what the canonical ones leave open: an A-pose rig's legs all
#: point down, its heading comes from its hips, shoulders and feet), each divided by 1 + (its angle from the
#: last fit / ``FRAME_FIT_SCALE`` degrees)^2 (a Cauchy weight: an arm hanging 45 degrees counts 1/82).
BUILD_WEIGHT = 0.05
FRAME_FIT_SCALE = 5.0
FRAME_FIT_ITERATIONS = 5
#: Degrees: a canonical bone's rest offset below ``MIN_OFFSET`` is the fit's rounding, not a posed rest; one
#: below ``NOTED_OFFSET`` is not worth a note.
MIN_OFFSET = 0.5
NOTED_OFFSET = 2.0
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


def _kabsch(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The rotation Q minimising sum w_i |Q s_i - t_i|^2 (rows are vectors)."""
    w = np.ones(len(source)) if weights is None else np.asarray(weights, dtype=np.float64)
    u, _, vt = np.linalg.svd((target * w[:, None]).T @ source)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Degrees between the rows of ``a`` and ``b`` (any lengths)."""
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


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
        want = _mapped_parent(template, names, cmu) or "root"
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
    blender_dirs, cmu_dirs = np.asarray(blender_dirs), np.asarray(cmu_dirs)
    # refit, the canonical bones first (CANONICAL_REST) and each bone the less the further it points from
    # the fit (iteratively reweighted), so that neither a posed rest (arms hanging, a knee bent) nor a
    # subject's build tilts the frame
    q = _kabsch(cmu_dirs, blender_dirs)
    prior = np.where(np.isin(mapped, CANONICAL_REST), 1.0, BUILD_WEIGHT)
    for _ in range(FRAME_FIT_ITERATIONS):
        residual = _angles(cmu_dirs @ q.T, blender_dirs)
        q = _kabsch(cmu_dirs, blender_dirs, prior / (1.0 + (residual / FRAME_FIT_SCALE) ** 2))
    angles = _angles(cmu_dirs @ q.T, blender_dirs)
    worst = (mapped[int(np.argmax(angles))], float(angles.max())) if len(mapped) else None
    if worst is not None and worst[1] > REST_TOLERANCE:
        cmu, angle = worst
        raise SourceError(f"armature {obj.name!r}: expected every bone at rest within {REST_TOLERANCE:.0f} degrees "
                          f"of CMU's rest pose (the ASF zero pose, arms out to the sides), found bone "
                          f"{names[cmu]!r} (CMU {cmu}) {angle:.0f} degrees away from it")
    frame = q @ g  # CMU world -> this armature's space
    # a stature estimate sets the scale of the root's translation (the features use its velocity)
    leg = sum(data_bones[names[b]].length for b in ("lfemur", "ltibia"))
    template_leg = sum(template.bones[b].length for b in ("lfemur", "ltibia")) * template.units.to_metres
    metres_per_unit = template_leg / leg if leg > 0 else 1.0

    offsets, parents, turned = _rest_offsets(template, data_bones, names, frame)
    skeleton = _skeleton_like(template, obj, names, frame, offsets)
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
    # a rest pose that is itself posed: the keys re-expressed from CMU's zero pose (bones it does not turn,
    # nor their parents, are left exactly as they are)
    turns = {b: o for b, o in offsets.items() if o is not None}
    moved = [b for b, up in parents.items() if b in turns or up in turns]
    rotations.update(arm.retarget_rest_offsets(rotations, {b: rest_bones[b].matrix for b in moved}, turns,
                                               parents, times.shape[0]))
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
    posed = sorted(((d, b) for b, d in turned.items() if d >= NOTED_OFFSET), reverse=True)
    if posed:
        listed = ", ".join(f"{names[b]} {d:.0f}" for d, b in posed[:4])
        notes.append(f"rest pose turned from CMU's at {listed}{' ...' if len(posed) > 4 else ''} degrees: "
                     "its keys are read from that rest, so every bone is scored where it is shown")
    return Source(skeleton, motion, names, "mapped", notes)


def _mapped_parent(template: Skeleton, names: dict[str, str], cmu: str) -> str | None:
    """The nearest ancestor of CMU bone ``cmu`` that the armature has (None: the root)."""
    up = template.parent[cmu]
    while up != "root" and up not in names:
        up = template.parent[up]
    return None if up == "root" else up


def _rest_offsets(template: Skeleton, data_bones, names: dict[str, str], frame: np.ndarray):
    """How far the rig's rest pose is posed: per mapped bone, the turn (armature space) from CMU's zero pose
    to the rig's rest. A canonical bone (``CANONICAL_REST``) turns from CMU's direction to the rig's; any
    other bone turns with its parent (its own rest direction is its build). Returns (offsets: bone -> 3x3,
    None where there is no turn; parents: bone -> nearest mapped ancestor or None under the root; turned:
    canonical bone -> degrees its rest turns from its parent's, for the notes)."""
    offsets, parents, turned = {}, {}, {}
    for cmu in template.topological_order():
        if cmu not in names:
            continue
        parents[cmu] = _mapped_parent(template, names, cmu)
        inherited = offsets.get(parents[cmu])
        offsets[cmu] = inherited
        if cmu in CANONICAL_REST:
            c_dir = frame @ np.asarray(template.bones[cmu].direction, dtype=np.float64)
            r_dir = _armature_vector(data_bones[names[cmu]])
            if np.linalg.norm(r_dir) > 1e-9 and _angles(c_dir[None], r_dir[None])[0] >= MIN_OFFSET:
                offsets[cmu] = arm.rest_offset(c_dir, r_dir)
            local = (np.eye(3) if inherited is None else inherited).T @ \
                (np.eye(3) if offsets[cmu] is None else offsets[cmu])
            turned[cmu] = float(np.degrees(np.arccos(np.clip((np.trace(local) - 1.0) / 2.0, -1.0, 1.0))))
    return offsets, parents, turned


def _skeleton_like(template: Skeleton, obj, names, frame, offsets) -> Skeleton:
    """The template's bones (CMU dofs, axes and lengths) with this armature's rest directions, its rest
    offsets taken out (``_rest_offsets``): the canonical bones keep CMU's directions, the others point as
    the rig's do when its canonical bones are turned back to CMU's zero pose."""
    bones = {}
    for name, bone in template.bones.items():
        direction = bone.direction
        if name in names and name not in CANONICAL_REST:
            vec = _armature_vector(obj.data.bones[names[name]])
            if np.linalg.norm(vec) > 1e-9:
                turn = np.eye(3) if offsets.get(name) is None else offsets[name]
                direction = tuple(float(x) for x in frame.T @ turn.T @ (vec / np.linalg.norm(vec)))
        bones[name] = dataclasses.replace(bone, direction=direction)
    return dataclasses.replace(template, name=f"{obj.name} (mapped to CMU)", bones=bones, documentation="")
