"""The scoring CLI's contract, run as other tools run it: a subprocess, JSON lines, exit statuses 0/1/2.

Uses the shipped models (models/ at the repository root) and clips of a TEST subject (never trained on).
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from naturalness_addon import ensemble
from naturalness_addon.core.amc import format_amc, write_amc

from .conftest import REPO, load_trial

#: The default method's members: the 26 of ens-slds and the 27 of dynamics (18 joints, 2 feet, 6 mirror pairs, flights).
HYBRID_GROUPS = (ensemble.METHODS["ens-slds"][1] + ensemble.METHODS["dynamics"][1] + ensemble.METHODS["retiming120"][1]
                 + ensemble.METHODS["kinks120"][1])

NATURAL = "02_01"  # a walk of test subject 02
FIELDS = {"clip", "method", "score", "threshold", "natural", "models", "flagged_bones", "windows"}


def run_score(*args, cwd=REPO):
    proc = subprocess.run([sys.executable, "-m", "naturalness_addon", "score", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)
    return proc.returncode, [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")], proc


@pytest.fixture(scope="module")
def clips(cmu_dir, tmp_path_factory):
    """The natural clip, a copy with the right arm shaken hard over frames 201-440, and broken files."""
    folder = tmp_path_factory.mktemp("clips")
    (folder / "02.asf").symlink_to(cmu_dir / "subjects" / "02" / "02.asf")
    natural = cmu_dir / "subjects" / "02" / f"{NATURAL}.amc.xz"
    skeleton, motion = load_trial(NATURAL)
    bad = motion.copy()
    rng = np.random.default_rng(0)
    inside = (bad.frame_numbers >= 201) & (bad.frame_numbers <= 440)
    for bone in ("rhumerus", "rradius", "rwrist"):
        bad.channels[bone][inside] += rng.normal(0.0, 25.0, bad.channels[bone][inside].shape)
    write_amc(folder / "02_91.amc", bad)
    (folder / "02_92.amc").write_bytes(np.random.default_rng(1).bytes(3000))
    write_amc(folder / "02_93.amc.gz", motion.take(slice(0, 40)))  # 0.33 s: too short even for one window
    write_amc(folder / "02_96.amc", motion.take(slice(0, 150)))  # 1.25 s: scored as one short window
    text = format_amc(motion).decode().splitlines()
    at = [i for i, line in enumerate(text) if line.startswith("lfemur ")][50]
    text[at] = "lfemur 0 nan 0"
    (folder / "02_94.amc").write_text("\n".join(text) + "\n")
    write_amc(folder / "02_95.amc.gz", motion)
    every_5th = np.arange(0, motion.n_frames, 5)  # as exported from a 24 fps scene, numbered 1, 2, ...
    natural_24, shaken_24 = motion.take(every_5th), bad.take(every_5th)
    for m in (natural_24, shaken_24):
        m.frame_numbers = np.arange(1, m.n_frames + 1)
    write_amc(folder / "02_97.amc", natural_24)
    write_amc(folder / "02_98.amc", shaken_24)
    return {"natural": natural, "shaken": folder / "02_91.amc", "garbage": folder / "02_92.amc",
            "short": folder / "02_93.amc.gz", "nan": folder / "02_94.amc", "gz": folder / "02_95.amc.gz",
            "one_window": folder / "02_96.amc", "natural_24": folder / "02_97.amc", "shaken_24": folder / "02_98.amc",
            "folder": folder}


def test_natural_clip_exits_0_with_every_field(clips):
    status, lines, proc = run_score("--json", clips["natural"])
    assert status == 0, proc.stderr
    assert len(lines) == 1
    result = lines[0]
    assert FIELDS <= set(result)
    assert result["clip"] == str(clips["natural"]) and result["method"] == "hybrid"  # the default
    assert result["natural"] is True and result["score"] >= result["threshold"]
    # the 26 ens-slds members, 45 dynamics members (joints, feet, mirror pairs, flights, oscillations, ranges,
    # twists, roughness), the retiming check and the kink check
    assert len(result["models"]) == len(HYBRID_GROUPS) == 73 and min(result["models"].values()) == pytest.approx(result["score"])
    assert isinstance(result["flagged_bones"], list) and isinstance(result["windows"], list)


def test_shaken_arm_exits_1_and_names_the_arm_and_the_frames(clips):
    status, lines, proc = run_score("--json", clips["shaken"])
    assert status == 1, proc.stderr
    result = lines[0]
    assert result["natural"] is False and result["score"] < result["threshold"]
    flagged = [b["bone"] for b in result["flagged_bones"]]
    assert flagged and set(flagged[:3]) <= {"rhumerus", "rradius", "rwrist"}, flagged
    scores = [b["score"] for b in result["flagged_bones"]]
    assert scores == sorted(scores)  # worst first
    assert result["windows"], "no flagged frame range"
    for w in result["windows"]:
        assert set(w) == {"start", "end", "score", "bones", "member", "why"} and 1 <= w["start"] <= w["end"]
        assert w["member"] in result["models"] and w["why"]  # what gives the range away
    # the shaken frames lie in a flagged window, and the flagged windows stay near them
    assert any(w["start"] <= 300 <= w["end"] for w in result["windows"])
    assert all(w["end"] >= 201 - 60 * 4 and w["start"] <= 440 + 60 * 4 for w in result["windows"])


def test_clips_at_24_fps_are_scored_at_their_rate(clips):
    """--frame-rate 24 (AMC files do not record their rate): the 24 fps clips are brought to 30 Hz by
    interpolation; the natural one is natural, the shaken arm is flagged on its own frames (24 fps numbers)."""
    status, lines, proc = run_score("--json", "--frame-rate", "24", clips["natural_24"], clips["shaken_24"])
    assert status == 1, proc.stderr
    natural, shaken = lines
    assert natural["natural"] is True and shaken["natural"] is False
    assert {b["bone"] for b in shaken["flagged_bones"][:3]} <= {"rhumerus", "rradius", "rwrist"}
    shaken_frames = (201 // 5 + 1, 440 // 5 + 1)  # frames 201-440 at 120 Hz are 41-89 at 24 fps
    assert any(w["start"] <= 60 <= w["end"] for w in shaken["windows"])
    assert all(w["end"] >= shaken_frames[0] - 60 and w["start"] <= shaken_frames[1] + 60 for w in shaken["windows"])
    status, _, proc = run_score("--frame-rate", "fast", clips["natural_24"])
    assert status == 2 and "expected a frame rate in Hz above 0, found 'fast'" in proc.stderr


def test_the_capture_rate_method_scores_120_hz_clips_and_refuses_others(clips):
    status, lines, proc = run_score("--json", "--method", "hybrid120", clips["natural"], clips["shaken"])
    assert status == 1, proc.stderr
    natural, shaken = lines
    assert natural["natural"] is True and len(natural["models"]) == len(HYBRID_GROUPS) + 18  # and the 120 Hz joints
    assert shaken["natural"] is False and any(g.endswith(".dynamics120") for g in shaken["models"])
    status, lines, proc = run_score("--method", "hybrid120", "--frame-rate", "24", clips["natural_24"])
    assert status == 2 and not lines
    assert "expected a clip at 120 Hz (or a multiple)" in proc.stderr and "found one at 24 Hz" in proc.stderr


def test_a_bad_file_among_good_ones_exits_2_and_the_others_are_scored(clips):
    status, lines, proc = run_score("--json", clips["natural"], clips["garbage"], clips["short"], clips["shaken"],
                                    clips["nan"], clips["folder"] / "absent_01.amc", clips["gz"])
    assert status == 2
    assert [line["clip"] for line in lines] == [str(clips["natural"]), str(clips["shaken"]), str(clips["gz"])]
    assert lines[2]["score"] == pytest.approx(lines[0]["score"], abs=1e-6)  # the same motion, gzipped AMC
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 4
    assert str(clips["garbage"]) in errors[0]
    assert str(clips["short"]) in errors[1] and "at least 0.5 s" in errors[1] and "found 40 frames" in errors[1]
    assert str(clips["nan"]) in errors[2] and "finite" in errors[2]
    assert "absent_01" in errors[3]


def test_a_clip_shorter_than_a_window_is_scored_with_a_note(clips):
    status, lines, proc = run_score("--json", clips["one_window"])
    assert status in (0, 1), proc.stderr
    result = lines[0]
    assert np.isfinite(result["score"]) and len(result["models"]) == len(HYBRID_GROUPS)
    assert result["notes"] and "scored as one window of 1.2" in result["notes"][0]
    status, _, proc = run_score(clips["one_window"])
    assert "note: shorter than the method's 2 s window" in proc.stdout


def test_skeleton_that_is_not_cmus_is_an_error(clips, tmp_path):
    asf = (clips["folder"] / "02.asf").read_text().replace("rfemur", "femur_r")
    (tmp_path / "other.asf").write_text(asf)
    status, lines, proc = run_score("--json", "--asf", tmp_path / "other.asf", clips["natural"])
    assert status == 2 and not lines
    assert "rfemur" in proc.stderr or "femur_r" in proc.stderr


def test_human_readable_table_and_other_method(clips):
    status, lines, proc = run_score("--method", "naive_bayes", clips["natural"])
    assert status in (0, 1) and not lines
    assert proc.stdout.count("\n") == 1 and "score" in proc.stdout and "threshold" in proc.stdout


def test_missing_models_folder_is_an_error(clips, tmp_path):
    status, lines, proc = run_score("--models", tmp_path, "--json", clips["natural"])
    assert status == 2 and not lines and "train" in proc.stderr
