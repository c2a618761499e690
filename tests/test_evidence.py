"""Why a range is flagged (naturalness_addon/evidence.py): each flagged range names the member whose evidence
it rests on, in words an animator reads, and the CLI's JSON and the accuracy report carry it."""
import json

import numpy as np
import pytest

from naturalness_addon import evidence, scoring
from naturalness_addon.evaluation import benchmark
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.features import groups as fgroups

from .conftest import REPO, load_trial


@pytest.fixture(scope="module")
def hybrid():
    return scoring.load_method("hybrid", REPO / "models")


@pytest.mark.parametrize("name", ["hybrid", "hybrid120", "ens-slds", "naive_bayes"])
def test_every_shipped_member_says_what_it_found_in_its_own_words(name):
    groups = scoring.load_method(name, REPO / "models").groups
    phrases = [evidence.what_fails(g) for g in groups]
    assert len(set(phrases)) == len(groups), "two members would read the same"
    for group, phrase in zip(groups, phrases):
        assert phrase and "." not in phrase and "_" not in phrase.replace(group.partition(".")[0], "")
        joint = group.partition(".")[0]
        if joint in fgroups.BONES and len(fgroups.BONES[joint]) == 1:  # a joint's member names its joint
            assert joint in phrase, (group, phrase)


@pytest.mark.parametrize("group, phrase", [
    ("right_foot.contact", "right foot slides while planted"), ("rtibia.dynamics", "rtibia texture for its speed"),
    ("rhumerus.dynamics120", "rhumerus texture at 120 Hz"), ("lfemur.twist", "lfemur turned over"),
    ("ltibia.range", "ltibia beyond its range"), ("femur.symmetry", "left and right femur copy each other"),
    ("left_arm.oscillation", "left arm oscillates"), ("right_leg.roughness", "right leg too rough for its speed"),
    ("body.flight", "a flight that defies gravity"),
    ("body.resampling120", "traces of a retiming"), ("thorax", "thorax pose"), ("right_leg", "right leg pose"),
    ("full_body", "whole-body pose"), (evidence.JUMP, "a jump")])
def test_what_each_kind_of_member_found(group, phrase):
    assert evidence.what_fails(group) == phrase


def test_the_worst_member_is_taken_over_the_windows_behind_the_range_only():
    groups = ["thorax", "rtibia.dynamics", "right_foot.contact"]
    spans = np.array([[1, 60], [16, 75], [31, 90], [200, 259]])
    z = np.array([[-1.0, -2.0, -1.0, -50.0],   # thorax: worst of all, but in a window far from the range
                  [-3.0, -9.0, -4.0, 0.0],
                  [-8.0, -1.0, -2.0, 0.0]])
    assert evidence.worst_member({"start": 20, "end": 70}, groups, z, spans) == "rtibia.dynamics"
    assert evidence.worst_member({"start": 1, "end": 10}, groups, z, spans) == "right_foot.contact"
    assert evidence.worst_member({"start": 210, "end": 220}, groups, z, spans) == "thorax"
    assert evidence.worst_member({"start": 120, "end": 150}, groups, z, spans) is None
    out = evidence.explained([{"start": 20, "end": 70}, {"start": 1, "end": 4, "member": evidence.JUMP},
                              {"start": 120, "end": 150}], groups, z, spans)
    assert [(w["member"], w["why"]) for w in out] == [("rtibia.dynamics", "rtibia texture for its speed"),
                                                      (evidence.JUMP, "a jump"), (None, "")]


def test_a_pop_rests_on_a_jump_and_a_skating_foot_on_its_contact(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    popped = motion.copy()
    popped.channels["rhumerus"][200:204, popped.rotation_columns("rhumerus")[0]] += 30.0
    result = scoring.score_motion(hybrid, skeleton, popped)
    assert [(w["start"], w["end"], w["member"], w["why"]) for w in result.windows] == \
        [(201, 204, evidence.JUMP, "a jump")]
    # one 30 degree pop on an arm does not fail a walk, but its frames are worth a look
    assert result.natural and result.frames_text() == "worth a look, the clip passes: 201-204 (a jump)"
    skating = dfx.make_defect("foot_skating", skeleton, motion, 3, np.random.default_rng(5))
    result = scoring.score_motion(hybrid, skeleton, skating.motion)
    (a, b), = skating.truth.frames[:1]
    over = [w for w in result.windows if w["start"] <= b and w["end"] >= a]
    assert over and all(w["member"] in result.models and w["why"] == evidence.what_fails(w["member"]) for w in over)
    assert any(fgroups.is_contact(w["member"]) for w in over), [w["member"] for w in over]
    # every range's member flags a window there: its window score lies below the window threshold
    for w in over:
        inside = (result.window_spans[:, 0] <= w["end"]) & (result.window_spans[:, 1] >= w["start"])
        assert result.window_scores[w["member"]][inside].min() < result.window_threshold
    record = json.loads(json.dumps(result.to_json()))
    assert [(w["member"], w["why"]) for w in record["windows"]] == [(w["member"], w["why"]) for w in result.windows]


def test_a_natural_clip_with_a_flagged_range_says_the_clip_passes(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    result = scoring.score_motion(hybrid, skeleton, motion)
    assert result.natural and result.frames_text() == "-"
    result.windows = evidence.explained([{"start": 30, "end": 90, "score": -10.0, "bones": ["rtibia"]}],
                                        list(result.window_scores),
                                        np.stack(list(result.window_scores.values())), result.window_spans)
    text = result.frames_text()
    assert text.startswith("worth a look, the clip passes: 30-90 (") and text.endswith(")")


def test_the_accuracy_report_says_what_natural_frames_flagged_rest_on():
    truth = {"localised_bones": False, "localised_frames": False, "bones": [], "frames": []}
    entries = {i: {"natural": True, "kind": "natural", "truth": truth, "frames": 100} for i in "ab"}
    windows = [{"start": 1, "end": 10, "member": "right_foot.contact"}, {"start": 5, "end": 24, "member": "thorax"},
               {"start": 41, "end": 50, "member": "right_foot.contact"}]
    record = lambda i, w: {"id": i, "score": 0.0, "threshold": -6.0, "windows": w,  # noqa: E731
                           "flagged_bones": [], "score_without_jumps": None}
    loc = benchmark._localisation([record("a", windows), record("b", [{"start": 1, "end": 5}])], entries)
    assert loc["natural_frames_flagged"] == pytest.approx((34 + 5) / 200)
    assert loc["natural_frames_flagged_by_member"] == pytest.approx(
        {"right_foot.contact": 20 / 200, "thorax": 20 / 200, "?": 5 / 200})
    assert list(loc["natural_frames_flagged_by_member"])[-1] == "?"
