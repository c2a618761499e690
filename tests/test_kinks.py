"""Kinks: the whole body's velocities stepping at one frame (features.kinks, WindowGaussian "kink")."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.core import kinematics
from naturalness_addon.features import groups as fgroups
from naturalness_addon.features import kinks
from naturalness_addon.features import quaternion_features as qf
from naturalness_addon.features.dynamics import DynamicsError
from naturalness_addon.models import load_model
from naturalness_addon.models.window_gaussian import WindowGaussian

from .conftest import load_trial, saved_arrays

RATE = 120.0


def _noisy(path, rng, sigma=1e-4):
    return path + rng.normal(0.0, sigma, path.shape)


def test_the_statistic_is_the_step_fit_against_a_line_by_least_squares():
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(0, 0.01, (60, 6)), axis=0)
    k = 8
    curve = kinks.kink_curve(x, k)
    v = np.diff(x, axis=0) * RATE
    n = 2 * k
    for frame in (k, 20, 33, len(x) - k - 1):
        w = v[frame - k: frame + k]  # the 2k velocities about the frame, the step between the k-th and (k+1)-th
        t = np.arange(n, dtype=float)
        line = np.stack([np.ones(n), t], axis=1)
        both = np.c_[line, (t >= k).astype(float)]
        rss = lambda design: float(sum(np.linalg.lstsq(design, w[:, c], rcond=None)[1].sum()  # noqa: E731
                                       for c in range(w.shape[1])))
        expected = (rss(line) - rss(both)) / (rss(both) / (n - 3))
        assert curve[frame] == pytest.approx(np.log(expected), rel=1e-9)
    # the first and last k frames have no velocities on one side
    assert np.all(np.isnan(curve[:k])) and np.all(np.isnan(curve[len(x) - k:]))
    assert np.all(np.isfinite(curve[k: len(x) - k]))


def test_a_velocity_step_stands_out_and_a_smooth_change_of_speed_or_size_does_not():
    rng = np.random.default_rng(2)
    t = np.arange(240) / RATE
    points = 5
    direction = rng.normal(size=(points, 3))
    smooth = np.sin(2 * np.pi * 0.7 * t)[:, None, None] * direction * 0.3  # a swing of the whole body
    # the same swing played backwards from frame 120 on, continuous in position: velocities flip there
    kinked = smooth.copy()
    kinked[120:] = smooth[120][None] - (smooth[120:] - smooth[120][None])
    a, b = (kinks.kink_curve(_noisy(p, np.random.default_rng(3))) for p in (smooth, kinked))
    assert np.nanargmax(b) == 120
    assert np.nanmax(b) > np.nanmax(a) + 3.0  # e^3: twenty times the step's share
    # a ratio: the same motion twice as large, or twice as slow, is judged alike (its noise scaled with it)
    np.testing.assert_allclose(kinks.kink_curve(2 * _noisy(kinked, np.random.default_rng(3))), b, rtol=1e-9)
    slower = kinks.kink_curve(_noisy(kinked, np.random.default_rng(3)), rate=RATE / 2)
    np.testing.assert_allclose(slower, b, rtol=1e-9)
    # a constant acceleration is a line in velocity: no step
    parabola = (t ** 2)[:, None, None] * direction
    assert np.nanmax(kinks.kink_curve(_noisy(parabola, rng))) < np.nanmax(b) - 3.0


def test_bad_positions_are_refused():
    with pytest.raises(DynamicsError, match="finite positions"):
        kinks.kink_curve(np.full((40, 3), np.nan))
    with pytest.raises(DynamicsError, match="at least 2"):
        kinks.kink_curve(np.zeros((40, 3)), k=1)
    assert np.all(np.isnan(kinks.kink_curve(np.zeros((10, 3)))))  # too short to judge a frame
    with pytest.raises(DynamicsError, match="kink rows"):
        kinks.kink_statistics(np.zeros((10, 3)), [0], 5)
    with pytest.raises(DynamicsError, match="inside the 10 rows"):
        kinks.kink_statistics(np.zeros((10, 4)), [8], 5)


def test_rows_are_the_curve_at_each_feature_rows_four_capture_frames_and_windows_take_their_largest():
    skeleton, motion = load_trial("02_01")
    motion = motion.take(np.arange(min(480, motion.n_frames)))
    fk = kinematics.forward_kinematics(skeleton, motion, units="m")
    n_rows = motion.n_frames // 4 - 3
    rows = kinks.kink_rows(fk, n_rows)
    ends = fk.ends[:, [fk.index(s) for s in kinks.KINK_SEGMENTS]]
    curve = kinks.kink_curve(ends)
    assert rows.shape == (n_rows, 4) and np.all(np.isfinite(rows))
    np.testing.assert_allclose(rows[10], curve[44:48])  # row r: capture frames 4 (r + 1) .. 4 (r + 1) + 3
    # the first frames have no velocities before them: the clip's smoothest value, never a window's largest
    assert rows[0, :4].tolist() == [np.nanmin(curve)] * 4
    got = kinks.kink_statistics(rows, [0, 10, 22], 60)
    assert got.shape == (3, 1)
    for w, s in enumerate((0, 10, 22)):
        assert got[w, 0] == rows[s: s + 60].max()
    # the clip's features carry them beside the capture-rate rows, cut into the same segments
    reference = np.tile([1.0, 0.0, 0.0, 0.0], (18, 1))
    features = qf.clip_features(skeleton, motion, reference)
    assert [len(k) for k in features.kinks] == [len(s) for s in features.segments]
    np.testing.assert_allclose(np.concatenate(features.kinks), kinks.kink_rows(fk, features.n_rows))
    # and at 30 Hz there is nothing to judge them by
    low = motion.take(np.arange(0, motion.n_frames, 4), frame_rate=30.0)
    assert qf.clip_features(skeleton, low, reference).kinks == []


def test_a_segment_played_backwards_is_found_at_its_ends_in_a_real_walk():
    from naturalness_addon.evaluation.defects import time_reversal

    skeleton, motion = load_trial("02_01")
    rng = np.random.default_rng(4)
    defect = time_reversal(skeleton, motion, 2, rng)
    (first, last), = defect.truth.frames
    first, last = first - 1, last + 1  # the frames altered lie inside the two that step

    def curve(m):
        fk = kinematics.forward_kinematics(skeleton, m, units="m")
        return kinks.kink_curve(fk.ends[:, [fk.index(s) for s in kinks.KINK_SEGMENTS]])

    natural, reversed_ = curve(motion), curve(defect.motion)
    peak = int(np.nanargmax(reversed_))
    frames = np.asarray(motion.frame_numbers)
    assert min(abs(frames[peak] - first), abs(frames[peak] - last)) <= 2
    assert np.nanmax(reversed_) > np.nanmax(natural) + 1.0


def test_the_kink_model_is_one_sided_and_round_trips_through_its_file():
    rng = np.random.default_rng(5)
    rows = [rng.normal(2.0, 0.3, (200, 4)) for _ in range(6)]
    model = WindowGaussian(statistic="kink", window_length=60, window_step=15).fit(rows)
    calm = np.full((60, 4), 1.0)  # smoother than any natural window: not held against it
    typical = np.full((60, 4), 3.0)  # about a natural window's largest (2 + 0.3 x 2.9)
    sharp = typical.copy()
    sharp[30, 2] = 6.0
    d = lambda x: float(model.window_log_density(x, [0], 60)[0])  # noqa: E731
    assert d(calm) == pytest.approx(d(np.full((60, 4), 2.5)))  # below the mean: both at the peak
    assert d(sharp) < d(typical) - 5.0
    again = load_model(saved_arrays(model))
    assert again.statistic == "kink"
    assert float(again.window_log_density(sharp, [0], 60)[0]) == pytest.approx(d(sharp))
    # the level a kinked range is narrowed by: the fitted statistic's mean plus so many deviations
    window_max = np.array([r[s: s + 60].max() for r in rows for s in range(0, 141, 15)])
    assert float(model.upper_level(2.0)[0]) == pytest.approx(window_max.mean() + 2 * window_max.std(), rel=0.05)
    assert fgroups.width(fgroups.KINK_GROUP) == kinks.PER_ROW
    assert fgroups.is_capture_rate(fgroups.KINK_GROUP) and not fgroups.is_fine(fgroups.KINK_GROUP)


def test_the_default_finds_a_second_played_backwards_in_a_held_out_walk_by_its_kinks(cmu_dir):
    from naturalness_addon import scoring
    from naturalness_addon.evaluation import defects as dfx

    skeleton, motion = load_trial("02_05")  # 15 s of a test subject's walking
    method = scoring.load_method("hybrid")
    natural = scoring.score_motion(method, skeleton, motion)
    assert natural.natural and natural.models[fgroups.KINK_GROUP] > -1.0
    for seed in (0, 1):
        defect = dfx.make_defect("time_reversal", skeleton, motion, 2, np.random.default_rng(seed))
        result = scoring.score_motion(method, skeleton, defect.motion)
        assert not result.natural and min(result.models, key=result.models.get) == fgroups.KINK_GROUP
        (a, b), = defect.truth.frames
        kinked, = [w for w in result.windows if w["member"] == fgroups.KINK_GROUP]
        assert "velocities step" in kinked["why"]
        # narrowed from its 2 s windows to the two frames that step, either side of the frames played backwards
        assert abs(kinked["start"] - (a - 1)) <= 2 and abs(kinked["end"] - (b + 1)) <= 2, (kinked, a, b)


def test_kink_frames_are_the_capture_frames_above_the_level_in_clip_frame_numbers():
    rows = [np.zeros((3, 4)), np.zeros((2, 4))]
    rows[0][1, 2] = 5.0  # segment 0, row 1, capture frame 2
    rows[1][0, 0] = 7.0
    spans = [np.array([[5, 8], [9, 12], [13, 16]]), np.array([[21, 24], [25, 28]])]
    assert kinks.kink_frames(rows, spans, 1.0).tolist() == [11, 21]
    assert kinks.kink_frames(rows, spans, 6.0).tolist() == [21]
    # a 240 Hz clip: each row stands for 8 clip frames, capture frame j for the 2 j-th
    assert kinks.kink_frames([rows[0]], [np.array([[1, 8], [9, 16], [17, 24]])], 1.0).tolist() == [13]
    with pytest.raises(DynamicsError, match="a span for each of the 3 kink rows"):
        kinks.kink_frames([rows[0]], [spans[1]], 1.0)
