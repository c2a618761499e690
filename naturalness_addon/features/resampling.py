"""Traces of resampling: a retimed clip's in-between frames are smoother than its captured ones.

Every frame of captured motion is a measurement of its own: marker and solver noise give each frame a small
acceleration of its own, so the floor of the angular accelerations is the same on every frame. A clip slowed
down by interpolation (a scaled NLA strip, a time remap, the accuracy suite's ``slowed``) is made of its
captured frames and in-betweens computed from them; the in-betweens lie on the interpolating curve and carry
no noise of their own. The floor then repeats with the period of the resampling: every second frame for a
clip played twice as slowly, every third for 1.5 or 3 times. Image forensics finds resampled photographs by
the same periodic correlations (Popescu and Farid, "Exposing digital forgeries by detecting traces of
resampling", IEEE TSP 2005).

Per frame, the floor is the median over the joints of each joint's log |angular acceleration| minus its
running median over ``BASELINE_FRAMES`` frames (which takes out what the joint is doing, and leaves its
frame-to-frame texture). Per window and per period ``p`` of ``PERIODS``, the statistic is the cube root of
the one-way analysis of variance's F ratio of the floor over the ``p`` phases (frame index modulo ``p``):
about 1 for captured motion at any period, large at the period of a resampling. The cube root (Wilson and
Hilferty's for a chi-squared variable) makes the natural windows' spread close to Gaussian, which the
one-sided Gaussian that judges it (``models.window_gaussian``) assumes; the log has a long lower tail. The
traces live at the rate the clip was resampled at, so the statistic is computed at the capture rate (120 Hz
rows): decimated to 30 Hz, the rows of a clip slowed at 120 Hz lie 2.7 or more capture frames apart, and
each keeps its share of capture noise (session 6 of ``docs/accuracy-notes.md``: no trace at 30 Hz). Factors
whose in-betweens repeat with a period beyond ``PERIODS`` (1.3: ten frames) are not seen. Nor, in practice,
are clips played faster: each of their samples is interpolated from several captured frames that no other
sample shares, so each keeps most of its own noise (``bench unseen_kinds``: 1.25 and 1.5 times faster leave
real walks within the natural range), and a whole-number speed-up keeps captured frames only.
"""
from __future__ import annotations

import numpy as np

from .dynamics import EPS, DynamicsError, angular_velocity

PERIODS = (2, 3, 4, 5)
RESAMPLING_STATISTICS = tuple(f"cbrt_f_period_{p}" for p in PERIODS)
#: Frames of the running median each joint's log acceleration is referred to (odd; 75 ms at 120 Hz).
BASELINE_FRAMES = 9
#: The fewest floor samples per phase of the longest period for a window to be judged.
MIN_PER_PHASE = 8
#: Rows at 30 Hz (6 s) each window's statistic is computed over, centred on the window (``WindowGaussian``'s
#: context): the F ratio's power grows with the frames it sees, and a retiming rarely lasts less.
CONTEXT_ROWS = 180
#: The Mahalanobis distance above the natural mean within which a window is not judged (``WindowGaussian``'s
#: dead zone): the strongest natural window of the training and validation subjects' trials of 800 frames or
#: more lies at 4.2 (the test subjects' at 3.7), the accuracy suite's clips played 1.5 times slower at
#: 6.1-7.6, twice or three times slower at 11.9 and more (``docs/accuracy-notes.md``, session 6).
RESAMPLING_DEAD_ZONE = 4.5


def frame_floor(orientations: np.ndarray, rate: float) -> np.ndarray:
    """(T-2,) the acceleration floor of each frame but the first and last (module docstring), from the joints'
    sign-continuous unit quaternions (T, J, 4)."""
    from scipy.ndimage import median_filter

    q = np.asarray(orientations, dtype=np.float64)
    if q.ndim != 3 or q.shape[2] != 4 or q.shape[0] < 3:
        raise DynamicsError(f"expected quaternions of shape (frames >= 3, joints, 4), found {q.shape}")
    omega = np.stack([angular_velocity(q[:, j], rate) for j in range(q.shape[1])])  # (J, T-1, 3)
    log_acc = np.log(np.linalg.norm(np.diff(omega, axis=1) * rate, axis=-1) + EPS)  # (J, T-2)
    texture = log_acc - median_filter(log_acc, size=(1, BASELINE_FRAMES), mode="nearest")
    return np.median(texture, axis=0)


def phase_f_ratios(floor: np.ndarray) -> np.ndarray:
    """(len(PERIODS),) cube roots of the F ratios of one window's floor over the phases of each period; NaN
    where the window is too short or its floor is constant (an exactly frozen body)."""
    x = np.asarray(floor, dtype=np.float64)
    out = np.full(len(PERIODS), np.nan)
    for i, p in enumerate(PERIODS):
        n = len(x) // p * p
        if n < MIN_PER_PHASE * max(PERIODS):
            continue
        phases = x[:n].reshape(-1, p)
        means = phases.mean(axis=0)
        between = phases.shape[0] * np.sum((means - means.mean()) ** 2) / (p - 1)
        within = np.sum((phases - means) ** 2) / (n - p)
        if within > 0:
            out[i] = np.cbrt(between / within)
    return out


def resampling_statistics(orientations: np.ndarray, starts, length: int, rate: float = 120.0) -> np.ndarray:
    """(W, len(PERIODS)) statistics of windows ``orientations[s:s+length]`` (frames at ``rate``) of the
    joints' sign-continuous unit quaternions (T, J, 4); NaN where undefined (``phase_f_ratios``)."""
    q = np.asarray(orientations, dtype=np.float64)
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    if starts.size and (starts.min() < 0 or starts.max() + length > len(q)):
        raise DynamicsError(f"expected windows inside the {len(q)} frames, found starts "
                            f"{starts.min()}..{starts.max()} of length {length}")
    out = np.full((len(starts), len(PERIODS)), np.nan)
    if len(q) < 3 or not starts.size:
        return out
    floor = frame_floor(q, rate)  # floor[i] belongs to frame i+1
    for w, s in enumerate(starts):
        out[w] = phase_f_ratios(floor[s: s + length - 2])
    return out
