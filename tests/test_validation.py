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
        "items": 2, "natural": 1, "unnatural": 1, "errors": 0, "compared": 0, "worse": 0}
    assert report["originals"] is None and all(e["original"] is None and e["against"] is None for e in report["items"])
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


# --originals: each edit judged against the clip it was made from (naturalness_addon/originals.py)

@pytest.fixture
def takes(tmp_path):
    """raw/ holds the original take; edited/ a faint edit of it under the same name, a broken-limb edit in a
    subfolder, and a clip with no original (tmp only: CMU data)."""
    subject = NATURAL.split("_")[0]
    raw, edited = tmp_path / "raw", tmp_path / "edited"
    for folder in (raw, edited, edited / "walks"):
        folder.mkdir(parents=True)
        shutil.copy(subject_dir() / f"{subject}.asf", folder / f"{subject}.asf")
    shutil.copy(subject_dir() / f"{NATURAL}.amc.xz", raw / f"{NATURAL}.amc.xz")
    _, motion = load_trial(NATURAL)
    write_amc(edited / f"{NATURAL}.amc", corrupt_limb(motion, degrees=15.0))
    write_amc(edited / "walks" / f"{NATURAL}.amc", corrupt_limb(motion))
    write_amc(edited / "02_77.amc", motion)
    return raw, edited


def test_edits_are_judged_against_the_original_of_their_name(takes):
    raw, edited = takes
    method = tiny_method()
    items, _ = validation.input_items([edited])
    assert [i.key for i in items] == ["02_05", "02_77", "walks/02_05"]
    alone = validation.score_items(method, items)
    report = validation.score_items(method, items, originals=validation_originals(raw))
    assert report["version"] == 2 and report["originals"] == str(raw)
    faint, unpaired, broken = report["items"]
    assert faint["original"] == broken["original"] == str(raw / f"{NATURAL}.amc.xz")
    assert faint["against"]["against"] == str(raw / f"{NATURAL}.amc.xz")
    # the faint edit's own score sits at the natural clip's side of the threshold, but it fell against its original
    assert alone["items"][0]["natural"] is True and faint["against"]["worse"] is True
    assert faint["against"]["drop"] < faint["against"]["threshold"]
    assert {b["bone"] for b in faint["against"]["bones"]} <= set(LEFT_ARM)
    # named where the edit changed the arm: its bones, and frames inside the edited 900-1140
    assert faint["against"]["changed"] == sorted(LEFT_ARM)
    assert faint["against"]["windows"] and all(900 <= w["start"] <= w["end"] <= 1140 for w in faint["against"]["windows"])
    assert broken["against"]["worse"] and broken["natural"] is False
    assert unpaired["original"] is None and unpaired["against"] is None
    assert any("no original named 02_77" in n for n in unpaired["notes"])
    assert report["summary"] == {"items": 3, "natural": 2, "unnatural": 1, "errors": 0, "compared": 2, "worse": 2}
    assert validation.exit_status(report) == 1
    table = validation.format_table(report).splitlines()
    assert table[0].split()[:3] == ["verdict", "score", "change"]
    assert table[1].startswith("WORSE") and table[2].startswith("natural") and table[3].startswith("WORSE")
    assert f"{faint['against']['drop']:+7.2f}" in table[1] and any(b in table[1] for b in LEFT_ARM)
    assert "2 compared with their originals" in table[-1] and "1 without one" in table[-1]
    json.dumps(report)


def validation_originals(folder):
    from naturalness_addon.originals import Originals

    return Originals(folder)


def test_an_original_is_found_by_path_first_and_an_ambiguous_name_is_an_error(takes, tmp_path):
    raw, edited = takes
    (raw / "walks").mkdir()
    shutil.copy(raw / f"{NATURAL}.amc.xz", raw / "walks" / f"{NATURAL}.amc.gz")  # not gzip: never read here
    (raw / "runs").mkdir()
    shutil.copy(raw / f"{NATURAL}.amc.xz", raw / "runs" / f"{NATURAL}.amc.xz")
    originals = validation_originals(raw)
    assert originals.find("walks/02_05") == raw / "walks" / f"{NATURAL}.amc.gz"
    assert originals.find("02_05") == raw / f"{NATURAL}.amc.xz"  # the same path (the top) wins
    assert originals.find("02_77") is None
    (raw / f"{NATURAL}.amc.xz").unlink()
    with pytest.raises(validation.NaturalnessError, match="expected one original named 02_05 under .*found 2"):
        validation_originals(raw).find("02_05")
    (raw / "runs" / f"{NATURAL}.amc").write_text("")
    with pytest.raises(validation.NaturalnessError, match="expected one original per name .*02_05.amc"):
        validation_originals(raw)
    with pytest.raises(validation.NaturalnessError, match="no such folder"):
        validation_originals(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(validation.NaturalnessError, match="found none"):
        validation_originals(tmp_path / "empty")


def test_an_original_that_cannot_be_read_is_its_edits_error_and_an_original_is_not_its_own_edit(takes):
    raw, edited = takes
    (raw / "02_77.amc").write_text("this is not an AMC file\n")
    method = tiny_method()
    report = validation.score_items(method, validation.input_items([edited])[0], originals=validation_originals(raw))
    unreadable = report["items"][1]
    assert unreadable["name"] == "02_77" and unreadable["score"] is None
    assert unreadable["error"].startswith("its original could not be scored: ") and "02_77.amc" in unreadable["error"]
    assert validation.exit_status(report) == 2
    itself = validation.score_items(method, validation.input_items([raw / f"{NATURAL}.amc.xz"])[0],
                                    originals=validation_originals(raw))["items"][0]
    assert itself["against"] is None and "its own original" in itself["notes"][-1]


def test_cli_originals_exit_status_and_errors(takes, models, tmp_path):
    raw, edited = takes
    before = digest(raw), digest(edited)
    faint = edited / f"{NATURAL}.amc"
    run = _cli("--models", models, "--originals", raw, "--json", faint, cwd=tmp_path)
    assert run.returncode == 1, run.stderr  # natural alone, worse than its original
    item = json.loads(run.stdout)["items"][0]
    assert item["natural"] is True and item["against"]["worse"] is True
    assert _cli("--models", models, faint, cwd=tmp_path).returncode == 0  # alone it passes
    # a broken clip fails alone, but passes beside an original as broken as it is (the edit changed nothing)
    broken = edited / "walks" / f"{NATURAL}.amc"
    assert _cli("--models", models, broken, cwd=tmp_path).returncode == 1
    copies = tmp_path / "copies"
    copies.mkdir()
    shutil.copy(broken, copies / broken.name)
    shutil.copy(edited / "walks" / "02.asf", copies / "02.asf")
    same = _cli("--models", models, "--originals", copies, broken, cwd=tmp_path)
    assert same.returncode == 0, same.stdout + same.stderr
    assert same.stdout.startswith("verdict") and "\nno worse " in same.stdout and "0 worse" in same.stdout
    missing = _cli("--models", models, "--originals", tmp_path / "nowhere", faint, cwd=tmp_path)
    assert missing.returncode == 2 and "expected a folder of original clips for --originals" in missing.stderr
    assert (digest(raw), digest(edited)) == before


def test_an_original_is_read_once_for_the_edits_made_from_it_and_only_the_last_few_are_kept(takes, monkeypatch):
    from naturalness_addon import scoring

    raw, edited = takes
    reads = []
    real = scoring.read_clip
    monkeypatch.setattr(scoring, "read_clip", lambda path, *a, **k: reads.append(str(path)) or real(path, *a, **k))
    items = validation.input_items([edited / f"{NATURAL}.amc", edited / "walks" / f"{NATURAL}.amc"])[0]
    report = validation.score_items(tiny_method(), items, originals=validation_originals(raw))
    assert [r for r in reads if r.startswith(str(raw))] == [str(raw / f"{NATURAL}.amc.xz")]  # two edits, one read
    assert report["summary"]["compared"] == 2
    monkeypatch.setattr(validation._OriginalScores, "KEPT", 0)  # nothing kept: read again, results the same
    reads.clear()
    again = validation.score_items(tiny_method(), items, originals=validation_originals(raw))
    assert len([r for r in reads if r.startswith(str(raw))]) == 2
    assert [e["against"]["drop"] for e in again["items"]] == [e["against"]["drop"] for e in report["items"]]
