"""The generalisation probe's defect kinds (bench/unseen_kinds.py) do what its report says they do."""
from __future__ import annotations

import numpy as np
import pytest

from bench import unseen_kinds as uk
from naturalness_addon.core import resample
from naturalness_addon.features import quaternion_features as qf

from .conftest import load_trial


def test_the_probes_defects_change_what_they_claim_and_nothing_else(cmu_dir):
    skeleton, motion = load_trial("02_01")
    rng = np.random.default_rng(0)
    faster = uk.played_faster(motion, 2.0, rng)
    assert faster.frame_rate == motion.frame_rate and abs(faster.n_frames - (motion.n_frames + 1) / 2) <= 1
    np.testing.assert_allclose(faster.channels["lfemur"][10], motion.channels["lfemur"][20], atol=1e-9)

    twice = uk.frames_shown_twice(motion, 3, rng)
    low = resample.to_rate(twice, 30.0).channels["lfemur"]  # what the 30 Hz models see
    repeated = np.flatnonzero(np.all(low[1:] == low[:-1], axis=1)) + 1
    assert len(repeated) and np.all(repeated % 3 == 0)

    quantised = uk.quantised(motion, 2.0, rng)
    cols = motion.rotation_columns("lfemur")
    values = quantised.channels["lfemur"][:, cols]
    np.testing.assert_allclose(values / 2.0, np.round(values / 2.0), atol=1e-9)
    np.testing.assert_array_equal(quantised.channels["root"], motion.channels["root"])

    smooth = uk.low_pass(motion, 1.5, rng)
    jerk = lambda m: np.abs(np.diff(m.channels["rtibia"], n=3, axis=0)).mean()
    assert jerk(smooth) < 0.2 * jerk(motion)

    filled = uk.gap_filled(motion, 0.5, np.random.default_rng(1))
    changed = {b for b in motion.channels if not np.array_equal(filled.channels[b], motion.channels[b])}
    assert changed and len(changed) <= 3
    bone = sorted(changed)[0]
    rows = np.flatnonzero(np.any(filled.channels[bone] != motion.channels[bone], axis=1))
    second = np.diff(filled.channels[bone][rows[0]:rows[-1] + 1], n=2, axis=0)
    np.testing.assert_allclose(second, 0.0, atol=1e-6)  # a straight line through the gap
    assert qf.clip_features(skeleton, filled, np.tile([1.0, 0, 0, 0], (18, 1))).n_rows > 0


def test_bent_backwards_turns_one_hinge_past_straight_by_the_severity(cmu_dir):
    _, motion = load_trial("02_01")
    bent = uk.bent_backwards(motion, 15.0, np.random.default_rng(3))
    changed = [b for b in motion.channels if not np.array_equal(bent.channels[b], motion.channels[b])]
    assert len(changed) == 1 and changed[0] in ("rtibia", "ltibia", "rradius", "lradius")
    angle = bent.channel(changed[0], "rx")
    assert abs(angle.min() + 15.0) < 1e-9  # the straightest frame, 15 degrees past straight
    rows = np.flatnonzero(angle != motion.channel(changed[0], "rx"))
    assert rows[-1] - rows[0] + 1 <= motion.frame_rate  # one second


def test_sunk_and_floating_move_only_the_roots_height_for_a_second(cmu_dir):
    skeleton, motion = load_trial("02_01")
    for make, sign in ((uk.sunk, -1.0), (uk.floating, 1.0)):
        moved = make(motion, 10.0, np.random.default_rng(2))
        changed = [b for b in motion.channels if not np.array_equal(moved.channels[b], motion.channels[b])]
        assert changed == ["root"]
        delta = (moved.channels["root"] - motion.channels["root"]) * skeleton.units.to_metres
        col = motion.dofs["root"].index("ty")
        assert np.allclose(np.delete(delta, col, axis=1), 0.0)
        extreme = delta[:, col].max() if sign > 0 else delta[:, col].min()
        assert abs(extreme - sign * 0.10) < 1e-9  # 10 cm, in the ASF's units
        assert np.count_nonzero(delta[:, col]) <= motion.frame_rate


def test_limb_turned_adds_the_severity_to_one_sideways_channel_for_a_second(cmu_dir):
    _, motion = load_trial("02_01")
    turned = uk.limb_turned(motion, 60.0, np.random.default_rng(4))
    changed = [b for b in motion.channels if not np.array_equal(turned.channels[b], motion.channels[b])]
    assert len(changed) == 1 and changed[0] in ("rhumerus", "lhumerus", "rfemur", "lfemur", "rfoot", "lfoot")
    delta = turned.channels[changed[0]] - motion.channels[changed[0]]
    col = motion.dofs[changed[0]].index("rz")
    assert np.allclose(np.delete(delta, col, axis=1), 0.0)
    assert abs(np.abs(delta[:, col]).max() - 60.0) < 1e-9 and np.count_nonzero(delta[:, col]) <= motion.frame_rate


def test_a_single_pop_moves_one_joint_by_its_size_for_one_30hz_frame(cmu_dir):
    _, motion = load_trial("02_01")
    popped = uk.single_pop(motion, 30.0, np.random.default_rng(5))
    changed = [b for b in motion.channels if not np.array_equal(popped.channels[b], motion.channels[b])]
    assert len(changed) == 1
    bone = changed[0]
    cols = motion.rotation_columns(bone)
    delta = popped.channels[bone][:, cols] - motion.channels[bone][:, cols]
    rows = np.flatnonzero(np.any(delta != 0, axis=1))
    assert len(rows) == 4 and rows[-1] - rows[0] == 3 and rows[0] % 4 == 0  # one 30 Hz frame of a 120 Hz clip
    np.testing.assert_allclose(np.linalg.norm(delta[rows], axis=1), 30.0)


def test_kinds_can_be_run_alone_and_unknown_ones_are_refused(capsys):
    with pytest.raises(SystemExit):
        uk.main(["--kinds", "no_such_kind"])
    assert "invalid choice" in capsys.readouterr().err and "single_pop" in uk.KINDS
