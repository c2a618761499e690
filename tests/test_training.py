"""Training: the subject split, the seeded corruptions, reproducible quick training, re-run thresholds."""
import numpy as np
import pytest

from naturalness_addon import ensemble, training
from naturalness_addon.core.cmu import LIMBS

from .conftest import load_trial

SUBJECTS = {"02": ["02_01", "02_02"], "05": ["05_01"], "13": ["13_30"], "16": ["16_15", "16_16"], "127": ["127_07"]}


@pytest.fixture(scope="module")
def user_folder(cmu_dir, tmp_path_factory):
    """A user's own folder of clips, flat (NN.asf beside NN_TT.amc.xz), linked from the shared corpus."""
    folder = tmp_path_factory.mktemp("user_clips")
    for subject, trials in SUBJECTS.items():
        (folder / f"{subject}.asf").symlink_to(cmu_dir / "subjects" / subject / f"{subject}.asf")
        for t in trials:
            source = cmu_dir / "subjects" / subject / f"{t}.amc.xz"
            if source.exists():
                (folder / source.name).symlink_to(source)
    return folder


def test_split_is_by_subject_disjoint_and_seeded():
    subjects = [f"{i:02d}" for i in range(1, 21)]
    a = training.split_subjects(subjects, seed=7)
    assert a == training.split_subjects(list(reversed(subjects)), seed=7)
    assert sorted(a["train"] + a["validation"] + a["test"]) == subjects
    assert len(a["test"]) == 4 and len(a["validation"]) == 2 and len(a["train"]) == 14
    assert not set(a["train"]) & set(a["test"]) and not set(a["validation"]) & set(a["test"])
    assert training.split_subjects(subjects, seed=8) != a


def test_discover_pairs_each_clip_with_its_skeleton(user_folder):
    clips = training.discover(user_folder)
    assert {c.subject for c in clips} == set(SUBJECTS)
    for c in clips:
        assert c.asf.name == c.subject + ".asf" and c.name.startswith(c.subject + "_")


@pytest.mark.parametrize("kind", training.CORRUPTIONS)
def test_corruptions_are_seeded_and_alter_only_what_they_report(cmu_dir, kind):
    skeleton, motion = load_trial("02_01")
    a, bones, (first, last) = training.corrupt(skeleton, motion, kind, np.random.default_rng(5))
    b, bones_b, frames_b = training.corrupt(skeleton, motion, kind, np.random.default_rng(5))
    assert bones == bones_b and (first, last) == frames_b
    for bone in a.channels:
        np.testing.assert_array_equal(a.channels[bone], b.channels[bone])
    inside = (motion.frame_numbers >= first) & (motion.frame_numbers <= last)
    assert 1.5 * 120 - 1 <= inside.sum() <= 3 * 120
    changed_bones = set()
    for bone in motion.channels:
        diff = np.any(a.channels[bone] != motion.channels[bone], axis=1)
        assert not diff[~inside].any(), bone
        if diff.any():
            changed_bones.add(bone)
    assert changed_bones and changed_bones <= set(bones) | {"root"}
    if kind in ("noise", "frozen"):
        assert tuple(bones) in LIMBS.values()


def test_quick_training_is_reproducible_and_thresholds_can_be_rerun(user_folder, tmp_path, monkeypatch):
    kwargs = dict(jobs=1, profile="quick", seed=11, progress=None, log=lambda m: None)
    first = training.train(user_folder, ["naive_bayes", "hmm"], tmp_path / "a", **kwargs)
    second = training.train(user_folder, ["naive_bayes", "hmm"], tmp_path / "b", **kwargs)
    for name in ("naive_bayes", "hmm"):
        with np.load(first[name], allow_pickle=False) as x, np.load(second[name], allow_pickle=False) as y:
            assert sorted(x.files) == sorted(y.files)
            for key in x.files:
                if key == "header":
                    continue
                if x[key].dtype.kind == "f":  # EM in floating point: equal to rounding (threads sum in any order)
                    np.testing.assert_allclose(x[key], y[key], rtol=1e-9, atol=1e-12, err_msg=f"{name} {key}")
                else:
                    np.testing.assert_array_equal(x[key], y[key], err_msg=f"{name} {key}")
        a, b = ensemble.load(first[name]), ensemble.load(second[name])
        assert a.threshold == pytest.approx(b.threshold, abs=1e-9) and a.info["split"] == b.info["split"]
        split = a.info["split"]
        assert not set(split["test"]) & (set(split["train"]) | set(split["validation"]))
        assert set(a.info["train_clips"]) and all(c.split("_")[0] in split["train"] for c in a.info["train_clips"])
        assert np.isfinite(a.threshold) and np.isfinite(a.window_threshold)
        assert a.info["validation"]["excerpts"]["natural"] >= 1
    again = training.rethreshold(tmp_path / "a", user_folder, ["hmm"], log=lambda m: None)
    reloaded = ensemble.load(first["hmm"])
    assert reloaded.threshold == pytest.approx(ensemble.load(second["hmm"]).threshold)
    assert again["hmm"]["auc"] == pytest.approx(reloaded.info["validation"]["auc"])
    recorded = reloaded.info["validation"]["operating"]  # the scores a share of false alarms is chosen on
    assert ensemble.equal_error_threshold(recorded["natural_clip_scores"],
                                          recorded["defect_clip_scores"])[0] == pytest.approx(reloaded.threshold)
    # the file's score rule is kept, whatever the method's default has become since it was made
    monkeypatch.setattr(training, "default_combination", lambda name: "selfref")
    training.rethreshold(tmp_path / "a", user_folder, ["hmm"], log=lambda m: None)
    assert ensemble.load(first["hmm"]).combination == "thesis"


def test_excerpts_keep_the_clips_frame_numbers(cmu_dir):
    _, motion = load_trial("13_30")
    pieces = training.excerpts(motion, seconds=2.0)
    assert len(pieces) == motion.n_frames // 240
    start, piece = pieces[1]
    assert start == motion.frame_numbers[240] and piece.n_frames == 240
    np.testing.assert_array_equal(piece.frame_numbers, motion.frame_numbers[240:480])


def test_unknown_method_or_profile_is_refused(user_folder, tmp_path):
    with pytest.raises(Exception, match="expected methods among"):
        training.train(user_folder, ["lstm"], tmp_path, progress=None, log=lambda m: None)
    with pytest.raises(Exception, match="expected a profile"):
        training.train(user_folder, ["hmm"], tmp_path, profile="huge", progress=None, log=lambda m: None)


def test_one_persons_folder_is_split_by_clip(cmu_dir, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "16.asf").symlink_to(cmu_dir / "subjects" / "16" / "16.asf")
    for t in ("16_15", "16_16", "16_21", "16_22", "16_31"):
        (folder / f"{t}.amc.xz").symlink_to(cmu_dir / "subjects" / "16" / f"{t}.amc.xz")
    messages = []
    written = training.train(folder, ["naive_bayes"], tmp_path / "out", jobs=1, profile="quick",
                             progress=None, log=messages.append)
    assert any("splitting by clip" in m for m in messages)
    split = ensemble.load(written["naive_bayes"]).info["split"]
    assert len(split["test"]) == 1 and len(split["validation"]) == 1 and len(split["train"]) == 3


def test_the_shipped_model_card_is_the_one_the_shipped_files_give():
    """MODEL_CARD.md is generated from the model files' headers: a retrained file without a regenerated
    card (or a hand edit) shows here. The window members are named for what they are."""
    from pathlib import Path

    from naturalness_addon import training as t

    models = Path(__file__).resolve().parents[1] / "models"
    card = t.model_card(models)
    assert (models / "MODEL_CARD.md").read_text(encoding="utf-8").rstrip("\n") == card.rstrip("\n")
    rows = {}
    for line in card.splitlines():  # the first table: one row per method file
        if line.startswith("| "):
            rows.setdefault(line.split(" | ")[0].lstrip("| "), line)
    assert ("one Gaussian each, gravity for flights, a range for knees and elbows, a twist range for shoulders "
            "and hips (ours)") in rows["dynamics"]
    assert "one Gaussian each (ours)" in rows["dynamics120"] and "gravity" not in rows["dynamics120"]


def test_training_the_default_records_its_comparison_threshold_where_a_suite_can_be_built(cmu_dir, tmp_path):
    from naturalness_addon import operating_point
    from naturalness_addon.evaluation.suite import SuiteConfig

    layout, flat_folder = tmp_path / "cmu" / "subjects", tmp_path / "flat_clips"  # subjects/NN/, or all in one
    flat_folder.mkdir()
    for subject in ("02", "05", "08", "13", "16", "127"):
        (layout / subject).mkdir(parents=True)
        for path in [cmu_dir / "subjects" / subject / f"{subject}.asf",
                     *sorted((cmu_dir / "subjects" / subject).glob("*.amc.xz"))[:2]]:
            (layout / subject / path.name).symlink_to(path)
            (flat_folder / path.name).symlink_to(path)
    options = dict(profile="quick", jobs=1, progress=None, comparison_config=SuiteConfig.quick(kinds=("pops",), n_sources=2))
    messages = []
    written = training.train(layout.parent, ["hybrid"], tmp_path / "out", log=messages.append, comparison=True, **options)
    method = ensemble.load(written["hybrid"])
    recorded = method.info["validation"]["comparison"]
    assert recorded["suite"]["subjects"] == method.info["split"]["validation"] and len(recorded["defect_drops"]) == 2 * 3
    assert operating_point.drop_threshold(method) == recorded["threshold"]
    assert any(m.startswith("hybrid: comparison threshold") for m in messages)
    # a flat folder of the user's own clips (NN.asf beside NN_TT.amc.xz) holds its suites too
    flat = training.train(flat_folder, ["hybrid"], tmp_path / "flat", log=messages.append, comparison=True, **options)
    assert ensemble.load(flat["hybrid"]).info["validation"]["comparison"]["suite"]["subjects"] == ["127"]
    # where no suite can be built (the validation subject's skeleton in two folders: which one?), the file is
    # kept without one, and the log says why
    (flat_folder / "elsewhere").mkdir()
    (flat_folder / "elsewhere" / "127.asf").symlink_to(cmu_dir / "subjects" / "127" / "127.asf")
    messages.clear()
    unsure = training.train(flat_folder, ["hybrid"], tmp_path / "unsure", log=messages.append, comparison=True, **options)
    assert "comparison" not in ensemble.load(unsure["hybrid"]).info["validation"]
    assert any("comparison's threshold is not recorded" in m and "expected 127.asf" in m for m in messages)
    messages.clear()
    training.train(layout.parent, ["hybrid"], tmp_path / "off", log=messages.append, **options)  # quick: none
    assert not any("comparison" in m for m in messages)
