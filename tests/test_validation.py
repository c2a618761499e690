"""Batch validation of folders of clips: the JSON report, the table, exit statuses, untouched inputs."""
import hashlib
import json
import os
import shutil
import subprocess
import sys

import pytest

from naturalness_addon import validation
from naturalness_addon.core.amc import write_amc

from tests.conftest import REPO, load_trial
from tests.tiny_method import LEFT_ARM, NATURAL, corrupt_limb, save_tiny_method, subject_dir, tiny_method


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    save_tiny_method(folder)
    return folder


@pytest.fixture
def clips(tmp_path):
    """02.asf, the natural clip, a copy with a noisy left arm, all in one folder (tmp only: CMU data)."""
    folder = tmp_path / "clips"
    (folder / "more").mkdir(parents=True)
    subject = NATURAL.split("_")[0]
    shutil.copy(subject_dir() / f"{subject}.asf", folder / f"{subject}.asf")
    shutil.copy(subject_dir() / f"{NATURAL}.amc.xz", folder / f"{NATURAL}.amc.xz")
    shutil.copy(subject_dir() / f"{subject}.asf", folder / "more" / f"{subject}.asf")
    _, motion = load_trial(NATURAL)
    write_amc(folder / "more" / f"{subject}_91.amc", corrupt_limb(motion))
    return folder


def digest(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_folder_report_names_the_unnatural_clip_and_its_limb(clips, models):
    items, errors = validation.input_items([clips])
    assert errors == [] and [i.name for i in items] == [NATURAL, "02_91"]
    report = validation.score_items(tiny_method(), items, inputs=[clips])
    assert report["schema"] == validation.SCHEMA and report["summary"] == {
        "items": 2, "natural": 1, "unnatural": 1, "errors": 0}
    good, bad = report["items"]
    assert good["natural"] is True and good["flagged_bones"] == [] and good["windows"] == [] and good["notes"] == []
    assert bad["natural"] is False and bad["error"] is None
    assert {b["bone"] for b in bad["flagged_bones"]} <= set(LEFT_ARM) and bad["flagged_bones"]
    # the flagged frames lie mostly inside the corrupted ones (900-1140) and cover most of them
    flagged = {f for w in bad["windows"] for f in range(w["start"], w["end"] + 1)}
    corrupted = set(range(900, 1141))
    assert len(flagged & corrupted) >= 0.6 * len(flagged) and len(flagged & corrupted) >= 0.6 * len(corrupted)
    assert validation.exit_status(report) == 1
    table = validation.format_table(report).splitlines()
    assert table[1].startswith("natural") and table[2].startswith("UNNATURAL") and "02_91" in table[2]
    first = bad["windows"][0]
    assert f"{first['start']}-{first['end']} ({first['why']})" in table[2] and first["why"]
    assert table[-1].startswith("2 scored with ens-hmm") and "1 unnatural" in table[-1]
    json.dumps(report)  # plain types throughout


def test_clips_are_read_at_the_frame_rate_given(clips):
    """AMC files do not record their rate: --frame-rate (validate's frame_rate) reaches every clip's load."""
    default = {i.name: i.load()[1].frame_rate for i in validation.input_items([clips])[0]}
    given = {i.name: i.load()[1].frame_rate for i in validation.input_items([clips], frame_rate=24.0)[0]}
    assert default == {NATURAL: 120.0, "02_91": 120.0} and given == {NATURAL: 24.0, "02_91": 24.0}


def test_a_broken_clip_is_an_error_entry_and_the_others_are_still_scored(clips):
    (clips / "02_92.amc").write_text("this is not an AMC file\n")
    report = validation.score_items(tiny_method(), validation.input_items([clips])[0])
    by_name = {e["name"]: e for e in report["items"]}
    assert by_name["02_92"]["error"] and "expected" in by_name["02_92"]["error"] and by_name["02_92"]["score"] is None
    assert by_name[NATURAL]["natural"] is True and by_name["02_91"]["natural"] is False
    assert validation.exit_status(report) == 2


def test_inputs_that_are_not_clips_folders_or_blends_are_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / "empty").mkdir()
    (tmp_path / "scene.blend").write_bytes(b"BLENDER")
    items, errors = validation.input_items([tmp_path / "notes.txt", tmp_path / "empty", tmp_path / "scene.blend",
                                            tmp_path / "gone.amc"])
    assert items == [] and len(errors) == 4
    assert "expected a folder, a clip" in errors[0]["error"]
    assert "found none" in errors[1]["error"]
    assert "needs Blender's bpy" in errors[2]["error"]
    assert "no such file" in errors[3]["error"]
    assert validation.exit_status(validation.make_report("ens-hmm", 0.0, errors)) == 2
    assert validation.exit_status(validation.make_report("ens-hmm", 0.0, [])) == 2  # nothing scored


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    # the tiny models folder holds ens-hmm only
    return subprocess.run([sys.executable, "-m", "naturalness_addon", "validate", "--method", "ens-hmm", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def test_cli_exit_statuses_report_progress_and_untouched_inputs(clips, models, tmp_path):
    before = digest(clips)
    report_path = tmp_path / "report.json"
    run = _cli("--models", models, "--report", report_path, clips, cwd=tmp_path)
    assert run.returncode == 1, run.stderr
    assert "[1/2]" in run.stderr and "[2/2]" in run.stderr  # progress on stderr, not stdout
    assert "UNNATURAL" in run.stdout and "[1/2]" not in run.stdout
    report = json.loads(report_path.read_text())
    assert report["summary"]["unnatural"] == 1 and report["inputs"] == [str(clips)]
    assert digest(clips) == before

    natural_only = _cli("--models", models, "--json", clips / f"{NATURAL}.amc.xz", cwd=tmp_path)
    assert natural_only.returncode == 0, natural_only.stderr
    assert json.loads(natural_only.stdout)["items"][0]["natural"] is True

    no_models = _cli("--models", tmp_path / "nowhere", clips, cwd=tmp_path)
    assert no_models.returncode == 2 and "expected a trained model file" in no_models.stderr

    (clips / "02_93.amc.gz").write_bytes(b"\x1f\x8bbroken")
    broken = _cli("--models", models, clips, cwd=tmp_path)
    assert broken.returncode == 2 and "02_93" in broken.stderr and "UNNATURAL" in broken.stdout
