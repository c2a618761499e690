"""Symmetry members: a limb that copies its mirror image (a mirror-pose or copy-paste edit) moves at exactly
the other side's speed, which captured motion never does; the statistic, the dead-zone Gaussian over it,
its file format, the ensemble's normalisation of a check natural motion never fails, and the shipped
models on a real mirrored edit."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon import ensemble, scoring
from naturalness_addon.core import rotations as rot
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.features import dynamics
from naturalness_addon.features import groups as fgroups
from naturalness_addon.models import ModelFormatError, ModelInputError, WindowGaussian, load_model
from naturalness_addon.models.window_gaussian import window_statistics

from .conftest import load_trial, saved_arrays

MIRROR = np.array([-1.0, 1.0, 1.0])  # a rotation vector mirrored across the x = 0 plane (up to its axis flip)


def _sides(rng, n=180, shared=0.05, own=0.01):
    """Two joints' quaternions: a shared random motion plus independent noise on each side."""
    motion = np.cumsum(rng.normal(scale=shared, size=(n, 3)), axis=0)
    right = rot.expmap_to_quat(motion + np.cumsum(rng.normal(scale=own, size=(n, 3)), axis=0))
    left = rot.expmap_to_quat(MIRROR * motion + np.cumsum(rng.normal(scale=own, size=(n, 3)), axis=0))
    return right, left


def test_an_exact_mirror_copy_sinks_to_the_floor_and_captured_sides_do_not():
    rng = np.random.default_rng(3)
    right, left = _sides(rng)
    copy = rot.expmap_to_quat(MIRROR * rot.quat_to_expmap(right))
    starts = [0, 60, 119]
    independent = dynamics.symmetry_statistics(right, left, starts, 60)[:, 0]
    copied = dynamics.symmetry_statistics(right, copy, starts, 60)[:, 0]
    np.testing.assert_allclose(copied, np.log(dynamics.SYMMETRY_FLOOR), atol=1e-3)
    assert np.all(independent > np.log(1e-3))  # some percent apart: orders of magnitude above a copy
    # the statistic is the percentile of |log speed ratio| over the frames where both move
    w_r = np.linalg.norm(dynamics.angular_velocity(right, 30.0), axis=-1)[:59]
    w_l = np.linalg.norm(dynamics.angular_velocity(left, 30.0), axis=-1)[:59]
    ratio = np.abs(np.log(w_r) - np.log(w_l))[(w_r > dynamics.MOVING_RAD_S) & (w_l > dynamics.MOVING_RAD_S)]
    expected = np.log(np.percentile(ratio, dynamics.SYMMETRY_PERCENTILE) + dynamics.SYMMETRY_FLOOR)
    assert independent[0] == pytest.approx(expected, rel=1e-12)


def test_sides_at_rest_are_not_judged_and_mismatched_input_is_refused():
    still = np.tile([1.0, 0.0, 0.0, 0.0], (90, 1))
    assert np.isnan(dynamics.symmetry_statistics(still, still, [0], 60)[0, 0])  # both rest: equal, natural
    with pytest.raises(dynamics.DynamicsError, match="same shape"):
        dynamics.symmetry_statistics(still, still[:80], [0], 60)


@pytest.fixture(scope="module")
def symmetry_model():
    rng = np.random.default_rng(4)
    train = [np.concatenate(_sides(rng, n=240), axis=1) for _ in range(10)]
    return WindowGaussian(statistic="symmetry", window_length=60, window_step=15,
                          dead_zone=dynamics.SYMMETRY_DEAD_ZONE).fit(train), rng


def test_the_dead_zone_passes_every_captured_window_alike_and_fails_a_copy(symmetry_model):
    model, rng = symmetry_model
    right, left = _sides(rng)
    natural = model.score_windows(np.concatenate([right, left], axis=1), 60, 15)
    copy = rot.expmap_to_quat(MIRROR * rot.quat_to_expmap(right))
    copied = model.score_windows(np.concatenate([right, copy], axis=1), 60, 15)
    best = 0.5 * (np.linalg.slogdet(model.precision_)[1] - np.log(2 * np.pi))  # the density's peak
    np.testing.assert_allclose(natural, best, rtol=1e-12)
    assert np.all(copied < best - 50)
    assert model.min_spread == 1.0 and WindowGaussian(statistic="contact").min_spread == 0.0


def test_beyond_the_dead_zone_a_window_scores_its_density_relative_to_the_edge_and_older_files_shift(symmetry_model):
    model, rng = symmetry_model
    right, left = _sides(rng)
    copy = rot.expmap_to_quat(MIRROR * rot.quat_to_expmap(right))
    x = np.concatenate([right, copy], axis=1)
    stats = window_statistics(x, [0, 15, 30], 60, "symmetry")
    z = (model.mean_[0] - stats[:, 0]) * np.sqrt(model.precision_[0, 0])  # one-sided: below the mean counts
    assert np.all(z > model.dead_zone)
    best = 0.5 * (np.linalg.slogdet(model.precision_)[1] - np.log(2 * np.pi))
    edge = model.score_windows(x, 60, 15)[:3]
    np.testing.assert_allclose(edge, best - 0.5 * (z ** 2 - model.dead_zone ** 2), rtol=1e-10)
    arrays = saved_arrays(model)
    assert str(arrays["dead_zone_rule"]) == "edge" and load_model(arrays).dead_zone_rule == "edge"
    older = load_model({k: v for k, v in arrays.items() if k != "dead_zone_rule"})  # written before the rule
    assert older.dead_zone_rule == "shift"
    np.testing.assert_allclose(older.score_windows(x, 60, 15)[:3], best - 0.5 * (z - model.dead_zone) ** 2, rtol=1e-10)
    assert np.all(edge < older.score_windows(x, 60, 15)[:3])  # a failure counts with its full improbability
    with pytest.raises(ModelFormatError, match="dead_zone_rule"):
        load_model(dict(arrays, dead_zone_rule=np.array("widen")))


def test_a_dead_zone_is_for_one_sided_statistics_only():
    with pytest.raises(ModelInputError, match="one-sided"):
        WindowGaussian(statistic="joint", dead_zone=2.0).fit([np.zeros((60, 8))])
    with pytest.raises(ModelInputError, match="dead zone >= 0"):
        WindowGaussian(statistic="symmetry", dead_zone=-1.0).fit([np.zeros((60, 8))])


def test_the_dead_zone_round_trips_and_older_files_have_none(symmetry_model):
    model, rng = symmetry_model
    arrays = saved_arrays(model)
    again = load_model(arrays)
    assert again.dead_zone == model.dead_zone and again.statistic == "symmetry"
    x = np.concatenate(_sides(rng), axis=1)
    np.testing.assert_array_equal(again.score_windows(x, 60, 15), model.score_windows(x, 60, 15))
    older = {k: v for k, v in arrays.items() if k != "dead_zone"}
    assert load_model(older).dead_zone == 0.0
    with pytest.raises(ModelFormatError, match="dead_zone"):
        load_model(dict(arrays, dead_zone=np.array(-3.0)))
    joint = saved_arrays(WindowGaussian(statistic="joint").fit(
        [np.concatenate([rot.expmap_to_quat(np.cumsum(rng.normal(scale=0.03, size=(200, 3)), axis=0)),
                         np.zeros((200, 4))], axis=1) for _ in range(4)]))
    with pytest.raises(ModelFormatError, match="two-sided"):
        load_model(dict(joint, dead_zone=np.array(2.0)))


def test_a_member_that_natural_motion_never_fails_is_normalised_in_its_own_units(symmetry_model):
    model, _ = symmetry_model
    member = ensemble.Member(group="humerus.symmetry", model=model)
    assert member.spread([-1.0] * 20) == (-1.0, 1.0)  # all alike: unit spread, not a division by ~0
    plain = ensemble.Member(group="lwrist.dynamics", model=WindowGaussian(statistic="joint"))
    mean, std = plain.spread([-1.0] * 20)
    assert std < 1e-6


def test_symmetry_groups_pair_a_joint_with_its_mirror_image():
    assert fgroups.SYMMETRY_PAIRS["humerus.symmetry"] == ("rhumerus", "lhumerus")
    assert fgroups.BONES["femur.symmetry"] == ("rfemur", "lfemur") and fgroups.group_level("tibia.symmetry") == 0
    assert fgroups.width("foot.symmetry") == 8 and fgroups.mirror_group("radius.symmetry") is None
    kind, groups = ensemble.METHODS["dynamics"]
    assert set(fgroups.SYMMETRY_GROUPS) <= set(groups) and len(fgroups.SYMMETRY_GROUPS) == 6


def test_shipped_dynamics_pass_a_natural_clip_and_flag_its_mirrored_limb_on_its_frames(cmu_dir):
    skeleton, motion = load_trial("02_06")  # bend over, scoop up, lift an arm: a test subject, never trained on
    method = scoring.load_method("dynamics")
    natural = scoring.score_motion(method, skeleton, motion)
    symmetry = {g: s for g, s in natural.models.items() if g.endswith(".symmetry")}
    assert len(symmetry) == 6 and min(symmetry.values()) > method.threshold, symmetry
    defect = dfx.make_defect("mirrored_phase", skeleton, motion, 2, np.random.default_rng(7))
    result = scoring.score_motion(method, skeleton, defect.motion)
    worst = min(result.models, key=result.models.get)
    assert not result.natural and worst.endswith(".symmetry"), result.models
    assert set(fgroups.BONES[worst]) & set(defect.truth.bones)
    (first, last), = defect.truth.frames
    assert any(w["start"] <= last and w["end"] >= first for w in result.windows), result.windows
