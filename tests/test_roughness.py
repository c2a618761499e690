"""A limb's roughness for its speed (features.roughness, WindowGaussian "roughness", the dynamics members)."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon import scoring
from naturalness_addon.core import kinematics
from naturalness_addon.core.cmu import LIMBS
from naturalness_addon.core.errors import NaturalnessError
from naturalness_addon.features import groups as fgroups
from naturalness_addon.features import quaternion_features as qf
from naturalness_addon.features import roughness
from naturalness_addon.features.dynamics import DynamicsError
from naturalness_addon.models import ModelInputError, load_model
from naturalness_addon.models.window_gaussian import WindowGaussian

from .conftest import load_trial, saved_arrays

RATE = 30.0


def test_limb_ends_are_in_the_pelvis_frame_so_turning_and_travelling_do_not_move_them():
    skeleton, motion = load_trial("02_01")
    motion = motion.take(np.arange(0, 240, 4), frame_rate=30.0)
    moved = motion.take(np.arange(motion.n_frames))
    n = moved.n_frames
    dofs = moved.dofs["root"]
    for dof, value in (("tx", np.linspace(0, 300, n)), ("tz", np.linspace(0, -120, n)),
                       ("ry", np.linspace(0, 270, n))):  # walk off and turn about the vertical, in file units
        moved.channels["root"][:, dofs.index(dof)] += value
    rows = roughness.limb_end_rows(kinematics.forward_kinematics(skeleton, motion, units="m"))
    again = roughness.limb_end_rows(kinematics.forward_kinematics(skeleton, moved, units="m"))
    assert rows.shape == (n, 4 * roughness.COLUMNS_PER_LIMB)
    # the limbs hang from the pelvis: however it turns or travels, their ends in its own frame stay put
    np.testing.assert_allclose(again, rows, atol=1e-9)
    # and they are where forward kinematics puts the segments: the left wrist's end, the third of left_arm's
    fk = kinematics.forward_kinematics(skeleton, motion, units="m")
    wrist = fk.ends[:, fk.index(LIMBS["left_arm"][2])] - fk.ends[:, 0]
    local = np.einsum("fji,fj->fi", fk.rotations[:, 0], wrist)
    column = list(roughness.ROUGHNESS_LIMBS).index("left_arm") * 9 + 6
    np.testing.assert_allclose(rows[:, column: column + 3], local, atol=1e-12)
    assert np.allclose(np.linalg.norm(local, axis=1), np.linalg.norm(wrist, axis=1))


def test_statistics_are_the_speed_and_acceleration_logs_computed_directly():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(0, 0.01, (90, 9)), axis=0)
    got = roughness.roughness_statistics(x, [0, 15, 30], 60)
    for w, s in enumerate((0, 15, 30)):
        seg = x[s: s + 60]
        v = (seg[1:] - seg[:-1]) * RATE
        a = (v[1:] - v[:-1]) * RATE
        speed = np.mean(np.log(np.sqrt((v ** 2).sum(axis=1)) + 0.01))
        acc = np.log((a ** 2).sum(axis=1) + 1e-3)
        np.testing.assert_allclose(got[w], [speed, acc.mean(), np.percentile(acc, 95)], rtol=1e-12)
    line = np.outer(np.arange(60), np.ones(9)) * 0.01  # a steady glide: no acceleration at all
    steady = roughness.roughness_statistics(line, [0], 60)[0]
    assert steady[1] == pytest.approx(np.log(1e-3)) and steady[2] == pytest.approx(np.log(1e-3), abs=1e-9)
    assert steady[0] == pytest.approx(np.log(0.01 * RATE * 3 + 0.01))


@pytest.mark.parametrize("rows, starts, length, expected", [
    (np.zeros((60, 6)), [0], 60, r"\(rows, 9\).*found shape \(60, 6\)"),
    (np.zeros((60, 9)), [10], 60, "inside the 60 rows"),
    (np.zeros((60, 9)), [0], 2, "at least 3 rows"),
])
def test_bad_rows_are_refused_with_what_was_expected(rows, starts, length, expected):
    with pytest.raises(DynamicsError, match=expected):
        roughness.roughness_statistics(rows, starts, length)


def _limbs(rng, n_clips=12, rows=240):
    """Smooth limb rows (a few slow sinusoids per coordinate, 1 mm of capture noise) whose roughness rises
    with their speed, as natural limbs' does."""
    t = np.arange(rows)[:, None] / RATE
    out = []
    for _ in range(n_clips):
        scale = rng.uniform(0.1, 1.0)
        x = np.zeros((rows, 9))
        for _ in range(3):
            x += (scale * rng.uniform(0.02, 0.3, 9) * np.sin(2 * np.pi * rng.uniform(0.3, 2.0, 9) * t
                                                                 + rng.uniform(0, 2 * np.pi, 9)))
        out.append(x + rng.normal(0, 0.001, x.shape))
    return out


def test_the_model_is_the_gaussian_conditioned_on_the_speed_counted_one_sided():
    rng = np.random.default_rng(3)
    train = _limbs(rng)
    model = WindowGaussian(statistic="roughness", given=(0,), given_squared=True).fit(train)
    back = load_model(saved_arrays(model))
    assert back.statistic == "roughness" and back.given == (0,) and back.given_squared
    x = _limbs(rng, 1)[0]
    np.testing.assert_allclose(back.score_windows(x, 60, 15), model.score_windows(x, 60, 15))
    # the textbook conditional Gaussian of the two acceleration statistics given (speed, speed^2)
    starts = np.arange(0, len(x) - 60 + 1, 15)
    s = roughness.roughness_statistics(x, starts, 60)
    s = np.c_[s, s[:, 0] ** 2]  # columns: speed, acc mean, acc p95, speed^2
    cov = np.linalg.inv(model.precision_)
    o, g = [1, 2], [0, 3]
    gain = cov[np.ix_(o, g)] @ np.linalg.inv(cov[np.ix_(g, g)])
    expected_mean = model.mean_[o] + (s[:, g] - model.mean_[g]) @ gain.T
    conditional = cov[np.ix_(o, o)] - gain @ cov[np.ix_(g, o)]
    excess = np.maximum(s[:, o] - expected_mean, 0.0)  # smoother than expected is no defect
    want = (-0.5 * np.einsum("wi,ij,wj->w", excess, np.linalg.inv(conditional), excess)
            - 0.5 * np.linalg.slogdet(2 * np.pi * conditional)[1])
    np.testing.assert_allclose(model.window_log_density(x, starts, 60), want, rtol=1e-9, atol=1e-9)
    # a limb gliding at the same speed without accelerating scores the best any window can; shaken, worse
    best = -0.5 * np.linalg.slogdet(2 * np.pi * conditional)[1]
    step = np.exp(s[:, 0].mean()) / RATE / 3
    glide = np.outer(np.arange(len(x)), np.ones(9)) * step
    assert np.allclose(model.window_log_density(glide, starts, 60), best)
    shaken = x + rng.normal(0, 0.02, x.shape)
    assert np.all(model.window_log_density(shaken, starts, 60) < model.window_log_density(x, starts, 60) - 5)


def test_only_roughness_among_the_one_sided_statistics_may_be_judged_given_its_speed():
    with pytest.raises(ModelInputError, match="two-sided statistic or one of roughness"):
        WindowGaussian(statistic="contact", given=(0,)).fit([np.zeros((100, 2))])


def test_the_groups_are_four_limbs_mirrored_with_their_bones_and_rows():
    assert fgroups.ROUGHNESS_GROUPS == ("left_arm.roughness", "right_arm.roughness", "left_leg.roughness",
                                        "right_leg.roughness")
    assert fgroups.mirror_group("left_arm.roughness") == "right_arm.roughness"
    assert fgroups.mirror_group("right_leg.roughness") == "left_leg.roughness"
    assert fgroups.BONES["left_leg.roughness"] == LIMBS["left_leg"]
    assert fgroups.group_level("right_arm.roughness") == 1 and fgroups.width("right_arm.roughness") == 9
    assert fgroups.ROUGHNESS_COLUMNS["right_arm.roughness"] == tuple(range(9, 18))


def test_clip_features_carry_the_limb_ends_segment_by_segment():
    skeleton, motion = load_trial("02_01")
    method = scoring.load_method("hybrid")
    features = qf.clip_features(skeleton, motion.take(np.arange(0, 340)), method.reference, capture_rate=False)
    assert [len(e) for e in features.limb_ends] == [len(s) for s in features.segments]
    member = next(m for m in scoring.load_method("dynamics").members if m.group == "left_arm.roughness")
    assert member.inputs(features, 0).shape == (len(features.segments[0]), 9)
    features.limb_ends = []
    with pytest.raises(NaturalnessError, match="needs the clip's limb-end rows"):
        member.inputs(features, 0)


def test_shipped_dynamics_find_noise_shaken_into_one_arm_on_that_arm():
    skeleton, motion = load_trial("02_05")  # a walk of a test subject: never seen in training
    motion = motion.take(np.arange(0, 6 * 120))
    method = scoring.load_method("dynamics")
    groups = [m.group for m in method.members if fgroups.is_roughness(m.group)]
    assert groups == list(fgroups.ROUGHNESS_GROUPS)
    clean = scoring.score_motion(method, skeleton, motion)
    assert min(clean.models[g] for g in groups) > method.threshold
    shaken = motion.take(np.arange(motion.n_frames))
    rng = np.random.default_rng(1)
    for bone in ("rhumerus", "rradius"):  # 3 degrees of tremor on the right arm's shoulder and elbow
        shaken.channels[bone] += rng.normal(0, 3.0, shaken.channels[bone].shape)
    bad = scoring.score_motion(method, skeleton, shaken)
    # the shaken arm's roughness is what falls most, of every member's, and by more than two deviations
    assert min(bad.models, key=bad.models.get) == "right_arm.roughness"
    assert bad.models["right_arm.roughness"] < clean.models["right_arm.roughness"] - 2.5
    assert bad.models["left_leg.roughness"] == clean.models["left_leg.roughness"]  # the arm is not the leg


def test_a_jumps_repair_interpolates_the_limb_ends_over_its_rows_and_nowhere_else():
    from naturalness_addon import pinpoint

    skeleton, motion = load_trial("02_01")
    features = qf.clip_features(skeleton, motion.take(np.arange(0, 340)), scoring.load_method("hybrid").reference,
                                capture_rate=False)
    repaired = pinpoint.repaired_features(features, [("lradius", 0, 40, 41)])
    before, after = features.limb_ends[0], repaired.limb_ends[0]
    assert after.shape == before.shape and after is not before
    np.testing.assert_allclose(after[40], before[39] + (before[42] - before[39]) / 3)
    np.testing.assert_allclose(after[41], before[39] + 2 * (before[42] - before[39]) / 3)
    untouched = np.r_[0:40, 42:len(before)]
    np.testing.assert_array_equal(after[untouched], before[untouched])
    assert np.array_equal(features.limb_ends[0], before)  # the clip's own features are not changed


def test_roughness_members_keep_their_training_statistics_where_others_take_the_validation_clips():
    import copy

    method = copy.deepcopy(scoring.load_method("dynamics"))
    raws = []
    for trial, frames in (("02_01", 340), ("02_05", 720), ("14_02", 720)):
        skeleton, motion = load_trial(trial)
        raws.append(method.raw_scores(qf.clip_features(skeleton, motion.take(np.arange(0, frames)), method.reference,
                                                       capture_rate=False)))
    method.set_selfref_statistics(raws)
    for i, member in enumerate(method.members):
        if fgroups.is_roughness(member.group):
            assert member.judged_on_training_spread
            assert (member.val_clip_mean, member.val_clip_std) == (member.clip_mean, member.clip_std)
        else:
            assert not member.judged_on_training_spread
            assert (member.val_clip_mean, member.val_clip_std) == member.spread([r.clip[i] for r in raws])
    shipped = scoring.load_method("hybrid")
    rough = [m for m in shipped.members if fgroups.is_roughness(m.group)]
    assert len(rough) == 4 and all((m.val_clip_mean, m.val_clip_std) == (m.clip_mean, m.clip_std) for m in rough)


def test_a_bigger_or_smaller_body_is_judged_alike_since_roughness_is_judged_given_speed():
    import dataclasses

    skeleton, motion = load_trial("02_05")  # mapped rigs come in every size: 0.6 to 1.6 times a CMU subject
    motion = motion.take(np.arange(0, 1440))
    method = scoring.load_method("dynamics")
    z = {}
    for factor in (0.6, 1.0, 1.6):
        units = dataclasses.replace(skeleton.units, length=skeleton.units.length / factor)
        models = scoring.score_motion(method, dataclasses.replace(skeleton, units=units), motion).models
        z[factor] = np.array([models[g] for g in fgroups.ROUGHNESS_GROUPS])
    assert np.abs(z[0.6] - z[1.0]).max() < 1.0 and np.abs(z[1.6] - z[1.0]).max() < 1.0
    assert min(z[0.6].min(), z[1.6].min()) > method.threshold
