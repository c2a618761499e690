"""The comparison's threshold recorded in a method file (`train --comparison-only`, ``comparison_calibration``)
and read back at the file's operating point or a chosen share of false alarms (``operating_point.drop_threshold``)."""
import dataclasses
import json

import numpy as np
import pytest

from naturalness_addon import comparison_calibration, ensemble, operating_point, scoring, training
from naturalness_addon.core.errors import NaturalnessError
from naturalness_addon.evaluation import suite as suite_mod

from .conftest import REPO, load_trial
from .tiny_method import NATURAL, save_tiny_method


def _arrays(path):
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k].copy() for k in npz.files if k != "header"}


@pytest.mark.parametrize("name", sorted(p.stem for p in (REPO / "models").glob("*.npz")))
def test_every_shipped_file_records_the_comparison_its_threshold_comes_from(name):
    method = ensemble.load(ensemble.method_path(REPO / "models", name))
    recorded = method.info["validation"]["comparison"]
    harmless, defects = recorded["harmless_drops"], recorded["defect_drops"]
    assert harmless == sorted(harmless) and defects == sorted(defects)
    assert len(harmless) == sum(recorded["suite"]["harmless"].values()) and len(defects) == recorded["suite"]["defects"]
    assert recorded["suite"]["subjects"] == method.info["split"]["validation"]  # never the test subjects
    assert recorded["suite"]["seeds"] == list(comparison_calibration.SUITE_SEEDS)
    assert ensemble.equal_error_threshold(harmless, defects)[0] == pytest.approx(recorded["threshold"], abs=1e-12)
    assert operating_point.drop_threshold(method) == recorded["threshold"]
    # fewer false alarms: a lower threshold, fewer harmless edits and fewer defects called worse
    few, more = (operating_point.at_false_alarms(method, s) for s in (0.05, 0.3))
    assert operating_point.drop_threshold(few) < operating_point.drop_threshold(more)
    assert operating_point.comparison_caught(few) <= operating_point.comparison_caught(more)
    drops = np.asarray(harmless)
    for moved, share in ((few, 0.05), (more, 0.3)):  # that share of the harmless edits, in whole edits
        k = int(round(share * drops.size))
        below = int(np.sum(drops < operating_point.drop_threshold(moved)))
        # k of them, or fewer where edits tie with the k-th (the thesis's methods: drops of exactly 0)
        assert below == k or (below < k and drops[below] == drops[k - 1])
    if name == "hybrid":  # its equal error rate calls about a fifth of the harmless edits worse
        assert operating_point.drop_threshold(few) < recorded["threshold"] < operating_point.drop_threshold(more)


def test_a_file_without_a_recorded_comparison_has_no_threshold_of_its_own(tmp_path):
    method = ensemble.load(save_tiny_method(tmp_path))
    assert operating_point.drop_threshold(method) is None and operating_point.comparison_caught(method) is None
    skeleton, motion = load_trial(NATURAL)
    assert scoring.score_motion(method, skeleton, motion).drop_threshold is None


def test_the_comparison_is_calibrated_on_a_suite_of_the_files_validation_subjects_and_nothing_else_changes(
        tmp_path, cmu_dir):
    models = tmp_path / "models"
    path = save_tiny_method(models)
    method = ensemble.load(path)
    method.info["split"] = {"train": ["08", "09"], "validation": ["02"], "test": ["49"]}
    method.save(path)
    before = _arrays(path)
    config = suite_mod.SuiteConfig.quick(kinds=("pops", "frozen_joint"), n_sources=4)
    said, stages = [], set()
    out = comparison_calibration.calibrate_comparison(models, cmu_dir, ["ens-hmm"], suite_config=config, log=said.append,
                                                      seeds=(suite_mod.DEFAULT_SEED, 7),
                                                      progress=lambda done, total, label: stages.add(label))
    assert stages == {"writing the suite", "scoring the suite"}  # a progress bar moves while the suite is built too
    loaded = ensemble.load(path)
    recorded = loaded.info["validation"]["comparison"]
    assert recorded == json.loads(json.dumps(out["ens-hmm"]))
    harmless, defects = recorded["harmless_drops"], recorded["defect_drops"]
    assert len(defects) == recorded["suite"]["defects"] == 8  # two seeds, two kinds at two severities
    assert harmless and set(recorded["suite"]["harmless"]) <= {"small_noise", "good_transition"}
    assert recorded["suite"]["subjects"] == ["02"] and recorded["suite"]["seeds"] == [suite_mod.DEFAULT_SEED, 7]
    assert sum("building the accuracy suite" in m for m in said) == 2
    assert recorded["threshold"] == ensemble.equal_error_threshold(harmless, defects)[0]
    assert min(defects) < -1.0 < max(harmless) <= 0.0  # a defect falls far; invisible noise barely moves
    assert "comparison threshold" in said[-1]
    arrays = _arrays(path)  # only the header changed: no model refitted
    assert arrays.keys() == before.keys() and all(np.array_equal(arrays[k], before[k]) for k in arrays)
    skeleton, motion = load_trial(NATURAL)
    assert scoring.score_motion(loaded, skeleton, motion).drop_threshold == recorded["threshold"]
    moved = dataclasses.replace(loaded, false_alarms=0.2)  # the tiny file records no clip scores to move
    assert operating_point.drop_threshold(moved) == operating_point.clip_threshold(harmless, 0.2)

    # a suite of other subjects (the test subjects, say) is refused, and the file is left as it was
    other = tmp_path / "other"
    suite_mod.generate_suite(cmu_dir, other, suite_mod.SuiteConfig.quick(subjects=("49",), kinds=("pops",), n_sources=2))
    written = path.read_bytes()
    with pytest.raises(NaturalnessError, match="expected a suite of its validation subjects 02, found one of 49"):
        comparison_calibration.calibrate_comparison(models, cmu_dir, ["ens-hmm"], suite_dirs=[other], log=said.append)
    assert path.read_bytes() == written


def test_train_comparison_only_takes_a_built_suite_and_refuses_one_of_other_subjects(tmp_path, cmu_dir, capsys):
    from naturalness_addon.__main__ import main

    models = tmp_path / "models"
    path = save_tiny_method(models)
    method = ensemble.load(path)
    method.info["split"] = {"train": ["08", "09"], "validation": ["49"], "test": ["02"]}
    method.save(path)
    built = tmp_path / "suite"
    suite_mod.generate_suite(cmu_dir, built, suite_mod.SuiteConfig.quick(subjects=("49",), kinds=("pops",), n_sources=2))
    argv = ["train", "--comparison-only", "--methods", "ens-hmm", "--out", str(models), "--data", str(cmu_dir)]
    assert main(argv + ["--suite", str(built)]) == 0
    recorded = ensemble.load(path).info["validation"]["comparison"]
    assert recorded["suite"]["subjects"] == ["49"] and len(recorded["defect_drops"]) == 2  # the suite given, alone
    assert recorded["suite"]["seeds"] == [suite_mod.DEFAULT_SEED]
    method = ensemble.load(path)
    method.info["split"]["validation"] = ["02"]  # the suite is now of another file's subjects
    method.save(path)
    written = path.read_bytes()
    assert main(argv + ["--suite", str(built)]) == 2
    assert "expected a suite of its validation subjects 02, found one of 49" in capsys.readouterr().err
    assert path.read_bytes() == written
    assert main(["train", "--suite", str(built), "--out", str(models)]) == 2  # nothing trained over the files
    assert "expected --suite with --comparison-only" in capsys.readouterr().err
    assert main(argv + ["--thresholds-only"]) == 2
    assert "expected one of --thresholds-only and --comparison-only, found both" in capsys.readouterr().err
    assert path.read_bytes() == written


def test_thresholds_recomputed_record_the_comparison_again_on_the_new_scores(tmp_path, cmu_dir):
    models = tmp_path / "models"
    path = save_tiny_method(models)
    method = ensemble.load(path)
    method.info["split"] = {"train": ["08", "09"], "validation": ["49"], "test": ["02"]}
    method.save(path)
    config = suite_mod.SuiteConfig.quick(subjects=("49",), kinds=("pops",), n_sources=2)
    comparison_calibration.calibrate_comparison(models, cmu_dir, ["ens-hmm"], suite_config=config, log=lambda m: None)
    said = []
    training.rethreshold(models, cmu_dir, ["ens-hmm"], log=said.append, comparison_config=config)
    again = ensemble.load(path)
    recorded = again.info["validation"]["comparison"]
    assert "operating" in again.info["validation"] and len(recorded["defect_drops"]) == 2 * 3  # three seeds
    assert any(m.startswith("ens-hmm: comparison threshold") for m in said)
