"""Headless batch validation of a .blend: the ``-c naturalness`` callback in-process, and the same through
subprocesses (the bpy module cannot parse ``blender -c``; ``python -m naturalness_addon.blender.cli_command``
does what Blender does: open the file, register, call the command)."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys

import bpy
import pytest

import naturalness_addon
from naturalness_addon.blender import cli_command, import_asf_amc, registration
from naturalness_addon.core.amc import write_amc
from tests.conftest import REPO, load_trial
from tests.tiny_method import LEFT_ARM, NATURAL, corrupt_limb, save_tiny_method, subject_dir


@pytest.fixture(scope="module")
def blend(tmp_path_factory):
    """A .blend with one armature and two actions: the natural clip and a copy with a noisy left arm."""
    folder = tmp_path_factory.mktemp("blend")
    models = folder / "models"
    save_tiny_method(models)
    shutil.copy(subject_dir() / "02.asf", folder / "02.asf")
    _, motion = load_trial(NATURAL)
    write_amc(folder / "02_91.amc", corrupt_limb(motion))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    import_asf_amc.load(asf_path=folder / "02.asf", amc_paths=[subject_dir() / f"{NATURAL}.amc.xz", folder / "02_91.amc"],
                        frame_rate_mode="SET_SCENE_FPS")
    path = folder / "two_takes.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return path, models


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_command_is_registered_with_the_add_on():
    if not registration._done:
        naturalness_addon.register()
    assert cli_command._handle is not None
    naturalness_addon.unregister()
    assert cli_command._handle is None
    naturalness_addon.register()
    assert cli_command._handle is not None


def test_callback_scores_every_action_of_the_open_file(blend, tmp_path, capsys):
    path, models = blend
    before = digest(path)
    bpy.ops.wm.open_mainfile(filepath=str(path))
    report_path = tmp_path / "report.json"
    status = cli_command.execute(["validate", "--method", "ens-hmm", "--models", str(models), "--report",
                                  str(report_path)])
    out = capsys.readouterr()
    assert status == 1
    report = json.loads(report_path.read_text())
    by_name = {e["name"]: e for e in report["items"]}
    assert set(by_name) == {f"02/{NATURAL}", "02/02_91"}
    assert by_name[f"02/{NATURAL}"]["natural"] is True and by_name["02/02_91"]["natural"] is False
    assert {b["bone"] for b in by_name["02/02_91"]["flagged_bones"]} <= set(LEFT_ARM)
    assert all(e["kind"] == "action" and e["source"].startswith(str(path)) for e in report["items"])
    assert "UNNATURAL" in out.out and "[1/2]" in out.err
    assert digest(path) == before and not path.with_suffix(".blend1").exists()


def test_callback_errors_and_help(blend, capsys):
    _, models = blend
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert cli_command.execute(["validate", "--method", "ens-hmm", "--models", str(models)]) == 2  # no file open
    assert "expected a .blend file" in capsys.readouterr().err
    assert cli_command.execute([]) == 2
    assert cli_command.execute(["validate", "--models", str(models / "nowhere"), str(blend[0])]) == 2
    assert "expected a trained model file" in capsys.readouterr().err


def test_callback_takes_a_share_of_false_alarms(blend, tmp_path, capsys):
    path, models = blend
    bpy.ops.wm.open_mainfile(filepath=str(path))
    report_path = tmp_path / "report.json"
    status = cli_command.execute(["validate", "--method", "hybrid", "--false-alarms", "1", "--report", str(report_path)])
    report = json.loads(report_path.read_text())
    assert status == 1 and report["false_alarms"] == 0.01 and "at 1% false alarms" in capsys.readouterr().out
    by_name = {e["name"]: e for e in report["items"]}
    assert by_name[f"02/{NATURAL}"]["natural"] is True and by_name["02/02_91"]["natural"] is False
    # a file that does not record its validation scores cannot move its thresholds, and says how to record them
    assert cli_command.execute(["validate", "--method", "ens-hmm", "--models", str(models), "--false-alarms", "1"]) == 2
    assert "--thresholds-only --methods ens-hmm" in capsys.readouterr().err


def test_callback_pairs_actions_with_originals_by_their_names(blend, tmp_path, capsys):
    """--originals DIR: each action is judged against the clip of its name under DIR."""
    path, models = blend
    originals = tmp_path / "raw"
    originals.mkdir()
    shutil.copy(subject_dir() / "02.asf", originals / "02.asf")
    shutil.copy(subject_dir() / f"{NATURAL}.amc.xz", originals / f"{NATURAL}.amc.xz")
    bpy.ops.wm.open_mainfile(filepath=str(path))
    args = ["validate", "--method", "ens-hmm", "--models", str(models), "--originals", str(originals), "--json"]
    assert cli_command.execute(args) == 1  # 02_91 has no original: judged alone, and it is unnatural
    by_name = {e["name"]: e for e in json.loads(capsys.readouterr().out)["items"]}
    natural, broken = by_name[f"02/{NATURAL}"], by_name["02/02_91"]
    assert natural["original"] == str(originals / f"{NATURAL}.amc.xz") and natural["against"]["worse"] is False
    assert abs(natural["against"]["drop"]) < 0.05  # the imported action is the clip it was imported from
    assert broken["against"] is None and any("no original named 02_91" in n for n in broken["notes"])
    _, motion = load_trial(NATURAL)
    write_amc(originals / "02_91.amc", corrupt_limb(motion))  # its original as broken as it is
    assert cli_command.execute(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["summary"]["compared"] == 2 and report["summary"]["worse"] == 0


def _run(args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def test_blender_style_command_in_a_subprocess(blend, tmp_path):
    path, models = blend
    before = digest(path)
    run = _run(["-m", "naturalness_addon.blender.cli_command", str(path), "validate", "--method", "ens-hmm", "--models",
                str(models)],
               tmp_path)
    assert run.returncode == 1, run.stderr[-2000:]
    lines = run.stdout.strip().splitlines()
    assert any(line.startswith("UNNATURAL") and "02_91" in line for line in lines)
    assert lines[-1].startswith("2 scored with ens-hmm")
    assert digest(path) == before


def test_python_cli_reads_blend_files_with_the_bpy_module(blend, tmp_path):
    path, models = blend
    run = _run(["-m", "naturalness_addon", "validate", "--json", "--method", "ens-hmm", "--models", str(models), str(path)], tmp_path)
    assert run.returncode == 1, run.stderr[-2000:]
    report = json.loads(run.stdout)
    assert report["summary"] == {"items": 2, "natural": 1, "unnatural": 1, "errors": 0, "compared": 0,
                                 "worse": 0}


def test_validate_all_actions_operator_writes_the_report(blend, tmp_path):
    path, models = blend
    bpy.ops.wm.open_mainfile(filepath=str(path))
    if not registration._done:
        naturalness_addon.register()
    s = bpy.context.scene.naturalness_scoring
    s.model_source, s.user_models_dir, s.method = "USER", str(models), "ens-hmm"  # the tiny models' method
    out = tmp_path / "from_panel.json"
    assert bpy.ops.naturalness.validate_file(filepath=str(out)) == {"FINISHED"}
    report = json.loads(out.read_text())
    assert report["summary"] == {"items": 2, "natural": 1, "unnatural": 1, "errors": 0, "compared": 0, "worse": 0}
    raw = tmp_path / "raw"
    raw.mkdir()
    shutil.copy(subject_dir() / "02.asf", raw / "02.asf")
    shutil.copy(subject_dir() / f"{NATURAL}.amc.xz", raw / "02_91.amc.xz")  # 02_91's original: the natural take
    assert bpy.ops.naturalness.validate_file(filepath=str(out), originals=str(raw)) == {"FINISHED"}
    broken = {e["name"]: e for e in json.loads(out.read_text())["items"]}["02/02_91"]
    assert broken["against"]["worse"] and {b["bone"] for b in broken["against"]["bones"]} <= set(LEFT_ARM)
    s.validate_originals = str(raw)  # the panel's Originals folder, when the operator is given none
    assert bpy.ops.naturalness.validate_file(filepath=str(out)) == {"FINISHED"}
    assert json.loads(out.read_text())["summary"]["worse"] == 1
    s.validate_originals = ""
    with pytest.raises(RuntimeError, match="expected a folder of original clips"):
        bpy.ops.naturalness.validate_file(filepath=str(out), originals=str(tmp_path / "nowhere"))
    written = out.read_bytes()
    s.user_models_dir = ""  # My Models with no folder: refused, not scored with the shipped models
    with pytest.raises(RuntimeError, match="expected a model folder for 'My Models', found none set"):
        bpy.ops.naturalness.validate_file(filepath=str(out))
    assert out.read_bytes() == written  # the last report is untouched
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert not bpy.ops.naturalness.validate_file.poll()  # nothing to validate in an empty file
