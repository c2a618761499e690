"""Suite generation on the real corpus: seeded, held-out subjects, AMC that re-parses, ground truth that
matches the written files."""
from __future__ import annotations

import json

import numpy as np
import pytest

from naturalness_addon.core.amc import parse_amc
from naturalness_addon.core.asf import parse_asf
from naturalness_addon.evaluation import defects as d
from naturalness_addon.evaluation import suite as s
from naturalness_addon.features import holds

SUBJECTS = ("02", "49")  # few trials each: quick to read


def _config(**kw):
    base = dict(subjects=SUBJECTS, n_sources=4, clip_seconds=4.0, per_kind_severity=1, severities=(2,), seed=9)
    base.update(kw)
    return s.SuiteConfig(**base)


@pytest.fixture(scope="module")
def small_suite(tmp_path_factory, cmu_dir):
    out = tmp_path_factory.mktemp("suite")
    s.generate_suite(cmu_dir, out, _config())
    return out, s.load_manifest(out)


def test_manifest_lists_every_clip_with_its_label_and_truth(small_suite):
    out, manifest = small_suite
    assert manifest["schema"] == s.SCHEMA and manifest["subjects"] == list(SUBJECTS)
    clips = manifest["clips"]
    kinds = {c["kind"] for c in clips}
    assert set(d.NEGATIVE_KINDS) - kinds <= {k for k in d.NEGATIVE_KINDS if any(
        x["kind"] == k for x in manifest["skipped"])}
    assert sum(c["kind"] == "natural" for c in clips) == 4
    assert sum(c["kind"] == "small_noise" for c in clips) == 2
    for c in clips:
        assert c["natural"] == (c["category"] == d.CATEGORY_POSITIVE)
        assert c["subject"] in SUBJECTS
        assert (out / c["file"]).is_file() and (out / c["asf"]).is_file()
        assert c["truth"]["kind"] == c["kind"]
    assert len({c["id"] for c in clips}) == len(clips)


def test_written_clips_reparse_and_naturals_equal_their_source(small_suite, cmu_dir):
    out, manifest = small_suite
    for entry, skeleton, motion in s.iter_clips(manifest):
        assert motion.n_frames == entry["frames"]
        np.testing.assert_array_equal(motion.frame_numbers, np.arange(1, motion.n_frames + 1))
        if entry["kind"] != "natural":
            continue
        trial = parse_amc(cmu_dir / "subjects" / entry["subject"] / f"{entry['source_trial']}.amc.xz", skeleton)
        first, last = entry["source_frames"]
        for bone, values in trial.channels.items():
            np.testing.assert_allclose(motion.channels[bone], values[first - 1:last], atol=1e-9)


def test_written_ground_truth_matches_the_files(small_suite):
    """Each defective clip differs from its natural source only where its ground truth (or knock-on) says."""
    out, manifest = small_suite
    root = out
    for entry in manifest["clips"]:
        if entry["natural"] or entry["kind"] == "slowed":
            continue  # slowed: every frame retimed (its own test covers it)
        skeleton = parse_asf(root / entry["asf"])
        clip = parse_amc(root / entry["file"], skeleton)
        source_id = f"{entry['source_trial']}-f{entry['source_frames'][0]:05d}-natural-s1"
        source_entry = next((c for c in manifest["clips"] if c["id"] == source_id), None)
        if source_entry is None:
            continue
        source = parse_amc(root / source_entry["file"], skeleton)
        truth = entry["truth"]
        allowed = {}
        for block in [{"bones": truth["bones"], "frames": truth["frames"]}] + truth["knock_on"]:
            for bone in block["bones"]:
                mask = allowed.setdefault(bone, np.zeros(clip.n_frames, bool))
                for a, b in block["frames"]:
                    mask |= (clip.frame_numbers >= a) & (clip.frame_numbers <= b)
        for bone, values in clip.channels.items():
            rot = np.array([x.startswith("r") for x in clip.dofs[bone]])
            diff = values - source.channels[bone]
            diff = np.where(rot, d.wrap_deg(diff), diff)
            changed = np.any(np.abs(diff) > 1e-6, axis=1)
            outside = changed & ~allowed.get(bone, np.zeros_like(changed))
            assert not outside.any(), f"{entry['id']}: {bone} changed outside the truth"


def test_same_seed_same_suite_other_seed_other_suite(tmp_path, cmu_dir):
    config = _config(kinds=("jitter", "bad_transition", "keyframed"), n_sources=3)
    a = s.generate_suite(cmu_dir, tmp_path / "a", config)
    b = s.generate_suite(cmu_dir, tmp_path / "b", config)
    for m in (a, b):
        m.pop("seconds_to_generate")
    assert a == b
    for entry in a["clips"]:
        assert (tmp_path / "a" / entry["file"]).read_bytes() == (tmp_path / "b" / entry["file"]).read_bytes()
    c = s.generate_suite(cmu_dir, tmp_path / "c", _config(kinds=("jitter", "bad_transition", "keyframed"),
                                                             n_sources=3, seed=10))
    c.pop("seconds_to_generate")
    assert c["clips"] != a["clips"]


def test_default_subjects_come_from_the_model_files(tmp_path):
    from tests.tiny_method import tiny_method

    subjects, where = s.default_test_subjects(tmp_path)  # no model files: the documented fallback
    assert subjects == s.FALLBACK_TEST_SUBJECTS and "fallback" in where
    method = tiny_method()
    saved_info = dict(method.info)
    try:
        method.info = dict(saved_info, split={"train": ["01"], "validation": ["05"], "test": ["49", "13"]})
        method.save(tmp_path / "ens-hmm.npz")
        subjects, where = s.default_test_subjects(tmp_path)
        assert subjects == ("13", "49") and "ens-hmm.npz" in where
        method.info = dict(saved_info, split={"test": ["02"]})
        method.save(tmp_path / "hmm.npz")
        with pytest.raises(s.SuiteError, match="one training split"):
            s.default_test_subjects(tmp_path)
    finally:
        method.info = saved_info


def test_suite_uses_model_split_by_default(tmp_path, cmu_dir):
    from tests.tiny_method import tiny_method

    method = tiny_method()
    saved_info = dict(method.info)
    try:
        method.info = dict(saved_info, split={"test": ["49"]})
        (tmp_path / "models").mkdir()
        method.save(tmp_path / "models" / "ens-hmm.npz")
    finally:
        method.info = saved_info
    manifest = s.generate_suite(cmu_dir, tmp_path / "suite", _config(subjects=None, kinds=("jitter",), n_sources=2),
                                models_dir=tmp_path / "models")
    assert manifest["subjects"] == ["49"]
    assert {c["subject"] for c in manifest["clips"]} == {"49"}


def test_bad_requests_raise_clear_errors(tmp_path, cmu_dir):
    with pytest.raises(s.SuiteError, match="defect kinds"):
        s.generate_suite(cmu_dir, tmp_path / "x", _config(kinds=("wobble",)))
    with pytest.raises(s.SuiteError, match="expected 77.asf"):
        s.generate_suite(cmu_dir, tmp_path / "y", _config(subjects=("77",)))
    with pytest.raises(s.SuiteError, match="no such file"):
        s.load_manifest(tmp_path / "nothing")
    (tmp_path / "bad.json").write_text(json.dumps({"schema": "other"}))
    with pytest.raises(s.SuiteError, match="schema"):
        s.load_manifest(tmp_path / "bad.json")


def test_a_failed_generation_leaves_nothing_and_other_folders_are_not_replaced(tmp_path, cmu_dir, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(s, "_write_clip", boom)
    with pytest.raises(RuntimeError):
        s.generate_suite(cmu_dir, tmp_path / "suite", _config(kinds=("jitter",), n_sources=2))
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    precious = tmp_path / "mine"
    precious.mkdir()
    (precious / "notes.txt").write_text("keep")
    with pytest.raises(s.SuiteError, match="previous suite"):
        s.generate_suite(cmu_dir, precious, _config(kinds=("jitter",), n_sources=2))
    assert (precious / "notes.txt").read_text() == "keep"
    # a previous suite is replaced whole
    s.generate_suite(cmu_dir, tmp_path / "again", _config(kinds=("jitter",), n_sources=2))
    (tmp_path / "again" / "clips" / "stale.amc").write_text("old")
    s.generate_suite(cmu_dir, tmp_path / "again", _config(kinds=("jitter",), n_sources=2))
    assert not (tmp_path / "again" / "clips" / "stale.amc").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again", "mine"]


def test_windows_with_lost_markers_are_not_cut_and_other_trials_keep_their_clips(cmu_dir):
    subjects = ("14",)
    config = _config(subjects=subjects, n_sources=30, clip_seconds=6.0)
    trials = {p: parse_amc(p, parse_asf(cmu_dir / "subjects" / "14" / "14.asf")) for p in s.trials_of(cmu_dir, "14")}
    counts = {p: m.n_frames for p, m in trials.items()}
    plain = s.choose_sources(cmu_dir, subjects, config, counts)
    left_out = []
    held = {p: holds.held_runs(m) for p, m in trials.items()}
    checked = s.choose_sources(cmu_dir, subjects, config, counts, held=held, left_out=left_out)
    assert left_out and all(x["trial"] == "14_10" and "lost markers" in x["reason"] for x in left_out)
    for src in checked:
        assert not any(a <= src.last and b >= src.first for _, a, b in held[src.amc])
    assert [x for x in plain if x.trial != "14_10"] == [x for x in checked if x.trial != "14_10"]
    assert any(x.trial == "14_10" for x in checked)  # the trial's clean windows are still used


def test_a_subjects_clips_are_found_in_the_corpus_layout_or_in_a_users_own_folder(cmu_dir, tmp_path):
    flat = tmp_path / "mine"
    flat.mkdir()
    for name in ("16.asf", "16_15.amc.xz", "16_16.amc.xz"):
        (flat / name).symlink_to(cmu_dir / "subjects" / "16" / name)
    assert s.subject_folder(cmu_dir, "16") == cmu_dir / "subjects" / "16"
    assert s.subject_folder(flat, "16") == flat
    assert [p.name for p in s.trials_of(flat, "16")] == ["16_15.amc.xz", "16_16.amc.xz"]
    (flat / "copy").mkdir()
    (flat / "copy" / "16.asf").symlink_to(cmu_dir / "subjects" / "16" / "16.asf")  # two skeletons: which one?
    with pytest.raises(s.SuiteError, match=r"expected 16.asf and 16_NN.amc\[.xz\] trials in .*subjects/16 \(the corpus"):
        s.trials_of(flat, "16")
