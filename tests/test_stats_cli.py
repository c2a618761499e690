"""`python -m naturalness_addon stats`: the JSON-lines contract and the files of a small real run."""
import json

import numpy as np

from naturalness_addon.__main__ import main
from naturalness_addon.core.cmu import TABLE_4_1


def test_json_lines_on_real_clips(cmu_dir, capsys):
    assert main(["stats", "--data", str(cmu_dir), "--trials", "02_01,02_03", "--json"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 42
    records = [json.loads(line) for line in lines]
    assert [(r["id"], r["bone"], r["dof"]) for r in records] == [(t[0], t[3], t[4]) for t in TABLE_4_1]
    knee = records[33]
    assert knee["bone"] == "rtibia" and -1e-9 <= knee["angle"]["min"] <= knee["angle"]["p1"] <= knee["angle"]["max"] <= 3
    assert all(set(r[q]) == {"min", "max", "p1", "p99", "mean", "sigma"} for r in records
               for q in ("angle", "velocity", "acceleration"))


def test_report_and_tables_of_a_small_run(cmu_dir, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["stats", "--data", str(cmu_dir), "--trials", "02_01,02_02,02_03", "--out", str(out),
                 "--no-comparisons", "--summary-step", "20", "--summary-size", "64"]) == 0
    report = (out / "report.md").read_text()
    assert "| dimensions for 95% of the variance |" in report and "| 22 |" in report and "| 28 |" in report
    assert "Table 4.4" in report and "Shoulder" in report
    pca = json.loads((out / "pca.json").read_text())
    assert len(pca["mean_pose"]) == 42 and np.array(pca["eigenposes"]["poses"]).shape == (6, 5, 42)
    assert 1 <= pca["dims_95"] <= pca["dims_99"] <= 42
    rom = json.loads((out / "range_of_motion.json").read_text())
    assert len(rom["joints"]) == 20
    synergies = json.loads((out / "synergies.json").read_text())
    assert len(synergies["all"]["labels"]) == 42 and len(set(synergies["all"]["labels"])) == 6
    with np.load(out / "summary_means.npz", allow_pickle=False) as means:
        assert set(means) == {"all_front", "all_side"} and 0 < means["all_front"].max() <= 1
    for name in ("hist_angle.png", "swing.png", "synergies_all.png", "pca_bases.png", "summary_all_front.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with np.load(out / "joint_histograms.npz", allow_pickle=False) as h:
        assert h["angle_counts"].shape[1] == 42


def test_missing_corpus_is_a_clear_error(tmp_path, capsys):
    assert main(["stats", "--data", str(tmp_path), "--json"]) == 1
    assert "expected a corpus folder" in capsys.readouterr().err


def test_comparisons_of_a_few_clips(cmu_dir, tmp_path):
    from naturalness_addon.stats.analysis import run_analysis, write_outputs

    results = run_analysis(cmu_dir, trials=["02_01", "02_03", "60_01", "16_15"], compression_frames=200)
    assert set(results.behaviour_stats) == {"walk", "run", "salsa"}
    assert set(results.compression) == {"all", "salsa", "salsa_clip"}
    errors = results.compression["all"]["errors"]
    assert set(errors) == {"markers", "euler", "normalized_euler", "expmap", "quaternion"}
    assert all(e.shape == (42,) and e[0] > e[-1] for e in errors.values())
    assert -1 <= results.estimator_check["adjusted_rand"] <= 1 and results.estimator_check["pearson"] > 0.5
    write_outputs(results, tmp_path)
    report = (tmp_path / "report.md").read_text()
    assert "Cross-check with the `ksg` estimator" in report and "**salsa_clip** (clip 60_01)" in report
    assert (tmp_path / "compression_salsa.csv").read_text().startswith("k,markers,euler")
    with np.load(tmp_path / "behaviour_histograms.npz", allow_pickle=False) as h:
        assert h["walk_angle_counts"].shape == (h["angle_edges"].size - 1, 42)
        assert h["walk_angle_counts"].sum() == 42 * results.behaviour_stats["walk"].counts["angle"]


def test_summary_images_drawn_by_a_blender_engine(cmu_dir, tmp_path):
    """--summary-engine workbench: the same files as the NumPy rasteriser's, the same images within boundary
    pixels (bpy imported from the environment, as `python -m naturalness_addon stats` does)."""
    runs = {}
    for engine in ("numpy", "workbench"):
        out = tmp_path / engine
        assert main(["stats", "--data", str(cmu_dir), "--trials", "02_01,02_03", "--out", str(out), "--no-comparisons",
                     "--summary-step", "10", "--summary-size", "96", "--summary-engine", engine]) == 0
        for view in ("front", "side"):
            assert (out / f"summary_all_{view}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with np.load(out / "summary_means.npz", allow_pickle=False) as means:
            runs[engine] = {k: means[k] for k in means}
    assert set(runs["workbench"]) == set(runs["numpy"]) == {"all_front", "all_side"}
    for key, ours in runs["workbench"].items():
        theirs = runs["numpy"][key]
        assert ours.shape == theirs.shape == (96, 96) and ours.max() == theirs.max() == 1
        assert np.abs(ours - theirs).sum() < 0.02 * theirs.sum()
        assert ((ours > 0) & (theirs > 0)).sum() > 0.97 * ((ours > 0) | (theirs > 0)).sum()


def test_blender_summary_engine_without_bpy_is_a_clear_error(cmu_dir, tmp_path, capsys, monkeypatch):
    import sys

    import naturalness_addon.blender as blender_package

    monkeypatch.setitem(sys.modules, "bpy", None)  # as if Blender's module were not installed
    monkeypatch.delitem(sys.modules, "naturalness_addon.blender.summary_render", raising=False)
    monkeypatch.delattr(blender_package, "summary_render", raising=False)
    out = tmp_path / "out"
    assert main(["stats", "--data", str(cmu_dir), "--trials", "02_01", "--out", str(out), "--summary-step", "10",
                 "--summary-engine", "eevee"]) == 1
    err = capsys.readouterr().err
    assert "--summary-engine" in err and "expected its Python module bpy" in err and "found none" in err
    assert not out.exists()  # refused before any work: nothing written
