"""The smooth CLI: the jumps a clip's score finds are bridged in a copy written to another folder, which is
scored again; the input is never touched, and a clip without jumps is not written."""
import hashlib
import re
import subprocess
import sys

import numpy as np
import pytest

from naturalness_addon.core.amc import parse_amc, write_amc
from naturalness_addon.core.asf import parse_asf
from naturalness_addon.evaluation import defects as dfx
from naturalness_addon.key_repair import KeyRepairError, smoothed_motion

from .conftest import REPO, load_trial


def run_smooth(*args):
    proc = subprocess.run([sys.executable, "-m", "naturalness_addon", "smooth", *map(str, args)],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    return proc.returncode, proc


@pytest.fixture(scope="module")
def clips(cmu_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("clips")
    (folder / "02.asf").symlink_to(cmu_dir / "subjects" / "02" / "02.asf")
    skeleton, motion = load_trial("02_05")
    popped = motion.copy()
    for bone, start in (("rhumerus", 400), ("lfemur", 900)):  # a pop of 30 degrees, 4 frames (one 30 Hz row)
        popped.channels[bone][start:start + 4, popped.rotation_columns(bone)[0]] += 30.0
    write_amc(folder / "02_81.amc", popped)
    write_amc(folder / "02_82.amc", motion)
    flipped = dfx.make_defect("euler_flip", skeleton, motion, 2, np.random.default_rng(4))
    write_amc(folder / "02_83.amc", flipped.motion)
    return {"popped": folder / "02_81.amc", "natural": folder / "02_82.amc", "flipped": folder / "02_83.amc",
            "flip": flipped, "motion": motion, "folder": folder}


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_popped_clip_is_written_smoothed_and_natural_and_the_input_is_untouched(clips, tmp_path):
    before = _digest(clips["popped"])
    status, proc = run_smooth("--out", tmp_path / "out", clips["popped"], clips["natural"])
    assert status == 0, proc.stderr
    assert _digest(clips["popped"]) == before
    popped_line, natural_line = proc.stdout.strip().splitlines()
    assert "2 jump(s) bridged (rhumerus 401-404, lfemur 901-904)" in popped_line and ": natural score" in popped_line
    assert "no jumps to smooth (natural" in natural_line and "not written" in natural_line
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["02_81.amc"]
    skeleton = parse_asf(clips["folder"] / "02.asf")
    out = parse_amc(tmp_path / "out" / "02_81.amc", skeleton)
    original = clips["motion"]
    bridged = np.zeros(original.n_frames, dtype=bool)
    for start in (400, 900):
        bridged[start - 2:start + 6] = True  # the jump's frames and half a row (2 frames) either side
    for bone, values in out.channels.items():
        np.testing.assert_allclose(values[~bridged], original.channels[bone][~bridged], atol=1e-9)
        assert np.abs(values[bridged] - original.channels[bone][bridged]).max() < 2.0  # degrees: the capture's way


def test_an_output_folder_that_would_overwrite_the_input_is_refused(clips):
    before = _digest(clips["popped"])
    status, proc = run_smooth("--out", clips["folder"], clips["popped"])
    assert status == 2 and "expected --out to be another folder than the clip's own" in proc.stderr
    assert _digest(clips["popped"]) == before


def test_a_jump_without_frames_either_side_is_refused():
    _, motion = load_trial("02_01")
    frames = motion.frame_numbers
    with pytest.raises(KeyRepairError, match="expected the frames before and after the jump"):
        smoothed_motion(motion, [("rhumerus", int(frames[0]), int(frames[3]))])
    with pytest.raises(KeyRepairError, match="expected a jump on a bone of the clip"):
        smoothed_motion(motion, [("tail", 10, 12)])


def test_an_euler_flip_is_bridged_in_rotation_space_and_the_clip_passes(clips, tmp_path):
    """The flip's two ends whirl through unrelated poses; between them the same rotation is written as the
    other Euler triple. Bridged in rotation space, both ends come back and the clip passes."""
    assert len(clips["flip"].truth.frames) == 2
    status, proc = run_smooth("--out", tmp_path, clips["flipped"])
    line = proc.stdout.strip()
    assert status == 0 and "2 jump(s) bridged" in line and ": natural score" in line, (line, proc.stderr)
    after, was, threshold = (float(x) for x in re.search(
        r"natural score (-?[\d.]+) \(was (-?[\d.]+), threshold (-?[\d.]+)\)", line).groups())
    assert was < threshold <= after  # it failed with the flip and passes without


def test_smooth_scores_at_a_chosen_share_of_false_alarms(clips, tmp_path):
    from naturalness_addon import operating_point, scoring

    status, proc = run_smooth("--out", tmp_path / "out", "--false-alarms", "20", clips["popped"])
    moved = operating_point.at_false_alarms(scoring.load_method("hybrid", REPO / "models"), 0.2)
    assert status == 0, proc.stderr
    assert f"threshold {moved.threshold:.2f})" in proc.stdout and "jump(s) bridged" in proc.stdout
