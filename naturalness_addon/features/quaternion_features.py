"""The 151-D per-frame feature vector of thesis §3.1, at 30 Hz.

Per frame, for each of the 18 joints of ``core.cmu.JOINTS``: its orientation as a unit quaternion and the
quaternion of its central-difference velocity (the rotation from the previous frame to the next, in the
joint's own frame); then the root's linear velocity in the root frame of that frame (3, m/s) and its
angular velocity as a quaternion (4, also in the root frame). 18 * 8 + 7 = 151.

Velocities are expressed in the moving frame, so turning the whole clip about the vertical axis leaves
every feature unchanged.

Quaternions have two signs. Each joint's orientation is put on the half of S^3 centred on a reference
(the mean orientation of that joint over the training data, saved with the model); where a joint's
(continuous) orientation crosses to the other half, the sign flips and the clip is split there into
separate continuous segments, as in the thesis. Velocity quaternions stay near the identity and are put
on its half (w >= 0) without splitting.

Central differences need a frame on each side, so the first and last frame (at 30 Hz) carry no feature
row. Every row records the span of the clip's own frame numbers it stands for, so results map back to
the clip (1-based, as in the AMC file) after decimation and after hemisphere splits.
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np

from ..core import kinematics, resample
from ..core import rotations as rot
from ..core.cmu import JOINTS
from ..core.errors import SkeletonMismatchError
from . import ballistics, dynamics, kinks, roughness
from .groups import FINE_RATE, N_FEATURES

FEATURE_RATE = 30.0


class FeatureError(SkeletonMismatchError):
    """A clip cannot be turned into features (not CMU's skeleton, bones missing, NaN values...)."""


@dataclass
class ClipFeatures:
    """Feature rows of one clip, as continuous segments (split at hemisphere crossings)."""

    segments: list[np.ndarray]  # each (T_i, 151)
    spans: list[np.ndarray]  # each (T_i, 2): first and last clip frame number a row stands for
    clip_frames: np.ndarray  # (n,) every frame number of the clip at its own rate
    split_frames: list[int] = field(default_factory=list)  # clip frame numbers where a new segment begins
    factor: float = 1  # clip frames per feature row (4 for a 120 Hz clip, 0.8 for 24 fps)
    #: each (T_i, 6), aligned with ``segments``: the toes' heights above the clip's ground and horizontal
    #: speeds (``features.dynamics.contact_rows``), then the centre of mass's and the lowest foot point's
    #: heights (``features.ballistics.ground_rows``); empty when not computed (synthetic features)
    contacts: list[np.ndarray] = field(default_factory=list)
    #: whether the clip stands on the floor (``features.dynamics.clip_ground``); off it, no foot is planted
    on_floor: bool = True
    # per segment (rows, 18, 16): the joints' 120 Hz quaternions behind each row; empty unless the clip is at
    # 120 Hz or a multiple (``capture_rate_rows``; the "dynamics120" members need them)
    fine: list[np.ndarray] = field(default_factory=list)
    #: each (T_i, 36), aligned with ``segments``: where the limbs' segments end in the pelvis's frame
    #: (``features.roughness.limb_end_rows``); empty when not computed (synthetic features)
    limb_ends: list[np.ndarray] = field(default_factory=list)
    #: each (T_i, 4), aligned with ``segments``: how sharply the whole body's velocities step at each row's
    #: four 120 Hz frames (``features.kinks.kink_rows``); empty unless the clip is at 120 Hz or a multiple
    kinks: list[np.ndarray] = field(default_factory=list)

    @property
    def n_rows(self) -> int:
        return int(sum(len(s) for s in self.segments))


# ------------------------------------------------------------------------------------ raw quantities
def check_cmu_motion(skeleton, motion) -> None:
    """Raise :class:`FeatureError` unless ``skeleton``/``motion`` carry CMU's 18 joints and the root."""
    missing = [j for j in JOINTS if j not in skeleton.bones]
    if missing:
        raise FeatureError(
            f"expected a CMU skeleton with the bones {', '.join(JOINTS)}; found none named "
            f"{', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''} (skeleton {skeleton.name!r})")
    no_dofs = [j for j in JOINTS if not skeleton.bones[j].rotation_dofs]
    if no_dofs:
        raise FeatureError(f"expected rotation dofs on the CMU joints, found none on {', '.join(no_dofs)}")
    root_rot = [d for d in skeleton.root.order if d.startswith("r")]
    root_trans = [d for d in skeleton.root.order if d.startswith("t")]
    if len(root_rot) != 3 or len(root_trans) != 3:
        raise FeatureError(f"expected a root with 3 translation and 3 rotation dofs, found {skeleton.root.order}")
    absent = [b for b in ("root",) + JOINTS if b not in motion.channels]
    if absent:
        raise FeatureError(f"expected motion channels for {', '.join(absent[:6])}, found none (bones missing)")
    for bone in ("root",) + JOINTS:
        values = motion.channels[bone]
        if not np.all(np.isfinite(values)):
            frame = int(np.argwhere(~np.isfinite(values))[0][0])
            raise FeatureError(f"expected finite values for {bone}, found {values[frame].tolist()} "
                               f"in frame {int(motion.frame_numbers[frame])}")


def joint_quaternions(skeleton, motion) -> np.ndarray:
    """(frames, 18, 4): each CMU joint's dof rotation as unit quaternions, sign-continuous in time."""
    return kinematics.joint_quaternions(skeleton, motion, JOINTS)


def to_feature_rate(motion):
    """``motion`` at 30 Hz and its clip frames per 30 Hz frame: every k-th frame of a clip at a multiple of
    30 Hz (k = 4 for 120 Hz), else interpolated (``resample.interpolate``; 0.8 for 24 fps)."""
    rate = float(motion.frame_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise FeatureError(f"expected a clip with a positive frame rate, found {motion.frame_rate!r}")
    ratio = rate / FEATURE_RATE
    whole = ratio >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio
    try:
        return resample.to_rate(motion, FEATURE_RATE), int(round(ratio)) if whole else ratio
    except resample.ResampleError as exc:
        raise FeatureError(f"expected a clip that can be brought to {FEATURE_RATE:g} Hz: {exc}") from None


# ----------------------------------------------------------------------------------------- features
def reference_orientations(joint_quats: list[np.ndarray]) -> np.ndarray:
    """(18, 4) mean orientation of each joint over training clips (each (frames, 18, 4))."""
    stacked = np.concatenate([np.asarray(q).reshape(-1, len(JOINTS), 4) for q in joint_quats], axis=0)
    return np.stack([rot.quat_mean(stacked[:, j]) for j in range(len(JOINTS))])


def features_from_trajectories(joint_q, root_linear, root_angular, reference):
    """Rows (T-2, 151) for the interior frames, and the hemisphere side (T-2, 18) of each joint there.

    ``joint_q`` (T, 18, 4) joint orientations; ``root_linear`` (T, 3) m/s and ``root_angular`` (T, 4) the
    root's velocities in its own frame (``core.kinematics.root_velocity_in_root_frame``); ``reference``
    (18, 4) the training mean orientation of each joint.
    """
    joint_q = np.asarray(joint_q, dtype=np.float64)
    n = joint_q.shape[0]
    if n < 3:
        raise FeatureError(f"expected at least 3 frames at {FEATURE_RATE:g} Hz for central differences, found {n}")
    joint_q = rot.quat_make_continuous(rot.quat_normalize(joint_q))
    side = np.where(np.einsum("tjk,jk->tj", joint_q, np.asarray(reference)) < 0, -1.0, 1.0)[1:-1]
    pose = joint_q[1:-1] * side[..., None]
    # the rotation from the previous frame to the next, in the joint's frame, on the identity's half
    velocity = rot.quat_mul(rot.quat_conj(joint_q[:-2]), joint_q[2:])
    velocity = np.where(velocity[..., :1] < 0, -velocity, velocity)
    rows = np.empty((n - 2, N_FEATURES))
    rows[:, :144] = np.concatenate([pose, velocity], axis=-1).reshape(n - 2, -1)
    rows[:, 144:147] = np.asarray(root_linear)[1:-1]
    rows[:, 147:151] = np.asarray(root_angular)[1:-1]
    return rows, side


def clip_features(skeleton, motion, reference, *, capture_rate: bool = True) -> ClipFeatures:
    """The clip's feature segments at 30 Hz (see the module docstring); with ``capture_rate`` also the 120 Hz
    rows behind them (``ClipFeatures.fine``, for clips at 120 Hz or a multiple), which only the methods with
    capture-rate members read (``Method.uses_capture_rate``)."""
    check_cmu_motion(skeleton, motion)
    clip_frames = np.asarray(motion.frame_numbers)
    low, factor = to_feature_rate(motion)
    if low.n_frames < 3:
        raise FeatureError(f"expected a clip of at least {math.ceil(2 * factor) + 1} frames at "
                           f"{motion.frame_rate:g} Hz, found {motion.n_frames}")
    root = kinematics.root_velocity_in_root_frame(skeleton, low)
    rows, side = features_from_trajectories(joint_quaternions(skeleton, low), root.linear, root.angular, reference)
    # row k is 30 Hz frame k+1, i.e. clip index (k+1)*factor, standing for the clip frames up to the next row's
    first = np.rint(np.arange(1, low.n_frames - 1) * factor).astype(np.int64)
    last = np.clip(np.rint(np.arange(2, low.n_frames) * factor).astype(np.int64) - 1, first, len(clip_frames) - 1)
    spans = np.stack([clip_frames[first], clip_frames[last]], axis=1)
    cuts = np.flatnonzero(np.any(side[1:] != side[:-1], axis=1)) + 1
    bounds = [0, *cuts.tolist(), len(rows)]
    segments = [rows[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    seg_spans = [spans[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    fk = kinematics.forward_kinematics(skeleton, low, units="m")
    contact, on_floor = ground_contact_rows(skeleton, low, fk=fk)
    contact = contact[1:-1]
    contacts = [contact[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    ends = roughness.limb_end_rows(fk)[1:-1]
    fine = capture_rate_rows(skeleton, motion, len(rows)) if capture_rate else None
    bent = kink_rows_of(skeleton, motion, len(rows)) if fine is not None else None
    cut = lambda r: [] if r is None else [r[a:b] for a, b in zip(bounds[:-1], bounds[1:])]  # noqa: E731
    return ClipFeatures(segments=segments, spans=seg_spans, clip_frames=clip_frames,
                        split_frames=[int(spans[c, 0]) for c in cuts], factor=factor, contacts=contacts,
                        on_floor=on_floor, limb_ends=cut(ends), fine=cut(fine), kinks=cut(bent))


def _at_capture_rate(motion):
    """The clip brought to 120 Hz by decimation, or None unless it is at 120 Hz or a multiple."""
    try:
        return resample.resample(motion, FINE_RATE)
    except resample.ResampleError:  # 120 Hz does not divide the clip's rate
        return None


def capture_rate_rows(skeleton, motion, n_rows: int) -> np.ndarray | None:
    """(n_rows, 18, 16): for each feature row, each joint's four 120 Hz orientation quaternions behind it
    (row k is 30 Hz frame k+1, capture frames 4(k+1) to 4(k+1)+3), sign-continuous; None unless the clip
    is at 120 Hz or a multiple (then brought to 120 Hz by decimation)."""
    capture = _at_capture_rate(motion)
    if capture is None:
        return None
    q = joint_quaternions(skeleton, capture)  # (T, 18, 4)
    fine = q[4: 4 + 4 * n_rows]
    if len(fine) != 4 * n_rows:
        raise FeatureError(f"expected {4 * n_rows} capture frames behind {n_rows} feature rows, found {len(fine)}")
    return fine.reshape(n_rows, 4, q.shape[1], 4).transpose(0, 2, 1, 3).reshape(n_rows, q.shape[1], 16)


def kink_rows_of(skeleton, motion, n_rows: int) -> np.ndarray | None:
    """(n_rows, 4) ``features.kinks.kink_rows`` of the clip brought to 120 Hz, or None unless it is at 120 Hz
    or a multiple (as ``capture_rate_rows``)."""
    capture = _at_capture_rate(motion)
    if capture is None:
        return None
    return kinks.kink_rows(kinematics.forward_kinematics(skeleton, capture, units="m"), n_rows)


def ground_contact_rows(skeleton, motion, *, fk=None) -> tuple[np.ndarray, bool]:
    """(frames, 6) of ``motion``: toe heights and horizontal speeds (``features.dynamics.contact_rows``),
    then the heights of the centre of mass and of the lowest foot point (``features.ballistics.ground_rows``),
    from one forward kinematics (``fk``, in metres, when the caller has it); and whether the clip stands on
    the floor (``dynamics.clip_ground``)."""
    if fk is None:
        fk = kinematics.forward_kinematics(skeleton, motion, units="m")
    # a skeleton without toe bones (a mapped foreign rig) is judged by the ends of its feet
    ends = dynamics.TOES if all(t in fk.names for t in dynamics.TOES) else ("lfoot", "rfoot")
    toes = fk.ends[:, [fk.index(t) for t in ends]]
    ground, on_floor = dynamics.clip_ground(toes[..., 1].min(axis=1))
    rows = np.concatenate([dynamics.contact_rows(toes, motion.frame_rate, ground=ground), ballistics.ground_rows(fk)],
                          axis=1)
    return rows, on_floor
