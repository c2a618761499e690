"""Procedural oscillation: channels of one limb swinging at unrelated frequencies.

Captured motion has broad spectra that fall with frequency; even a rhythmic movement (a wave, a walk, a
signal) moves a limb's joints at one rhythm and its harmonics. Procedural noise (Perlin's modulated sines,
thesis §2.1: an oscillator per channel) gives each channel its own frequency, so one limb shows two or
more narrow spectral peaks at unrelated frequencies, each standing far above the spectrum's trend.

``oscillation_statistics`` (per window of a limb's joint quaternions at 30 Hz): each joint's rotation
relative to the window's middle frame, as a rotation vector in degrees (three channels per joint, so the
check does not depend on a rig's Euler order); per channel, with its quadratic trend removed and a Hann
taper, the periodogram's largest excess of log power over a power law fitted over ``TREND_HZ``, within
``BAND_HZ``, where that peak's amplitude is at least ``MIN_AMPLITUDE_DEG``; the statistic is the weaker
of the two strongest peaks whose frequencies lie more than ``MIN_SEPARATION_HZ`` apart (0 when there is
no such pair). Windows of ``OSCILLATION_ROWS`` (3 s: the spectrum needs a few periods); a shorter window
(a short segment) is not judged (NaN).

The 6 s excerpts of the training and validation subjects stay below 3.3 (the test suite's sinusoidal
noise, 1-3 Hz and 4-16 degrees: 3.4-6.4). A dead zone keeps the check silent on everything natural
(``OSCILLATION_DEAD_ZONE``, in Mahalanobis distance of the one-sided Gaussian ``models.window_gaussian``
fits per limb, mirror-pooled): the strongest natural window of the training subjects lies at 2.3-4.0 per
limb, of the validation subjects at 2.5-4.1.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..core import rotations as rot
from ..core.windows import window_starts, windows_problem
from .dynamics import DynamicsError, _windows

OSCILLATION_ROWS = 90  # 3 s at 30 Hz
BAND_HZ = (0.9, 3.2)
TREND_HZ = (0.6, 6.0)
MIN_AMPLITUDE_DEG = 1.0
MIN_SEPARATION_HZ = 0.4
OSCILLATION_STATISTICS = ("log_second_peak",)
#: Mahalanobis distance of the one-sided Gaussian within which a window is not judged (module docstring).
OSCILLATION_DEAD_ZONE = 4.5


class OscillationError(DynamicsError):
    """Input the oscillation check cannot read (a window statistic's error, like the other checks')."""


@lru_cache(maxsize=8)
def _design(n: int, rate: float):
    """The projections the windows share (read-only): quadratic detrending, the taper, and the log-log
    trend fit."""
    t = np.arange(n, dtype=np.float64)
    vander = np.stack([np.ones(n), t, t * t], axis=1)
    detrend = np.eye(n) - vander @ np.linalg.pinv(vander)
    freq = np.fft.rfftfreq(n, 1.0 / rate)
    fit = (freq >= TREND_HZ[0]) & (freq <= TREND_HZ[1])
    logf = np.log(freq[fit])
    trend = np.stack([np.ones(fit.sum()), logf], axis=1)
    band = (freq[fit] >= BAND_HZ[0]) & (freq[fit] <= BAND_HZ[1])
    return detrend, np.hanning(n), freq[fit], fit, trend, np.linalg.pinv(trend), band


def channel_peaks(channels: np.ndarray, rate: float = 30.0) -> np.ndarray:
    """(..., K, 2) for channels (..., n, K) in degrees: each channel's peak excess of log power over the
    spectrum's power-law trend within ``BAND_HZ`` (0 where the peak's amplitude is under
    ``MIN_AMPLITUDE_DEG``), and its frequency in Hz."""
    x = np.asarray(channels, dtype=np.float64)
    n = x.shape[-2]
    detrend, taper, freq, fit, trend, trend_pinv, band = _design(int(n), float(rate))
    residual = (detrend @ x) * taper[:, None]  # matmul broadcasts over the windows (BLAS; einsum is 10x slower)
    power = np.abs(np.fft.rfft(residual, axis=-2)) ** 2  # (..., n_freq, K)
    logp = np.log(power[..., fit, :] + 1e-12)
    coef = trend_pinv @ logp
    excess = logp - trend @ coef
    masked = np.where(band[:, None], excess, -np.inf)
    k = np.argmax(masked, axis=-2)  # (..., K)
    peak = np.take_along_axis(excess, k[..., None, :], axis=-2)[..., 0, :]
    amplitude = 4.0 * np.sqrt(np.take_along_axis(power[..., fit, :], k[..., None, :], axis=-2)[..., 0, :]) / n
    return np.stack([np.where(amplitude >= MIN_AMPLITUDE_DEG, peak, 0.0), freq[k]], axis=-1)


def second_peak(peaks: np.ndarray) -> float:
    """The weaker of the two strongest peaks (K, 2) whose frequencies differ by more than
    ``MIN_SEPARATION_HZ``: each stronger peak met on the way down is compared with all before it."""
    excess, freq = peaks[:, 0], peaks[:, 1]
    order = np.argsort(-excess, kind="stable")
    for n, i in enumerate(order[1:], 1):
        if excess[i] <= 0:
            break
        if np.all(np.abs(freq[i] - freq[order[:n]]) > MIN_SEPARATION_HZ):
            return float(min(excess[order[0]], excess[i]))
    return 0.0


def oscillation_statistics(quaternions: np.ndarray, starts, length: int, rate: float = 30.0) -> np.ndarray:
    """(W, 1) statistics (module docstring) of windows of ``length`` rows from ``starts`` of a limb's
    sign-continuous joint quaternions (T, 4 J), J joints side by side."""
    q = np.asarray(quaternions, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] % 4 or q.shape[1] == 0:
        raise OscillationError(f"expected joint quaternions of shape (T, 4 J), found {q.shape}")
    starts = window_starts(starts)
    problem = windows_problem(len(q), starts, length)
    if problem:
        raise OscillationError(problem)
    if length < OSCILLATION_ROWS:  # too few periods for a spectrum: not judged
        return np.full((len(starts), 1), np.nan)
    out = np.zeros((len(starts), 1))
    if not starts.size:
        return out
    joints = q.reshape(len(q), -1, 4)  # (T, J, 4)
    windows = _windows(joints, starts, length)  # (W, n, J, 4)
    middle = rot.quat_conj(windows[:, length // 2])  # (W, J, 4)
    relative = rot.quat_mul(middle[:, None], windows)  # (W, n, J, 4)
    vectors = np.degrees(rot.quat_to_expmap(relative)).reshape(len(starts), length, -1)  # (W, n, 3 J)
    for w, peaks in enumerate(channel_peaks(vectors, rate)):
        out[w, 0] = second_peak(peaks)
    return out
