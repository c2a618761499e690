"""Thresholds at a chosen share of false alarms (naturalness_addon/operating_point.py): from the validation
scores each shipped method file records, through scoring, the CLI and the batch report."""
import json
import subprocess
import sys

import numpy as np
import pytest

from naturalness_addon import ensemble, operating_point, scoring, validation
from naturalness_addon.core.amc import write_amc

from .conftest import REPO, load_trial
from .tiny_method import corrupt_limb

SHIPPED = sorted(p.stem for p in (REPO / "models").glob("*.npz"))


@pytest.fixture(scope="module")
def hybrid():
    return scoring.load_method("hybrid", REPO / "models")


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_file_records_the_scores_its_thresholds_come_from(name):
    method = ensemble.load(ensemble.method_path(REPO / "models", name))
    recorded = method.info["validation"]["operating"]
    natural, defects = recorded["natural_clip_scores"], recorded["defect_clip_scores"]
    assert natural == sorted(natural) and defects == sorted(defects)
    assert len(natural) == method.info["validation"]["excerpts"]["natural"]
    # the equal error threshold of those scores is the file's threshold: they are the scores it was set on
    assert ensemble.equal_error_threshold(natural, defects)[0] == pytest.approx(method.threshold, abs=1e-12)
    q = np.asarray(recorded["natural_window_quantiles"])
    assert q.shape == operating_point.WINDOW_QUANTILES.shape and np.all(np.diff(q) >= 0)


def test_a_share_of_false_alarms_moves_both_thresholds_and_leaves_the_loaded_method_alone(hybrid):
    few, more = operating_point.at_false_alarms(hybrid, 0.01), operating_point.at_false_alarms(hybrid, 0.2)
    assert few.threshold < hybrid.threshold < more.threshold
    assert few.window_threshold < hybrid.window_threshold < more.window_threshold
    assert (few.false_alarms, more.false_alarms, hybrid.false_alarms) == (0.01, 0.2, None)
    assert operating_point.at_false_alarms(hybrid, None) is hybrid
    assert few.members is hybrid.members  # a copy of the thresholds, not of the models
    for method, share in ((few, 0.01), (more, 0.2)):
        assert operating_point.natural_failed(method) == pytest.approx(share, abs=0.006)  # whole clips of 88
    assert operating_point.caught(few) < operating_point.caught(hybrid) < operating_point.caught(more)
    windows = operating_point.WINDOW_QUANTILES
    recorded = np.asarray(hybrid.info["validation"]["operating"]["natural_window_quantiles"])
    assert np.interp(more.window_threshold, recorded, windows) == pytest.approx(0.2, abs=1e-3)


def test_a_method_is_loaded_at_a_share_of_false_alarms_without_moving_the_cached_one(hybrid):
    moved = scoring.load_method("hybrid", REPO / "models", false_alarms=0.01)
    assert moved.false_alarms == 0.01 and moved.threshold == operating_point.at_false_alarms(hybrid, 0.01).threshold
    again = scoring.load_method("hybrid", REPO / "models")
    assert again is hybrid and again.false_alarms is None and again.threshold > moved.threshold
    with pytest.raises(operating_point.OperatingPointError, match="expected a share of natural clips to fail"):
        scoring.load_method("hybrid", REPO / "models", false_alarms=0.7)


def test_the_clip_threshold_lies_between_natural_scores_so_that_the_share_fails():
    scores = np.arange(100.0)[::-1]
    for share in (0.004, 0.01, 0.05, 0.2, 0.49):
        t = operating_point.clip_threshold(scores, share)
        assert np.sum(scores < t) == round(share * 100) and not np.any(scores == t)


def test_a_method_moved_to_another_share_is_never_saved_over_its_file(hybrid, tmp_path):
    with pytest.raises(ensemble.NaturalnessError, match="refusing to save method hybrid with its thresholds moved"):
        operating_point.at_false_alarms(hybrid, 0.05).save(tmp_path / "hybrid.npz")
    assert not (tmp_path / "hybrid.npz").exists()


@pytest.mark.parametrize("share", [0.0, 0.5, -0.1, 1.0, float("nan"), "5"])
def test_a_share_out_of_range_is_refused_with_what_was_expected(hybrid, share):
    with pytest.raises(operating_point.OperatingPointError, match="expected a share of natural clips to fail "
                                                                  "between 0 and 0.5"):
        operating_point.at_false_alarms(hybrid, share)


def test_a_file_without_recorded_scores_says_how_to_record_them(hybrid):
    import dataclasses

    old = dataclasses.replace(hybrid, info={k: v for k, v in hybrid.info.items() if k != "validation"})
    with pytest.raises(operating_point.OperatingPointError, match="--thresholds-only --methods hybrid"):
        operating_point.at_false_alarms(old, 0.01)


def test_a_subtly_shaken_arm_fails_by_default_and_passes_where_few_false_alarms_are_wanted(hybrid, cmu_dir):
    skeleton, motion = load_trial("02_01")
    shaken = corrupt_limb(motion, frames=(100, 300), degrees=2.0)  # noise of 2 degrees on the left arm
    default = scoring.score_motion(hybrid, skeleton, shaken)
    few = scoring.score_motion(hybrid, skeleton, shaken, false_alarms=0.01)
    more = scoring.score_motion(hybrid, skeleton, shaken, false_alarms=0.2)
    assert few.score == default.score == more.score  # the models' verdict on the motion is the same
    assert not default.natural and few.natural and not more.natural
    assert default.windows and not few.windows  # the flagged range needs the stricter window threshold too
    assert (default.false_alarms, few.false_alarms) == (None, 0.01)
    assert few.to_json()["false_alarms"] == 0.01 and default.to_json()["false_alarms"] is None
    assert scoring.score_motion(hybrid, skeleton, motion, false_alarms=0.2).natural  # the walk itself passes


def _run(*args):
    proc = subprocess.run([sys.executable, "-m", "naturalness_addon", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=300)
    return proc.returncode, proc


def test_the_cli_takes_a_percentage_of_false_alarms_and_says_it(cmu_dir, tmp_path):
    skeleton, motion = load_trial("02_01")
    clip = tmp_path / "02_01.amc"
    write_amc(clip, corrupt_limb(motion, frames=(100, 300), degrees=2.0))
    (tmp_path / "02.asf").write_bytes((cmu_dir / "subjects" / "02" / "02.asf").read_bytes())
    code, proc = _run("score", "--json", clip)
    assert code == 1 and json.loads(proc.stdout)["false_alarms"] is None
    code, proc = _run("score", "--json", "--false-alarms", "1", clip)
    out = json.loads(proc.stdout)
    assert code == 0 and out["natural"] and out["false_alarms"] == 0.01
    code, proc = _run("score", "--false-alarms", "1", clip)
    assert "at 1% false alarms" in proc.stdout
    code, proc = _run("validate", "--false-alarms", "1", "--report", tmp_path / "r.json", tmp_path)
    report = json.loads((tmp_path / "r.json").read_text())
    assert code == 0 and report["false_alarms"] == 0.01 and "at 1% false alarms" in proc.stdout
    assert validation.exit_status(report) == 0
    for bad in ("0", "50", "five"):
        code, proc = _run("score", "--false-alarms", bad, clip)
        assert code == 2 and "expected a percentage of natural clips to fail, above 0 and below 50" in proc.stderr


def test_the_accuracy_report_measures_each_method_at_the_reported_shares(hybrid):
    import dataclasses

    from naturalness_addon.evaluation import benchmark

    points = benchmark.operating_points(hybrid)
    assert [p["false_alarms"] for p in points] == list(benchmark.REPORTED_FALSE_ALARMS)
    for p in points:
        moved = operating_point.at_false_alarms(hybrid, p["false_alarms"])
        assert p["threshold"] == moved.threshold
        assert p["validation_natural_failed"] == operating_point.natural_failed(moved)
    assert benchmark.operating_points(dataclasses.replace(hybrid, info={})) == []


def test_the_accuracy_bench_can_score_at_a_share_of_false_alarms(hybrid, cmu_dir, tmp_path, capsys):
    from naturalness_addon.__main__ import main
    from naturalness_addon.evaluation import benchmark

    from .tiny_method import save_tiny_method

    (scorer, info), = benchmark.method_scorers(["hybrid"], REPO / "models", false_alarms=0.01).values()
    skeleton, motion = load_trial("02_01")
    result = scorer(skeleton, motion)
    assert result.threshold == info["threshold"] == operating_point.at_false_alarms(hybrid, 0.01).threshold
    assert result.false_alarms == 0.01
    assert [p["threshold"] for p in info["operating_points"]] == [p["threshold"] for p in
                                                                  benchmark.operating_points(hybrid)]
    models = tmp_path / "models"
    save_tiny_method(models)  # a file without recorded validation scores
    status = main(["bench", "accuracy", "--quick", "--out", str(tmp_path / "out"), "--models-dir", str(models),
                   "--false-alarms", "1", "--data", str(cmu_dir)])
    assert status == 2 and "--thresholds-only --methods ens-hmm" in capsys.readouterr().err
