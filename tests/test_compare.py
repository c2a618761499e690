"""An edit judged against the clip it was made from (naturalness_addon/compare.py, `score --against`)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from naturalness_addon import compare, scoring
from naturalness_addon.core.amc import write_amc
from naturalness_addon.features import groups as fgroups

from .conftest import REPO, load_trial
from .tiny_method import corrupt_limb


@pytest.fixture(scope="module")
def hybrid():
    return scoring.load_method("hybrid", REPO / "models")


@pytest.fixture(scope="module")
def walk(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_05")  # a test subject's walk, never trained on
    return skeleton, motion, scoring.score_motion(hybrid, skeleton, motion, clip="02_05.amc")


def _popped(motion, bone="lfemur", at=900, degrees=30.0):
    out = motion.copy()
    out.channels[bone][at:at + 4, out.rotation_columns(bone)[0]] += degrees
    return out


def test_a_clip_against_itself_is_no_worse(hybrid, walk):
    skeleton, motion, original = walk
    same = compare.compare(scoring.score_motion(hybrid, skeleton, motion), original)
    assert same.drop == 0.0 and not same.worse and same.bones == [] and same.windows == []
    assert same.text().startswith("no worse than 02_05.amc")


def test_an_edit_that_passes_alone_is_worse_than_its_original_where_it_was_made(hybrid, walk):
    skeleton, motion, original = walk
    for edited, bone, frames in ((_popped(motion), "lfemur", (901, 904)),
                                 (corrupt_limb(motion, frames=(300, 500), degrees=2.0), "lradius", (301, 501))):
        alone = scoring.score_motion(hybrid, skeleton, edited)
        assert alone.natural  # the edit alone passes: subtler than the clip's own threshold sees
        c = compare.compare(alone, original)
        assert c.worse and c.drop < compare.DROP_THRESHOLD and bone in fgroups.BONES[c.member]
        # the bone heads the list, worse by its own members (a limb's member names it only beside them)
        assert c.bones[0]["bone"] == bone and c.drop <= c.bones[0]["drop"] < c.threshold
        assert c.windows and all(w["start"] <= frames[1] and w["end"] >= frames[0] for w in c.windows)
        assert any(bone in w["bones"] for w in c.windows)
        assert json.loads(json.dumps(c.to_json()))["worse"] is True
    popped = compare.compare(scoring.score_motion(hybrid, skeleton, _popped(motion)), original)
    # the window that fell is narrowed to the jump the edit's own result pinpoints: the pop's four frames
    assert [(w["start"], w["end"], w["bones"]) for w in popped.windows] == [(901, 904, ["lfemur"])]


def test_clips_of_other_lengths_are_compared_whole_and_other_methods_not_at_all(hybrid, walk):
    skeleton, motion, original = walk
    cut = compare.compare(scoring.score_motion(hybrid, skeleton, _popped(motion).take(slice(0, 1500))), original)
    assert cut.windows == [] and "compared as whole clips" in cut.notes[0]
    other = scoring.score_motion(scoring.load_method("dynamics", REPO / "models"), skeleton, motion)
    with pytest.raises(compare.CompareError, match="expected the edit and its original scored with one method"):
        compare.compare(other, original)


def test_score_against_an_original_judges_each_edit_by_what_it_changed(walk, cmu_dir, tmp_path):
    _, motion, _ = walk
    (tmp_path / "02.asf").write_bytes((cmu_dir / "subjects" / "02" / "02.asf").read_bytes())
    write_amc(tmp_path / "02_05.amc", motion)
    write_amc(tmp_path / "02_91.amc", _popped(motion))

    def run(*args):
        return subprocess.run([sys.executable, "-m", "naturalness_addon", "score", *map(str, args)],
                              capture_output=True, text=True, cwd=REPO, timeout=300)

    alone = run(tmp_path / "02_91.amc")
    assert alone.returncode == 0  # alone the popped walk passes
    proc = run("--json", "--against", tmp_path / "02_05.amc", tmp_path / "02_91.amc", tmp_path / "02_05.amc")
    assert proc.returncode == 1, proc.stderr
    popped, same = (json.loads(line) for line in proc.stdout.splitlines())
    assert popped["natural"] and popped["against"]["worse"] and popped["against"]["bones"][0]["bone"] == "lfemur"
    assert popped["against"]["changed"] == ["lfemur"]  # read from both clips
    assert not same["against"]["worse"] and same["against"]["drop"] == 0.0
    text = run("--against", tmp_path / "02_05.amc", tmp_path / "02_91.amc")
    assert "worse than" in text.stdout and "bones: lfemur" in text.stdout
    write_amc(tmp_path / "02_92.amc", _popped(motion).take(slice(600, 1500)))  # a trimmed export of the edit
    trimmed = json.loads(run("--json", "--against", tmp_path / "02_05.amc", tmp_path / "02_92.amc").stdout)["against"]
    assert trimmed["worse"] and [(w["start"], w["end"]) for w in trimmed["windows"]] == [(901, 904)]
    assert "compared with the original's frames 601-1500, the edit's" in trimmed["notes"]
    text = run("--against", tmp_path / "02_05.amc", tmp_path / "02_92.amc").stdout
    assert "(note: compared with the original's frames 601-1500, the edit's)" in text  # said in the table too
    missing = run("--against", tmp_path / "nowhere.amc", tmp_path / "02_91.amc")
    assert missing.returncode == 2 and "error: the original:" in missing.stderr


def test_changes_are_the_bones_and_frames_an_edit_turned(walk):
    skeleton, motion, _ = walk
    popped = compare.changes(skeleton, _popped(motion), motion)
    assert set(popped.bones) == {"lfemur"} and np.flatnonzero(popped.bones["lfemur"]).tolist() == [900, 901, 902, 903]
    assert popped.frame_numbers[popped.frames(["lfemur", "rtibia"])].tolist() == [901, 902, 903, 904]
    faint = motion.copy()
    for bone in ("lhumerus", "rfemur"):
        faint.channels[bone][:, faint.rotation_columns(bone)] += 0.15  # three axes together below CHANGE_DEGREES
    assert compare.changes(skeleton, faint, motion).bones == {}
    moved = motion.copy()
    moved.channels["root"][100:110, 0] += 0.02 / skeleton.units.to_metres  # 2 cm along x
    assert set(compare.changes(skeleton, moved, motion).bones) == {"root"}
    assert compare.changes(skeleton, motion.take(slice(0, 1500)), motion) is None  # other frames: nothing to narrow


def test_with_its_changes_the_comparison_names_only_what_the_edit_changed(hybrid, walk):
    skeleton, motion, original = walk
    edited = corrupt_limb(motion, frames=(300, 500), degrees=2.0)
    result = scoring.score_motion(hybrid, skeleton, edited)
    plain = compare.compare(result, original)
    found = compare.changes(skeleton, edited, motion)
    narrowed = compare.compare(result, original, changed=found)
    assert narrowed.worse and narrowed.drop == plain.drop and narrowed.changed == sorted(found.bones)
    assert {b["bone"] for b in narrowed.bones} <= set(found.bones) & {b["bone"] for b in plain.bones}
    # the windows (2 s each) are cut to the edited frames, 300-500 of the clip's numbering
    assert any(w["start"] < 300 or w["end"] > 500 for w in plain.windows)
    assert narrowed.windows and all(300 <= w["start"] <= w["end"] <= 500 for w in narrowed.windows)
    assert all(set(w["bones"]) <= set(found.bones) for w in narrowed.windows)
    assert json.loads(json.dumps(narrowed.to_json()))["changed"] == narrowed.changed


def test_an_edit_that_is_a_stretch_of_its_original_is_judged_against_that_stretch(hybrid, walk):
    skeleton, motion, original = walk
    trimmed = _popped(motion).take(slice(600, 1500))  # frames 601-1500 of the take, keeping their numbers
    result = scoring.score_motion(hybrid, skeleton, trimmed)
    rescored = []

    def rescore(stretch):
        rescored.append(stretch.frame_numbers[[0, -1]].tolist())
        return scoring.score_motion(hybrid, skeleton, stretch, clip="02_05.amc")

    c = compare.judge(result, skeleton, trimmed, original, motion, rescore)
    assert rescored == [[601, 1500]] and c.against == "02_05.amc"
    assert c.worse and [(w["start"], w["end"], w["bones"]) for w in c.windows] == [(901, 904, ["lfemur"])]
    assert c.notes == ["compared with the original's frames 601-1500, the edit's"] and c.changed == ["lfemur"]
    whole = compare.compare(result, original)  # without judge: compared as whole clips, no frames
    assert whole.windows == [] and "compared as whole clips" in whole.notes[0]
    assert compare.original_stretch(motion, motion) is None  # the same frames: nothing to cut
    assert compare.original_stretch(trimmed, motion.take(slice(0, 1000))) is None  # frames it does not hold
    renumbered = trimmed.copy()  # a stretch renumbered from 1: frames 1-900 of the take do not hold it
    renumbered.frame_numbers = renumbered.frame_numbers - 600
    rescored.clear()
    shifted = compare.judge(scoring.score_motion(hybrid, skeleton, renumbered), skeleton, renumbered, original, motion,
                            rescore)
    assert rescored == [] and shifted.windows == [] and shifted.changed == []
    assert "do not hold the edit" in shifted.notes[0] and "compared as whole clips" in shifted.notes[1]
    # without the original's result, it is scored once: only the stretch, or the whole take when needed
    rescored.clear()
    assert compare.judge(result, skeleton, trimmed, None, motion, rescore).windows == c.windows
    assert rescored == [[601, 1500]]
    rescored.clear()
    edited = scoring.score_motion(hybrid, skeleton, _popped(motion))
    assert compare.judge(edited, skeleton, _popped(motion), None, motion, rescore).worse
    assert rescored == [[int(motion.frame_numbers[0]), int(motion.frame_numbers[-1])]]


def test_each_result_is_compared_at_its_method_files_threshold_and_an_uncalibrated_one_says_so():
    from types import SimpleNamespace

    def result(method, score, threshold):
        return SimpleNamespace(method=method, models={"lfemur.dynamics": score}, window_spans=np.zeros((0, 2), int),
                               window_scores={"lfemur.dynamics": np.zeros(0)}, frame_numbers=np.arange(1, 11),
                               windows=[], clip=f"{method}.amc", drop_threshold=threshold)

    for method, threshold in (("hybrid", -1.263), ("hybrid120", -1.789), ("ens-hmm", None)):
        c = compare.compare(result(method, -1.5, threshold), result(method, 0.0, threshold))
        assert c.threshold == (compare.DROP_THRESHOLD if threshold is None else threshold) and c.drop == -1.5
        assert c.worse is (method != "hybrid120")  # 1.5 lower: beyond the hybrid's -1.26, within hybrid120's -1.79
        assert any("records no comparison threshold" in n for n in c.notes) is (threshold is None)
    assert compare.compare(result("hybrid120", -1.5, -1.789), result("hybrid120", 0.0, -1.789), threshold=-1.0).worse


def test_the_shipped_files_thresholds_reach_the_comparison_and_move_with_the_false_alarms(hybrid, walk):
    skeleton, motion, original = walk
    recorded = hybrid.info["validation"]["comparison"]
    assert original.drop_threshold == recorded["threshold"] and -2.0 < recorded["threshold"] < -0.5
    edited = scoring.score_motion(hybrid, skeleton, _popped(motion, degrees=12.0))
    assert compare.compare(edited, original).threshold == recorded["threshold"]
    few = [scoring.score_motion(hybrid, skeleton, m, false_alarms=0.05) for m in (_popped(motion, degrees=12.0), motion)]
    c = compare.compare(*few)
    assert c.threshold == few[0].drop_threshold < recorded["threshold"]  # fewer harmless edits called worse
    harmless = np.asarray(recorded["harmless_drops"])
    assert np.mean(harmless < c.threshold) == pytest.approx(0.05, abs=0.5 / harmless.size + 1e-9)