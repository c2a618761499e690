"""The defect generators on real CMU clips: exact ground truth, monotone severity, seeded, valid AMC."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.core.amc import format_amc, parse_amc
from naturalness_addon.core.cmu import JOINTS
from naturalness_addon.core.kinematics import forward_kinematics
from naturalness_addon.evaluation import defects as d
from tests.conftest import load_trial

# Punching, bending over to scoop, and a walk of held-out subjects, cut to 6 s (a suite clip's length).
CLIPS = ("02_05", "02_06", "49_01")
LENGTH = 720


def _clip(trial):
    skeleton, motion = load_trial(trial)
    return skeleton, motion.take(slice(0, min(LENGTH, motion.n_frames)))


def _donors(trial):
    """Other trials of the same subject (the suite passes every other trial of the clip's subject)."""
    others = ("49_02", "49_03", "49_04", "49_05") if trial.startswith("49") else ("02_07", "02_08", "02_09", "02_10")
    return [load_trial(t)[1] for t in others if t != trial]


def _changes(before, after):
    """bone -> boolean (frames,) where any channel of the bone changed (angles compared modulo 360)."""
    out = {}
    for bone, values in before.channels.items():
        rot = np.array([x in ("rx", "ry", "rz") for x in before.dofs[bone]])
        diff = after.channels[bone] - values
        diff = np.where(rot, d.wrap_deg(diff), diff)
        out[bone] = np.any(np.abs(diff) > 1e-6, axis=1)
    return out


def _frame_mask(motion, ranges):
    mask = np.zeros(motion.n_frames, dtype=bool)
    for a, b in ranges:
        mask |= (motion.frame_numbers >= a) & (motion.frame_numbers <= b)
    return mask


def _magnitude(before, after):
    """Total change of every channel (degrees modulo 360, translations in file units)."""
    total = 0.0
    for bone, values in before.channels.items():
        rot = np.array([x in ("rx", "ry", "rz") for x in before.dofs[bone]])
        diff = after.channels[bone] - values
        total += float(np.abs(np.where(rot, d.wrap_deg(diff), diff)).sum())
    return total


@pytest.mark.parametrize("trial", CLIPS)
@pytest.mark.parametrize("kind", d.NEGATIVE_KINDS + ("small_noise", "good_transition"))
def test_generator_changes_exactly_its_ground_truth(kind, trial):
    skeleton, motion = _clip(trial)
    before = motion.copy()
    try:
        result = d.make_defect(kind, skeleton, motion, 2, np.random.default_rng(5), donors=_donors(trial))
    except d.DefectError as exc:  # e.g. a knee that never bends beyond 20 degrees in this clip
        pytest.fail(f"{kind} on {trial}: {exc}")
    truth = result.truth
    # the input is never touched
    for bone in motion.channels:
        np.testing.assert_array_equal(motion.channels[bone], before.channels[bone])
    assert result.motion.n_frames == motion.n_frames
    changes = _changes(motion, result.motion)
    allowed = {b: _frame_mask(motion, truth.frames) for b in truth.bones}
    for extra in truth.knock_on:
        for b in extra["bones"]:
            allowed[b] = allowed.get(b, np.zeros(motion.n_frames, bool)) | _frame_mask(motion, extra["frames"])
    changed_bones = {b for b, m in changes.items() if m.any()}
    assert changed_bones == set(truth.bones), f"{kind}: changed {sorted(changed_bones)}, truth {truth.bones}"
    truth_mask = _frame_mask(motion, truth.frames)
    for bone, mask in changes.items():
        outside = mask & ~allowed.get(bone, np.zeros_like(mask))
        assert not outside.any(), f"{kind}: {bone} changed outside its ground truth at {np.flatnonzero(outside)[:5]}"
    # and the ground truth frames are really altered (every truth frame, by at least one truth bone)
    any_change = np.any([changes[b] for b in truth.bones], axis=0)
    assert truth_mask.sum() > 0
    assert np.all(any_change[truth_mask]), f"{kind}: {int((~any_change[truth_mask]).sum())} truth frames unchanged"
    assert truth.category in d.CATEGORIES
    assert truth.natural == (kind in ("small_noise", "good_transition"))


def _pose_speed(motion):
    """(frames - 1,) frame-to-frame change of all joint rotation channels (degrees)."""
    pose = np.concatenate([motion.channels[b] for b in JOINTS], axis=1)  # the 18 joints the models see
    return np.sqrt(np.sum(d.wrap_deg(np.diff(pose, axis=0)) ** 2, axis=1))


def _severity_measure(kind, before, result):
    if kind == "slowed":  # slower: the mean joint speed falls
        return -_pose_speed(result.motion).mean()
    if kind == "bad_transition":  # farther poses blended faster: the peak joint speed in the blend rises
        (a, b), = result.truth.frames
        return _pose_speed(result.motion)[a - 2:b].max()
    return _magnitude(before, result.motion)


@pytest.mark.parametrize("kind", d.NEGATIVE_KINDS)
def test_severity_increases_the_change(kind):
    totals = np.zeros(len(d.SEVERITIES))
    for trial in CLIPS:
        skeleton, motion = _clip(trial)
        for i, severity in enumerate(d.SEVERITIES):
            result = d.make_defect(kind, skeleton, motion, severity, np.random.default_rng(11), donors=_donors(trial))
            totals[i] += _severity_measure(kind, motion, result)
    assert np.all(np.diff(totals) > 0), f"{kind}: change by severity {totals}"


@pytest.mark.parametrize("kind", d.NEGATIVE_KINDS)
def test_seeded_generators_reproduce_and_differ_by_seed(kind):
    skeleton, motion = _clip("49_01")
    a = d.make_defect(kind, skeleton, motion, 3, np.random.default_rng(3), donors=_donors("49_01"))
    b = d.make_defect(kind, skeleton, motion, 3, np.random.default_rng(3), donors=_donors("49_01"))
    assert a.truth.to_json() == b.truth.to_json()
    for bone in motion.channels:  # (NumPy's SIMD loops may differ in the last bit with memory alignment)
        np.testing.assert_allclose(a.motion.channels[bone], b.motion.channels[bone], rtol=0, atol=1e-9)
    other = d.make_defect(kind, skeleton, motion, 3, np.random.default_rng(4), donors=_donors("49_01"))
    assert other.truth.to_json() != a.truth.to_json() or kind in ("slowed", "knee_not_extending", "knee_swing_out")  # no or a left-right choice


@pytest.mark.parametrize("kind", d.NEGATIVE_KINDS)
def test_output_reparses_as_amc(kind, tmp_path):
    skeleton, motion = _clip("02_06")
    result = d.make_defect(kind, skeleton, motion, 3, np.random.default_rng(8), donors=_donors("02_06"))
    path = tmp_path / f"{kind}.amc"
    path.write_bytes(format_amc(result.motion))
    again = parse_amc(path, skeleton)
    assert again.n_frames == result.motion.n_frames
    for bone, values in result.motion.channels.items():
        np.testing.assert_allclose(again.channels[bone], values, atol=1e-9, rtol=1e-9)
        assert np.all(np.isfinite(values))


@pytest.mark.parametrize("trial", CLIPS)
def test_small_noise_is_below_the_visibility_threshold(trial):
    skeleton, motion = _clip(trial)
    result = d.small_noise(skeleton, motion, 1, np.random.default_rng(2))
    before = forward_kinematics(skeleton, motion).ends
    after = forward_kinematics(skeleton, result.motion).ends
    moved = np.linalg.norm(after - before, axis=-1)
    assert moved.max() < d.INVISIBLE_DISPLACEMENT_M
    assert moved.max() > 0.1 * d.INVISIBLE_DISPLACEMENT_M  # but it is there
    assert result.truth.natural


def test_ik_edit_moves_the_end_effector_by_the_offset():
    skeleton, motion = _clip("49_01")
    for seed in range(4):
        result = d.ik_limb_edit(skeleton, motion, 2, np.random.default_rng(seed))
        limb = result.truth.params["limb"]
        upper, lower = d.TWO_BONE_CHAINS[limb]
        fk0, fk1 = forward_kinematics(skeleton, motion), forward_kinematics(skeleton, result.motion)
        i = fk0.index(lower)
        mid = _frame_mask(motion, result.truth.frames)
        centre = np.flatnonzero(mid)[len(np.flatnonzero(mid)) // 2]  # envelope 1 here
        moved = fk1.ends[centre, i] - fk0.ends[centre, i]
        expected = result.truth.params["offset_m"] * np.asarray(result.truth.params["direction"])
        # exact unless the hinge limit stopped it (then at least part of the way, in the same direction)
        assert np.dot(moved, expected) / np.dot(expected, expected) > 0.5
        if np.linalg.norm(moved - expected) > 1e-6:
            limits = skeleton.bones[lower].limits[0]
            angle = result.motion.channel(lower, "rx")[centre]
            assert min(abs(angle - limits[0]), abs(angle - limits[1])) < 1e-6 or \
                np.linalg.norm(moved) < np.linalg.norm(expected)


def test_mirror_rotation_mirrors_the_bone_direction():
    """The mirrored left humerus points where the right one points, reflected in the x = 0 plane, in the
    parent's rest frame: L_b dir_b with L_b = C_b M_b C_b^-1 (so the arm mirrors whatever the torso does)."""
    from naturalness_addon.core.kinematics import axis_matrices
    from naturalness_addon.core.rotations import euler_to_matrix

    skeleton, motion = _clip("49_01")
    axes = axis_matrices(skeleton)
    index = np.arange(motion.n_frames)
    mirror = np.diag([-1.0, 1.0, 1.0])

    def pointing(bone, values):
        m = euler_to_matrix(np.radians(values), "XYZ")
        c = axes[bone]
        return (c @ m @ c.T) @ np.asarray(skeleton.bones[bone].direction)

    left = d.mirror_rotation(skeleton, motion, "rhumerus", "lhumerus", index)
    right = pointing("rhumerus", motion.channels["rhumerus"])
    np.testing.assert_allclose(pointing("lhumerus", left), right @ mirror, atol=1e-9)
    assert not np.allclose(pointing("lhumerus", motion.channels["lhumerus"]), right @ mirror, atol=1e-2)
    # and mirroring the mirror gives the original back (up to the Euler representation)
    out = motion.copy()
    out.channels["lhumerus"][:, :] = left
    back = d.mirror_rotation(skeleton, out, "lhumerus", "rhumerus", index)
    np.testing.assert_allclose(d.wrap_deg(back - motion.channels["rhumerus"]), 0, atol=1e-6)


def test_bad_inputs_raise_clear_errors():
    skeleton, motion = _clip("49_01")
    with pytest.raises(d.DefectError, match="severity"):
        d.make_defect("jitter", skeleton, motion, 7, np.random.default_rng(0))
    with pytest.raises(d.DefectError, match="defect kind"):
        d.make_defect("wobble", skeleton, motion, 1, np.random.default_rng(0))
    with pytest.raises(d.DefectError, match="donor"):
        d.make_defect("bad_transition", skeleton, motion, 1, np.random.default_rng(0))
    with pytest.raises(d.DefectError, match="at least"):
        d.make_defect("frozen_joint", skeleton, motion.take(slice(0, 100)), 1, np.random.default_rng(0))


def test_knee_swing_out_moves_the_ankle_outwards():
    skeleton, motion = _clip("49_01")
    for seed in range(3):
        result = d.knee_swing_out(skeleton, motion, 3, np.random.default_rng(seed))
        side = result.truth.bones[0][0]
        fk0, fk1 = forward_kinematics(skeleton, motion), forward_kinematics(skeleton, result.motion)
        i = fk0.index(side + "tibia")
        lateral = fk0.rotations[:, fk0.index("root"), :, 0]  # the pelvis's +x points to the subject's left
        dx = np.einsum("fi,fi->f", fk1.ends[:, i] - fk0.ends[:, i], lateral)
        worst = dx[np.argmax(np.abs(dx))]
        assert (worst > 0.05) if side == "l" else (worst < -0.05)


def test_pops_last_one_frame_at_30_hz():
    skeleton, motion = _clip("02_05")
    result = d.pops(skeleton, motion, 2, np.random.default_rng(1))
    assert len(result.truth.frames) == 3
    for a, b in result.truth.frames:
        assert b - a + 1 == 4  # every 4-frame run holds exactly one frame of every decimation phase


def test_donors_too_short_are_passed_over():
    skeleton, motion = _clip("02_05")
    short, long_ = motion.take(slice(0, 100)), _donors("02_05")[0].take(slice(0, 1500))
    for seed in range(4):
        for kind in ("bad_transition", "limb_transplant"):
            result = d.make_defect(kind, skeleton, motion, 2, np.random.default_rng(seed), donors=[short, long_])
            assert result.truth.params["donor"] == long_.path
    with pytest.raises(d.DefectError, match="donor clip of at least"):
        d.make_defect("limb_transplant", skeleton, motion, 2, np.random.default_rng(0), donors=[short])


def test_euler_flip_keeps_the_rotation_between_the_whirls():
    from naturalness_addon.core.rotations import euler_to_matrix

    skeleton, motion = _clip("49_01")
    result = d.euler_flip(skeleton, motion, 2, np.random.default_rng(2))
    bone = result.truth.bones[0]
    rot = lambda m: euler_to_matrix(np.radians(m.channels[bone]), "XYZ")  # noqa: E731
    same = np.all(np.abs(rot(result.motion) - rot(motion)) < 1e-9, axis=(1, 2))
    truth = _frame_mask(motion, result.truth.frames)
    knock_on = _frame_mask(motion, result.truth.knock_on[0]["frames"])
    assert knock_on.sum() > 100 and np.all(same[knock_on])  # other channel values, the same rotation
    assert not np.any(same[truth])  # the whirls: really other rotations
    assert np.all(same[~truth])


def test_good_transitions_are_gentler_than_bad_ones():
    peaks = {"good_transition": [], "bad_transition": []}
    for trial in CLIPS:
        skeleton, motion = _clip(trial)
        for kind, severity in (("good_transition", 1), ("bad_transition", 3)):
            result = d.make_defect(kind, skeleton, motion, severity, np.random.default_rng(21), donors=_donors(trial))
            (a, b), = result.truth.frames
            peaks[kind].append(_pose_speed(result.motion)[a - 2:b].max())
            assert result.truth.natural == (kind == "good_transition")
    assert np.mean(peaks["good_transition"]) < 0.75 * np.mean(peaks["bad_transition"])


def test_largest_displacement_is_the_farthest_joint_moves():
    skeleton, motion = _clip("02_06")
    assert d.largest_displacement(skeleton, motion, motion.copy()) == 0.0
    moved = motion.copy()
    ix = moved.dofs["root"].index("tx")
    moved.channels["root"][100:110, ix] += 0.05 / skeleton.units.to_metres  # 5 cm, in file units
    assert d.largest_displacement(skeleton, motion, moved) == pytest.approx(0.05, rel=1e-6)


def test_an_invisible_defect_is_refused_with_what_was_expected():
    skeleton, motion = _clip("02_06")
    # a knee held at 21 degrees: the swing-out grows with flexion beyond 20, so the twist is a quarter
    # degree and the foot moves by millimetres
    still = motion.copy()
    still.channels["rtibia"][:] = 21.0
    still.channels["ltibia"][:] = 21.0
    made = d.knee_swing_out(skeleton, still, 1, np.random.default_rng(0))
    assert 0.0 < d.largest_displacement(skeleton, still, made.motion) <= d.INVISIBLE_DISPLACEMENT_M
    with pytest.raises(d.DefectError, match=r"more than 1 cm \(the visibility threshold\), found at most 0\.\d\d cm"):
        d.make_defect("knee_swing_out", skeleton, still, 1, np.random.default_rng(0))
    # the same knees bent far enough swing out visibly
    bent = motion.copy()
    bent.channels["rtibia"][:] = 90.0
    bent.channels["ltibia"][:] = 90.0
    visible = d.make_defect("knee_swing_out", skeleton, bent, 1, np.random.default_rng(0))
    moved = d.largest_displacement(skeleton, bent, visible.motion)
    assert moved > d.INVISIBLE_DISPLACEMENT_M
    assert visible.truth.params["largest_displacement_m"] == pytest.approx(moved, abs=1e-4)  # for the report
