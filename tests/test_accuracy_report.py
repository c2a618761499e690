"""The benchmark's scoring, summary and report, end to end on a small real suite.

The scorer here is a stand-in defined for these tests only (joint-speed z-scores against natural clips):
it exercises the pipeline without trained models and is never a result. One test runs the real
``bench accuracy`` command on a tiny real method (``tests/tiny_method.py``).
"""
from __future__ import annotations

import json
import struct
import zlib
from types import SimpleNamespace

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from naturalness_addon.core.cmu import JOINTS
from naturalness_addon.evaluation import benchmark, report
from naturalness_addon.evaluation import defects as d
from naturalness_addon.evaluation import suite as s
from tests.conftest import load_trial

STAND_IN_GROUPS = JOINTS + ("full_body",)


class JointSpeedScorer:
    """Stand-in: each joint's mean 30 Hz acceleration, as a z-score against natural clips (negated so
    higher is more natural); the clip score is the minimum, windows of 2 s are scored the same way."""

    def __init__(self, natural_trials=("02_05", "02_06", "49_02")):
        rows = [self._accel(load_trial(t)[1]) for t in natural_trials]
        stacked = np.concatenate(rows)
        self.mean = stacked.mean(axis=0)
        self.std = stacked.std(axis=0) + 1e-6
        self.threshold = -2.0

    @staticmethod
    def _accel(motion):
        low = motion.take(slice(None, None, 4))
        cols = []
        for j in JOINTS:
            v = low.channels[j]
            a = d.wrap_deg(v[2:] - 2 * v[1:-1] + v[:-2])
            cols.append(np.sqrt((a ** 2).sum(axis=1)))
        return np.log1p(np.stack(cols, axis=1))

    def _z(self, accel):
        z = -(accel.mean(axis=0) - self.mean) / (self.std / np.sqrt(len(accel)) * 3)
        return np.r_[z, z.mean()]

    def __call__(self, skeleton, motion):
        accel = self._accel(motion)
        z = self._z(accel)
        models = dict(zip(STAND_IN_GROUPS, z.tolist()))
        flagged = sorted(({"bone": g, "score": v} for g, v in models.items() if g in JOINTS and v < self.threshold),
                         key=lambda b: b["score"])
        windows = []
        for start in range(0, len(accel) - 60 + 1, 15):
            wz = self._z(accel[start:start + 60])
            if wz.min() < self.threshold:
                first, last = int(motion.frame_numbers[4 * start]), int(motion.frame_numbers[min(4 * (start + 61), motion.n_frames - 1)])
                windows.append({"start": first, "end": last, "score": float(wz.min()),
                                "bones": [JOINTS[i] for i in np.flatnonzero(wz[:-1] < self.threshold)]})
        return SimpleNamespace(score=float(z.min()), threshold=self.threshold, models=models,
                               flagged_bones=flagged, windows=windows)


@pytest.fixture(scope="module")
def scored(tmp_path_factory, cmu_dir):
    out = tmp_path_factory.mktemp("bench")
    config = s.SuiteConfig(subjects=("02", "49"), n_sources=6, clip_seconds=4.0, per_kind_severity=1,
                           severities=(1, 3), seed=4)
    s.generate_suite(cmu_dir, out / "suite", config)
    manifest = s.load_manifest(out / "suite")
    scorer = JointSpeedScorer()

    def failing(skeleton, motion):
        if motion.n_frames % 2:
            raise d.DefectError("stand-in refuses odd clips")
        return scorer(skeleton, motion)

    results = benchmark.score_suite(manifest, {"ens-hmm": scorer, "hmm": failing})
    summary = benchmark.summarise(manifest, results, infos={"ens-hmm": {"n_parameters": 1234}}, bootstrap=200)
    paths = report.write_report(out, manifest, results, summary, {"command": "test", "date": "today", "seconds": 1.0})
    return out, manifest, results, summary, paths


def test_summary_matches_sklearn_and_its_own_threshold(scored):
    _, manifest, results, summary, _ = scored
    natural = {c["id"]: c["natural"] for c in manifest["clips"]}
    recs = results["ens-hmm"]
    labels = [int(natural[r["id"]]) for r in recs]
    scores = [r["score"] for r in recs]
    s_ = summary["ens-hmm"]
    assert s_["auc"] == pytest.approx(roc_auc_score(labels, scores))
    lo, hi = s_["auc_interval"]
    assert lo <= s_["auc"] <= hi
    thr = s_["eer_threshold"]
    for cat, v in s_["by_category"].items():
        ids = [c["id"] for c in manifest["clips"] if c["category"] == cat]
        mine = [r["score"] for r in recs if r["id"] in ids]
        expected = np.mean([(x >= thr) == (cat == d.CATEGORY_POSITIVE) for x in mine])
        assert v["accuracy_at_eer"] == pytest.approx(expected)
        assert v["n"] == len(ids)
    for kind, v in s_["by_kind"].items():
        if not d.DEFECTS[kind].natural:
            neg = [r["score"] for r in recs if r["id"] in {c["id"] for c in manifest["clips"] if c["kind"] == kind}]
            pos = [x for x, y in zip(scores, labels) if y]
            assert v["auc"] == pytest.approx(roc_auc_score([1] * len(pos) + [0] * len(neg), pos + neg))
    severity = {c["id"]: c["severity"] for c in manifest["clips"]}
    assert sorted(s_["by_severity"]) == ["1", "3"]  # the config's severities
    for sv, v in s_["by_severity"].items():
        neg = [r["score"] for r in recs if not natural[r["id"]] and severity[r["id"]] == int(sv)]
        pos = [x for x, y in zip(scores, labels) if y]
        assert v["n"] == len(neg) > 0
        assert v["auc"] == pytest.approx(roc_auc_score([1] * len(pos) + [0] * len(neg), pos + neg))


def test_defects_are_banded_by_how_far_they_move_a_joint(scored):
    _, manifest, results, summary, paths = scored
    clip = {c["id"]: c for c in manifest["clips"]}
    recs = results["ens-hmm"]
    pos = [r["score"] for r in recs if clip[r["id"]]["natural"]]
    by_size = summary["ens-hmm"]["by_size"]
    assert by_size  # every negative of a new suite records its largest displacement
    counted = 0
    for band, v in by_size.items():
        neg = [r["score"] for r in recs if not clip[r["id"]]["natural"]
               and benchmark.size_band(clip[r["id"]]["truth"]["params"]["largest_displacement_m"]) == band]
        assert v["n"] == len(neg) > 0
        assert v["auc"] == pytest.approx(roc_auc_score([1] * len(pos) + [0] * len(neg), pos + neg))
        counted += v["n"]
    assert counted == sum(1 for r in recs if not clip[r["id"]]["natural"])
    assert all(clip[r["id"]]["truth"]["params"]["largest_displacement_m"] > d.INVISIBLE_DISPLACEMENT_M
               for r in recs if not clip[r["id"]]["natural"])
    md = paths["markdown"].read_text()
    band, v = next(iter(by_size.items()))
    assert f"| {band} | {v['n']} | {v['auc']:.2f}" in md


def test_size_bands():
    assert benchmark.size_band(0.004) == "under 1 cm"
    assert benchmark.size_band(0.015) == "1-3 cm"
    assert benchmark.size_band(0.03) == "3-10 cm"
    assert benchmark.size_band(0.29) == "10-30 cm"
    assert benchmark.size_band(1.5) == "30 cm and more"


def test_errors_are_counted_not_scored(scored):
    _, manifest, results, summary, _ = scored
    odd = sum(1 for c in manifest["clips"] if c["frames"] % 2)
    assert summary["hmm"]["n_errors"] == odd
    assert summary["hmm"].get("n_scored", 0) == len(manifest["clips"]) - odd


def test_localisation_by_hand(scored):
    _, manifest, results, summary, _ = scored
    entries = {c["id"]: c for c in manifest["clips"]}
    hits, ious, ious_flagged = [], [], []
    for r in results["ens-hmm"]:
        e = entries[r["id"]]
        if e["natural"]:
            continue
        flagged = {b["bone"] for b in r["flagged_bones"]}
        observed = set(e["truth"]["bones"]) & (set(JOINTS) | {"root"})
        if e["truth"]["localised_bones"] and observed:
            hits.append(bool(flagged & observed))
        if e["truth"]["localised_frames"]:
            f = {x for w in r["windows"] for x in range(w["start"], w["end"] + 1)}
            t = {x for a, b in e["truth"]["frames"] for x in range(a, b + 1)}
            ious.append(len(f & t) / len(f | t))
            if f:
                ious_flagged.append(ious[-1])
    loc = summary["ens-hmm"]["localisation"]
    assert loc["bone_cases"] == len(hits) and loc["bone_hit_rate"] == pytest.approx(np.mean(hits))
    assert loc["time_cases"] == len(ious) and loc["window_iou"] == pytest.approx(np.mean(ious))
    assert ious_flagged and len(ious_flagged) < len(ious)
    assert loc["window_iou_when_flagged"] == pytest.approx(np.mean(ious_flagged))


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    # the image data decompresses to height rows of (1 + 3 * width) bytes
    idat = b""
    pos = 8
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        if kind == b"IDAT":
            idat += data[pos + 8:pos + 8 + n]
        pos += 12 + n
    assert len(zlib.decompress(idat)) == height * (1 + 3 * width)
    return width, height


def test_report_files(scored):
    out, manifest, results, summary, paths = scored
    md = paths["markdown"].read_text()
    assert "| Ensemble HMM | thesis |" in md and "| Human Subjects | thesis |" in md
    assert "| **Ensemble HMM** | ours |" in md
    assert f"{summary['ens-hmm']['auc']:.3f}" in md
    assert "1,234" in md  # parameters from the method's info
    by_severity = summary["ens-hmm"]["by_severity"]["3"]
    assert f"| 3 | {by_severity['n']} | {by_severity['auc']:.2f}" in md  # every kind at one severity
    assert "not scored" not in md.split("## Per defect kind")[0] or "hmm" in summary
    for kind in d.NEGATIVE_KINDS:
        if any(c["kind"] == kind for c in manifest["clips"]):
            assert f"| {kind} |" in md
    loc = summary["ens-hmm"]["localisation"]
    per_kind = md.split("Per defect kind: bone hit / window IoU")[1].split("\n\n")[1]
    assert loc["window_iou_by_kind"]
    for kind, iou in loc["window_iou_by_kind"].items():  # the localisation by kind, as the JSON has it
        hit = loc["bone_hit_rate_by_kind"].get(kind)
        assert f"| {kind} | {f'{100 * hit:.0f}%' if hit is not None else '—'} / {iou:.2f} |" in per_kind
    data = json.loads(paths["json"].read_text())
    assert data["schema"] == report.REPORT_SCHEMA
    assert data["summary"]["ens-hmm"]["auc"] == pytest.approx(summary["ens-hmm"]["auc"])
    assert data["thesis_table_3_1"]["Ensemble HMM"]["auc"] == 0.91
    for key in ("roc", "roc_members_ens-hmm", "heatmap_ens-hmm"):
        w, h = _png_size(paths[key])
        assert w > 100 and h > 100
        assert paths[key].name in md


def test_heat_map_sample_and_columns(scored):
    _, manifest, results, _, _ = scored
    rows = report.heat_map_sample(manifest, results["ens-hmm"])
    assert rows[0]["kind"] == "natural"
    cats = {r["category"] for r in rows}
    assert d.CATEGORY_BAD_CAPTURE in cats and d.CATEGORY_TRANSITION in cats
    order, bands = report.member_columns(["full_body", "left_arm", "root", "head"])
    assert order == ["root", "head", "left_arm", "full_body"]
    assert bands == [("A", 0, 2), ("B", 2, 1), ("C", 3, 1)]
    order, bands = report.member_columns(["lwrist.dynamics", "full_body", "left_foot.contact", "head",
                                          "humerus.symmetry"])
    assert order == ["head", "full_body", "lwrist.dynamics", "left_foot.contact", "humerus.symmetry"]
    assert bands == [("A", 0, 1), ("C", 1, 1), ("D", 2, 3)]


def test_thesis_table_is_transcribed():
    t = report.THESIS_TABLE_3_1
    assert len(t) == 8
    assert t["Ensemble HMM"]["auc"] == 0.91 and t["SLDS"]["Transition"] == 1.00
    assert t["Naive Bayes"]["parameters"] == 45600 and t["Human Subjects"]["Keyframed"] == 0.81
    for row in t.values():
        assert set(report.THESIS_COLUMNS) <= set(row)


def test_bench_accuracy_command_end_to_end(tmp_path, cmu_dir):
    from naturalness_addon.__main__ import main
    from tests.tiny_method import save_tiny_method

    models = tmp_path / "models"
    save_tiny_method(models)
    out = tmp_path / "out"
    status = main(["bench", "accuracy", "--quick", "--out", str(out), "--models-dir", str(models),
                   "--subjects", "02", "49", "--clips", "3", "--bootstrap", "50", "--data", str(cmu_dir)])
    assert status == 0
    data = json.loads((out / "report.json").read_text())
    assert list(data["summary"]) == ["ens-hmm", "ens-hmm@windows"]
    assert (out / "suite" / "manifest.json").is_file()
    assert (out / "report.md").read_text().startswith("# Accuracy benchmark")
    assert data["summary"]["ens-hmm"]["n_scored"] + data["summary"]["ens-hmm"]["n_errors"] == len(
        json.loads((out / "suite" / "manifest.json").read_text())["clips"])
    # real results: every altered clip is also judged against its source clip (``compare``)
    against = data["summary"]["ens-hmm"]["against_source"]
    assert against["n_defects"] > 0 and 0.0 <= against["defects_caught"] <= 1.0 and against["threshold"] == -1.27
    assert "against_source" not in data["summary"]["ens-hmm@windows"]
    assert "## Judged against the source clip" in (out / "report.md").read_text()
    assert data["figures"]["roc_against_source"] == "roc_against_source.png" and _png_size(out / "roc_against_source.png")
    assert against["roc_against_noise"]["fpr"][-1] == 1.0 and against["roc_against_noise"]["tpr"][-1] == 1.0


def test_against_source_by_hand():
    """Positives are the natural kinds beside a source, negatives the defects; frames and bones from ``against``."""
    truth = lambda bones, frames: {"bones": bones, "frames": frames, "localised_bones": bool(bones),  # noqa: E731
                                   "localised_frames": bool(frames)}
    entries = {"n1": {"kind": "small_noise", "natural": True, "frames": 100, "truth": truth([], [])},
               "n2": {"kind": "good_transition", "natural": True, "frames": 100, "truth": truth([], [])},
               "d1": {"kind": "pops", "natural": False, "frames": 100, "truth": truth(["lfemur"], [(11, 20)])},
               "d2": {"kind": "pops", "natural": False, "frames": 100, "truth": truth(["rfemur"], [(51, 60)])},
               "x": {"kind": "pops", "natural": False, "frames": 100, "truth": truth(["rfemur"], [(51, 60)])}}
    against = lambda drop, bones=(), windows=(): {"drop": drop, "worse": drop < -1.27, "threshold": -1.27,  # noqa: E731
                                                   "bones": list(bones), "windows": list(windows)}
    records = [{"id": "n1", "against": against(-0.1)},
               {"id": "n2", "against": against(-2.0, ["lfemur"], [{"start": 1, "end": 25}])},
               {"id": "d1", "against": against(-5.0, ["lfemur", "ltibia"], [{"start": 11, "end": 15}])},
               {"id": "d2", "against": against(-1.0)},
               {"id": "x"}]  # no source in the suite: not compared
    a = benchmark._against_source(records, entries)
    assert a["n_defects"] == 2 and a["n_noise"] == 1 and a["n_positives"] == 2
    assert a["auc_against_noise"] == roc_auc_score([1, 0, 0], [-0.1, -5.0, -1.0]) == 1.0
    assert a["auc_against_positives"] == roc_auc_score([1, 1, 0, 0], [-0.1, -2.0, -5.0, -1.0])
    assert a["defects_caught"] == 0.5 and a["positives_flagged_by_kind"] == {"good_transition": 1.0, "small_noise": 0.0}
    assert a["window_iou"] == pytest.approx((5 / 10 + 0.0) / 2) and a["bone_hit_rate"] == 0.5
    assert a["bone_precision"] == 0.5 and a["positive_frames_flagged"] == 25 / 200
    assert a["roc_against_noise"]["tpr"][:2] == [0.0, 1.0]  # the noise clip scores above both defects
    assert benchmark._against_source([records[0]], entries) is None  # no defect compared


def test_bench_refuses_the_repository_and_missing_models(tmp_path, capsys):
    from naturalness_addon.__main__ import main
    from tests.conftest import REPO

    assert main(["bench", "accuracy", "--quick", "--out", str(REPO / "accuracy-out")]) == 2
    assert "outside the repository" in capsys.readouterr().err
    assert not (REPO / "accuracy-out").exists()
    assert main(["bench", "accuracy", "--quick", "--out", str(tmp_path / "o"), "--models-dir", str(tmp_path)]) == 2
    assert "trained method files" in capsys.readouterr().err
    assert main(["bench", "accuracy", "--out", str(tmp_path / "o"), "--models-dir", str(tmp_path),
                 "--methods", "ens-hmm", "wobble"]) == 2
    err = capsys.readouterr().err
    assert "wobble (unknown)" in err and "ens-hmm (not trained)" in err


def test_heat_colours_and_text_rendering():
    from naturalness_addon.evaluation import plots

    colours = plots.heat_colour(np.array([0.5, -1.0, -1.5, -3.0, -9.0, np.nan]), threshold=-1.0, worst=-3.0)
    assert colours[0].tolist() == [0, 0, 0] and colours[1].tolist() == [0, 0, 0]  # natural: black
    assert colours[2].tolist() == [255, 63, 0]  # a quarter of the way: red towards yellow
    assert colours[3].tolist() == [255, 255, 0] and colours[4].tolist() == [255, 255, 0]  # most unnatural
    assert colours[5].tolist() == [90, 90, 90]  # no score: grey
    canvas = plots.Canvas(40, 20)
    width = canvas.text(1, 1, "A1", scale=1)
    assert width == 11
    ink = np.argwhere(np.all(canvas.image == 0, axis=-1))
    assert ink[:, 1].min() >= 1 and ink[:, 1].max() <= 11 and ink[:, 0].min() >= 1 and ink[:, 0].max() <= 7
    assert (canvas.image[1:8, 1:6] == 0).all(axis=-1).sum() == plots.GLYPHS["A"].sum()


def test_paired_and_limiting_members(scored):
    _, manifest, results, summary, _ = scored
    entries = {c["id"]: c for c in manifest["clips"]}
    recs = results["ens-hmm"]
    source = {(entries[r["id"]]["source_trial"], tuple(entries[r["id"]]["source_frames"])): r["score"]
              for r in recs if entries[r["id"]]["kind"] == "natural"}
    lower = [r["score"] < source[(entries[r["id"]]["source_trial"], tuple(entries[r["id"]]["source_frames"]))]
             for r in recs if not entries[r["id"]]["natural"]]
    assert summary["ens-hmm"]["paired"]["n"] == len(lower)
    assert summary["ens-hmm"]["paired"]["share_below_source"] == pytest.approx(np.mean(lower))
    shares = summary["ens-hmm"]["limiting_members_natural"]
    assert sum(shares.values()) == pytest.approx(1.0)
    assert list(shares.values()) == sorted(shares.values(), reverse=True)


def test_window_variant_scores_the_worst_window():
    records = [{"id": "a", "error": None, "score": 1.0, "threshold": 0.0, "window_score": -2.0, "window_threshold": -1.0},
               {"id": "b", "error": None, "score": 2.0, "threshold": 0.0, "window_score": None, "window_threshold": -1.0},
               {"id": "c", "error": "too short"}]
    out = benchmark.with_window_variants({"ens-hmm": records, "mog": [dict(records[2])]})
    assert list(out) == ["ens-hmm", "ens-hmm@windows", "mog"]
    a, b, c = out["ens-hmm@windows"]
    assert a["score"] == -2.0 and a["threshold"] == -1.0
    assert b["error"] and c["error"] == "too short"
    assert out["ens-hmm"] is records
    assert report.method_label("ens-hmm@windows") == "Ensemble HMM, windows"


def test_by_subject_auc(scored):
    _, manifest, results, summary, paths = scored
    entries = {c["id"]: c for c in manifest["clips"]}
    for subject, b in summary["ens-hmm"]["by_subject"].items():
        recs = [r for r in results["ens-hmm"] if entries[r["id"]]["subject"] == subject]
        labels = [int(entries[r["id"]]["natural"]) for r in recs]
        assert b["n_natural"] == sum(labels) and b["n_unnatural"] == len(labels) - sum(labels)
        if 0 < sum(labels) < len(labels):
            assert b["auc"] == pytest.approx(roc_auc_score(labels, [r["score"] for r in recs]))
    assert "subject 02" in paths["markdown"].read_text()


def test_paired_same_and_member_shares(scored):
    _, manifest, results, summary, _ = scored
    entries = {c["id"]: c for c in manifest["clips"]}
    recs = results["ens-hmm"]
    source = {(entries[r["id"]]["source_trial"], tuple(entries[r["id"]]["source_frames"])): r
              for r in recs if entries[r["id"]]["kind"] == "natural"}
    same, member = [], []
    for r in recs:
        e = entries[r["id"]]
        if e["natural"]:
            continue
        src = source[(e["source_trial"], tuple(e["source_frames"]))]
        same.append(r["score"] == src["score"])
        joints = [b for b in e["truth"]["bones"] if b in r["models"]]
        if e["truth"]["localised_bones"] and joints:
            member.append(min(r["models"][b] - src["models"][b] for b in joints) < 0)
    paired = summary["ens-hmm"]["paired"]
    assert paired["share_same_as_source"] == pytest.approx(np.mean(same))
    assert paired["altered_members_cases"] == len(member) > 0
    assert paired["altered_members_lower"] == pytest.approx(np.mean(member))


def test_every_thesis_method_has_a_row(scored):
    _, _, _, _, paths = scored
    table = paths["markdown"].read_text().split("## Per defect kind")[0]
    thesis = [label for label in report.METHOD_LABELS.values() if label in report.THESIS_TABLE_3_1]
    assert len(thesis) == 7
    for label in thesis:
        assert f"| {label} | thesis |" in table
    assert "| SLDS | ours |" in table and "not run (not trained or not asked for)" in table
    assert "| Dynamics (ours) | ours |" in table  # ours beyond the thesis: a row, no thesis row beneath
    order = [table.index(f"| {label} | thesis |") for label in thesis]
    assert order == sorted(order)  # Table 3.1's order


def test_clips_brought_to_another_rate_keep_their_source_frame_numbers():
    """bench accuracy --frame-rate (core.resample.to_rate): 24 divides 120 (every 5th frame), 25 does not
    (interpolated); frame numbers stay the source's, so the ground truth's altered frames still apply."""
    from naturalness_addon.core.resample import to_rate

    _, motion = load_trial("02_01")
    every_5th = to_rate(motion, 24.0)
    assert every_5th.frame_rate == 24.0
    np.testing.assert_array_equal(every_5th.frame_numbers, motion.frame_numbers[::5])
    np.testing.assert_array_equal(every_5th.channels["lfemur"], motion.channels["lfemur"][::5])
    pal = to_rate(motion, 25.0)
    assert pal.frame_rate == 25.0 and abs(pal.n_frames - motion.n_frames * 25 / 120) <= 1
    assert set(pal.frame_numbers.tolist()) <= set(motion.frame_numbers.tolist())
    assert np.all(np.diff(pal.frame_numbers) > 0)


def test_windows_left_out_for_lost_markers_are_reported(scored):
    _, manifest, _, summary, _ = scored
    lost = dict(manifest, left_out_sources=[{"trial": "14_10", "first": 1501, "last": 2220,
                                              "reason": "lhumerus held exactly still for 4.5 s (lost markers)"}])
    md = report.render_markdown(lost, summary, {"command": "x", "date": "d", "seconds": 1.0}, {})
    assert "not cut as natural clips, being badly cleaned capture (1)" in md
    assert "14_10 frames 1501-2220: lhumerus held exactly still for 4.5 s (lost markers)" in md
    assert "not cut as natural clips" not in report.render_markdown(
        dict(manifest, left_out_sources=[]), summary, {"command": "x", "date": "d", "seconds": 1.0}, {})


def test_clips_that_pass_without_their_jumps_are_counted_by_kind():
    from naturalness_addon.evaluation import benchmark

    truth = {"localised_bones": False, "localised_frames": False, "bones": [], "frames": []}
    entries = {i: {"natural": False, "kind": kind, "truth": truth, "frames": 720}
               for i, kind in (("a", "pops"), ("b", "pops"), ("c", "pops"), ("d", "jitter"))}
    record = lambda i, score, without: {"id": i, "score": score, "threshold": -6.0, "windows": [],  # noqa: E731
                                        "flagged_bones": [], "score_without_jumps": without}
    loc = benchmark._localisation([record("a", -9.0, -2.0), record("b", -9.0, -7.0), record("c", -1.0, None),
                                   record("d", -8.0, None)], entries)
    assert loc["pass_without_jumps_by_kind"] == {"pops": [2, 1], "jitter": [1, 0]}


def test_the_bones_an_animator_sees_coloured_are_counted_too():
    """A clip that passes names no flagged bones, but Blender colours its worst range's bones: the report
    counts a hit where those are the altered ones (``colours.result_bone_colours``)."""
    from naturalness_addon.evaluation import benchmark

    truth = {"localised_bones": True, "localised_frames": False, "bones": ["rfoot"], "frames": []}
    entries = {i: {"natural": False, "kind": "pops", "truth": truth, "frames": 720} for i in "abcd"}
    record = lambda i, flagged, windows: {"id": i, "score": -1.0, "threshold": -6.0, "windows": windows,  # noqa: E731
                                          "flagged_bones": [{"bone": b, "score": -7.0} for b in flagged],
                                          "score_without_jumps": None}
    loc = benchmark._localisation([
        record("a", [], [{"start": 1, "end": 4, "score": -9.0, "bones": ["rfoot"]},
                         {"start": 9, "end": 12, "score": -8.0, "bones": ["head"]}]),   # the worst range: a hit
        record("b", [], [{"start": 1, "end": 4, "score": -8.0, "bones": ["rfoot"]},
                         {"start": 9, "end": 12, "score": -9.0, "bones": ["head"]}]),   # the worst range elsewhere
        record("c", ["rfoot"], []),                                                   # flagged: a hit either way
        record("d", ["head"], [{"start": 1, "end": 4, "score": -9.0, "bones": ["rfoot"]}])], entries)
    assert loc["bone_hit_rate"] == pytest.approx(0.25) and loc["coloured_bone_hit_rate"] == pytest.approx(0.5)
    assert loc["coloured_bone_hit_rate_by_kind"] == {"pops": pytest.approx(0.5)}


def test_other_shares_of_false_alarms_are_measured_on_the_suite(scored):
    out, manifest, results, _, _ = scored
    points = [{"false_alarms": None, "threshold": -2.0, "validation_natural_failed": 0.05, "validation_caught": 0.9},
              {"false_alarms": 0.01, "threshold": -6.0, "validation_natural_failed": 0.01, "validation_caught": 0.5}]
    summary = benchmark.summarise(manifest, {"ens-hmm": results["ens-hmm"]},
                                  infos={"ens-hmm": {"operating_points": points}}, bootstrap=0)
    natural = {c["id"]: c["natural"] for c in manifest["clips"]}
    ok = [r for r in results["ens-hmm"] if r.get("error") is None]
    pos = np.array([r["score"] for r in ok if natural[r["id"]]])
    neg = np.array([r["score"] for r in ok if not natural[r["id"]]])
    got = summary["ens-hmm"]["operating_points"]
    for p, want in zip(got, points):
        assert p["threshold"] == want["threshold"]
        assert p["natural_failed"] == pytest.approx(np.mean(pos < want["threshold"]))
        assert p["caught"] == pytest.approx(np.mean(neg < want["threshold"]))
    assert got[0]["caught"] >= got[1]["caught"]  # a lower bar catches no more
    md = report.render_markdown(manifest, summary, {"command": "test"}, {})
    table = md.split("## At other shares of false alarms")[1].split("\n\n")[2]
    assert "| Ensemble HMM | the file's (EER) | -2.00 | 5.0% | 90.0% |" in table
    assert f"| Ensemble HMM | 1% | -6.00 | 1.0% | 50.0% | {100 * got[1]['natural_failed']:.1f}% |" in table
