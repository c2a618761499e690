"""Forward kinematics of an Acclaim (ASF/AMC) skeleton, vectorised over frames.

The Acclaim convention, with column vectors and every matrix a rotation:

- ``C_b``: the bone's ``axis`` (ASF, in the file's angle unit and the axis order it names), the
  orientation of the bone's local frame in the world at rest; the root's comes from ``:root orientation``.
- ``M_b``: the AMC dof rotation, Euler angles over the bone's rotation dofs in the order the ASF lists
  them ("rx ry rz" means X applied first: ``M = Rz @ Ry @ Rx``), missing axes zero.
- The root sits at ``position + (tx, ty, tz)`` with orientation ``W_root = C_root M_root``;
  ``W_b = W_p C_p^-1 C_b M_b`` for a bone ``b`` with parent ``p``. ``W_b`` is the world orientation of
  the bone's local frame (the textbook ``G_b = G_p C_b M_b C_b^-1`` is ``W_b C_b^-1``).
- A bone starts where its parent ends (the root's children start at the root) and ends at
  ``start + W_b C_b^-1 (direction * length)``: ASF directions are given in world axes at rest.

Segments are the root (a zero-length segment at the root position) followed by the bones in the
skeleton's topological order, so a CMU skeleton has 31 segments and 31 joint positions (the root and
the end of each of the 30 bones). Lengths are metres unless asked otherwise; angles are radians.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .amc import Motion, check_motion_fits
from .asf import ROTATION_DOFS, TRANSLATION_DOFS, Skeleton
from .errors import NaturalnessError
from .rotations import (euler_to_matrix, euler_to_quat, matrix_to_quat, quat_conj, quat_make_continuous,
                        quat_mul)

ROOT = "root"
#: Virtual markers sit beside a segment's end, this fraction of its length off the bone (virtual_markers).
MARKER_FRACTION = 0.5
#: ... and this far (metres) for a zero-length segment such as the root.
MARKER_OFFSET_ZERO_LENGTH = 0.1
#: Frames worked on at a time by forward_kinematics (keeps its scratch memory small and in cache).
FK_CHUNK_FRAMES = 2048
#: Length units forward_kinematics can report.
LENGTH_UNITS = ("m", "cm", "asf")

_AXIS = {"X": 0, "Y": 1, "Z": 2}
# For a rotation about axis i, the two columns it mixes: (j, k) with (i, j, k) cyclic.
_MIXED_COLUMNS = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


class KinematicsError(NaturalnessError, ValueError):
    """The skeleton, motion or arguments cannot be used for kinematics as given."""


@dataclass(frozen=True)
class FKResult:
    """Forward kinematics of every frame. ``S`` segments: the root, then bones in topological order."""

    names: tuple[str, ...]  # (S,) "root" first
    parents: tuple[int, ...]  # (S,) index of each segment's parent segment, -1 for the root
    rotations: np.ndarray  # (F, S, 3, 3) W_b: world orientation of each segment's local frame
    ends: np.ndarray  # (F, S, 3) where each segment ends (the root's: the root position)
    units: str = "m"

    @cached_property
    def starts(self) -> np.ndarray:
        """(F, S, 3) where each segment begins: its parent's end (the root begins where it ends)."""
        return self.ends[:, [max(p, 0) for p in self.parents]]

    @property
    def joint_positions(self) -> np.ndarray:
        """(F, S, 3): the root position, then the end of each bone (equal to ``ends``)."""
        return self.ends

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KinematicsError(f"expected a segment of the skeleton ({', '.join(self.names[:6])}, ...), "
                                  f"found {name!r}") from None

    def rotation(self, name: str) -> np.ndarray:
        """(F, 3, 3) W of one segment."""
        return self.rotations[:, self.index(name)]


class RootVelocity(NamedTuple):
    linear: np.ndarray  # (F, 3) m/s in each frame's root coordinate system
    angular: np.ndarray  # (F, 4) relative quaternion q_{t-1}^-1 q_{t+1} (two frame steps), w >= 0


# ----------------------------------------------------------------------------------- local rotations
def _rotation_order(dofs) -> str:
    return "".join(d[1].upper() for d in dofs if d in ROTATION_DOFS)


def _motion_angles(motion: Motion, bone: str, dofs) -> np.ndarray:
    """(F, k) radians of the bone's rotation dofs, in the order given."""
    if motion.angle_unit not in ("deg", "rad"):
        raise KinematicsError(f"expected motion angles in 'deg' or 'rad', found {motion.angle_unit!r}")
    scale = np.pi / 180.0 if motion.angle_unit == "deg" else 1.0
    rot = [d for d in dofs if d in ROTATION_DOFS]
    if not rot:
        return np.zeros((motion.n_frames, 0))
    return np.stack([motion.channel(bone, d) for d in rot], axis=1) * scale


def _check(skeleton: Skeleton, motion: Motion) -> None:
    check_motion_fits(motion, skeleton)


def local_rotation_matrices(skeleton: Skeleton, motion: Motion) -> dict[str, np.ndarray]:
    """Each bone's dof rotation ``M_b`` (F, 3, 3), the root's included (key ``"root"``)."""
    _check(skeleton, motion)
    out = {}
    for name in [ROOT] + list(skeleton.bones):
        dofs = skeleton.dofs(name)
        order = _rotation_order(dofs)
        if order:
            out[name] = euler_to_matrix(_motion_angles(motion, name, dofs), order)
        else:
            out[name] = np.broadcast_to(np.eye(3), (motion.n_frames, 3, 3)).copy()
    return out


def joint_quaternions(skeleton: Skeleton, motion: Motion, bones) -> np.ndarray:
    """(F, len(bones), 4) quaternions (w, x, y, z) of each bone's ``M_b``, sign-continuous in time."""
    _check(skeleton, motion)
    bones = list(bones)
    out = np.empty((motion.n_frames, len(bones), 4))
    for i, name in enumerate(bones):
        if name != ROOT and name not in skeleton.bones:
            raise KinematicsError(f"expected bones of skeleton {skeleton.name!r}, found {name!r}")
        dofs = skeleton.dofs(name)
        order = _rotation_order(dofs)
        if order:
            q = euler_to_quat(_motion_angles(motion, name, dofs), order)
        else:
            q = np.tile([1.0, 0.0, 0.0, 0.0], (motion.n_frames, 1))
        out[:, i] = quat_make_continuous(q)
    return out


def axis_matrices(skeleton: Skeleton) -> dict[str, np.ndarray]:
    """``C_b`` (3, 3) of every bone from its ASF ``axis``, and the root's from ``orientation``."""
    to_rad = skeleton.units.to_radians
    entries = [(ROOT, skeleton.root.orientation, skeleton.root.axis_order)]
    entries += [(name, bone.axis, bone.axis_order) for name, bone in skeleton.bones.items()]
    out = {}
    for order in sorted({e[2] for e in entries}):  # one vectorised call per axis order
        group = [e for e in entries if e[2] == order]
        matrices = euler_to_matrix(np.array([e[1] for e in group], dtype=np.float64) * to_rad, order)
        out.update({e[0]: m for e, m in zip(group, matrices)})
    return {e[0]: out[e[0]] for e in entries}


# ------------------------------------------------------------------------------ forward kinematics
def _length_scale(skeleton: Skeleton, units: str) -> float:
    if units == "m":
        return skeleton.units.to_metres
    if units == "cm":
        return skeleton.units.to_metres * 100.0
    if units == "asf":
        return 1.0
    raise KinematicsError(f"expected units among {', '.join(LENGTH_UNITS)}, found {units!r}")


def _segments(skeleton: Skeleton) -> tuple[tuple[str, ...], tuple[int, ...]]:
    names = (ROOT,) + tuple(skeleton.topological_order())
    if len(names) != len(skeleton.bones) + 1:
        missing = sorted(set(skeleton.bones) - set(names))
        raise KinematicsError(f"expected every bone to hang from the root, found {', '.join(missing[:5])} unreachable")
    where = {n: i for i, n in enumerate(names)}
    parents = (-1,) + tuple(where[skeleton.parent[n]] for n in names[1:])
    return names, parents


def _rotate_columns(w: np.ndarray, order: str, angles: np.ndarray) -> None:
    """In place: ``W <- W @ euler_to_matrix(angles, order)`` for ``W`` held frames-last, (3, 3, F).

    ``euler_to_matrix`` is ``R_last @ ... @ R_first``, so the right-multiplications go last axis
    first. Each one mixes only two columns: far cheaper than a batched 3x3 product.
    """
    for k in range(len(order) - 1, -1, -1):
        j, m = _MIXED_COLUMNS[_AXIS[order[k]]]
        c, s = np.cos(angles[:, k]), np.sin(angles[:, k])
        col_j = w[:, j].copy()
        w[:, j] *= c
        w[:, j] += w[:, m] * s
        w[:, m] *= c
        w[:, m] -= col_j * s


def _root_pose(skeleton: Skeleton, motion: Motion, scale: float, c_root: np.ndarray):
    """(F, 3) root position in the chosen units and W_root frames-last (3, 3, F)."""
    n = motion.n_frames
    translation = np.stack([motion.channel(ROOT, d) for d in TRANSLATION_DOFS], axis=1)
    position = (np.asarray(skeleton.root.position, dtype=np.float64) + translation) * scale
    w = np.repeat(c_root[:, :, None], n, axis=2)
    order = _rotation_order(skeleton.root.order)
    if order:
        _rotate_columns(w, order, _motion_angles(motion, ROOT, skeleton.root.order))
    return position, w


def _root_rotation(skeleton: Skeleton, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) root position in metres and (F, 3, 3) W_root."""
    position, w = _root_pose(skeleton, motion, skeleton.units.to_metres, axis_matrices(skeleton)[ROOT])
    return position, np.ascontiguousarray(w.transpose(2, 0, 1))


def forward_kinematics(skeleton: Skeleton, motion: Motion, *, units: str = "m") -> FKResult:
    """Global orientations and segment start/end points of every frame (see the module docstring)."""
    _check(skeleton, motion)
    scale = _length_scale(skeleton, units)
    names, parents = _segments(skeleton)
    axes = axis_matrices(skeleton)
    n, s = motion.n_frames, len(names)
    position, w_root = _root_pose(skeleton, motion, scale, axes[ROOT])
    steps = []  # per bone: K^T with K = C_p^-1 C_b, its dof order and angles, C_b^-1 d L
    for name in names[1:]:
        bone = skeleton.bones[name]
        order = _rotation_order(bone.dofs)
        steps.append(((axes[skeleton.parent[name]].T @ axes[name]).T, order,
                      _motion_angles(motion, name, bone.dofs) if order else None,
                      axes[name].T @ (np.asarray(bone.direction) * bone.length * scale)))
    rotations = np.empty((n, s, 3, 3))
    ends = np.empty((n, s, 3))
    # Worked out frames-last (segment, row, column, frame) so every operation runs over contiguous
    # frames, in chunks that stay in cache; each chunk is one 2-D transpose from the output layout.
    size = max(1, min(FK_CHUNK_FRAMES, n))
    w_chunk, end_chunk = np.empty((s, 3, 3, size)), np.empty((s, 3, size))
    for a in range(0, n, size):
        b = min(a + size, n)
        w_all, end_all = w_chunk[..., : b - a], end_chunk[..., : b - a]
        w_all[0], end_all[0] = w_root[..., a:b], position[a:b].T
        for i, (k_t, order, angles, local_bone) in enumerate(steps, start=1):
            p, w = parents[i], w_all[i]
            np.matmul(k_t, w_all[p], out=w)  # W_p @ K: per row r, W[r] = K^T @ W_p[r]
            if order:
                _rotate_columns(w, order, angles[a:b])  # ... @ M_b
            np.add(end_all[p], local_bone @ w, out=end_all[i])  # end = start + W C_b^-1 d L
        rotations[a:b].reshape(b - a, s * 9)[...] = w_all.reshape(s * 9, b - a).T
        ends[a:b].reshape(b - a, s * 3)[...] = end_all.reshape(s * 3, b - a).T
    return FKResult(names=names, parents=parents, rotations=rotations, ends=ends, units=units)


# --------------------------------------------------------------------------------- virtual markers
def virtual_marker_offsets(skeleton: Skeleton) -> np.ndarray:
    """(S, 3, 3): the three markers of each segment in its local frame, metres, relative to its start.

    Marker 0 is the segment's end (``C_b^-1 d L``). Markers 1 and 2 sit beside the end, offset
    perpendicular to the bone by ``MARKER_FRACTION`` of its length along ``u1`` (the local X axis made
    perpendicular to the bone; local Z where X lies nearly along it, as for the clavicles) and
    ``u2 = bone x u1``. CMU's local Y runs along most bones, so ``u1, u2`` are usually local X and -Z.
    A zero-length segment (the root) uses bone = local Y and an offset of ``MARKER_OFFSET_ZERO_LENGTH``.
    """
    names, _ = _segments(skeleton)
    axes = axis_matrices(skeleton)
    to_m = skeleton.units.to_metres
    out = np.empty((len(names), 3, 3))
    for i, name in enumerate(names):
        if name == ROOT:
            along, length = np.array([0.0, 1.0, 0.0]), 0.0
        else:
            bone = skeleton.bones[name]
            along, length = axes[name].T @ np.asarray(bone.direction), bone.length * to_m
        u1, u2 = _marker_axes(along)
        offset = MARKER_FRACTION * length if length > 0 else MARKER_OFFSET_ZERO_LENGTH
        end = along * length
        out[i] = [end, end + offset * u1, end + offset * u2]
    return out


def _marker_axes(along: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    along = along / np.linalg.norm(along)
    first = np.array([1.0, 0.0, 0.0]) if abs(along[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u1 = first - (first @ along) * along
    u1 /= np.linalg.norm(u1)
    return u1, np.cross(along, u1)


def virtual_markers(skeleton: Skeleton, motion: Motion, *, fk: FKResult | None = None) -> np.ndarray:
    """(F, S, 3 markers, xyz) in metres; pass ``fk`` (in metres) to reuse a forward-kinematics result."""
    fk = forward_kinematics(skeleton, motion) if fk is None else fk
    if fk.units != "m":
        raise KinematicsError(f"expected a forward-kinematics result in metres, found {fk.units!r}")
    offsets = virtual_marker_offsets(skeleton)
    # W @ offsets^T gives (F, S, xyz, marker); swap to (F, S, marker, xyz)
    rotated = np.swapaxes(fk.rotations @ np.swapaxes(offsets, -1, -2)[None], -1, -2)
    return fk.starts[:, :, None, :] + rotated


def rotations_from_virtual_markers(skeleton: Skeleton, markers) -> np.ndarray:
    """(F, S, 3, 3) W_b back from :func:`virtual_markers` (exact for exact markers).

    Noisy markers (a PCA reconstruction, say) give the nearest frame by Gram-Schmidt on the two
    marker-to-end directions, so the result is always a rotation.
    """
    markers = np.asarray(markers, dtype=np.float64)
    offsets = virtual_marker_offsets(skeleton)
    if markers.ndim != 4 or markers.shape[1:] != offsets.shape:
        raise KinematicsError(f"expected markers shaped (frames, {offsets.shape[0]}, 3, 3), found {markers.shape}")
    local = _frame_from_two(offsets[:, 1] - offsets[:, 0], offsets[:, 2] - offsets[:, 0])  # (S, 3, 3)
    world = _frame_from_two(markers[:, :, 1] - markers[:, :, 0], markers[:, :, 2] - markers[:, :, 0])
    # world = W @ local  =>  W = world @ local^T
    return world @ np.swapaxes(local, -1, -2)[None]


def _frame_from_two(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3) with columns a', b', a' x b' (Gram-Schmidt)."""
    e1 = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - np.sum(b * e1, axis=-1, keepdims=True) * e1
    e2 = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


# ------------------------------------------------------------------------------------ root velocity
def root_velocity_in_root_frame(skeleton: Skeleton, motion: Motion, frame_rate: float | None = None) -> RootVelocity:
    """The root's linear velocity (m/s) in each frame's root frame and its relative rotation quaternion.

    Linear: central differences ``(p[t+1] - p[t-1]) / 2dt``, one-sided at the two ends, rotated into
    the frame's root coordinates (``W_root^T v``). Angular: ``q[t-1]^-1 q[t+1]``, the rotation over two
    frame steps in the root's local frame; at the ends the one-sided step is doubled
    (``(q0^-1 q1)^2``) so every row spans the same time. ``w >= 0`` (the shorter rotation).
    """
    _check(skeleton, motion)
    rate = motion.frame_rate if frame_rate is None else float(frame_rate)
    if not np.isfinite(rate) or rate <= 0:
        raise KinematicsError(f"expected a positive frame rate, found {frame_rate!r}")
    position, w = _root_rotation(skeleton, motion)
    n = motion.n_frames
    if n < 2:
        return RootVelocity(np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)))
    velocity = np.gradient(position, 1.0 / rate, axis=0, edge_order=1)
    linear = np.einsum("fji,fj->fi", w, velocity)  # W^T v
    q = quat_make_continuous(matrix_to_quat(w))
    rel = np.empty((n, 4))
    rel[1:-1] = quat_mul(quat_conj(q[:-2]), q[2:])
    first, last = quat_mul(quat_conj(q[0]), q[1]), quat_mul(quat_conj(q[-2]), q[-1])
    rel[0], rel[-1] = quat_mul(first, first), quat_mul(last, last)
    rel[rel[:, 0] < 0] *= -1
    return RootVelocity(linear, rel)
