"""Window statistics of a joint's dynamics and of foot contacts: what the pose models do not see.

The thesis's models score poses and velocities frame by frame. Most defects an animator meets are visible
first in the *texture* of the motion: captured motion carries a steady high-frequency floor (markers,
tremor, micro-corrections) that splines, frozen or slowed joints lack, and that pops, flips and jitter
exceed by orders of magnitude; and a planted foot of captured motion does not slide. So, per window of
feature rows at 30 Hz:

``joint_statistics`` (one joint, from its orientation quaternion columns), six numbers:
  0. median of log |angular acceleration|      (the noise floor: too smooth, frozen)
  1. 99.5th percentile minus median of it       (spikes: pops, flips, jitter)
  2. log mean |angular velocity|                (how much the joint moves at all: frozen, slowed)
  3. median of log |angular jerk|               (floor of the next derivative)
  4. 99.5th percentile minus median of it       (its spikes)
  5. median minus 10th percentile of 0.        (spans smoother than the rest of the window: a frozen or
                                                 splined part of it)
Velocities come from consecutive frames (the rotation from one to the next, as a rotation vector, times
the rate), accelerations and jerks from differences of those; ``EPS`` keeps the log of an exactly frozen
joint finite (it lands far below anything natural).

A joint held exactly at its zero pose is *at its stop*, not frozen: CMU's solver clamps a straight knee or
elbow at exactly 0 degrees (a tenth of the frames of some natural trials), and anatomy stops a real knee
there. Samples whose frames all rest within ``STOP_TOLERANCE_RAD`` of the zero pose are left out of the
statistics; a window entirely at the stop has none (NaN: the model treats it as typical). A knee that
never straightens (stuck at 15 degrees) or a limb frozen mid-motion is not at its stop and still shows.

``contact_statistics`` (one foot, from ``contact_rows``): the log of the ``CONTACT_PERCENTILE``th percentile
of the toe's horizontal speed over the window's frames where it is within ``CONTACT_HEIGHT_M`` of the
clip's ground (the 2nd percentile of the lower toe's height over the clip), NaN when fewer than
``MIN_CONTACT_ROWS`` frames are in contact (nothing to judge; the model treats it as typical). A low
percentile, not the median: a natural stance has a still core even when the foot rolls, pivots or lands
(boxing, dance), while a skating foot slides through all of its stance. Half a second of planted frames at
least: a window that holds only the few frames of a touch-down or a lift-off (a stance cut by the window's
edge, its still core outside) would judge the foot by the moments it moves.

A clip's lowest toe is its ground only near the floor: a clip whose ground lies more than
``GROUND_TOLERANCE_M`` above the coordinate floor (height 0: the floor of CMU's capture volume and of a
Blender scene; capture sessions put it a few centimetres either side) never stands on it. It hangs from
ropes or bars, climbs, sits with its legs dangling, stands on a ladder or a platform; the bottom of a
dangling foot's swing is no planted foot sliding. Its heights are then measured from the floor itself
(``clip_ground``), so no frame is planted and the contact members have nothing to judge.

``symmetry_statistics`` (a joint and its mirror image on the other side): the log of the
``SYMMETRY_PERCENTILE``th percentile, over the window's frames where both move, of the absolute log ratio
of their angular speeds. Captured motion never repeats itself exactly: even a symmetric movement (jumping
jacks) carries independent noise on the two sides, so the two speeds differ by some percent on almost every
frame. A limb given a (mirrored) copy of the other limb's motion, as a mirror-pose or copy-paste edit does,
moves at exactly the other's speed (speeds are mirror-invariant): the ratio's log sinks towards
``SYMMETRY_FLOOR``, far below anything captured.
"""
from __future__ import annotations

import numpy as np

from ..core import rotations as rot
from ..core.errors import NaturalnessError
from ..core.windows import window_starts, windows_problem
from .ballistics import GROUND_PERCENTILE  # the clip's ground: the same percentile for the toes' heights

EPS = 1e-6
CONTACT_HEIGHT_M = 0.05
GROUND_TOLERANCE_M = 0.10  # the highest a clip's ground may lie above the coordinate floor (module docstring)
MIN_CONTACT_ROWS = 15  # planted rows a window needs to be judged (module docstring); model files keep their own
CONTACT_PERCENTILE = 10.0  # of a window's planted speeds (module docstring); model files keep their own
SPEED_FLOOR = 1e-3  # m/s: the log of a perfectly still planted toe stays finite
TAIL_PERCENTILE = 99.5
LOW_PERCENTILE = 10.0
JOINT_STATISTICS = ("log_acc_median", "log_acc_tail", "log_speed_mean", "log_jerk_median", "log_jerk_tail",
                    "log_acc_low_tail")
CONTACT_STATISTICS = ("log_contact_speed_low",)
#: The toe segments whose ends stand for the feet on the ground, left then right.
TOES = ("ltoes", "rtoes")
#: The fewest rows a window needs for a jerk (three differences) and a percentile of it.
MIN_ROWS = 6
#: A joint within this angle of its zero pose is at its stop (module docstring): half a degree, so that a
#: clamped knee with invisible noise on it (an edit's smoothing, a resample; the accuracy suite's positives
#: add up to 0.25 degrees) still counts as resting there.
STOP_TOLERANCE_RAD = float(np.radians(0.5))
SYMMETRY_STATISTICS = ("log_speed_ratio_low",)
SYMMETRY_PERCENTILE = 25.0
#: rad/s: both sides must move for their speeds to be compared (a joint at rest repeats itself).
MOVING_RAD_S = 0.05
#: The fewest frames of a window where both sides move for the window to be judged.
MIN_SYMMETRY_ROWS = 15
SYMMETRY_FLOOR = 1e-6  # the log of an exact copy stays finite
#: Standard deviations below the natural mean within which a symmetry window is not judged at all
#: (``models.window_gaussian``'s dead zone): natural windows of the training and validation subjects stay
#: within 6, exact (mirrored) copies lie 19 and more below it.
SYMMETRY_DEAD_ZONE = 8.0


class DynamicsError(NaturalnessError, ValueError):
    """Input that window statistics cannot be computed from."""


def _check_starts(n: int, starts, length: int) -> np.ndarray:
    starts = window_starts(starts)
    problem = windows_problem(n, starts, length, minimum=MIN_ROWS)
    if problem:
        raise DynamicsError(problem)
    return starts


def _windows(values: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """(W, length, ...) views of ``values`` (T, ...) at ``starts``."""
    index = starts[:, None] + np.arange(length)[None, :]
    return values[index]


def angular_velocity(orientation: np.ndarray, rate: float) -> np.ndarray:
    """(T-1, 3) rad/s at half frames: the rotation from each frame to the next, in the joint's frame at the
    first, as a rotation vector times the rate."""
    q = np.asarray(orientation, dtype=np.float64)
    return rot.quat_to_expmap(rot.quat_mul(rot.quat_conj(q[:-1]), q[1:])) * rate


def joint_statistics(orientation: np.ndarray, starts, length: int, rate: float = 30.0) -> np.ndarray:
    """(W, 6) statistics (module docstring) of windows ``orientation[s:s+length]`` of one joint's
    sign-continuous unit quaternions (T, 4); NaN where a window has no sample off the joint's stop."""
    q = np.asarray(orientation, dtype=np.float64)
    starts = _check_starts(len(q), starts, length)
    omega = angular_velocity(q, rate)
    acc = np.diff(omega, axis=0) * rate  # (T-2, 3)
    jerk = np.diff(acc, axis=0) * rate  # (T-3, 3)
    # sin(angle / 2) of each frame's rotation from the zero pose, against the stop tolerance
    at_stop = np.linalg.norm(q[:, 1:], axis=-1) < np.sin(STOP_TOLERANCE_RAD / 2)
    speed = _windows(_off_stop(np.linalg.norm(omega, axis=-1), at_stop, 2), starts, length - 1)
    log_acc = _windows(_off_stop(np.log(np.linalg.norm(acc, axis=-1) + EPS), at_stop, 3), starts, length - 2)
    log_jerk = _windows(_off_stop(np.log(np.linalg.norm(jerk, axis=-1) + EPS), at_stop, 4), starts, length - 3)
    acc_median, acc_tail, acc_low = row_percentiles(log_acc, (50.0, TAIL_PERCENTILE, LOW_PERCENTILE))
    jerk_median, jerk_tail = row_percentiles(log_jerk, (50.0, TAIL_PERCENTILE))
    moving = ~np.isnan(speed)
    count = moving.sum(axis=1)
    mean_speed = np.where(moving, speed, 0.0).sum(axis=1) / np.maximum(count, 1)
    mean_speed[count == 0] = np.nan  # a window entirely at the stop
    return np.stack([acc_median, acc_tail - acc_median, np.log(mean_speed + EPS), jerk_median,
                     jerk_tail - jerk_median, acc_median - acc_low], axis=1)


def _off_stop(values: np.ndarray, at_stop: np.ndarray, frames: int) -> np.ndarray:
    """``values`` with NaN where every one of the ``frames`` orientation frames behind a sample is at the stop."""
    if not at_stop.any():
        return values
    n = len(values)
    resting = np.logical_and.reduce([at_stop[k:k + n] for k in range(frames)])
    return np.where(resting, np.nan, values)


def row_percentiles(values: np.ndarray, percentiles) -> list[np.ndarray]:
    """Each row's percentiles (linear interpolation, as ``np.percentile``), ignoring NaN: the same as
    ``np.nanpercentile(values, p, axis=1)`` without its per-row loop; NaN for a row of NaN only."""
    values = np.asarray(values, dtype=np.float64)
    if not np.isnan(values).any():
        return list(np.percentile(values, percentiles, axis=1))
    ordered = np.sort(values, axis=1)  # NaN sort last
    count = np.sum(~np.isnan(values), axis=1)
    rows = np.arange(len(values))
    out = []
    for p in percentiles:
        position = p / 100.0 * np.maximum(count - 1, 0)
        low = np.floor(position).astype(np.intp)
        high = np.minimum(low + 1, np.maximum(count - 1, 0))
        a, b = ordered[rows, low], ordered[rows, high]
        result = a + (b - a) * (position - low)
        out.append(np.where(count > 0, result, np.nan))
    return out


def contact_statistics(contact: np.ndarray, starts, length: int, percentile: float = CONTACT_PERCENTILE,
                       min_rows: int = MIN_CONTACT_ROWS) -> np.ndarray:
    """(W, 1) statistics of windows of one foot's ``contact`` rows (T, 2): height above the clip's ground
    (m) and horizontal speed (m/s); NaN where fewer than ``min_rows`` of the window's frames are planted.
    The ``percentile`` of the planted frames' speeds is NumPy's linear interpolation."""
    c = np.asarray(contact, dtype=np.float64)
    starts = _check_starts(len(c), starts, length)
    height, speed = _windows(c[:, 0], starts, length), _windows(c[:, 1], starts, length)
    planted = height < CONTACT_HEIGHT_M
    masked = np.where(planted, speed, np.nan)
    out = np.full((len(starts), 1), np.nan)
    enough = planted.sum(axis=1) >= max(int(min_rows), 1)
    if enough.any():
        low = row_percentiles(masked[enough], [percentile])[0]
        out[enough, 0] = np.log(low + SPEED_FLOOR)
    return out


def symmetry_statistics(right: np.ndarray, left: np.ndarray, starts, length: int, rate: float = 30.0) -> np.ndarray:
    """(W, 1) statistics (module docstring) of windows of two joints' sign-continuous unit quaternions
    (T, 4) each: a joint and its mirror image; NaN where fewer than ``MIN_SYMMETRY_ROWS`` frames of the
    window have both moving."""
    r, l = np.asarray(right, dtype=np.float64), np.asarray(left, dtype=np.float64)
    if r.shape != l.shape:
        raise DynamicsError(f"expected the two sides' quaternions to have the same shape, found {r.shape} "
                            f"and {l.shape}")
    starts = _check_starts(len(r), starts, length)
    speed_r = np.linalg.norm(angular_velocity(r, rate), axis=-1)
    speed_l = np.linalg.norm(angular_velocity(l, rate), axis=-1)
    moving = (speed_r > MOVING_RAD_S) & (speed_l > MOVING_RAD_S)
    ratio = np.abs(np.log(np.where(moving, speed_r, 1.0)) - np.log(np.where(moving, speed_l, 1.0)))
    ratio = _windows(np.where(moving, ratio, np.nan), starts, length - 1)
    out = np.full((len(starts), 1), np.nan)
    enough = np.sum(~np.isnan(ratio), axis=1) >= MIN_SYMMETRY_ROWS
    if enough.any():
        low = row_percentiles(ratio[enough], [SYMMETRY_PERCENTILE])[0]
        out[enough, 0] = np.log(low + SYMMETRY_FLOOR)
    return out


def clip_ground(lower_toe_height: np.ndarray) -> tuple[float, bool]:
    """The height contacts are measured from, for a clip whose lower toe is at ``lower_toe_height`` (T,)
    metres, and whether the clip stands on the floor: the ``GROUND_PERCENTILE``th percentile of the height
    where that lies at most ``GROUND_TOLERANCE_M`` above the coordinate floor (or below it: a floor that
    sits lower), else the floor itself, 0 (module docstring)."""
    ground = float(np.percentile(lower_toe_height, GROUND_PERCENTILE))
    on_floor = ground <= GROUND_TOLERANCE_M
    return (ground if on_floor else 0.0), on_floor


def contact_rows(toe_positions: np.ndarray, rate: float, up_axis: int = 1, ground: float | None = None) -> np.ndarray:
    """(T, 4) per frame: left toe height above the ground, its horizontal speed, the same for the right.

    ``toe_positions`` (T, 2, 3) world positions in metres of the left and right toe ends; the ground is
    the clip's own (``clip_ground``: its lowest toe, near the floor; or ``ground`` where the caller has it
    already), so a clip need not stand at exactly y = 0. Speeds are central differences (one-sided at the
    ends)."""
    p = np.asarray(toe_positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (2, 3):
        raise DynamicsError(f"expected toe positions of shape (T, 2, 3), found {p.shape}")
    if len(p) < 2:
        raise DynamicsError(f"expected at least 2 frames of toe positions, found {len(p)}")
    height = p[..., up_axis]
    if ground is None:
        ground, _ = clip_ground(height.min(axis=1))
    flat = [a for a in range(3) if a != up_axis]
    velocity = np.gradient(p[..., flat], axis=0) * rate
    speed = np.linalg.norm(velocity, axis=-1)
    return np.stack([height[:, 0] - ground, speed[:, 0], height[:, 1] - ground, speed[:, 1]], axis=1)
