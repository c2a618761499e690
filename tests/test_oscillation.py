"""Procedural oscillation: a limb's channels swinging at unrelated frequencies, which captured motion (even
a rhythmic gesture) does not show, and the shipped check on real clips."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon import scoring
from naturalness_addon.core import rotations as rot
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.features import groups as fgroups
from naturalness_addon.features import oscillation as osc
from naturalness_addon.models import ModelInputError, load_model
from naturalness_addon.models.window_gaussian import WindowGaussian

from .conftest import load_trial, saved_arrays

RATE = 30.0
N = osc.OSCILLATION_ROWS


def _limb(angles_deg: np.ndarray) -> np.ndarray:
    """(T, 12) quaternions of three joints from (T, 9) rotation vectors in degrees."""
    q = rot.expmap_to_quat(np.radians(angles_deg).reshape(len(angles_deg), 3, 3))
    return q.reshape(len(angles_deg), 12)


def _drift(rng, n: int) -> np.ndarray:
    """Smooth broadband motion (a random walk, twice smoothed): a spectrum that falls with frequency."""
    walk = np.cumsum(np.cumsum(rng.normal(size=(n, 9)), axis=0), axis=0)
    return 20.0 * (walk - walk.mean(0)) / (walk.std(0) + 1e-9)


def test_channel_peaks_find_a_sinusoid_above_the_trend_and_ignore_a_tiny_one():
    rng = np.random.default_rng(0)
    t = np.arange(N) / RATE
    base = _drift(rng, N)[:, :2]
    loud = base + np.stack([6.0 * np.sin(2 * np.pi * 2.0 * t), 0.2 * np.sin(2 * np.pi * 2.0 * t)], axis=1)
    peaks = osc.channel_peaks(loud, RATE)
    assert peaks.shape == (2, 2)
    assert peaks[0, 1] == pytest.approx(2.0, abs=0.34) and peaks[0, 0] > 3.0
    quiet = osc.channel_peaks(base[:, 1:] + 0.2 * np.sin(2 * np.pi * 2.0 * t)[:, None], RATE)
    assert quiet[0, 0] == 0.0  # under a degree: not judged


def test_unrelated_frequencies_on_one_limb_stand_out_and_one_rhythm_does_not():
    rng = np.random.default_rng(1)
    n = 3 * N
    t = np.arange(n) / RATE
    base = _drift(rng, n)
    procedural = base.copy()  # an oscillator per channel: two joints' channels at 1.2 and 2.6 Hz
    procedural[:, 0] += 8.0 * np.sin(2 * np.pi * 1.2 * t)
    procedural[:, 4] += 8.0 * np.sin(2 * np.pi * 2.6 * t + 1.0)
    rhythm = base + 15.0 * np.sin(2 * np.pi * 1.4 * t)[:, None] * rng.uniform(0.5, 1.0, 9)  # a wave: one beat
    starts = np.arange(0, n - N + 1, 15)
    a = osc.oscillation_statistics(_limb(procedural), starts, N)
    b = osc.oscillation_statistics(_limb(rhythm), starts, N)
    c = osc.oscillation_statistics(_limb(base), starts, N)
    assert a.shape == (len(starts), 1)
    assert a.min() > 3.5 > b.max() and c.max() < 3.0
    # a window shorter than a spectrum needs is not judged
    assert np.isnan(osc.oscillation_statistics(_limb(base), [0], N - 1)).all()
    with pytest.raises(osc.OscillationError, match="inside"):
        osc.oscillation_statistics(_limb(base), [n - N + 1], N)
    with pytest.raises(osc.OscillationError, match="4 J"):
        osc.oscillation_statistics(np.zeros((n, 7)), [0], N)


def test_second_peak_needs_two_separate_frequencies():
    assert osc.second_peak(np.array([[5.0, 1.5], [4.0, 1.6], [0.0, 2.0]])) == 0.0  # one rhythm
    assert osc.second_peak(np.array([[5.0, 1.5], [4.0, 1.6], [3.0, 2.5]])) == 3.0
    assert osc.second_peak(np.array([[2.0, 1.2], [6.0, 2.9]])) == 2.0


def test_the_oscillation_model_judges_each_window_on_three_seconds_and_keeps_its_context():
    rng = np.random.default_rng(2)
    t = np.arange(300) / RATE
    train = []  # broadband motion with faint oscillations of their own on two channels: statistics that vary
    for k in range(8):
        x = _drift(rng, 300)
        x[:, 0] += rng.uniform(0, 3) * np.sin(2 * np.pi * rng.uniform(1.0, 1.5) * t)
        x[:, 5] += rng.uniform(0, 3) * np.sin(2 * np.pi * rng.uniform(2.2, 3.0) * t)
        train.append(_limb(x))
    with pytest.raises(ModelInputError, match="constant"):  # nothing to learn a spread from: a clear refusal
        WindowGaussian(statistic="oscillation", context=N).fit([_limb(_drift(rng, 300)) for _ in range(6)])
    model = WindowGaussian(statistic="oscillation", window_length=60, window_step=15,
                           dead_zone=osc.OSCILLATION_DEAD_ZONE, context=N).fit(train)
    back = load_model(saved_arrays(model))
    assert back.context == N and back.statistic == "oscillation" and back.dead_zone == osc.OSCILLATION_DEAD_ZONE
    x = train[0]
    np.testing.assert_allclose(back.score_windows(x, 60, 15), model.score_windows(x, 60, 15))
    assert np.all(model.score_windows(x, 60, 15) == model.score_windows(x, 60, 15).max())  # inside the dead zone


@pytest.fixture(scope="module")
def held_out():
    skeleton, motion = load_trial("02_05")  # a walk of a test subject: never seen in training
    return skeleton, motion.take(np.arange(0, 6 * 120))


def test_shipped_dynamics_pass_a_natural_walk_and_flag_sinusoidal_noise_on_its_limb(held_out):
    skeleton, motion = held_out
    method = scoring.load_method("dynamics")
    groups = [m.group for m in method.members if fgroups.is_oscillation(m.group)]
    assert groups == list(fgroups.OSCILLATION_GROUPS)
    clean = scoring.score_motion(method, skeleton, motion)
    assert all(clean.models[g] == pytest.approx(0.0, abs=1e-9) for g in groups)  # natural: inside the dead zone
    defect = dfx.sinusoidal_noise(skeleton, motion, 3, np.random.default_rng(5))
    limb = defect.truth.params["limb"]
    bad = scoring.score_motion(method, skeleton, defect.motion)
    assert bad.models[limb + fgroups.OSCILLATION_SUFFIX] < method.threshold
    assert min(bad.models[g] for g in groups) == bad.models[limb + fgroups.OSCILLATION_SUFFIX]


def test_the_oscillation_checks_errors_are_window_statistic_errors():
    from naturalness_addon.features.dynamics import DynamicsError

    with pytest.raises(DynamicsError, match="4 J"):
        osc.oscillation_statistics(np.zeros((90, 5)), [0], 90)


def test_channel_peaks_of_many_windows_are_numpys_polynomial_fits_window_by_window():
    rng = np.random.default_rng(5)
    windows = _drift(rng, 4 * N).reshape(4, N, 9) + 3.0 * np.sin(2 * np.pi * 1.7 * np.arange(N) / RATE)[:, None]
    got = osc.channel_peaks(windows, RATE)  # (4, 9, 2), the windows broadcast through one projection
    t = np.arange(N)
    freq = np.fft.rfftfreq(N, 1.0 / RATE)
    fit = (freq >= osc.TREND_HZ[0]) & (freq <= osc.TREND_HZ[1])
    band = (freq[fit] >= osc.BAND_HZ[0]) & (freq[fit] <= osc.BAND_HZ[1])
    for w in range(4):
        for k in range(9):
            y = windows[w, :, k]
            residual = (y - np.polyval(np.polyfit(t, y, 2), t)) * np.hanning(N)
            power = np.abs(np.fft.rfft(residual)) ** 2
            logp = np.log(power[fit] + 1e-12)
            excess = logp - np.polyval(np.polyfit(np.log(freq[fit]), logp, 1), np.log(freq[fit]))
            i = int(np.argmax(np.where(band, excess, -np.inf)))
            amplitude = 4.0 * np.sqrt(power[fit][i]) / N
            want = excess[i] if amplitude >= osc.MIN_AMPLITUDE_DEG else 0.0
            assert got[w, k] == pytest.approx([want, freq[fit][i]], abs=1e-8)
    assert np.all(got[..., 1] == pytest.approx(1.7, abs=0.35))  # the shared sinusoid stands out everywhere
