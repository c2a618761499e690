"""An ASF skeleton as a Blender armature, and AMC channels as Blender pose-bone channels (pure NumPy, no bpy).

Conventions (column vectors, every matrix a rotation):

- ``G`` turns CMU's Y-up world into Blender's Z-up world: (x, y, z) -> (x, -z, y), a +90 degree turn
  about X, so a subject facing CMU's +Z faces Blender's -Y (the "front" view). ``G`` is baked into
  armature space; the armature object keeps an identity transform.
- ``C_b`` is the bone's ASF ``axis`` (the root's: ``:root orientation``) in CMU's world, ``A_b = G C_b``
  the same frame in armature space, ``M_b`` the AMC dof rotation (Euler over the bone's rotation dofs in
  dof order, missing axes zero) and ``B_b`` the Blender rest matrix of the bone (3x3, armature space).
- ASF forward kinematics is ``W_root = C_root M_root`` and ``W_b = W_p C_p^-1 C_b M_b``; Blender's is
  ``X_root = B_root P_root`` and ``X_b = X_p B_p^-1 B_b P_b``. Asking every Blender bone to move rigidly
  with its ASF frame, ``X_b = G W_b C_b^-1 G^-1 B_b``, gives for every bone, the root included,

      P_b = K_b M_b K_b^-1   with   K_b = B_b^-1 A_b,

  and back, ``M_b = K_b^-1 P_b K_b``.
- The root's pose-bone location is its displacement from the rest head in the root bone's rest frame:
  ``loc = B_root^-1 G (translation) * metres_per_unit``; the root sits at ``position + translation``
  (the convention of ``core.kinematics``).
- Bone rest frames: the bone's Y axis runs head to tail (Blender's rule); the roll puts the bone's X
  axis on the ASF axis's X (the ``rx`` axis, so knee and elbow bends are bends about the Blender bone's
  X) or, where ASF X lies closer to the bone than ASF Z does (the clavicles), the bone's Z on ASF Z.
- Keys: where ``K_b`` is a signed permutation (the root, limbs, hands: the bone runs along an ASF axis)
  ``P_b`` is itself an Euler rotation, so the bone is keyed as Euler angles, one curve per dof, holding
  the AMC values themselves (less whole turns, so float32 keys stay precise): exact both ways. Other
  bones (the tilted spine, clavicles, feet) are keyed as quaternions; the exporter turns them back into
  the dof order's Euler angles, each frame taking the solution closest to the frame before, with a few
  stored anchors where the original clip itself jumps (:func:`export_anchors`).

Quaternions are (w, x, y, z) as in ``core.rotations``; lengths in metres; angles in radians except where
a ``Motion`` holds them in its file's unit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .amc import Motion
from .asf import ROTATION_DOFS, TRANSLATION_DOFS, Skeleton
from .errors import NaturalnessError
from .rotations import (axis_rotation, euler_to_matrix, euler_to_quat, matrix_to_euler, matrix_to_quat, quat_conj,
                        quat_make_continuous, quat_mul, quat_normalize, quat_to_matrix, rotation_between)

ROOT = "root"
#: CMU's Y-up world to Blender's Z-up armature space.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: The root has no length in an ASF; its Blender bone points up its local Y this far (metres, before scale).
ROOT_BONE_LENGTH = 0.1
#: Blender drops zero-length bones; shorter ASF bones get this length (metres, before scale).
MIN_BONE_LENGTH = 0.001


class ArmatureError(NaturalnessError, ValueError):
    """The skeleton or the pose cannot be mapped between ASF/AMC and a Blender armature as given."""


@dataclass(frozen=True)
class RestBone:
    """One Blender bone at rest, in armature space (metres)."""

    name: str
    parent: str | None  # None for the root
    head: np.ndarray  # (3,)
    tail: np.ndarray  # (3,) where the Blender bone ends (ASF end, except for the root and zero-length bones)
    end: np.ndarray  # (3,) where the ASF bone ends: its children's head
    matrix: np.ndarray  # (3, 3) B_b, columns = the bone's X, Y (head to tail), Z axes
    axis: np.ndarray  # (3, 3) A_b = G C_b
    rotation_dofs: tuple[str, ...]  # e.g. ("rx", "rz"), in file order
    translation_dofs: tuple[str, ...] = ()  # the root's only

    @property
    def conversion(self) -> np.ndarray:
        """K_b = B_b^-1 A_b: the ASF dof frame seen from the Blender bone's rest frame."""
        return self.matrix.T @ self.axis

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.tail - self.head))


@dataclass(frozen=True)
class RestPose:
    """The armature of a skeleton: bones with every parent before its children, the root first."""

    bones: dict[str, RestBone]
    metres_per_unit: float  # ASF length unit to metres, the import scale included
    scale: float = 1.0
    connected: frozenset = field(default_factory=frozenset)  # bones whose head is their parent's tail

    @property
    def names(self) -> list[str]:
        return list(self.bones)


@dataclass(frozen=True)
class EulerMapping:
    """How a bone whose ``K_b`` is a signed axis permutation keys its dofs as Blender Euler angles exactly.

    Then ``P_b = K_b M_b K_b^-1`` is itself an Euler rotation: dof ``i`` (file order) turns about Blender
    axis ``axes[i]`` by ``signs[i]`` times its value, in Blender rotation mode ``order``.
    """

    order: str  # Blender rotation_mode, e.g. "XZY"
    axes: tuple[int, ...]  # per rotation dof (file order): index into rotation_euler
    signs: tuple[float, ...]


@dataclass
class BlenderPose:
    """Pose-bone channels of every frame: what the importer keys and the exporter reads back.

    A bone is either in ``eulers`` (rotation_euler, mode ``euler_orders[bone]``) or in ``rotations``
    (rotation_quaternion); bones in neither rest.
    """

    rotations: dict[str, np.ndarray]  # bone -> (F, 4) rotation_quaternion (w, x, y, z)
    root_location: np.ndarray | None  # (F, 3) location of the root pose bone, or None without translation dofs
    eulers: dict[str, np.ndarray] = field(default_factory=dict)  # bone -> (F, 3) rotation_euler (x, y, z)
    euler_orders: dict[str, str] = field(default_factory=dict)  # bone -> Blender rotation_mode
    #: whole turns taken off each Euler-keyed dof (file order) so that float32 keys stay small
    turns: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        if self.root_location is not None:
            return int(self.root_location.shape[0])
        for table in (self.rotations, self.eulers):
            if table:
                return int(next(iter(table.values())).shape[0])
        return 0

    def quaternions(self, bone: str) -> np.ndarray | None:
        """(F, 4) rotation of ``bone`` whichever way it is stored, None if it rests."""
        if bone in self.eulers:
            order = self.euler_orders[bone]
            angles = self.eulers[bone][:, ["XYZ".index(a) for a in order]]
            return euler_to_quat(angles, order)
        return self.rotations.get(bone)


# ------------------------------------------------------------------------------------------ rest pose
def bone_frame(direction, axis: np.ndarray) -> np.ndarray:
    """B (3, 3) with Y along ``direction`` and the roll taken from ``axis`` (see the module docstring)."""
    y = np.asarray(direction, dtype=np.float64)
    y = y / np.linalg.norm(y)
    ax, az = axis[:, 0], axis[:, 2]
    if abs(ax @ y) <= abs(az @ y) + 1e-6:  # ties (femur: both perpendicular) go to X
        x = ax - (ax @ y) * y
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
    else:
        z = az - (az @ y) * y
        z /= np.linalg.norm(z)
        x = np.cross(y, z)
    return np.column_stack([x, y, z])


def _rotation_order(dofs) -> str:
    return "".join(d[1].upper() for d in dofs if d in ROTATION_DOFS)


def euler_mapping(bone: RestBone, *, tolerance: float = 1e-6) -> EulerMapping | None:
    """The Euler keying of ``bone`` when ``K_b`` is a signed permutation of the axes, else None.

    ``tolerance`` (radians) absorbs the ASF file's own rounding of directions (CMU: 6 digits, so a
    femur's direction sits up to 3e-7 rad off its axis frame); the mapping then treats ``K_b`` as the
    exact permutation, both ways, so import and export stay exact inverses.
    """
    if not bone.rotation_dofs:
        return None
    k = bone.conversion
    big = np.abs(k).argmax(axis=0)  # Blender axis each ASF axis maps to
    if len(set(big.tolist())) != 3:
        return None
    signed = np.zeros((3, 3))
    signed[big, np.arange(3)] = np.sign(k[big, np.arange(3)])
    if np.abs(k - signed).max() > tolerance:
        return None
    full = _full_order(bone.rotation_dofs)
    order = "".join("XYZ"[big["XYZ".index(a)]] for a in full)
    axes = tuple(int(big["XYZ".index(d[1].upper())]) for d in bone.rotation_dofs)
    signs = tuple(float(np.sign(k[big[i], i])) for i in ("XYZ".index(d[1].upper()) for d in bone.rotation_dofs))
    return EulerMapping(order=order, axes=axes, signs=signs)


def check_supported(skeleton: Skeleton) -> None:
    """Raise :class:`ArmatureError` for what a Blender armature here cannot carry (bone translations, ``l``)."""
    for bone in skeleton.bones.values():
        extra = [d for d in bone.dofs if d not in ROTATION_DOFS]
        if extra:
            raise ArmatureError(f"{skeleton.path or skeleton.name}: expected rotation dofs only (rx ry rz) on bone "
                                f"{bone.name!r} (line {bone.line}), found {' '.join(extra)}")


def rest_pose(skeleton: Skeleton, *, scale: float = 1.0) -> RestPose:
    """Bone heads, tails and rest frames in armature space, metres times ``scale``."""
    if not (math.isfinite(scale) and scale > 0):
        raise ArmatureError(f"expected a positive, finite scale, found {scale!r}")
    check_supported(skeleton)
    to_m = skeleton.units.to_metres * scale
    to_rad = skeleton.units.to_radians
    g = Y_UP_TO_Z_UP
    root = skeleton.root
    axis = g @ euler_to_matrix(np.asarray(root.orientation) * to_rad, root.axis_order)
    head = g @ np.asarray(root.position, dtype=np.float64) * to_m
    bones = {ROOT: RestBone(
        name=ROOT, parent=None, head=head, tail=head + axis[:, 1] * ROOT_BONE_LENGTH * scale, end=head,
        matrix=bone_frame(axis[:, 1], axis), axis=axis,
        rotation_dofs=tuple(d for d in root.order if d in ROTATION_DOFS),
        translation_dofs=tuple(d for d in root.order if d in TRANSLATION_DOFS))}
    connected = set()
    order = skeleton.topological_order()
    if len(order) != len(skeleton.bones):
        raise ArmatureError(f"expected every bone of {skeleton.name!r} to hang from the root, found "
                            f"{len(skeleton.bones) - len(order)} unreachable")
    for name in order:
        bone = skeleton.bones[name]
        parent = bones[skeleton.parent[name]]
        axis = g @ euler_to_matrix(np.asarray(bone.axis) * to_rad, bone.axis_order)
        direction = g @ np.asarray(bone.direction, dtype=np.float64)
        head = parent.end
        end = head + direction * bone.length * to_m
        length = max(bone.length * to_m, MIN_BONE_LENGTH * scale)
        tail = head + direction * length
        if parent.name != ROOT and np.allclose(parent.tail, head, atol=1e-9, rtol=0):
            connected.add(name)
        bones[name] = RestBone(name=name, parent=parent.name, head=head, tail=tail, end=end,
                               matrix=bone_frame(direction, axis), axis=axis, rotation_dofs=bone.rotation_dofs)
    return RestPose(bones=bones, metres_per_unit=to_m, scale=scale, connected=frozenset(connected))


# ------------------------------------------------------------------------------------- AMC -> Blender
def _angle_factor(unit: str) -> float:
    if unit == "deg":
        return math.pi / 180.0
    if unit == "rad":
        return 1.0
    raise ArmatureError(f"expected motion angles in 'deg' or 'rad', found {unit!r}")


def motion_to_pose(skeleton: Skeleton, motion: Motion, rest: RestPose | None = None, *,
                   use_euler: bool = True) -> BlenderPose:
    """Every frame of ``motion`` as pose-bone channels, and the root location.

    Bones with an :func:`euler_mapping` get their dof values as Euler angles (exact, one curve per dof);
    the others quaternions, sign-continuous in time. ``use_euler=False`` gives quaternions throughout.
    """
    rest = rest_pose(skeleton) if rest is None else rest
    to_rad = _angle_factor(motion.angle_unit)
    rotations, eulers, orders, turns = {}, {}, {}, {}
    n = motion.n_frames
    for name, bone in rest.bones.items():
        if not bone.rotation_dofs:
            continue
        if name not in motion.channels:
            raise ArmatureError(f"{motion.path or '<motion>'}: expected values for bone {name!r}, found none")
        angles = np.stack([motion.channel(name, d) for d in bone.rotation_dofs], axis=1) * to_rad
        mapping = euler_mapping(bone) if use_euler else None
        if mapping is not None:
            euler = np.zeros((n, 3))
            middle = (angles.max(axis=0) + angles.min(axis=0)) / 2 if n else np.zeros(angles.shape[1])
            k = np.round(middle / (2 * math.pi)).astype(int)
            for j, (axis, sign) in enumerate(zip(mapping.axes, mapping.signs)):
                euler[:, axis] = sign * (angles[:, j] - 2 * math.pi * k[j])
            eulers[name], orders[name], turns[name] = euler, mapping.order, tuple(int(x) for x in k)
            continue
        q_m = euler_to_quat(angles, _rotation_order(bone.rotation_dofs))
        q_k = matrix_to_quat(bone.conversion)
        q = quat_mul(quat_mul(q_k, q_m), quat_conj(q_k))
        if q.shape[0]:
            q[0] *= 1.0 if q[0, 0] >= 0 else -1.0
        rotations[name] = quat_make_continuous(q)
    root = rest.bones[ROOT]
    location = None
    if root.translation_dofs:
        translation = np.stack([motion.channel(ROOT, d) for d in TRANSLATION_DOFS], axis=1)
        location = (translation * rest.metres_per_unit) @ (root.matrix.T @ Y_UP_TO_Z_UP).T
    return BlenderPose(rotations=rotations, root_location=location, eulers=eulers, euler_orders=orders,
                       turns=turns)


# ------------------------------------------------------------------------------------- Blender -> AMC
def _wrap(angles):
    return (angles + math.pi) % (2 * math.pi) - math.pi


def _anchor_table(anchors, n: int, width: int) -> dict[int, np.ndarray]:
    """{frame: reference angles} from a mapping or pairs, frame 0 always present (zeros by default)."""
    table = {0: np.zeros(width)}
    items = anchors.items() if isinstance(anchors, dict) else (anchors or ())
    for frame, values in items:
        frame = int(frame)
        if 0 <= frame < n:
            v = np.zeros(width)
            given = np.asarray(values, dtype=np.float64).reshape(-1)[:width]
            v[:given.size] = given
            table[frame] = v
    return table


def _unwrap_segments(angles: np.ndarray, table: dict[int, np.ndarray], mask: np.ndarray) -> np.ndarray:
    """2 pi wraps: each anchor frame nearest its anchor, every other frame nearest the frame before."""
    starts = sorted(table)
    for i, begin in enumerate(starts):
        stop = starts[i + 1] if i + 1 < len(starts) else angles.shape[0]
        seg = angles[begin:stop]
        seg[0, mask] += 2 * math.pi * np.round((table[begin][mask] - seg[0, mask]) / (2 * math.pi))
        seg[:, mask] = np.unwrap(seg[:, mask], axis=0)
    return angles


def matrices_to_euler_continuous(m: np.ndarray, order: str, *, free: int = 3, reference=None,
                                 anchors=None) -> np.ndarray:
    """Euler angles (F, 3) of rotations (F, 3, 3) in ``order`` (X applied first for "XYZ"), continuous in time.

    Each frame takes, of the two Euler solutions (a, b, c) and (a + pi, pi - b, c + pi) and their 2 pi
    wraps, the one closest to the previous frame's. The first frame, and any frame in ``anchors``
    ({frame: angles}), takes the one closest to its anchor instead (default: zero; ``reference`` is the
    first frame's anchor). Only the first ``free`` axes of ``order`` are the bone's dofs; the others must
    stay near zero, which decides between the two solutions by itself.
    """
    m = np.asarray(m, dtype=np.float64)
    n = m.shape[0]
    if n == 0:
        return np.zeros((0, 3))
    table = _anchor_table(anchors, n, 3)
    if reference is not None:
        table[0] = np.asarray(reference, dtype=np.float64).reshape(3)
    first = matrix_to_euler(m, order)
    second = _wrap(first + np.array([math.pi, 0.0, math.pi]))
    second[:, 1] = _wrap(math.pi - first[:, 1])
    branches = (first, second)
    mask = np.arange(3) < free

    def cost(a, b):
        d = _wrap(a - b)
        d = np.where(mask, d, _wrap(a))  # a missing axis is measured from zero, never from the last frame
        return np.sum(d * d, axis=-1)

    fixed = {t: bool(cost(second[t], ref) < cost(first[t], ref)) for t, ref in table.items()}
    # pick[k][t]: the branch frame t + 1 takes when frame t took branch k
    p0, p1 = ((cost(second[1:], b[:-1]) < cost(first[1:], b[:-1])).tolist() for b in branches)
    c = fixed[0]
    out = [c]
    for t in range(1, n):
        c = fixed[t] if t in fixed else (p1[t - 1] if c else p0[t - 1])
        out.append(c)
    choice = np.array(out, dtype=bool)
    angles = np.where(choice[:, None], second, first)
    _unwrap_segments(angles, table, mask)
    angles[:, ~mask] = _wrap(angles[:, ~mask])
    return angles


def _about(m: np.ndarray, axis: int) -> np.ndarray:
    """Angle of (near-)rotations ``m`` (F, 3, 3) about one principal axis."""
    j, k = (axis + 1) % 3, (axis + 2) % 3
    return np.arctan2(m[:, k, j] - m[:, j, k], m[:, j, j] + m[:, k, k])


def dof_angles(m: np.ndarray, order: str, *, anchors=None) -> np.ndarray:
    """The bone's dof angles (F, len(order)) of rotations ``m`` (F, 3, 3), continuous in time.

    Three dofs: :func:`matrices_to_euler_continuous`. One or two: solved directly, without a third
    Euler angle whose noise near 90 degrees would leak into the others (a rotation with a component
    about the missing axis is projected onto the bone's dofs). An anchor whose angles give the frame's
    rotation (to ``EXACT_MATCH`` radians) is taken as the frame's angles: near gimbal lock, float32
    keys cannot pin the outer angles to 1e-4 degrees by themselves.
    """
    m = np.asarray(m, dtype=np.float64)
    k = len(order)
    if k == 3:
        return _take_matching_anchors(matrices_to_euler_continuous(m, order, anchors=anchors), m, order, anchors)
    axes = ["XYZ".index(a) for a in order]
    if k == 1:
        angles = _about(m, axes[0])[:, None]
    elif k == 2:
        i, j = axes
        column = m[:, :, i]  # R_j(b) R_i(a) e_i = R_j(b) e_i
        b = np.arctan2(column @ np.cross(np.eye(3)[j], np.eye(3)[i]), column[:, i])
        rest = np.swapaxes(axis_rotation("XYZ"[j], b), -1, -2) @ m
        angles = np.stack([_about(rest, i), b], axis=1)
    else:
        raise ArmatureError(f"expected 1 to 3 rotation axes, found {order!r}")
    if angles.shape[0]:
        _unwrap_segments(angles, _anchor_table(anchors, angles.shape[0], k), np.ones(k, dtype=bool))
    return _take_matching_anchors(angles, m, order, anchors)


#: An anchor stands for its frame when its rotation and the frame's differ by less than this (radians):
#: far above float32 key noise (1e-7), far below any edit an animator makes.
EXACT_MATCH = 1e-5


def _take_matching_anchors(angles: np.ndarray, m: np.ndarray, order: str, anchors) -> np.ndarray:
    if not anchors:
        return angles
    k = len(order)
    items = [(int(f), v) for f, v in (anchors.items() if isinstance(anchors, dict) else anchors)
             if 0 <= int(f) < angles.shape[0]]
    if not items:
        return angles
    frames = np.array([f for f, _ in items])
    values = np.array([np.asarray(v, dtype=np.float64).reshape(-1)[:k] for _, v in items])
    if values.shape[1] != k:
        return angles
    r = euler_to_matrix(values, order)
    cos = (np.einsum("aij,aij->a", r, m[frames]) - 1) / 2  # trace(R^T M) = 1 + 2 cos(angle)
    near = np.arccos(np.clip(cos, -1.0, 1.0)) < EXACT_MATCH
    angles[frames[near], :k] = values[near]
    return angles


def _full_order(dofs) -> str:
    """The bone's dof order with its missing axes after it: e.g. rx rz -> "XZY"."""
    order = _rotation_order(dofs)
    return order + "".join(a for a in "XYZ" if a not in order)


def pose_to_motion(skeleton: Skeleton, pose: BlenderPose, rest: RestPose | None = None, *,
                   angle_unit: str = "deg", frame_numbers=None, comments=(), anchors=None,
                   bone_order=None) -> Motion:
    """Blender pose channels back to AMC values (the inverse of :func:`motion_to_pose`).

    Euler-keyed bones (``pose.eulers`` in their :func:`euler_mapping` order) map back exactly, turns
    included. Other rotations are turned into dof angles frame by frame, each frame taking the solution
    closest to the frame before; ``anchors`` (bone -> {frame index: dof values in radians, file order},
    see :func:`export_anchors`) fix the first frame and any frame where the original jumped.
    ``bone_order``: the AMC line order (default: the skeleton's, root first).
    """
    rest = rest_pose(skeleton) if rest is None else rest
    n = pose.n_frames
    from_rad = 1.0 / _angle_factor(angle_unit)
    anchors = anchors or {}
    channels, dofs = {}, {}
    layout = dict(skeleton.channel_layout())
    names = [b for b, d in layout.items() if d] if bone_order is None else list(bone_order)
    for bone_name in names:
        bone_dofs = layout.get(bone_name)
        if not bone_dofs:
            raise ArmatureError(f"expected bones with dofs of skeleton {skeleton.name!r} in the AMC line order, "
                                f"found {bone_name!r}")
        bone = rest.bones[bone_name]
        values = np.zeros((n, len(bone_dofs)))
        if bone.rotation_dofs:
            mapping = euler_mapping(bone)
            if (mapping is not None and bone_name in pose.eulers
                    and pose.euler_orders.get(bone_name) == mapping.order):
                euler = np.asarray(pose.eulers[bone_name], dtype=np.float64)
                turns = pose.turns.get(bone_name, (0,) * len(mapping.axes))
                angles = np.stack([s * euler[:, a] + 2 * math.pi * k
                                   for a, s, k in zip(mapping.axes, mapping.signs, turns)], axis=1)
            else:
                q_p = pose.quaternions(bone_name)
                if q_p is None:
                    q_p = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
                q_p = np.asarray(q_p, dtype=np.float64)
                if q_p.shape != (n, 4):
                    raise ArmatureError(f"expected ({n}, 4) quaternions for {bone_name!r}, found {q_p.shape}")
                q_k = matrix_to_quat(bone.conversion)
                q_m = quat_mul(quat_mul(quat_conj(q_k), quat_normalize(q_p)), q_k)
                angles = dof_angles(quat_to_matrix(q_m), _rotation_order(bone.rotation_dofs),
                                    anchors=anchors.get(bone_name))
            for j, d in enumerate(bone.rotation_dofs):
                values[:, bone_dofs.index(d)] = angles[:, j] * from_rad
        if bone.translation_dofs:
            loc = np.zeros((n, 3)) if pose.root_location is None else np.asarray(pose.root_location, dtype=np.float64)
            translation = loc @ (Y_UP_TO_Z_UP.T @ bone.matrix).T / rest.metres_per_unit
            for d in bone.translation_dofs:
                values[:, bone_dofs.index(d)] = translation[:, TRANSLATION_DOFS.index(d)]
        channels[bone_name] = values
        dofs[bone_name] = tuple(bone_dofs)
    numbers = np.arange(1, n + 1, dtype=np.int64) if frame_numbers is None else np.asarray(frame_numbers, dtype=np.int64)
    if numbers.shape != (n,):
        raise ArmatureError(f"expected {n} frame numbers, found {numbers.shape}")
    return Motion(channels=channels, dofs=dofs, frame_numbers=numbers, angle_unit=angle_unit,
                  fully_specified=True, comments=list(comments))


def _dof_radians(motion: Motion, bone: str, dofs) -> np.ndarray:
    return np.stack([motion.channel(bone, d) for d in dofs], axis=1) * _angle_factor(motion.angle_unit)


def export_anchors(skeleton: Skeleton, motion: Motion, pose: BlenderPose, rest: RestPose | None = None, *,
                   jump: float = 1e-3, precision: float = 2e-5, limit: int = 256) -> dict[str, dict[int, list[float]]]:
    """What :func:`pose_to_motion` needs besides ``pose`` to give back ``motion``'s own Euler angles.

    A rotation has many Euler angles; the exporter follows the solution closest to the previous frame,
    so the first frame and frames where the original clip itself jumps (a 360 degree wrap, a switch to
    the other Euler solution: CMU has some) need an anchor (at most ``limit`` per bone). So do frames
    near gimbal lock, where float32 keys leave the outer angles off by more than ``precision``; there
    the exporter takes the anchor's values while the pose still matches them. ``pose`` should be what
    Blender keeps (its float32 keys). Tolerances in degrees.
    """
    rest = rest_pose(skeleton) if rest is None else rest
    out: dict[str, dict[int, list[float]]] = {}
    if motion.n_frames == 0:
        return out
    for name, bone in rest.bones.items():
        if not bone.rotation_dofs or name in pose.eulers:
            continue
        original = _dof_radians(motion, name, bone.rotation_dofs)
        q_k = matrix_to_quat(bone.conversion)
        q_p = pose.quaternions(name)
        m = quat_to_matrix(quat_mul(quat_mul(quat_conj(q_k), quat_normalize(q_p)), q_k))
        order = _rotation_order(bone.rotation_dofs)
        anchors = {0: original[0].tolist()}
        for _ in range(limit):
            error = np.abs(dof_angles(m, order, anchors=anchors) - original).max(axis=1)
            bad = np.flatnonzero(error > math.radians(jump))
            if bad.size == 0:
                break
            anchors[int(bad[0])] = original[bad[0]].tolist()
        for t in np.flatnonzero(error > math.radians(precision)).tolist():
            anchors.setdefault(int(t), original[t].tolist())
        out[name] = anchors
    return out


# ----------------------------------------------------------------------------- Blender's own kinematics
def pose_heads(rest: RestPose, pose: BlenderPose) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Blender's forward kinematics of the pose: per bone, head positions (F, 3) and orientations (F, 3, 3).

    ``pose_matrix_b = pose_matrix_parent @ rest_parent^-1 @ rest_b @ basis_b``: what Blender's
    ``PoseBone.head``/``matrix`` report (armature space), used to check the importer and by the tests.
    """
    n = pose.n_frames
    heads, frames = {}, {}
    for name, bone in rest.bones.items():
        q = pose.quaternions(name)
        p = np.broadcast_to(np.eye(3), (n, 3, 3)) if q is None else quat_to_matrix(q)
        loc = pose.root_location if (bone.parent is None and pose.root_location is not None) else np.zeros((n, 3))
        if bone.parent is None:
            frames[name] = bone.matrix @ p
            heads[name] = bone.head + loc @ bone.matrix.T
        else:
            parent = rest.bones[bone.parent]
            to_parent = frames[bone.parent] @ parent.matrix.T  # X_p B_p^-1
            frames[name] = to_parent @ bone.matrix @ p
            offset = bone.head - parent.head
            heads[name] = heads[bone.parent] + np.einsum("fij,j->fi", to_parent, offset) \
                + np.einsum("fij,fj->fi", to_parent @ bone.matrix, loc)
    return heads, frames


# ------------------------------------------------------------------------------- rigs at another rest
def rest_offset(cmu_direction, rig_direction, *, largest: float = 150.0) -> np.ndarray:
    """(3, 3) the smallest rotation taking a bone's direction in CMU's zero pose to its direction in a rig's
    rest pose (both in the rig's armature space): how far the rig's rest pose is posed, for that bone."""
    a, b = (np.asarray(v, dtype=np.float64) for v in (cmu_direction, rig_direction))
    if not (np.linalg.norm(a) > 1e-12 and np.linalg.norm(b) > 1e-12):
        raise ArmatureError("expected two bone directions of non-zero length, found a zero vector")
    angle = math.degrees(math.acos(float(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))))
    if angle > largest:
        raise ArmatureError(f"expected a rest direction within {largest:g} degrees of CMU's, found {angle:.0f}")
    return rotation_between(a, b)


def retarget_rest_offsets(rotations: dict[str, np.ndarray], matrices: dict[str, np.ndarray],
                          offsets: dict[str, np.ndarray], parents: dict[str, str | None],
                          n_frames: int) -> dict[str, np.ndarray]:
    """A rig's pose-bone quaternions re-expressed as if its rest pose were CMU's zero pose.

    Bone ``b``'s rotation relative to its rest, in armature space, is ``D_b = B_b P_b B_b^-1`` (``B_b``:
    its rest frame, ``matrices``; ``P_b``: its pose quaternion). Posed, it points where the chain's
    ``W_b = W_p D_b`` turns its rest direction, which is ``O_b`` (``offsets``, :func:`rest_offset`) turning
    CMU's: so the CMU bone turns by ``W_b O_b`` from CMU's zero pose, that is by ``O_p^-1 D_b O_b`` from its
    parent ``p`` (``parents``: the nearest ancestor in ``matrices``, None under the root, whose offset is the
    identity). Returns ``P'_b = B_b^-1 O_p^-1 D_b O_b B_b`` as (n_frames, 4) quaternions for every bone of
    ``matrices`` (bones missing from ``rotations`` rest: ``P_b`` = 1). The twist of a rest offset about the
    bone is unknown from directions alone and taken as none.
    """
    identity = np.eye(3)
    out = {}
    for bone, b in matrices.items():
        b = np.asarray(b, dtype=np.float64)
        q = rotations.get(bone)
        p = np.tile(identity, (n_frames, 1, 1)) if q is None else quat_to_matrix(quat_normalize(q))
        if p.shape != (n_frames, 3, 3):
            raise ArmatureError(f"expected ({n_frames}, 4) quaternions for {bone!r}, found {np.shape(q)}")
        parent = parents.get(bone)
        o_p = identity if parent is None else offsets.get(parent, identity)
        o_b = offsets.get(bone, identity)
        left, right = b.T @ o_p.T @ b, b.T @ o_b @ b  # B^-1 O_p^-1 B and B^-1 O_b B
        out[bone] = quat_make_continuous(matrix_to_quat(left @ p @ right))
    return out
