"""Range of motion in twist-swing form (thesis §4.2, Fig. 4.4-4.7).

Parametrisation. A joint's AMC rotation ``q`` (its Euler dofs in the ASF order, missing dofs zero,
acting in the bone's local frame) is split as ``q = swing * twist`` (twist applied first):

- ``twist``: rotation by ``twist_angle`` in (-pi, pi] about the twist axis ``a``;
- ``swing``: rotation about an axis perpendicular to ``a``; it is reported as its exponential map (axis
  times angle, |s| <= pi) in 2-D coordinates ``(s . e1, s . e2)`` with ``e1`` the first principal axis
  other than ``a`` and ``e2 = e1 x a``. For the CMU skeleton ``a = +Y``, ``e1 = X``, ``e2 = Z``: the swing
  is the thesis's "X and Z" pair, its direction says where the bone tilts and its length how far (the
  angle between the rest and the current bone direction).

``a`` is the local coordinate axis closest to the bone's direction (ASF ``direction`` taken into the
bone's local frame), taken with positive sign; for every CMU limb that is Y, as the thesis says. This is
the exact swing-twist decomposition of Baerlocher and Boulic (the thesis's [5]); the thesis's own
recipe (XYZ -> YXZ Euler angles, twist = the Y angle) agrees to first order but puts a little of the
swing into the twist far from the rest pose.

1-DOF and 2-DOF joints go through the same decomposition: a knee (rx only) has zero twist and a swing
of (rx, 0); a CMU "wrist" (ry, the thesis's forearm) has only twist.
"""
from __future__ import annotations

import numpy as np

from ..core.amc import Motion
from ..core.asf import Skeleton
from ..core.kinematics import joint_quaternions
from ..core.rotations import euler_to_matrix, quat_conj, quat_mul, quat_to_expmap
from .corpus import POSE_BONES, CorpusError

PARAMETRISATION = ("q = swing * twist; twist: angle (rad, (-pi, pi]) about the local axis nearest the bone; "
                   "swing: exponential map (rad) in coordinates (e1, e2) perpendicular to that axis")
TWIST_BIN = 0.03  # rad (the thesis's Fig. 4.3 bin size)
SWING_BIN = 0.05  # rad


def swing_twist(q: np.ndarray, axis) -> tuple[np.ndarray, np.ndarray]:
    """Split unit quaternions (..., 4) into (swing, twist) quaternions with ``q = swing * twist``."""
    q = np.asarray(q, dtype=np.float64)
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    along = q[..., 1:] @ a
    twist = np.concatenate([q[..., :1], along[..., None] * a], axis=-1)
    norm = np.linalg.norm(twist, axis=-1, keepdims=True)
    # a half-turn swing leaves no twist information: call the twist zero there
    identity = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), twist.shape)
    twist = np.where(norm > 1e-12, twist / np.maximum(norm, 1e-300), identity)
    swing = quat_mul(q, quat_conj(twist))
    return swing, twist


def swing_basis(axis) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2): e1 the first principal axis not along ``axis``, made perpendicular; e2 = e1 x axis."""
    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    for k in range(3):
        e = np.eye(3)[k]
        if abs(e @ a) < 0.9:
            e1 = e - (e @ a) * a
            e1 /= np.linalg.norm(e1)
            return e1, np.cross(e1, a)
    raise AssertionError("unreachable: some principal axis is far from any unit vector")


def decompose(q: np.ndarray, axis) -> tuple[np.ndarray, np.ndarray]:
    """(twist angle (...,), swing (..., 2)) of unit quaternions ``q`` about ``axis`` (see the module doc)."""
    swing, twist = swing_twist(q, axis)
    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    angle = 2.0 * np.arctan2(twist[..., 1:] @ a, twist[..., 0])
    angle = (angle + np.pi) % (2 * np.pi) - np.pi  # (-pi, pi]
    angle = np.where(angle == -np.pi, np.pi, angle)
    e1, e2 = swing_basis(a)
    s = quat_to_expmap(swing)
    return angle, np.stack([s @ e1, s @ e2], axis=-1)


def recompose(twist_angle, swing_2d, axis) -> np.ndarray:
    """Quaternions from (twist angle, 2-D swing): the inverse of :func:`decompose`."""
    from ..core.rotations import expmap_to_quat

    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    e1, e2 = swing_basis(a)
    swing_2d = np.asarray(swing_2d, dtype=np.float64)
    swing = expmap_to_quat(swing_2d[..., :1] * e1 + swing_2d[..., 1:] * e2)
    twist = expmap_to_quat(np.asarray(twist_angle, dtype=np.float64)[..., None] * a)
    return quat_mul(swing, twist)


def twist_axis(skeleton: Skeleton, bone: str) -> np.ndarray:
    """The positive local coordinate axis nearest the bone's direction (in the bone's local frame)."""
    b = skeleton.bones[bone]
    c = euler_to_matrix(np.asarray(b.axis) * skeleton.units.to_radians, b.axis_order)
    local = c.T @ np.asarray(b.direction, dtype=np.float64)
    if not np.linalg.norm(local) > 0:
        raise CorpusError(f"expected bone {bone!r} to have a direction, found {b.direction}")
    return np.eye(3)[int(np.argmax(np.abs(local)))]


class RangeOfMotionAccumulator:
    """Twist angles and 2-D swings per joint, accumulated clip by clip (float32 samples)."""

    def __init__(self, bones=POSE_BONES):
        self.bones = tuple(bones)
        self._twist = {b: [] for b in self.bones}
        self._swing = {b: [] for b in self.bones}
        self.axes: dict[str, np.ndarray] = {}
        self.dofs: dict[str, tuple[str, ...]] = {}

    def add(self, skeleton: Skeleton, motion: Motion) -> None:
        missing = [b for b in self.bones if not skeleton.bones.get(b) or not skeleton.bones[b].rotation_dofs]
        if missing:
            raise CorpusError(f"expected rotation dofs for {', '.join(missing)} in {skeleton.path or skeleton.name}, found none")
        quaternions = joint_quaternions(skeleton, motion, self.bones)  # (F, bones, 4), AMC dof rotations
        for i, b in enumerate(self.bones):
            axis = twist_axis(skeleton, b)
            if b in self.axes and not np.array_equal(axis, self.axes[b]):
                raise CorpusError(f"expected bone {b!r} to twist about {self.axes[b]} in every skeleton, "
                                  f"found {axis} in {skeleton.path or skeleton.name}")
            self.axes[b], self.dofs[b] = axis, tuple(skeleton.bones[b].rotation_dofs)
            angle, swing = decompose(quaternions[:, i], axis)
            self._twist[b].append(angle.astype(np.float32))
            self._swing[b].append(swing.astype(np.float32))

    def samples(self, bone: str) -> tuple[np.ndarray, np.ndarray]:
        if not self._twist[bone]:
            raise CorpusError("expected at least one clip, found none")
        return np.concatenate(self._twist[bone]), np.concatenate(self._swing[bone])

    def summary(self) -> dict:
        """Per joint: JSON-serialisable Gaussian statistics and limits, for soft joint limits.

        ``{bone: {"dofs", "twist_axis", "swing_basis", "frames", "twist": {mean, sigma, min, max, p1, p99},
        "swing": {mean[2], covariance[2][2], min[2], max[2], p1[2], p99[2]}}}`` plus ``"parametrisation"``.
        """
        out: dict = {"parametrisation": PARAMETRISATION, "units": "rad", "joints": {}}
        for b in self.bones:
            twist, swing = (x.astype(np.float64) for x in self.samples(b))
            e1, e2 = swing_basis(self.axes[b])
            out["joints"][b] = {
                "dofs": list(self.dofs[b]),
                "twist_axis": self.axes[b].tolist(),
                "swing_basis": [e1.tolist(), e2.tolist()],
                "frames": int(twist.size),
                "twist": {"mean": float(twist.mean()), "sigma": float(twist.std()), "min": float(twist.min()),
                          "max": float(twist.max()), "p1": float(np.percentile(twist, 1)),
                          "p99": float(np.percentile(twist, 99))},
                "swing": {"mean": swing.mean(0).tolist(), "covariance": np.cov(swing.T, bias=True).tolist(),
                          "min": swing.min(0).tolist(), "max": swing.max(0).tolist(),
                          "p1": np.percentile(swing, 1, axis=0).tolist(),
                          "p99": np.percentile(swing, 99, axis=0).tolist()},
            }
        return out

    def twist_histogram(self, bone: str, bin_width: float = TWIST_BIN):
        """(counts, edges) of the twist angle over [-pi, pi]."""
        edges = _edges(bin_width)
        return np.histogram(self.samples(bone)[0], bins=edges)[0], edges

    def swing_histogram(self, bone: str, bin_width: float = SWING_BIN):
        """(counts (e1 bins, e2 bins), edges) of the 2-D swing over [-pi, pi]^2."""
        edges = _edges(bin_width)
        swing = self.samples(bone)[1]
        return np.histogram2d(swing[:, 0], swing[:, 1], bins=[edges, edges])[0].astype(np.int64), edges


def _edges(width: float) -> np.ndarray:
    bins = int(np.ceil(2 * np.pi / width))
    return np.linspace(-np.pi, np.pi, bins + 1)


def range_of_motion(clips) -> dict:
    """:meth:`RangeOfMotionAccumulator.summary` of clips: :class:`.corpus.Clip` or (skeleton, motion) pairs."""
    acc = RangeOfMotionAccumulator()
    for clip in clips:
        skeleton, motion = (clip.skeleton, clip.motion) if hasattr(clip, "motion") else clip
        acc.add(skeleton, motion)
    return acc.summary()
