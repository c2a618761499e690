"""Traces of resampling: in-betweens computed by interpolation carry no capture noise of their own, so a
retimed clip's acceleration floor repeats with the period of the retiming. The statistic on synthetic
series, the check's model and file format, and the shipped capture-rate members on a real walk slowed."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from naturalness_addon import ensemble, scoring
from naturalness_addon.core import rotations as rot
from naturalness_addon.core.cmu import JOINTS
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.features import dynamics, resampling
from naturalness_addon.features import groups as fgroups
from naturalness_addon.models import ModelFormatError, ModelInputError, WindowGaussian, load_model
from naturalness_addon.models.window_gaussian import window_statistics

from .conftest import load_trial, saved_arrays

RATE = 120.0


def _captured(n=1440, joints=3, seed=0):
    """(n, joints, 4) quaternions of smooth swings with white capture noise on every frame."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] / RATE
    angles = 0.6 * np.sin(2 * np.pi * rng.uniform(0.3, 1.5, (1, joints)) * t + rng.uniform(0, 6, joints))
    angles = angles + rng.normal(0.0, 0.002, angles.shape)  # about 0.1 degree of marker noise per frame
    vec = np.zeros((n, joints, 3))
    vec[..., 0] = angles
    vec[..., 1] = 0.5 * angles[:, ::-1]
    return rot.expmap_to_quat(vec), vec


def _retimed(vec, factor):
    """The same rotation vectors played ``factor`` times slower: cubic splines through the captured frames."""
    n = len(vec)
    return rot.expmap_to_quat(CubicSpline(np.arange(n), vec, axis=0)(np.arange(n) / factor))


def test_captured_noise_leaves_no_period_and_a_retiming_leaves_its_own():
    q, vec = _captured()
    natural = resampling.resampling_statistics(q, [0], 720)[0]
    assert np.all(natural < 2.0), natural  # F ratios about 1: cube roots about 1
    for factor, period in ((2.0, 2), (1.5, 3), (3.0, 3)):
        stats = resampling.resampling_statistics(_retimed(vec, factor), [0], 720)[0]
        at = resampling.PERIODS.index(period)
        assert stats[at] > 2.5 and stats[at] == stats.max(), (factor, stats)


def test_the_phase_f_ratios_of_many_windows_are_scipys_one_way_anova():
    from scipy.stats import f_oneway

    rng = np.random.default_rng(1)
    floor = rng.normal(size=3000) + 0.4 * (np.arange(3000) % 3 == 1)  # a trace at period 3
    starts = np.arange(0, 3000 - 718, 37)
    fast = resampling.windows_phase_f_ratios(floor, starts, 718)
    for w, s in enumerate(starts):
        for i, p in enumerate(resampling.PERIODS):
            phases = floor[s: s + 718 // p * p].reshape(-1, p)
            expected = np.cbrt(f_oneway(*phases.T).statistic)
            assert fast[w, i] == pytest.approx(expected, rel=1e-9)
    assert np.all(fast[:, 1] > fast[:, [0, 2, 3]].max(axis=1))


def test_a_frozen_body_or_a_short_window_is_undefined_not_a_trace():
    still = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (400, 2, 1))
    assert np.all(np.isnan(resampling.resampling_statistics(still, [0, 100], 300)))
    q, _ = _captured(n=200)
    assert np.all(np.isnan(resampling.resampling_statistics(q, [0], 30)))  # fewer than 8 samples a phase
    with pytest.raises(dynamics.DynamicsError, match=r"inside the 200 frames"):
        resampling.resampling_statistics(q, [150], 100)
    with pytest.raises(dynamics.DynamicsError, match=r"\(frames >= 3, joints, 4\)"):
        resampling.frame_floor(np.zeros((10, 4)), RATE)


def _rows(q):
    """Capture-rate rows (rows, 18 * 16) as ``ClipFeatures.fine`` holds them, from (4 * rows, 18, 4)."""
    rows = len(q) // 4
    return q[: 4 * rows].reshape(rows, 4, len(JOINTS), 4).transpose(0, 2, 1, 3).reshape(rows, -1)


def test_the_window_statistic_reads_the_whole_body_and_widens_each_window_to_its_context():
    q, vec = _captured(n=2400, joints=len(JOINTS))
    x = _rows(q)
    assert x.shape == (600, fgroups.width(fgroups.RESAMPLING_GROUP))
    plain = window_statistics(x, [0, 15], 60, "resampling")
    np.testing.assert_allclose(plain, resampling.resampling_statistics(q[:2400], [0, 60], 240))
    # with a context of 180 rows each 60-row window is judged on the 180 rows about its centre, kept inside
    wide = window_statistics(x, [0, 300, 540], 60, "resampling", context=180)
    np.testing.assert_allclose(wide, resampling.resampling_statistics(q[:2400], [0, 4 * 240, 4 * 420], 720))


def test_the_check_is_one_sided_with_a_dead_zone_and_round_trips_its_context():
    sequences = [_rows(_captured(n=2400, joints=len(JOINTS), seed=s)[0]) for s in range(3)]
    model = WindowGaussian(statistic="resampling", window_length=60, window_step=15, dead_zone=4.0,
                           context=180).fit(sequences)
    natural = model.score_windows(sequences[0], 60, 15)
    assert np.ptp(natural) == pytest.approx(0.0, abs=1e-9)  # every natural window inside the dead zone
    _, vec = _captured(n=2400, joints=len(JOINTS), seed=9)
    slowed = _rows(_retimed(vec, 2.0))
    assert model.score_windows(slowed, 60, 15).max() < natural.min() - 10.0
    back = load_model(saved_arrays(model))
    assert back.context == 180 and back.statistic == "resampling"
    np.testing.assert_allclose(back.score_windows(slowed, 60, 15), model.score_windows(slowed, 60, 15))
    arrays = saved_arrays(model)
    arrays["context"] = np.array(2.5)
    with pytest.raises(ModelFormatError, match=r"'context' to be a scalar integer"):
        load_model(arrays)
    with pytest.raises(ModelInputError, match=r"context of 0 rows, or more for the statistics resampling, oscillation only"):
        WindowGaussian(statistic="joint", context=180).fit(sequences)


def test_the_group_is_a_whole_body_capture_rate_group_of_dynamics120():
    g = fgroups.RESAMPLING_GROUP
    assert fgroups.is_fine(g) and fgroups.group_level(g) == 2 and fgroups.mirror_group(g) is None
    assert "root" in fgroups.BONES[g] and set(JOINTS) <= set(fgroups.BONES[g])
    assert g in ensemble.METHODS["dynamics120"][1] and g not in ensemble.METHODS["dynamics"][1]


def test_shipped_capture_rate_check_flags_a_real_clip_played_slower_and_passes_it_as_captured():
    skeleton, motion = load_trial("02_05")  # 15 s of a test subject: never seen in training
    method = scoring.load_method("dynamics120")
    member = next(m for m in method.members if m.group == fgroups.RESAMPLING_GROUP)
    assert member.model.statistic == "resampling" and member.model.dead_zone == resampling.RESAMPLING_DEAD_ZONE
    assert member.model.context == resampling.CONTEXT_ROWS
    natural = scoring.score_motion(method, skeleton, motion).models[fgroups.RESAMPLING_GROUP]
    assert natural == pytest.approx(0.0, abs=1e-6)  # inside the dead zone: the check passes it
    for severity in (1, 2, 3):  # 1.5, 2 and 3 times slower, resampled at 120 Hz
        slowed = dfx.make_defect("slowed", skeleton, motion, severity, np.random.default_rng(0)).motion
        score = scoring.score_motion(method, skeleton, slowed).models[fgroups.RESAMPLING_GROUP]
        assert score < natural - 5.0, (severity, score)
    hybrid120 = scoring.score_motion("hybrid120", skeleton, dfx.make_defect(
        "slowed", skeleton, motion, 2, np.random.default_rng(0)).motion)
    assert not hybrid120.natural
    assert min(hybrid120.models, key=hybrid120.models.get) == fgroups.RESAMPLING_GROUP
