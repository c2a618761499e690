"""Flagged ranges narrowed to a jump's frames (naturalness_addon/pinpoint.py): a pop is reported where it is,
a defect of the motion itself keeps its range, and a repair rebuilds the rows the way the features do."""
import numpy as np
import pytest

from naturalness_addon import pinpoint, scoring
from naturalness_addon.core import rotations as rot
from naturalness_addon.core.cmu import JOINTS
from naturalness_addon.features import groups as fgroups
from naturalness_addon.features import quaternion_features as qf

from .conftest import REPO, load_trial


@pytest.fixture(scope="module")
def hybrid():
    return scoring.load_method("hybrid", REPO / "models")


def _popped(motion, bone: str, frames, degrees: float = 30.0):
    """The clip with one rotation channel of ``bone`` pushed by ``degrees`` for each 4-frame run in ``frames``
    (one 30 Hz row of a 120 Hz clip each)."""
    out = motion.copy()
    col = out.rotation_columns(bone)[0]
    for f in frames:
        out.channels[bone][f:f + 4, col] += degrees
    return out


def test_a_pop_is_reported_at_its_own_frames_and_bone(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    assert scoring.score_motion(hybrid, skeleton, motion).windows == []
    # 35 degrees: the windows about it are flagged (since the kink check, 30 degrees is found by the scan of
    # jumps no window flags, at the same frames)
    result = scoring.score_motion(hybrid, skeleton, _popped(motion, "rhumerus", [200], 35.0))
    # indices 200-203 are the clip's frames 201-204 (AMC frames count from 1)
    assert [(w["start"], w["end"], w["bones"]) for w in result.windows] == [(201, 204, ["rhumerus"])]
    assert any(n.startswith("a jump at rhumerus frames 201-204 (a pop") for n in result.notes)


def test_three_pops_in_one_range_are_three_ranges(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    result = scoring.score_motion(hybrid, skeleton, _popped(motion, "rhumerus", [120, 160, 200], 45.0))
    assert [(w["start"], w["end"]) for w in result.windows] == [(121, 124), (161, 164), (201, 204)]
    assert all(w["bones"] == ["rhumerus"] for w in result.windows)


def test_a_pop_every_second_of_a_long_walk_is_each_reported_once(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_05")  # 15 s: one stretch of flagged windows, more pops than MAX_JUMPS
    frames = list(range(100, motion.n_frames - 10, 120))
    assert len(frames) > pinpoint.MAX_JUMPS
    result = scoring.score_motion(hybrid, skeleton, _popped(motion, "rhumerus", frames, 45.0))
    assert [(w["start"], w["end"], w["bones"]) for w in result.windows] == [(f + 1, f + 4, ["rhumerus"]) for f in frames]


def test_a_clip_failed_by_its_jumps_alone_says_it_passes_without_them(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_05")
    popped = _popped(motion, "rhumerus", [100, 400, 900], 60.0)
    result = scoring.score_motion(hybrid, skeleton, popped)
    assert not result.natural
    note, = [n for n in result.notes if "fix those frames and it passes" in n]
    assert note.startswith("with its 3 jumps interpolated the clip scores natural")
    assert float(note.split("natural (")[1].split(",")[0]) >= hybrid.threshold
    assert result.score_without_jumps >= hybrid.threshold > result.score
    assert result.to_json()["score_without_jumps"] == pytest.approx(result.score_without_jumps)
    assert scoring.score_motion(hybrid, skeleton, motion).score_without_jumps is None  # natural: not asked
    frozen = popped.copy()  # and something else wrong besides: no such promise
    frozen.channels["lhumerus"][1200:1500] = frozen.channels["lhumerus"][1200]
    other = scoring.score_motion(hybrid, skeleton, frozen)
    assert not other.natural and any("jumps at rhumerus frames" in n for n in other.notes)
    assert not [n for n in other.notes if "it passes" in n]


def test_a_joint_held_still_keeps_its_range(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    frozen = motion.copy()
    frozen.channels["rhumerus"][100:300] = frozen.channels["rhumerus"][100]
    result = scoring.score_motion(hybrid, skeleton, frozen)
    assert result.windows and max(w["end"] - w["start"] + 1 for w in result.windows) >= 120  # a second or more
    assert not any("jump" in n for n in result.notes)


def _rows(angles_deg: np.ndarray) -> np.ndarray:
    """Feature rows of a body at its zero pose but for rhumerus turning about x by ``angles_deg`` per frame."""
    n = len(angles_deg)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, len(JOINTS), 1))
    half = np.radians(angles_deg) / 2
    q[:, JOINTS.index("rhumerus")] = np.c_[np.cos(half), np.sin(half), np.zeros(n), np.zeros(n)]
    rows, _ = qf.features_from_trajectories(q, np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)),
                                            np.tile([1.0, 0, 0, 0], (len(JOINTS), 1)))
    return rows


def test_a_repair_rebuilds_pose_and_velocity_columns_as_the_features_do():
    steady = 2.0 * np.arange(40)  # 2 degrees a frame: a neighbour's midpoint is the frame itself
    popped = steady.copy()
    popped[21] += 25.0  # feature row 20 (rows are the interior frames)
    repaired = pinpoint._repaired(_rows(popped), "rhumerus", 20, 20)
    np.testing.assert_allclose(repaired, _rows(steady), atol=1e-12)
    assert pinpoint._repaired(_rows(popped), "rhumerus", 1, 1) is None  # needs rows beyond the segment


def test_a_change_of_speed_is_not_a_jump_but_a_pose_out_of_line_is():
    kink = np.r_[2.0 * np.arange(20), 38.0 + 6.0 * np.arange(1, 21)]  # 2 then 6 degrees a frame from frame 19
    rows = _rows(kink)
    seam = pinpoint._repaired(rows, "rhumerus", 18, 18)
    assert not pinpoint._is_jump(rows, seam, "rhumerus", 18, 18)
    popped = 2.0 * np.arange(40)
    popped[21] += 25.0
    rows = _rows(popped)
    assert pinpoint._is_jump(rows, pinpoint._repaired(rows, "rhumerus", 20, 20), "rhumerus", 20, 20)


@pytest.mark.parametrize("group, asked, with_fine", [
    ("rtibia.dynamics", True, False), ("rtibia", True, False), ("humerus.symmetry", True, False),
    ("left_foot.contact", False, True), ("body.flight", False, True),
    ("rtibia" + fgroups.FINE_SUFFIX, True, True), ("rtibia" + fgroups.FINE_SUFFIX, False, False),
    (fgroups.RESAMPLING_GROUP, True, True)])
def test_only_members_whose_rows_a_repair_changes_are_asked(group, asked, with_fine):
    from types import SimpleNamespace

    features = SimpleNamespace(segments=[np.zeros((3, 151))], fine=[np.zeros((3, 18, 16))] if with_fine else [])
    assert pinpoint._repairable(SimpleNamespace(group=group), features) is asked


def test_a_repair_at_the_capture_rate_interpolates_the_four_frames_behind_each_row():
    angles = np.radians(0.5 * np.arange(4 * 30))  # 0.5 degrees a capture frame about x
    fine_q = np.tile([1.0, 0.0, 0.0, 0.0], (len(angles), len(JOINTS), 1))
    j = JOINTS.index("lfemur")
    steady = np.c_[np.cos(angles / 2), np.sin(angles / 2), np.zeros_like(angles), np.zeros_like(angles)]
    fine_q[:, j] = steady
    popped = fine_q.copy()
    popped[40:48, j] = rot.quat_mul(popped[40:48, j], [np.cos(0.2), 0.0, np.sin(0.2), 0.0])  # rows 10 and 11
    fine = lambda q: q.reshape(30, 4, len(JOINTS), 4).transpose(0, 2, 1, 3).reshape(30, len(JOINTS), 16)
    repaired = pinpoint._repaired_fine(fine(popped), "lfemur", 10, 11)
    np.testing.assert_allclose(repaired, fine(fine_q), atol=1e-4)  # a chord of 4.5 degrees: lerp ~ slerp
    others = [k for k in range(len(JOINTS)) if k != j]
    np.testing.assert_array_equal(repaired[:, others], fine(popped)[:, others])


def _scanned(angles_deg, **kwargs):
    from types import SimpleNamespace

    rows = _rows(np.asarray(angles_deg, dtype=np.float64))
    spans = np.c_[np.arange(len(rows)), np.arange(len(rows))] + 1
    return pinpoint.scan(SimpleNamespace(segments=[rows], spans=[spans]), **kwargs)


def test_a_scan_finds_a_pose_out_of_line_that_no_window_need_flag():
    steady = 2.0 * np.arange(40)  # 2 degrees a frame
    popped = steady.copy()
    popped[21] += 20.0  # feature row 20
    assert _scanned(steady) == []
    (joint, segment, first, last, degrees), = _scanned(popped)
    assert (joint, segment, first, last) == ("rhumerus", 0, 20, 20) and degrees == pytest.approx(20.0, abs=0.1)
    popped[22] += 20.0  # two rows out of line: one jump of two rows (a two-row flip)
    assert [j[:4] for j in _scanned(popped)] == [("rhumerus", 0, 20, 21)]
    flipped = steady.copy()
    flipped[21:23] += 150.0  # two rows turned far over: each out of line alone too, still one jump
    assert [j[:4] for j in _scanned(flipped)] == [("rhumerus", 0, 20, 21)]
    zigzag = steady.copy()
    zigzag[20:23] += [60.0, -60.0, 60.0]  # three rows each out of line alone: a shake, not a jump
    q = _rows(zigzag)[:, list(fgroups.joint_columns("rhumerus", velocity=False))]
    assert (pinpoint._off_path(q, 1)[18:21] > 60.0).all()  # rows 19-21 each far off its neighbours' midpoint
    assert _scanned(zigzag, ratio=0.0) == []
    popped[23] += 20.0  # three: fast motion, no jump
    assert _scanned(popped) == []
    fast = 6.0 * np.arange(40)
    fast[21] += 20.0  # out of line by less than five times the motion about it
    assert _scanned(fast) == []
    small = steady.copy()
    small[21] += 12.0  # out of line by less than SCAN_MIN_DEG
    assert _scanned(small) == []


def test_a_jump_beside_a_flagged_range_is_not_reported_again_and_scores_no_lower_than_the_threshold():
    from types import SimpleNamespace

    popped = 2.0 * np.arange(40)
    popped[21] += 20.0
    rows = _rows(popped)
    features = SimpleNamespace(segments=[rows], spans=[np.c_[np.arange(len(rows)), np.arange(len(rows))] + 1])
    spans, scores = np.array([[1, 20], [15, 38]]), np.array([-3.0, -8.0])
    ranges, notes = pinpoint.unflagged_jumps(features, [], spans, scores, threshold=-6.0)
    assert [(w["start"], w["end"], w["bones"], w["member"], w["score"]) for w in ranges] == \
        [(21, 21, ["rhumerus"], "jump", -6.0)]
    assert notes == ["a jump off the path no window flags, worth a look (a pop, a flipped key or a capture "
                     "glitch): rhumerus frames 21-21 (20 degrees)"]
    assert pinpoint.unflagged_jumps(features, [], np.array([[1, 21]]), np.array([2.0]), -6.0)[0][0]["score"] == 2.0
    flagged = [{"start": 5, "end": 18}]
    assert pinpoint.unflagged_jumps(features, flagged, spans, scores, -6.0, margin=3) == ([], [])
    assert len(pinpoint.unflagged_jumps(features, flagged, spans, scores, -6.0, margin=2)[0]) == 1


def test_a_single_pop_on_a_walking_hip_is_worth_a_look_though_the_clip_passes(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    result = scoring.score_motion(hybrid, skeleton, _popped(motion, "lfemur", [200], 30.0))
    assert result.natural  # its windows move by z = -1: the models' verdict stands
    assert [(w["start"], w["end"], w["bones"], w["member"]) for w in result.windows] == [(201, 204, ["lfemur"], "jump")]
    assert result.windows[0]["score"] >= result.window_threshold
    note, = [n for n in result.notes if "no window flags" in n]
    assert note.endswith("lfemur frames 201-204 (31 degrees)")
    assert result.frames_text() == "worth a look, the clip passes: 201-204 (a jump)"
    from naturalness_addon import colours

    assert colours.result_bone_colours(result) == {"lfemur": colours.RED}  # where to look, not how bad


def test_a_capture_rate_scan_finds_glitches_of_one_to_four_frames():
    angles = np.radians(0.5 * np.arange(60))  # 0.5 degrees a capture frame about x
    q = np.tile([1.0, 0.0, 0.0, 0.0], (60, len(JOINTS), 1))
    j = JOINTS.index("lradius")
    frames = np.arange(1, 61)

    def glitched(start, n, degrees):
        out = q.copy()
        a = angles.copy()
        a[start:start + n] += np.radians(degrees)
        out[:, j] = np.c_[np.cos(a / 2), np.sin(a / 2), np.zeros(60), np.zeros(60)]
        return out

    assert pinpoint.scan_capture(glitched(30, 0, 0.0), frames) == []
    for n in (1, 2, 3):
        (joint, first, last, degrees), = pinpoint.scan_capture(glitched(30, n, 20.0), frames)
        assert (joint, first, last) == ("lradius", 31, 30 + n) and degrees == pytest.approx(20.0, abs=0.5)
    (joint, first, last, _), = pinpoint.scan_capture(glitched(30, 4, 20.0), frames)  # up to a row's worth
    assert (first, last) == (31, 34)
    assert pinpoint.scan_capture(glitched(30, 5, 20.0), frames) == []  # longer: the rows' scan's


def test_a_glitch_between_the_rows_is_reported_though_no_30_hz_member_can_see_it(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    natural = scoring.score_motion(hybrid, skeleton, motion)
    between = motion.copy()  # one capture frame (index 201) that the 30 Hz rows skip: they keep every fourth
    between.channels["lfemur"][201, between.rotation_columns("lfemur")[0]] += 30.0
    result = scoring.score_motion(hybrid, skeleton, between)
    assert result.score == pytest.approx(natural.score, abs=1e-9)  # the rows do not hold it
    assert [(w["start"], w["end"], w["bones"], w["member"]) for w in result.windows] == [(202, 202, ["lfemur"], "jump")]
    assert any(n.endswith("lfemur frames 202-202 (30 degrees)") for n in result.notes)
    straddling = motion.copy()  # four frames across two rows: seen in one row and between the rows, one range
    straddling.channels["lfemur"][203:207, straddling.rotation_columns("lfemur")[0]] += 30.0
    result = scoring.score_motion(hybrid, skeleton, straddling)
    assert [(w["start"], w["end"]) for w in result.windows] == [(204, 208)]


def test_the_capture_scan_looks_only_where_a_joint_steps_far_and_finds_what_looking_everywhere_finds(cmu_dir):
    skeleton, motion = load_trial("02_05")
    glitched = motion.copy()
    for bone, index, n in (("lfemur", 201, 1), ("rwrist", 803, 3), ("head", 1200, 4)):
        glitched.channels[bone][index:index + n, glitched.rotation_columns(bone)[0]] += 25.0
    q, frames = qf.joint_quaternions(skeleton, glitched), glitched.frame_numbers
    everywhere = sorted([(JOINTS[j], int(frames[a]), int(frames[b]), d) for j in range(len(JOINTS))
                         for a, b, d in pinpoint._jumps_in(q[:, j], pinpoint.SCAN_MIN_DEG, pinpoint.SCAN_RATIO,
                                                           (1, 2, 3, 4), edges=True)],
                        key=lambda x: (x[1], JOINTS.index(x[0])))
    found = pinpoint.scan_capture(q, frames)
    assert found == everywhere
    assert [(j, a, b) for j, a, b, _ in found] == [("lfemur", 202, 202), ("rwrist", 804, 806), ("head", 1201, 1204)]


def test_a_repair_and_a_scan_measure_the_motion_about_a_run_alike():
    # the two steps before the row ahead of a run and the two after the row behind it, those that exist
    step = np.random.default_rng(3).uniform(0.0, 10.0, size=12)  # 13 rows
    for first in range(2, 11):
        for last in range(first, 11):
            around = [k for k in (first - 3, first - 2, last + 1, last + 2) if 0 <= k < len(step)]
            assert pinpoint._motion_about(step, first, last) == pytest.approx(np.mean(step[around]))
    r = np.arange(3, 9)  # a scan's first rows of two-row runs, every step about them inside
    np.testing.assert_allclose(pinpoint._motion_about(step, r, r + 1),
                               (step[r - 3] + step[r - 2] + step[r + 2] + step[r + 3]) / 4.0)
    assert pinpoint._motion_about(np.zeros(0), 0, 0) == 0.0


def test_a_capture_rate_scan_measures_only_runs_that_step_in_and_out_and_finds_what_measuring_all_finds():
    rng = np.random.default_rng(11)
    q = rot.quat_normalize(np.cumsum(rng.normal(scale=0.05, size=(400, 4)), axis=0) + [4.0, 0, 0, 0])
    for at, width in ((50, 1), (120, 2), (200, 3), (300, 4)):  # glitches of one to four frames
        q[at:at + width] = rot.quat_normalize(q[at:at + width] + [0.0, 0.6, 0.0, 0.0])
    q = pinpoint._aligned(q, q[:1])
    step = pinpoint._angles_deg(q[:-1], q[1:])
    everywhere = pinpoint._off_path(q, 2)
    np.testing.assert_allclose(pinpoint._off_path(q, 2, [5, 17, 300]), everywhere[[4, 16, 299]])
    for width in (1, 2, 3, 4):
        r = np.arange(3, len(q) - 2 - width)
        off = pinpoint._off_path(q, width)[r - 1]
        around = (step[r - 3] + step[r - 2] + step[r + width] + step[r + width + 1]) / 4.0
        dense = ((off >= 15.0) & (off >= 5.0 * around) & (step[r - 1] >= 15.0) & (step[r + width - 1] >= 15.0))
        first, measured, hit = pinpoint._hits(q, step, width, 15.0, 5.0, edges=True)
        assert len(first) < len(r) // 10  # only the runs that step far into and out of them are measured
        assert first[hit].tolist() == r[dense].tolist()
        np.testing.assert_allclose(measured[hit], off[dense])
    assert [(a, b) for a, b, _ in pinpoint._jumps_in(q, 15.0, 5.0, (1, 2, 3, 4), edges=True)] == [
        (50, 50), (120, 121), (200, 202), (300, 303)]
