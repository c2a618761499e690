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

from ..core.windows import window_starts, windows_problem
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
    omega = np.moveaxis(angular_velocity(q, rate), 1, 0)  # (J, T-1, 3): every joint at once
    log_acc = np.log(np.linalg.norm(np.diff(omega, axis=1) * rate, axis=-1) + EPS)  # (J, T-2)
    texture = log_acc - median_filter(log_acc, size=(1, BASELINE_FRAMES), mode="nearest")
    return np.median(texture, axis=0)


def windows_phase_f_ratios(floor: np.ndarray, starts, length: int) -> np.ndarray:
    """(W, len(PERIODS)) cube roots of the F ratios of the windows ``floor[s:s+length]`` over the phases of
    each period (the first ``length // p * p`` frames, so that every phase has as many; as
    ``scipy.stats.f_oneway``); NaN where a window is too short or its floor constant (an exactly frozen body).
    The phases' sums come from running sums over each residue class of the frame index, so the cost does not
    grow with the window (a clip's windows overlap twelvefold)."""
    x = np.asarray(floor, dtype=np.float64)
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    out = np.full((len(starts), len(PERIODS)), np.nan)
    index = np.arange(len(x))
    squares = np.concatenate([[0.0], np.cumsum(x * x)])
    for i, p in enumerate(PERIODS):
        n = length // p * p
        if n < MIN_PER_PHASE * max(PERIODS) or not starts.size:
            continue
        k = n // p  # frames per phase
        by_residue = np.stack([np.concatenate([[0.0], np.cumsum(np.where(index % p == r, x, 0.0))])
                               for r in range(p)])
        residue = (starts[:, None] + np.arange(p)[None, :]) % p  # (W, p): each phase's residue class
        sums = by_residue[residue, (starts + n)[:, None]] - by_residue[residue, starts[:, None]]
        total = sums.sum(axis=1)
        explained = np.sum(sums * sums, axis=1) / k
        between = np.maximum(explained - total * total / n, 0.0) / (p - 1)
        within = (squares[starts + n] - squares[starts] - explained) / (n - p)
        ok = within > 1e-12 * (squares[starts + n] - squares[starts])
        out[ok, i] = np.cbrt(between[ok] / within[ok])
    return out


def resampling_statistics(orientations: np.ndarray, starts, length: int, rate: float = 120.0) -> np.ndarray:
    """(W, len(PERIODS)) statistics of windows ``orientations[s:s+length]`` (frames at ``rate``) of the
    joints' sign-continuous unit quaternions (T, J, 4); NaN where undefined (``windows_phase_f_ratios``)."""
    q = np.asarray(orientations, dtype=np.float64)
    starts = window_starts(starts)
    problem = windows_problem(len(q), starts, length, unit="frames")
    if problem:
        raise DynamicsError(problem)
    if len(q) < 3 or not starts.size:
        return np.full((len(starts), len(PERIODS)), np.nan)
    return windows_phase_f_ratios(frame_floor(q, rate), starts, length - 2)  # floor[i] belongs to frame i+1
