"""The range-of-motion check of knees and elbows (``models.range_of_motion``): the range two training
sequences reach, a window's excess beyond it, the file format, and the shipped models on a real walk with a
knee bent backwards."""
from __future__ import annotations

import numpy as np
import pytest

from bench.unseen_kinds import bent_backwards
from naturalness_addon import ensemble, scoring, training
from naturalness_addon.features import groups as fgroups
from naturalness_addon.models import ModelFormatError, ModelInputError, RangeOfMotion, load_model
from naturalness_addon.models.range_of_motion import hinge_angles

from .conftest import load_trial, saved_arrays


def _hinge(degrees, axis=(1.0, 0.0, 0.0)):
    """Quaternions (T, 4) of rotations by ``degrees`` about ``axis``."""
    half = np.radians(np.asarray(degrees, dtype=np.float64)) / 2
    return np.column_stack([np.cos(half), np.sin(half)[:, None] * np.asarray(axis)[None]])


def _bends(n=5, rows=300):
    """Sequences of a knee swinging between 0 and 110 degrees (clamped at straight, as CMU's knees are)."""
    t = np.linspace(0.0, 20.0, rows)
    return [_hinge(np.clip(45.0 + 65.0 * np.sin(t + k), 0.0, None)) for k in range(n)]


def test_the_range_is_what_two_sequences_reach_and_one_glitch_does_not_widen_it():
    sequences = _bends()
    glitchy = _hinge(np.r_[np.full(100, 30.0), np.full(40, -25.0), np.full(100, 30.0)])  # one clip, long
    model = RangeOfMotion().fit(sequences + [glitchy])
    np.testing.assert_allclose(model.axis_, [1.0, 0.0, 0.0], atol=1e-9)
    assert model.low_ == pytest.approx(0.0, abs=1e-6) and model.high_ == pytest.approx(110.0, abs=0.1)
    twice = RangeOfMotion().fit(sequences + [glitchy, glitchy])  # two sequences reach -25: natural
    assert twice.low_ == pytest.approx(-25.0, abs=1e-6)
    np.testing.assert_array_equal(model.score_windows(sequences[0], 60, 15), 0.0)


def test_a_window_scores_its_worst_excess_beyond_the_tolerance_and_a_one_row_pop_is_not_a_reach():
    model = RangeOfMotion().fit(_bends())
    angles = np.full(180, 40.0)
    angles[60:90] = -20.0  # bent 20 degrees backwards for a second
    scores = model.score_windows(_hinge(angles), 60, 60)
    expected = -0.5 * ((20.0 - model.tolerance) / model.scale) ** 2
    assert scores[0] == 0.0 and scores[1] == pytest.approx(expected) and scores[2] == 0.0
    assert expected < -15
    slight = angles.copy()
    slight[60:90] = -model.tolerance + 0.5  # within the tolerance of straight
    np.testing.assert_array_equal(model.score_windows(_hinge(slight), 60, 60), 0.0)
    pop = np.full(180, 40.0)
    pop[100] = -60.0  # one row: the median filter removes it
    np.testing.assert_array_equal(model.score_windows(_hinge(pop), 60, 60), 0.0)
    assert model.min_spread == 1.0


def test_the_hinge_axis_is_found_and_signed_so_that_flexion_is_positive():
    axis = np.array([0.0, -0.6, 0.8])
    model = RangeOfMotion().fit([_hinge(np.linspace(0.0, 90.0, 200), axis) for _ in range(3)])
    np.testing.assert_allclose(model.axis_, axis, atol=1e-9)
    reversed_axis = RangeOfMotion().fit([_hinge(np.linspace(0.0, 90.0, 200), -axis) for _ in range(3)])
    np.testing.assert_allclose(reversed_axis.axis_, -axis, atol=1e-9)
    np.testing.assert_allclose(hinge_angles(_hinge([30.0, -10.0], axis), axis), [30.0, -10.0], atol=1e-9)
    # a rotation off the axis is not judged: the angle about the axis is what counts
    off = _hinge([40.0], (0.0, 1.0, 0.0))
    assert hinge_angles(off, np.array([1.0, 0.0, 0.0]))[0] == pytest.approx(0.0, abs=1e-9)


def test_the_check_round_trips_and_refuses_junk():
    model = RangeOfMotion().fit(_bends())
    arrays = saved_arrays(model)
    again = load_model(arrays)
    bent = _hinge(np.r_[np.full(60, 20.0), np.full(60, -30.0)])
    np.testing.assert_array_equal(again.score_windows(bent, 60, 15), model.score_windows(bent, 60, 15))
    assert (again.low_, again.high_, again.n_sequences_) == (model.low_, model.high_, 5)
    with pytest.raises(ModelFormatError, match="unit vector"):
        load_model(dict(arrays, axis=np.array([2.0, 0.0, 0.0])))
    with pytest.raises(ModelFormatError, match="'low' <= 'high'"):
        load_model(dict(arrays, low=np.array(120.0)))
    with pytest.raises(ModelFormatError, match="support"):
        load_model({k: v for k, v in arrays.items() if k != "support"})
    with pytest.raises(ModelInputError, match="4 columns"):
        RangeOfMotion().fit([np.zeros((60, 3))] * 2)
    with pytest.raises(ModelInputError, match="at least 2 training sequences"):
        RangeOfMotion().fit(_bends(n=1))
    with pytest.raises(ModelInputError, match="tolerance >= 0 and a scale > 0"):
        RangeOfMotion(scale=0.0).fit(_bends())
    with pytest.raises(ModelInputError, match="windows of 60 rows inside the 30 rows"):
        model.window_log_density(_bends(rows=30)[0], [0], 60)


def test_the_range_groups_read_a_hinges_quaternion_and_name_it():
    assert fgroups.RANGE_GROUPS == ("rradius.range", "lradius.range", "rtibia.range", "ltibia.range")
    assert fgroups.width("rtibia.range") == 4 and fgroups.BONES["rtibia.range"] == ("rtibia",)
    assert fgroups.group_level("ltibia.range") == 0 and fgroups.mirror_group("ltibia.range") == "rtibia.range"
    assert set(fgroups.RANGE_GROUPS) <= set(ensemble.METHODS["dynamics"][1])
    assert isinstance(training.make_estimator("window_checks", 1, 0, "rtibia.range"), RangeOfMotion)


def test_shipped_dynamics_pass_a_real_walk_and_flag_its_knee_bent_backwards(cmu_dir):
    skeleton, motion = load_trial("02_01")  # a walk of a test subject
    method = scoring.load_method("dynamics")
    groups = [m.group for m in method.members]
    assert set(fgroups.RANGE_GROUPS) <= set(groups)
    natural = scoring.score_motion(method, skeleton, motion)
    assert all(natural.models[g] == pytest.approx(0.0, abs=1e-9) for g in fgroups.RANGE_GROUPS), natural.models
    rng = np.random.default_rng(0)
    while True:  # a knee, not an elbow
        bent = bent_backwards(motion, 25.0, rng)
        changed = [b for b in ("rtibia", "ltibia") if not np.array_equal(bent.channels[b], motion.channels[b])]
        if changed:
            break
    result = scoring.score_motion(method, skeleton, bent)
    group = changed[0] + ".range"
    assert result.models[group] < method.threshold and not result.natural
    assert min(result.models, key=result.models.get) == group
    assert result.flagged_bones[0]["bone"] == changed[0]
    rows = np.flatnonzero(bent.channels[changed[0]][:, 0] != motion.channels[changed[0]][:, 0])
    first, last = motion.frame_numbers[rows[0]], motion.frame_numbers[rows[-1]]
    assert any(w["start"] <= last and w["end"] >= first and changed[0] in w["bones"] for w in result.windows)


def test_the_verdict_says_which_hinge_went_how_far_and_where(cmu_dir):
    skeleton, motion = load_trial("02_01")
    method = scoring.load_method("hybrid")
    assert not [n for n in scoring.score_motion(method, skeleton, motion).notes if "natural range" in n]
    bent = motion.copy()
    col = motion.dofs["ltibia"].index("rx")
    rows = np.arange(120, 240)
    bent.channels["ltibia"][rows, col] = -30.0  # a second bent 30 degrees backwards
    result = scoring.score_motion(method, skeleton, bent)
    note, = [n for n in result.notes if "natural range" in n]
    assert note.startswith("ltibia goes up to ") and "degrees beyond its natural range" in note
    worst = float(note.split("up to ")[1].split(" ")[0])
    assert abs(worst - (30.0 + method.members[[m.group for m in method.members].index("ltibia.range")].model.low_)) <= 1
    first, last = map(int, note.rsplit("frames ", 1)[1].split("-"))
    frames = motion.frame_numbers[rows]
    assert frames[0] - 4 <= first <= frames[0] + 8 and frames[-1] - 8 <= last <= frames[-1] + 4
    assert not result.natural


def test_a_twist_range_about_a_given_axis_keeps_that_axis_and_catches_a_limb_turned_over():
    from naturalness_addon.models.range_of_motion import TWIST_AXIS, TWIST_SUPPORT

    t = np.linspace(0.0, 20.0, 300)
    # a thigh twisting -30..50 degrees about its own axis while it swings (the swing is not judged)
    sequences = [np.array([_compose(_hinge([a], (0.0, 1.0, 0.0))[0], _hinge([s], (1.0, 0.0, 0.0))[0])
                           for a, s in zip(10.0 + 40.0 * np.sin(t + k), 40.0 * np.sin(2 * t + k))])
                 for k in range(4)]
    model = RangeOfMotion(axis=TWIST_AXIS, support=TWIST_SUPPORT).fit(sequences)
    np.testing.assert_allclose(model.axis_, [0.0, 1.0, 0.0])  # as given, not the data's principal axis
    assert model.low_ == pytest.approx(-30.0, abs=0.5) and model.high_ == pytest.approx(50.0, abs=0.5)
    np.testing.assert_array_equal(model.score_windows(sequences[0], 60, 15), 0.0)
    turned = sequences[0].copy()
    turned[100:130] = np.array([_compose(q, _hinge([180.0], (0.0, 1.0, 0.0))[0]) for q in turned[100:130]])
    scores = model.score_windows(turned, 60, 60)
    assert scores.min() < -50 and scores[0] == 0.0 and scores[-1] == 0.0
    # the learned axis is kept in the file, and a bad one is refused
    again = load_model(saved_arrays(model))
    np.testing.assert_array_equal(again.score_windows(turned, 60, 15), model.score_windows(turned, 60, 15))
    with pytest.raises(ModelInputError, match="axis as a non-zero 3-vector"):
        RangeOfMotion(axis=(0.0, 0.0, 0.0)).fit(sequences)


def _compose(a, b):
    """Quaternion product a * b (w first)."""
    from naturalness_addon.core.rotations import quat_mul

    return quat_mul(np.asarray(a)[None], np.asarray(b)[None])[0]


def test_the_twist_groups_read_a_shoulders_or_hips_quaternion_and_are_not_mirror_pooled():
    assert fgroups.TWIST_GROUPS == ("lhumerus.twist", "rhumerus.twist", "lfemur.twist", "rfemur.twist")
    assert fgroups.width("lfemur.twist") == 4 and fgroups.BONES["lfemur.twist"] == ("lfemur",)
    assert fgroups.group_level("rhumerus.twist") == 0
    assert set(fgroups.TWIST_GROUPS) <= set(ensemble.METHODS["dynamics"][1])
    estimator = training.make_estimator("window_checks", 1, 0, "lfemur.twist")
    assert isinstance(estimator, RangeOfMotion) and estimator.axis == (0.0, 1.0, 0.0) and estimator.support == 3
    assert training.make_estimator("window_checks", 1, 0, "ltibia.range").axis is None


def test_shipped_dynamics_flag_a_femur_turned_over_and_say_so(cmu_dir):
    skeleton, motion = load_trial("02_01")  # a walk of a test subject
    method = scoring.load_method("hybrid")
    natural = scoring.score_motion(method, skeleton, motion)
    assert all(natural.models[g] == pytest.approx(0.0, abs=1e-9) for g in fgroups.TWIST_GROUPS), natural.models
    assert not [n for n in natural.notes if "twists up to" in n]
    flipped = motion.copy()
    # the left femur: the right one's range is wide (subject 05's flips), a flip lands inside it more often
    col = motion.dofs["lfemur"].index("ry")
    rows = np.arange(150, 270)  # a second with the thigh turned over
    flipped.channels["lfemur"][rows, col] += 180.0
    result = scoring.score_motion(method, skeleton, flipped)
    assert result.models["lfemur.twist"] < method.threshold and not result.natural
    note, = [n for n in result.notes if "twists up to" in n]
    assert note.startswith("lfemur twists up to ") and "a limb turned over" in note
    first, last = map(int, note.rsplit("frames ", 1)[1].split("-"))
    frames = motion.frame_numbers[rows]
    assert frames[0] - 4 <= first <= frames[0] + 8 and frames[-1] - 8 <= last <= frames[-1] + 4
    # the turned second is a segment of its own, too short for a window: its frames are a flagged range still
    assert [(w["start"], w["end"], w["bones"]) for w in result.windows if "lfemur" in w["bones"]] == \
        [(first, last, ["lfemur"])]


def test_a_range_member_judges_segments_too_short_for_a_window():
    """A limb turned over for a second is cut from the rest of the clip where its quaternion jumps: a
    segment shorter than a window, which the window members never see. The range check's clip score is its
    worst row's, that segment's included."""
    from naturalness_addon.features.quaternion_features import ClipFeatures

    model = RangeOfMotion(axis=(0.0, 1.0, 0.0), support=1, window_length=60, window_step=15).fit(
        [_hinge(np.linspace(-30.0, 50.0, 200), (0.0, 1.0, 0.0))])
    member = ensemble.Member(group="lfemur.twist", model=model)
    member.clip_mean = member.window_mean = member.val_clip_mean = 0.0
    member.clip_std = member.window_std = member.val_clip_std = 1.0
    method = ensemble.Method(name="twist", members=[member], reference=np.tile([1.0, 0, 0, 0], (18, 1)),
                             window_length=60, window_step=15)
    column = fgroups.COLUMNS["lfemur.twist"][0]

    def rows(degrees):
        x = np.zeros((len(degrees), 151))
        x[:, column:column + 4] = _hinge(degrees, (0.0, 1.0, 0.0))
        return x

    long, turned = rows(np.full(90, 10.0)), rows(np.full(30, 10.0 + 180.0))  # 1 s turned over
    spans = [np.stack([np.arange(1, 91)] * 2, 1), np.stack([np.arange(91, 121)] * 2, 1)]
    features = ClipFeatures(segments=[long, turned], spans=spans, clip_frames=np.arange(1, 121))
    raw = method.raw_scores(features)
    assert raw.windows.shape[1] == 3 and np.all(raw.windows == 0.0)  # the full windows lie in the long segment
    expected = -0.5 * ((min(190.0 - 50.0, 30.0 + 170.0) - model.tolerance) / model.scale) ** 2
    assert raw.clip[0] == pytest.approx(expected)
    alone = method.raw_scores(ClipFeatures(segments=[long], spans=spans[:1], clip_frames=np.arange(1, 91)))
    assert alone.clip[0] == 0.0


def test_a_femur_turned_over_for_a_tenth_of_a_second_is_flagged_at_its_frames(cmu_dir):
    method = scoring.load_method("hybrid")
    for trial, starts in (("02_01", (150,)), ("02_05", (600, 1200))):  # 02_01 has no segment left for a window
        skeleton, motion = load_trial(trial)
        flipped = motion.copy()
        col = motion.dofs["lfemur"].index("ry")
        for a in starts:
            flipped.channels["lfemur"][a:a + 12, col] += 180.0  # 0.1 s at 120 Hz: three 30 Hz rows
        result = scoring.score_motion(method, skeleton, flipped)
        assert not result.natural and result.models["lfemur.twist"] < method.threshold
        ranges = [(w["start"], w["end"]) for w in result.windows if "lfemur" in w["bones"]]
        assert len(ranges) == len(starts) and len([n for n in result.notes if "lfemur twists" in n]) == len(starts)
        for (first, last), a in zip(ranges, starts):
            frames = motion.frame_numbers[[a, a + 11]]
            assert frames[0] - 4 <= first <= frames[0] + 4 and frames[1] - 4 <= last <= frames[1] + 4


def test_a_range_whose_worst_member_is_a_range_check_becomes_its_frames():
    from types import SimpleNamespace

    twist = SimpleNamespace(group="lfemur.twist")
    spans = np.array([[1, 240], [61, 300], [121, 360]])
    z = np.array([[-50.0, -60.0, -1.0],   # lfemur.twist
                  [-12.0, -20.0, -1.0]])  # lfemur.dynamics
    windows = [{"start": 100, "end": 240, "score": -60.0, "bones": ["lfemur"]}]
    narrowed = scoring._narrowed_to_range_findings(windows, [(twist, 95.0, 150, 162)], ["lfemur.twist", "lfemur.dynamics"],
                                                   z, spans)
    assert narrowed == [{"start": 150, "end": 162, "score": -60.0, "bones": ["lfemur"], "member": "lfemur.twist"}]
    z[1, 1] = -80.0  # the texture member fails worse: the range stays (the twist is not all that is wrong)
    kept = scoring._narrowed_to_range_findings(windows, [(twist, 95.0, 150, 162)], ["lfemur.twist", "lfemur.dynamics"],
                                               z, spans)
    assert kept == windows
    z[1, 1] = -20.0
    twice = scoring._narrowed_to_range_findings(windows + [{"start": 241, "end": 300, "score": -50.0, "bones": ["lfemur"]}],
                                                [(twist, 95.0, 150, 162)], ["lfemur.twist", "lfemur.dynamics"], z, spans)
    assert twice == narrowed  # both ranges' windows name the same run: it is reported once
