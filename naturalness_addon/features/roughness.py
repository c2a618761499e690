"""How roughly a limb moves for its speed: the texture of its joints' positions, not of their angles.

The joint dynamics members (``features.dynamics``) read each joint's orientation on its own. Noise laid on
a limb, a limb cut in from another clip, or a blend that drags a limb across the body can leave every
joint's angular texture within what natural motion does, and still shake the limb's elbow, wrist and hand
(or knee, ankle and ball) more than natural motion of that speed does, in the space where they move.

Rows (``limb_end_rows``): where each limb's three segments end, in metres in the pelvis's own frame (the
root segment's world orientation), so that turning or travelling does not count as the limb's motion.
Window statistics (``roughness_statistics``), from a window's rows at 30 Hz:

- ``log_speed``: the mean over the window of log(|v| + 1 cm/s), |v| the speed of the limb's nine
  coordinates together (m/s): what the person is doing, which the others are judged given;
- ``log_acceleration_mean`` and ``log_acceleration_p95``: the mean and the 95th percentile over the window
  of log(|a|^2 + 1e-3), |a| the acceleration of the nine coordinates (m/s^2).

A window is judged one-sided (``models.window_gaussian``): only a limb rougher than natural motion at that
speed counts against it. Measured on the accuracy suites in ``docs/accuracy-notes.md`` (session 19).
"""
from __future__ import annotations

import numpy as np

from ..core.cmu import LIMBS
from .dynamics import DynamicsError

#: The limbs judged, and the segments whose ends describe each (CMU's names, ``core.cmu.LIMBS``).
ROUGHNESS_LIMBS: dict[str, tuple[str, ...]] = {
    limb: LIMBS[limb] for limb in ("left_arm", "right_arm", "left_leg", "right_leg")}
#: Columns per limb in the rows: three segment ends, three coordinates each.
COLUMNS_PER_LIMB = 9
ROUGHNESS_STATISTICS = ("log_speed", "log_acceleration_mean", "log_acceleration_p95")
RATE = 30.0  # Hz: the rows' rate
SPEED_FLOOR = 0.01  # m/s: keeps the log of a still limb finite
ACCELERATION_FLOOR = 1e-3  # (m/s^2)^2, likewise
UPPER_PERCENTILE = 95.0


def limb_end_rows(fk) -> np.ndarray:
    """(frames, 36) from ``core.kinematics.forward_kinematics`` in metres: for each limb of
    ``ROUGHNESS_LIMBS`` in order, where its segments end, in the pelvis's frame (x, y, z per end)."""
    root = fk.ends[:, 0]
    pelvis = fk.rotations[:, 0]  # world orientation of the root's frame
    names = [bone for limb in ROUGHNESS_LIMBS.values() for bone in limb]
    ends = fk.ends[:, [fk.index(bone) for bone in names]] - root[:, None]  # (F, 12, 3)
    local = np.einsum("fji,fkj->fki", pelvis, ends)  # W^T (p - root)
    return local.reshape(len(local), -1)


def roughness_statistics(X: np.ndarray, starts, length: int) -> np.ndarray:
    """(W, 3) ``ROUGHNESS_STATISTICS`` of the windows of ``length`` rows at ``starts`` of one limb's rows
    ``X`` (rows, 9)."""
    x = np.asarray(X, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] < COLUMNS_PER_LIMB:
        raise DynamicsError(f"expected a limb's rows (rows, {COLUMNS_PER_LIMB}): three segment ends' x, y, z; "
                            f"found shape {x.shape}")
    x = x[:, :COLUMNS_PER_LIMB]
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    if length < 3 or (len(starts) and (starts.min() < 0 or starts.max() + length > len(x))):
        raise DynamicsError(f"expected windows of at least 3 rows (an acceleration needs three) inside the "
                            f"{len(x)} rows, found windows of {length} starting at {starts.min(initial=0)} to "
                            f"{starts.max(initial=0)}")
    v = np.diff(x, axis=0) * RATE  # v[t]: from row t to t + 1
    a = np.diff(v, axis=0) * RATE  # a[t]: about row t + 1
    log_speed = np.log(np.linalg.norm(v, axis=1) + SPEED_FLOOR)
    log_acceleration = np.log(np.einsum("ti,ti->t", a, a) + ACCELERATION_FLOOR)
    speed = log_speed[starts[:, None] + np.arange(length - 1)]
    acceleration = log_acceleration[starts[:, None] + np.arange(length - 2)]
    return np.stack([speed.mean(axis=1), acceleration.mean(axis=1),
                     np.percentile(acceleration, UPPER_PERCENTILE, axis=1)], axis=1)
