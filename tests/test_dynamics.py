"""Dynamics members: window statistics of a joint's motion texture and of foot contacts, the Gaussian
over them, the composite "hybrid" method, and what the shipped models make of real defects."""
from __future__ import annotations

import io

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from naturalness_addon import ensemble, scoring, training
from naturalness_addon.core import rotations as rot
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.features import dynamics
from naturalness_addon.features import groups as fgroups
from naturalness_addon.features import quaternion_features as qf
from naturalness_addon.models import ModelFormatError, ModelInputError, WindowGaussian, load_model

from .conftest import load_trial, saved_arrays

RATE = 30.0


def _spin(n: int, rad_per_s: float, axis=(0.0, 0.0, 1.0)) -> np.ndarray:
    t = np.arange(n) / RATE
    return rot.expmap_to_quat(np.outer(t * rad_per_s, np.asarray(axis) / np.linalg.norm(axis)))


# ------------------------------------------------------------------------------------------ statistics
def _hinge(degrees: np.ndarray) -> np.ndarray:
    """Unit quaternions of a hinge (rotation about x) at these angles."""
    return rot.expmap_to_quat(np.outer(np.radians(degrees), [1.0, 0.0, 0.0]))


def test_row_percentiles_match_numpys_nanpercentile():
    rng = np.random.default_rng(11)
    values = rng.normal(size=(40, 57))
    values[rng.random(values.shape) < 0.3] = np.nan
    values[3] = np.nan  # a row with nothing left
    values[4, 1:] = np.nan  # and one with one value
    qs = (0.0, 10.0, 50.0, 99.5, 100.0)
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning):
        expected = np.nanpercentile(values, qs, axis=1)
    np.testing.assert_allclose(np.array(dynamics.row_percentiles(values, qs)), expected, rtol=0, atol=1e-12)
    full = rng.normal(size=(5, 30))
    np.testing.assert_array_equal(np.array(dynamics.row_percentiles(full, qs)), np.percentile(full, qs, axis=1))


def test_a_knee_resting_straight_at_its_stop_is_not_frozen_but_one_stuck_bent_is():
    rng = np.random.default_rng(4)
    flex = 40.0 + np.cumsum(rng.normal(scale=1.5, size=60))  # a living knee, 40 degrees give or take
    moving = dynamics.joint_statistics(_hinge(flex), [0], 60)[0]
    for stop in (0.0, 0.2):  # clamped straight by the solver, or with invisible noise on top of that
        straight = flex.copy()
        straight[40:] = stop + 0.05 * np.sin(np.arange(20) / 3.0) * (stop > 0)
        at_stop = dynamics.joint_statistics(_hinge(straight), [0], 60)[0]
        assert at_stop[5] < moving[5] + 1.0, (stop, at_stop, moving)  # no frozen stretch in the low tail
    stuck = flex.copy()
    stuck[40:] = 15.0  # held bent: a knee that does not extend
    assert dynamics.joint_statistics(_hinge(stuck), [0], 60)[0][5] > moving[5] + 5.0
    # a window entirely at the stop has no statistics (NaN), which the Gaussian treats as typical
    resting = dynamics.joint_statistics(_hinge(np.zeros(60)), [0], 60)[0]
    assert np.isnan(resting).all()
    model = WindowGaussian(window_length=60, window_step=15).fit(
        [np.c_[_hinge(40.0 + np.cumsum(rng.normal(scale=1.5, size=200))), np.zeros((200, 4))] for _ in range(4)])
    typical = model.window_log_density(np.c_[_hinge(np.zeros(60)), np.zeros((60, 4))], [0], 60)[0]
    assert typical == pytest.approx(float(model._log_density(model.mean_[None])[0]))


def test_a_steady_spin_has_its_speed_and_no_acceleration():
    q = _spin(60, 2.0)
    stats = dynamics.joint_statistics(q, [0], 60)
    assert stats.shape == (1, len(dynamics.JOINT_STATISTICS))
    assert stats[0, 2] == pytest.approx(np.log(2.0 + dynamics.EPS), abs=1e-9)
    # no acceleration: the floor of the log is EPS's (far below any captured motion)
    assert stats[0, 0] < np.log(1e-4) and stats[0, 3] < np.log(1e-2)


def test_a_one_frame_pop_shows_in_the_tails_only():
    rng = np.random.default_rng(0)
    smooth = rot.expmap_to_quat(np.cumsum(rng.normal(scale=0.02, size=(60, 3)), axis=0))  # a random walk
    popped = smooth.copy()
    popped[30] = rot.quat_mul(popped[30], rot.expmap_to_quat(np.array([0.3, 0.0, 0.0])))  # 17 degrees, one frame
    a, b = dynamics.joint_statistics(smooth, [0], 60)[0], dynamics.joint_statistics(popped, [0], 60)[0]
    assert b[1] > a[1] + 1.0 and b[4] > a[4] + 1.0  # tails of acceleration and jerk rise by e and more
    assert abs(b[0] - a[0]) < 0.5  # the typical level barely moves


def test_a_frozen_part_of_the_window_shows_in_the_low_tail():
    rng = np.random.default_rng(3)
    moving = rot.expmap_to_quat(np.cumsum(rng.normal(scale=0.02, size=(60, 3)), axis=0))
    held = moving.copy()
    held[40:] = held[40]  # the last third of the window does not move at all
    a, b = dynamics.joint_statistics(moving, [0], 60)[0], dynamics.joint_statistics(held, [0], 60)[0]
    assert b[5] > a[5] + 5.0  # log EPS against a living floor
    assert dynamics.JOINT_STATISTICS[5] == "log_acc_low_tail"


def test_windows_are_scored_where_they_are():
    rate = np.r_[np.full(60, 1.0), np.full(60, 4.0)]  # rad/s about z: 2 s slow, then 2 s fast
    angle = np.cumsum(rate / RATE)
    q = rot.expmap_to_quat(np.outer(angle, [0.0, 0.0, 1.0]))
    stats = dynamics.joint_statistics(q, [0, 60], 60)
    assert stats[0, 2] == pytest.approx(np.log(1.0 + dynamics.EPS), abs=1e-6)
    assert stats[1, 2] == pytest.approx(np.log(4.0 + dynamics.EPS), abs=1e-6)
    with pytest.raises(dynamics.DynamicsError, match="inside the 120 rows"):
        dynamics.joint_statistics(q, [61], 60)
    with pytest.raises(dynamics.DynamicsError, match="at least 6 rows"):
        dynamics.joint_statistics(q, [0], 4)


def test_contact_rows_measure_height_above_the_clips_ground_and_sliding():
    n = 90
    t = np.arange(n) / RATE
    left = np.stack([0.5 * t, np.full(n, 0.07), np.zeros(n)], axis=1)  # slides at 0.5 m/s on a floor at 7 cm
    right = np.stack([np.zeros(n), 0.07 + 0.3 * (t > 1.0), np.ones(n)], axis=1)  # still, then lifted 30 cm
    rows = dynamics.contact_rows(np.stack([left, right], axis=1), RATE)
    np.testing.assert_allclose(rows[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(rows[:, 1], 0.5, atol=1e-9)
    assert rows[0, 2] == pytest.approx(0.0) and rows[-1, 2] == pytest.approx(0.3)
    stats_left = dynamics.contact_statistics(rows[:, :2], [0], 30)
    assert stats_left[0, 0] == pytest.approx(np.log(0.5 + dynamics.SPEED_FLOOR))
    # the right toe is off the ground for the whole last window: nothing to judge
    assert np.isnan(dynamics.contact_statistics(rows[:, 2:], [60], 30)[0, 0])
    with pytest.raises(dynamics.DynamicsError, match=r"\(T, 2, 3\)"):
        dynamics.contact_rows(np.zeros((10, 3)), RATE)


def test_a_clip_that_never_comes_near_the_floor_has_no_planted_foot():
    # hanging from ropes: the feet swing, their lowest point 15 cm above the floor, fast at the bottom of the arc
    n = 180
    t = np.arange(n) / RATE
    swing = np.sin(2 * np.pi * 0.8 * t)
    left = np.stack([0.3 * swing, 0.15 + 0.1 * (1 - np.cos(2 * np.pi * 0.8 * t)), np.zeros(n)], axis=1)
    right = left + [0.0, 0.1, 0.2]
    toes = np.stack([left, right], axis=1)
    ground, on_floor = dynamics.clip_ground(toes[..., 1].min(axis=1))
    assert (ground, on_floor) == (0.0, False)
    rows = dynamics.contact_rows(toes, RATE)
    np.testing.assert_allclose(rows[:, 0], left[:, 1], atol=1e-12)  # heights from the floor itself
    assert np.isnan(dynamics.contact_statistics(rows[:, :2], [0, 60, 120], 60)).all()
    # the same swing 10 cm lower brushes its own ground: judged, and it slides
    low = toes - [0.0, 0.1, 0.0]
    assert dynamics.clip_ground(low[..., 1].min(axis=1))[1]
    assert np.isfinite(dynamics.contact_statistics(dynamics.contact_rows(low, RATE)[:, :2], [0], 180)).all()
    # a floor below the coordinate floor (a capture calibrated lower) is the clip's own ground
    assert dynamics.clip_ground(np.full(50, -0.3)) == (pytest.approx(-0.3), True)


def test_contact_statistic_is_the_stance_still_core_not_its_median():
    # a natural stance: planted for 1 s, still for 40% of it, rolling onto the toe for the rest
    n = 30
    height = np.zeros(n)
    rolling = np.r_[np.full(12, 0.005), np.linspace(0.1, 0.6, 18)]
    skating = np.full(n, 0.15)  # the whole stance slides at 0.15 m/s
    low = dynamics.contact_statistics(np.stack([height, rolling], axis=1), [0], n)[0, 0]
    slid = dynamics.contact_statistics(np.stack([height, skating], axis=1), [0], n)[0, 0]
    assert low == pytest.approx(np.log(np.percentile(rolling, dynamics.CONTACT_PERCENTILE) + dynamics.SPEED_FLOOR))
    assert np.median(rolling) > 0.005 and low < np.log(0.01) < np.log(0.1) < slid
    # frames off the ground do not count, whatever their speed
    lifted = np.r_[np.zeros(n), np.full(30, 0.5)]
    speed = np.r_[rolling, np.full(30, 0.001)]
    both = dynamics.contact_statistics(np.stack([lifted, speed], axis=1), [0], 60)[0, 0]
    assert both == pytest.approx(low)


def test_a_window_judges_a_stance_only_with_half_a_second_of_it():
    # a stance that ends 3 rows into the window: the toe lifts off at 0.9 m/s, its still core lies before
    n = 90
    height = np.where(np.arange(n) < 33, 0.0, 0.2)
    speed = np.where(np.arange(n) < 30, 0.005, 0.9)
    contact = np.stack([height, speed], axis=1)
    assert dynamics.MIN_CONTACT_ROWS == 15
    assert np.isnan(dynamics.contact_statistics(contact, [30], 60)[0, 0])  # 3 planted rows: the lift-off only
    assert dynamics.contact_statistics(contact, [30], 60, min_rows=3)[0, 0] == pytest.approx(np.log(0.9 + 1e-3))
    # the window holding the stance's still core judges it
    assert dynamics.contact_statistics(contact, [0], 60)[0, 0] == pytest.approx(np.log(0.005 + 1e-3))


def test_contact_models_keep_how_many_planted_rows_a_window_needs_older_files_needed_three():
    rng = np.random.default_rng(4)
    train = [np.stack([np.zeros(120), np.exp(rng.normal(np.log(0.05), 0.5, size=120))], axis=1) for _ in range(8)]
    model = WindowGaussian(statistic="contact", window_length=30, window_step=15).fit(train)
    arrays = saved_arrays(model)
    assert load_model(arrays).contact_min_rows == model.contact_min_rows == dynamics.MIN_CONTACT_ROWS
    older = load_model({k: v for k, v in arrays.items() if k != "contact_min_rows"})
    assert older.contact_min_rows == 3
    touch = np.stack([np.where(np.arange(30) < 5, 0.0, 0.3), np.full(30, 0.9)], axis=1)  # 5 planted rows
    assert np.isnan(model._statistics(touch, [0], 30)).all() and np.isfinite(older._statistics(touch, [0], 30)).all()
    with pytest.raises(ModelFormatError, match="contact_min_rows"):
        load_model(dict(arrays, contact_min_rows=np.array(0)))
    with pytest.raises(ModelInputError, match="at least 1 planted row"):
        WindowGaussian(statistic="contact", contact_min_rows=0).fit(train)


# ------------------------------------------------------------------------------------------------ model
@pytest.fixture(scope="module")
def joint_model():
    rng = np.random.default_rng(1)
    train = [rot.expmap_to_quat(np.cumsum(rng.normal(scale=0.03, size=(200, 3)), axis=0)) for _ in range(6)]
    train = [np.concatenate([q, np.zeros((len(q), 4))], axis=1) for q in train]  # the group's 8 columns
    return WindowGaussian(statistic="joint", window_length=60, window_step=15).fit(train), train


def test_window_density_is_the_library_gaussian(joint_model):
    model, train = joint_model
    from sklearn.covariance import LedoitWolf

    stats = np.concatenate([dynamics.joint_statistics(x[:, :4], np.arange(0, 141, 15), 60) for x in train])
    lw = LedoitWolf().fit(stats)
    np.testing.assert_allclose(model.mean_, lw.location_, rtol=1e-12)
    starts = np.array([0, 15, 135])  # score_windows: every 15 rows while a whole window fits
    ours = model.score_windows(train[0], 60, 15)[[0, 1, -1]]
    reference = multivariate_normal(lw.location_, lw.covariance_).logpdf(
        dynamics.joint_statistics(train[0][:, :4], starts, 60))
    np.testing.assert_allclose(ours, reference, rtol=1e-9)


def test_a_joint_judged_given_its_speed_scores_the_library_conditional_gaussian(joint_model):
    model, train = joint_model
    speed = dynamics.JOINT_STATISTICS.index("log_speed_mean")
    given = WindowGaussian(statistic="joint", window_length=60, window_step=15, given=(speed,)).fit(train)
    np.testing.assert_array_equal(given.mean_, model.mean_)
    stats = dynamics.joint_statistics(train[0][:, :4], np.array([0, 15, 135]), 60)
    # the conditional Gaussian of the other five given the speed, written out (Schur complement)
    cov, mu = np.linalg.inv(given.precision_), given.mean_
    rest = [i for i in range(6) if i != speed]
    gain = cov[np.ix_(rest, [speed])] / cov[speed, speed]
    conditional = cov[np.ix_(rest, rest)] - gain @ cov[np.ix_([speed], rest)]
    reference = [multivariate_normal(mu[rest] + gain[:, 0] * (x[speed] - mu[speed]), conditional).logpdf(x[rest])
                 for x in stats]
    np.testing.assert_allclose(given.score_windows(train[0], 60, 15)[[0, 1, -1]], reference, rtol=1e-9)


def test_a_joint_judged_given_its_speed_and_its_square_scores_the_library_conditional_gaussian(joint_model):
    _, train = joint_model
    speed = dynamics.JOINT_STATISTICS.index("log_speed_mean")
    model = WindowGaussian(statistic="joint", window_length=60, window_step=15, given=(speed,),
                           given_squared=True).fit(train)
    assert model.mean_.shape == (7,) and model.n_parameters == 7 + 28  # the speed's square is the 7th column
    stats = dynamics.joint_statistics(train[0][:, :4], np.array([0, 15, 135]), 60)
    x7 = np.c_[stats, stats[:, speed] ** 2]
    cov, mu = np.linalg.inv(model.precision_), model.mean_
    given, rest = [speed, 6], [i for i in range(6) if i != speed]
    gain = cov[np.ix_(rest, given)] @ np.linalg.inv(cov[np.ix_(given, given)])
    conditional = cov[np.ix_(rest, rest)] - gain @ cov[np.ix_(given, rest)]
    reference = [multivariate_normal(mu[rest] + gain @ (x[given] - mu[given]), conditional).logpdf(x[rest])
                 for x in x7]
    np.testing.assert_allclose(model.score_windows(train[0], 60, 15)[[0, 1, -1]], reference, rtol=1e-9)
    arrays = model.to_arrays()
    again = load_model(arrays)
    assert again.given == (speed,) and again.given_squared
    np.testing.assert_array_equal(again.score_windows(train[1], 60, 15), model.score_windows(train[1], 60, 15))
    with pytest.raises(ModelFormatError, match="'given_squared' as one boolean"):
        load_model(dict(arrays, given_squared=np.array([1, 0])))
    with pytest.raises(ModelFormatError, match=r"'mean'"):
        load_model(dict(arrays, given_squared=np.array(False)))  # a 7-column Gaussian without the square
    with pytest.raises(ModelInputError, match="squares of given statistics only where some are given"):
        WindowGaussian(statistic="joint", given_squared=True).fit(train)


def test_a_still_joint_with_a_captured_texture_is_no_rarer_given_its_speed(joint_model):
    model, train = joint_model
    speed = dynamics.JOINT_STATISTICS.index("log_speed_mean")
    given = WindowGaussian(statistic="joint", window_length=60, window_step=15, given=(speed,)).fit(train)
    # the same texture at a tenth of the speed: a seated knee's noise is its own, its motion small
    rng = np.random.default_rng(7)
    slow = np.concatenate([rot.expmap_to_quat(np.cumsum(rng.normal(scale=0.003, size=(200, 3)), axis=0)),
                           np.zeros((200, 4))], axis=1)
    assert model.score_windows(slow, 60, 15).min() < given.score_windows(slow, 60, 15).min() - 5
    # a frozen stretch is still far less likely (no texture at all), and the choice survives a file
    frozen = train[0].copy()
    frozen[60:140, :4] = frozen[60, :4]
    assert given.score_windows(frozen, 60, 15)[5] < given.score_windows(train[0], 60, 15)[5] - 50
    arrays = given.to_arrays()
    again = load_model(arrays)
    assert again.given == (speed,)
    np.testing.assert_array_equal(again.score_windows(train[1], 60, 15), given.score_windows(train[1], 60, 15))
    assert load_model({k: v for k, v in arrays.items() if k != "given"}).given == ()  # files from before
    with pytest.raises(ModelFormatError, match="'given': expected .* distinct indices below 6"):
        load_model(dict(arrays, given=np.array([2, 9])))
    with pytest.raises(ModelInputError, match=r"found \(0, 1, 2, 3, 4, 5\) for 'joint'"):
        WindowGaussian(statistic="joint", given=tuple(range(6))).fit(train)
    with pytest.raises(ModelInputError, match="two-sided statistic"):
        WindowGaussian(statistic="contact", given=(0,)).fit([np.ones((60, 2))])


def test_a_frozen_joint_is_far_less_likely(joint_model):
    model, train = joint_model
    frozen = train[0].copy()
    frozen[60:140, :4] = frozen[60, :4]
    natural, bad = model.score_windows(train[0], 60, 15), model.score_windows(frozen, 60, 15)
    assert bad[5] < natural[5] - 50  # the window inside the frozen span


def test_round_trip_is_exact_and_junk_is_refused(joint_model):
    model, train = joint_model
    buffer = io.BytesIO()
    np.savez(buffer, **model.to_arrays())
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    again = load_model(arrays)
    np.testing.assert_array_equal(again.score_windows(train[1], 60, 15), model.score_windows(train[1], 60, 15))
    asymmetric = dict(arrays, precision=arrays["precision"] + np.triu(np.ones((6, 6)), 1))
    with pytest.raises(ModelFormatError, match="symmetric"):
        load_model(asymmetric)
    with pytest.raises(ModelFormatError, match="positive definite"):
        load_model(dict(arrays, precision=-arrays["precision"]))
    with pytest.raises(ModelFormatError, match="statistic"):
        load_model(dict(arrays, statistic=np.array("wobble")))


def test_contact_model_forgives_a_stiller_foot_but_not_a_sliding_one():
    rng = np.random.default_rng(2)
    train = []
    for _ in range(8):
        speed = np.exp(rng.normal(np.log(0.05), 0.3, size=120))
        train.append(np.stack([np.zeros(120), speed], axis=1))
    model = WindowGaussian(statistic="contact", window_length=30, window_step=15).fit(train)
    still = np.stack([np.zeros(30), np.full(30, 0.001)], axis=1)
    sliding = np.stack([np.zeros(30), np.full(30, 0.8)], axis=1)
    typical = np.stack([np.zeros(30), np.full(30, float(np.exp(model.mean_[0])) - dynamics.SPEED_FLOOR)], axis=1)
    assert model.score_windows(still, 30, 30)[0] == pytest.approx(model.score_windows(typical, 30, 30)[0])
    assert model.score_windows(sliding, 30, 30)[0] < model.score_windows(typical, 30, 30)[0] - 10


def test_contact_models_keep_the_percentile_they_were_fitted_on():
    rng = np.random.default_rng(3)
    train = [np.stack([np.zeros(120), np.exp(rng.normal(np.log(0.05), 0.5, size=120))], axis=1) for _ in range(8)]
    model = WindowGaussian(statistic="contact", window_length=30, window_step=15).fit(train)
    assert model.contact_percentile == dynamics.CONTACT_PERCENTILE
    arrays = saved_arrays(model)
    assert load_model(arrays).contact_percentile == model.contact_percentile
    older = {k: v for k, v in arrays.items() if k != "contact_percentile"}
    median = load_model(older)  # written before the percentile was recorded: fitted on the median
    assert median.contact_percentile == 50.0
    x = train[0]
    expected = dynamics.contact_statistics(x, [0, 15], 30, 50.0)
    np.testing.assert_allclose(median.window_log_density(x, [0, 15], 30), model._log_density(expected))
    with pytest.raises(ModelFormatError, match="contact_percentile"):
        load_model(dict(arrays, contact_percentile=np.array(150.0)))
    with pytest.raises(ModelInputError, match="contact percentile"):
        WindowGaussian(statistic="contact", contact_percentile=-5.0).fit(train)


def test_shipped_contact_members_judge_the_stillest_tenth_of_a_stance():
    method = scoring.load_method("dynamics")
    contacts = [m for m in method.members if fgroups.is_contact(m.group)]
    assert len(contacts) == 2 and all(m.model.contact_percentile == dynamics.CONTACT_PERCENTILE for m in contacts)
    assert all(m.model.contact_min_rows == dynamics.MIN_CONTACT_ROWS for m in contacts)


def test_fit_refuses_what_it_cannot_use():
    with pytest.raises(ModelInputError, match="statistic"):
        WindowGaussian(statistic="wobble").fit([np.zeros((60, 8))])
    with pytest.raises(ModelInputError, match="at least 4 columns"):
        WindowGaussian(statistic="joint").fit([np.zeros((60, 2))])
    with pytest.raises(ModelInputError, match="windows with defined statistics"):
        WindowGaussian(statistic="contact").fit([np.ones((60, 2))])  # never in contact


# ------------------------------------------------------------------------------------ groups, methods
def test_dynamics_groups_name_their_bones():
    assert fgroups.BONES["lwrist.dynamics"] == ("lwrist",) and fgroups.group_level("lwrist.dynamics") == 0
    assert fgroups.BONES["left_foot.contact"] == ("lfemur", "ltibia", "lfoot")
    assert fgroups.group_level("left_foot.contact") == 1 and fgroups.width("left_foot.contact") == 2
    kind, groups = ensemble.METHODS["dynamics"]
    # 18 joints, 2 feet, 6 pairs, flights, 6 limbs, 4 hinges, 4 twists, 4 limbs' roughness
    assert kind == "window_checks" and len(groups) == 45
    assert fgroups.BONES["left_arm.oscillation"] == ("lhumerus", "lradius", "lwrist")
    assert fgroups.group_level("left_arm.oscillation") == 1 and fgroups.width("left_arm.oscillation") == 12
    assert fgroups.mirror_group("left_arm.oscillation") == "right_arm.oscillation"
    assert fgroups.mirror_group("head_neck.oscillation") is None
    assert ensemble.METHODS["hybrid"] == ("composite", ("ens-slds", "dynamics", "retiming120", "kinks120"))
    assert training.default_combination("hybrid") == "val-z"


def test_shipped_joint_members_are_judged_given_their_speed_at_30_hz_only():
    speed = dynamics.JOINT_STATISTICS.index("log_speed_mean")
    hybrid, hybrid120 = scoring.load_method("hybrid"), scoring.load_method("hybrid120")
    joints = [m for m in hybrid.members if getattr(m.model, "statistic", None) == "joint"]
    assert len(joints) == 18 and all(m.model.given == (speed,) and m.model.given_squared for m in joints)
    fine = [m for m in hybrid120.members if getattr(m.model, "statistic", None) == "joint_fine"]
    assert len(fine) == 18 and all(m.model.given == () for m in fine)  # jitter raises the speed at 120 Hz


def test_compose_refuses_parts_that_do_not_fit_together():
    a = ensemble.Method(name="a", members=[], reference=np.tile([1.0, 0, 0, 0], (18, 1)))
    b = ensemble.Method(name="b", members=[], reference=np.tile([0.0, 1.0, 0, 0], (18, 1)))
    with pytest.raises(Exception, match="share reference orientations"):
        training.compose("hybrid", [a, b])


def test_contact_members_need_contact_rows():
    features = qf.ClipFeatures(segments=[np.zeros((70, 151))], spans=[np.zeros((70, 2), int)],
                               clip_frames=np.arange(280))
    member = ensemble.Member(group="left_foot.contact", model=None)
    with pytest.raises(Exception, match="foot contact rows"):
        member.inputs(features, 0)


# -------------------------------------------------------------------------------- shipped, real data
@pytest.fixture(scope="module")
def held_out_walk(cmu_dir):
    skeleton, motion = load_trial("02_01")  # a walk of a test subject: never seen in training
    return skeleton, motion


@pytest.mark.parametrize("kind, bone_of", [("frozen_joint", None), ("foot_skating", "contact")])
def test_shipped_dynamics_flag_real_defects_where_they_are(held_out_walk, kind, bone_of):
    skeleton, motion = held_out_walk
    method = scoring.load_method("dynamics")
    natural = scoring.score_motion(method, skeleton, motion)
    assert natural.natural, natural.models
    defect = dfx.make_defect(kind, skeleton, motion, 3, np.random.default_rng(5))
    result = scoring.score_motion(method, skeleton, defect.motion)
    assert not result.natural and result.score < natural.score
    truth = set(defect.truth.bones)
    flagged = {b["bone"] for b in result.flagged_bones}
    assert flagged & (truth | {"lfemur", "ltibia", "lfoot", "rfemur", "rtibia", "rfoot"} if bone_of else truth)
    worst = min(result.models, key=result.models.get)
    if bone_of == "contact":
        assert worst.endswith(".contact")
    else:
        assert worst.split(".")[0] in truth
    # the flagged frames overlap the altered ones
    (a, b), = [(lo, hi) for lo, hi in defect.truth.frames][:1]
    assert any(w["start"] <= b and w["end"] >= a for w in result.windows)


def test_shipped_hybrid_holds_both_parts_and_passes_a_natural_held_out_clip(held_out_walk):
    method = scoring.load_method("hybrid")
    slds, dyn = scoring.load_method("ens-slds"), scoring.load_method("dynamics")
    assert method.groups == slds.groups + dyn.groups + [fgroups.RESAMPLING_GROUP, fgroups.KINK_GROUP]
    assert method.combination == "val-z"
    assert scoring.DEFAULT_METHOD == "hybrid"
    result = scoring.score_motion(method, *held_out_walk)
    assert result.natural and np.isfinite(result.score)


def test_shipped_tibia_members_pass_a_natural_clip_whose_knee_rests_clamped_straight(cmu_dir):
    skeleton, motion = load_trial("49_22")  # a test subject; the solver holds the left knee at exactly 0
    excerpt = motion.take(np.arange(60, 60 + 6 * 120))  # the accuracy suite's clip
    assert np.mean(np.abs(excerpt.channel("ltibia", "rx")) < 1e-6) > 0.05
    for name in ("hybrid", "hybrid120"):
        result = scoring.score_motion(scoring.load_method(name), skeleton, excerpt)
        assert result.natural, (name, result.score, sorted(result.models.items(), key=lambda kv: kv[1])[:3])


# ----------------------------------------------------------------------------- capture rate (120 Hz)
def test_capture_rate_rows_are_the_four_120_hz_quaternions_behind_each_row(held_out_walk):
    skeleton, motion = held_out_walk
    reference = scoring.load_method("hybrid").reference
    f = qf.clip_features(skeleton, motion, reference)
    q = qf.joint_quaternions(skeleton, motion)  # (T, 18, 4) at 120 Hz
    assert len(f.fine) == len(f.segments) and f.fine[0].shape == (len(f.segments[0]), 18, 16)
    fine = np.concatenate(f.fine)
    for k in (0, 7, len(fine) - 1):  # row k is 30 Hz frame k+1: capture frames 4(k+1) .. 4(k+1)+3
        np.testing.assert_array_equal(fine[k].reshape(18, 4, 4), q[4 * (k + 1): 4 * (k + 1) + 4].transpose(1, 0, 2))
    # window statistics of the rows are the joint statistics of the 120 Hz series, windows 4x as long
    j = 5
    from naturalness_addon.models.window_gaussian import window_statistics

    np.testing.assert_array_equal(window_statistics(fine[:, j], [0, 15], 60, "joint_fine"),
                                  dynamics.joint_statistics(q[4:, j], [0, 60], 240, rate=120.0))
    # other rates have no capture-rate rows: 60 Hz and 30 Hz (decimated) and 24 fps (interpolated)
    for step in (2, 4, 5):
        low = motion.take(slice(None, None, step), frame_rate=120.0 / step)
        assert qf.clip_features(skeleton, low, reference).fine == []


def test_capture_rate_members_refuse_clips_at_other_rates_clearly(held_out_walk):
    skeleton, motion = held_out_walk
    method = scoring.load_method("hybrid120")
    assert method.groups == (scoring.load_method("ens-slds").groups + scoring.load_method("dynamics").groups
                             + list(fgroups.FINE_GROUPS) + [fgroups.RESAMPLING_GROUP, fgroups.KINK_GROUP])
    assert method.combination == "val-z"
    result = scoring.score_motion(method, skeleton, motion)
    assert result.natural and len(result.models) == len(method.groups) == 26 + 45 + 19 + 1  # ens-slds, dynamics, 120 Hz, kinks
    low = motion.take(slice(None, None, 4), frame_rate=30.0)
    with pytest.raises(Exception, match=r"expected a clip at 120 Hz \(or a multiple\) .* found one at 30 Hz"):
        scoring.score_motion(method, skeleton, low)


def test_shipped_capture_rate_members_see_jitter_more_sharply_than_the_30_hz_ones(held_out_walk):
    """The reason for them: much of the jitter lives above 15 Hz, beyond what 30 Hz rows hold."""
    skeleton, motion = held_out_walk
    fine, coarse = scoring.load_method("dynamics120"), scoring.load_method("dynamics")
    defect = dfx.make_defect("jitter", skeleton, motion, 1, np.random.default_rng(3))
    joints = [b for b in defect.truth.bones if b + fgroups.FINE_SUFFIX in fgroups.FINE_GROUPS]
    assert joints
    drop = {}
    for name, method in (("fine", fine), ("coarse", coarse)):
        before = scoring.score_motion(method, skeleton, motion).models
        after = scoring.score_motion(method, skeleton, defect.motion).models
        suffix = fgroups.FINE_SUFFIX if name == "fine" else fgroups.DYNAMICS_SUFFIX
        drop[name] = max(before[b + suffix] - after[b + suffix] for b in joints)
    assert drop["fine"] > drop["coarse"] + 2.0, drop  # in each member's own normalised units


def test_only_methods_with_capture_rate_members_compute_the_120_hz_rows(held_out_walk, monkeypatch):
    assert [n for n in ensemble.METHODS if ensemble.uses_capture_rate(n)] == [
        "dynamics120", "retiming120", "kinks120", "hybrid", "hybrid120"]  # the default for its optional checks
    assert scoring.load_method("hybrid").uses_capture_rate and not scoring.load_method("dynamics").uses_capture_rate
    skeleton, motion = held_out_walk
    reference = scoring.load_method("hybrid").reference
    with_rows, without = (qf.clip_features(skeleton, motion, reference, capture_rate=c) for c in (True, False))
    assert with_rows.fine and without.fine == []
    for a, b in zip(with_rows.segments, without.segments):
        np.testing.assert_array_equal(a, b)
    calls = []
    real = qf.capture_rate_rows
    monkeypatch.setattr(qf, "capture_rate_rows", lambda *a: calls.append(1) or real(*a))
    dyn = scoring.score_motion("dynamics", skeleton, motion)
    assert calls == []
    hybrid120 = scoring.score_motion("hybrid120", skeleton, motion)
    assert calls == [1] and dyn.natural and hybrid120.natural


def test_the_default_judges_the_retiming_check_where_a_clip_has_120_hz_rows_and_leaves_it_out_elsewhere(cmu_dir):
    skeleton, motion = load_trial("02_05")  # 15 s of a test subject
    method = scoring.load_method("hybrid")
    member = method.members[method.groups.index(fgroups.RESAMPLING_GROUP)]
    kink = method.members[method.groups.index(fgroups.KINK_GROUP)]
    assert member.optional and kink.optional
    assert not any(m.optional for m in method.members if m is not member and m is not kink)
    slowed = dfx.make_defect("slowed", skeleton, motion, 2, np.random.default_rng(0)).motion
    at_120 = scoring.score_motion(method, skeleton, slowed)
    assert not at_120.natural and min(at_120.models, key=at_120.models.get) == fgroups.RESAMPLING_GROUP
    assert not any("not judged" in n for n in at_120.notes)
    natural = scoring.score_motion(method, skeleton, motion)
    assert natural.natural and natural.models[fgroups.RESAMPLING_GROUP] == pytest.approx(0.0, abs=1e-9)
    # at 30 Hz the check cannot look: it is left out, scored as natural, and the result says so; the other
    # members score exactly as the method without it would
    low = slowed.take(slice(None, None, 4), frame_rate=30.0)
    at_30 = scoring.score_motion(method, skeleton, low)
    assert at_30.models[fgroups.RESAMPLING_GROUP] == 0.0 and at_30.models[fgroups.KINK_GROUP] == 0.0
    assert any("not judged by body.resampling120, body.kinks120: they read" in n and "30 fps" in n for n in at_30.notes)
    without = ensemble.Method(name="hybrid", members=[m for m in method.members if not m.optional],
                              reference=method.reference, threshold=method.threshold,
                              window_threshold=method.window_threshold, combination=method.combination)
    alone = scoring.score_motion(without, skeleton, low)
    assert at_30.score == pytest.approx(alone.score, abs=1e-12)
    for group, z in alone.models.items():
        assert at_30.models[group] == pytest.approx(z, abs=1e-12)
    only = ensemble.Method(name="retiming120", members=[member], reference=method.reference,
                           combination=method.combination)
    with pytest.raises(Exception, match=r"expected a clip at 120 Hz .* 'retiming120', whose members all read"):
        scoring.score_motion(only, skeleton, low)  # nothing left to judge by: an error, not a silent pass


def test_left_and_right_dynamics_members_learn_from_both_sides():
    assert fgroups.mirror_group("lfemur.dynamics") == "rfemur.dynamics"
    assert fgroups.mirror_group("rtibia.dynamics120") == "ltibia.dynamics120"
    assert fgroups.mirror_group("left_foot.contact") == "right_foot.contact"
    assert fgroups.mirror_group("left_arm") == "right_arm"
    assert [fgroups.mirror_group(g) for g in ("lowerback.dynamics", "lowerneck", "head", "full_body", "root")] == [None] * 5
    for name in ("dynamics", "dynamics120"):
        method = scoring.load_method(name)
        assert method.info["mirror_pooled"]
        members = {m.group: m.model for m in method.members}
        for group, model in members.items():
            other = fgroups.mirror_group(group)
            if other and fgroups.is_range(group):  # one range fitted on both sides' hinges
                np.testing.assert_allclose(model.axis_, members[other].axis_, rtol=1e-12)
                assert (model.low_, model.high_) == (members[other].low_, members[other].high_)
            elif other and fgroups.is_twist(group):  # a twist's sign turns with the side: each its own
                assert (model.low_, model.high_) != (members[other].low_, members[other].high_)
            elif other:  # one Gaussian fitted on both sides' windows
                np.testing.assert_allclose(model.mean_, members[other].mean_, rtol=1e-10)
                np.testing.assert_allclose(model.precision_, members[other].precision_, rtol=1e-8)
        suffix = fgroups.FINE_SUFFIX if name == "dynamics120" else fgroups.DYNAMICS_SUFFIX
        assert not np.allclose(members["lowerback" + suffix].mean_, members["upperback" + suffix].mean_)


def test_window_members_score_their_worst_window_or_their_frame_terms_without_a_full_window(held_out_walk):
    skeleton, motion = held_out_walk
    method = scoring.load_method("dynamics")
    f = qf.clip_features(skeleton, motion, method.reference, capture_rate=False)
    raw = method.raw_scores(f)
    length, step = method.window_length, method.window_step
    for i, member in enumerate(method.members):
        assert member.windows_only
        x = member.inputs(f, 0)
        windows = member.model.score_windows(x, length, step)
        assert raw.clip[i] == pytest.approx(min(windows.min(), raw.windows[i].min()), abs=1e-9)
        assert raw.clip[i] == pytest.approx(raw.windows[i].min(), abs=1e-12)
    # the same rows cut into segments shorter than a window: no window to judge, the frame terms stand in
    cut = 40
    pieces = [(a, min(a + cut, f.n_rows)) for a in range(0, f.n_rows, cut)]
    split = qf.ClipFeatures(segments=[f.segments[0][a:b] for a, b in pieces],
                            spans=[f.spans[0][a:b] for a, b in pieces], clip_frames=f.clip_frames,
                            factor=f.factor, contacts=[f.contacts[0][a:b] for a, b in pieces],
                            limb_ends=[f.limb_ends[0][a:b] for a, b in pieces])
    assert len(f.segments) == 1 and all(len(s) < length for s in split.segments)
    raw = method.raw_scores(split)
    assert raw.windows.shape[1] == 0
    usable = [k for k, s in enumerate(split.segments) if len(s) >= max(m.min_frames for m in method.members)]
    for i, member in enumerate(method.members):
        expected = sum(float(member.model.frame_log_likelihood(member.inputs(split, k)).sum()) for k in usable)
        assert raw.clip[i] == pytest.approx(expected / raw.n_rows, rel=1e-9, abs=1e-12)


def test_a_clip_off_the_floor_is_not_judged_by_its_feet_and_the_verdict_says_so(cmu_dir):
    skeleton, motion = load_trial("49_21")  # a test subject: 6 s hanging on ropes, the toes 12 cm or more up
    hanging = motion.take(np.arange(780, 1500))
    reference = scoring.load_method("dynamics").reference
    assert not qf.clip_features(skeleton, hanging, reference, capture_rate=False).on_floor
    result = scoring.score_motion("dynamics", skeleton, hanging)
    # the bottom of a dangling foot's swing was taken for a planted foot sliding at 1 m/s (z about -20)
    assert min(result.models["left_foot.contact"], result.models["right_foot.contact"]) > -1.0
    assert any("foot contacts not judged" in n and "10 cm of the floor" in n for n in result.notes)
    skeleton, walk = load_trial("02_05")
    on_floor = scoring.score_motion("dynamics", skeleton, walk)
    assert qf.clip_features(skeleton, walk, reference, capture_rate=False).on_floor
    assert not any("foot contacts" in n for n in on_floor.notes)
    lifted = walk.copy()  # the same walk 30 cm up: off the floor; nothing but the contacts depends on height
    lifted.channels["root"][:, walk.dofs["root"].index("ty")] += 0.3 / skeleton.units.to_metres
    raised = scoring.score_motion("dynamics", skeleton, lifted)
    assert any("foot contacts not judged" in n for n in raised.notes)
    assert raised.models["ltibia.dynamics"] == pytest.approx(on_floor.models["ltibia.dynamics"])
    assert not any("foot contacts" in n for n in scoring.score_motion("ens-slds", skeleton, lifted).notes)
