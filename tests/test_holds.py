"""Joints held exactly still (a frozen channel or lost markers), found in real capture and in edits."""
from __future__ import annotations

import numpy as np

from naturalness_addon.features import holds

from .conftest import load_trial


def test_lost_markers_in_real_capture_are_found_and_clean_capture_has_none():
    _, motion = load_trial("14_10")  # the left arm's markers are lost, 8 s at the longest (the solver repeats)
    runs = holds.held_runs(motion)
    assert {j for j, _, _ in runs} >= {"lhumerus", "lradius", "lwrist"}
    assert max(b - a + 1 for _, a, b in runs) == 969  # the longest: 969 frames that repeat one value
    mask = np.zeros(motion.n_frames, dtype=bool)  # the frames some joint holds
    for _, a, b in runs:
        mask[a:b + 1] = True
    assert 12 < mask.sum() / 120.0 < 13.5 and not mask[:600].any()
    for joint, a, b in runs:
        values = motion.channels[joint][a:b + 1, motion.rotation_columns(joint)]
        assert np.ptp(values, axis=0).max() <= holds.HELD_TOLERANCE_DEG
    _, walk = load_trial("02_01")  # clean capture: its fingers never move, but they are not modelled joints
    assert holds.held_runs(walk) == []


def test_a_hold_off_the_stop_counts_a_rest_at_the_stop_or_a_short_pause_does_not():
    _, walk = load_trial("02_01")  # 343 frames at 120 Hz
    still = walk.copy()
    still.channels["rtibia"][40:300] = 0.0  # straight at its stop (the solver clamps knees there)
    assert holds.held_runs(still) == []
    still.channels["rtibia"][40:300] = 12.5  # held bent for 2.2 s
    assert holds.held_runs(still) == [("rtibia", 40, 299)]
    still.channels["rtibia"][140:300] = walk.channels["rtibia"][140:300]  # only 100 frames: under 1 s
    assert holds.held_runs(still) == []
    assert holds.held_runs(still, seconds=0.5) == [("rtibia", 40, 139)]
    at_30 = still.take(np.arange(0, still.n_frames, 4), frame_rate=30.0)  # seconds, not frames
    assert holds.held_runs(at_30, seconds=0.5) == [("rtibia", 10, 34)]


def test_a_verdict_says_where_a_joint_is_held_exactly_still():
    from naturalness_addon import scoring

    skeleton, walk = load_trial("02_05")
    method = scoring.load_method("dynamics")
    assert not any("held exactly still" in n for n in scoring.score_motion(method, skeleton, walk).notes)
    frozen = walk.copy()
    frozen.channels["lhumerus"][300:700] = frozen.channels["lhumerus"][300]  # an animator's hold of 3.3 s
    result = scoring.score_motion(method, skeleton, frozen)
    note = next(n for n in result.notes if "held exactly still" in n)
    assert f"lhumerus frames {walk.frame_numbers[300]}-{walk.frame_numbers[699]}" in note
    assert not result.natural and result.models["lhumerus.dynamics"] < method.threshold
