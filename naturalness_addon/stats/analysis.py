"""One run of the chapter 4 analysis over a corpus (or a behaviour subset): numbers and figures on disk.

``run_analysis`` loads each clip once (its 42-D pose vectors, float64, ~170 MB for the whole corpus) and
feeds the per-clip accumulators; the behaviour comparisons (Fig. 4.3, 4.13, 4.14) reuse those poses.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.fileio import atomic_write_bytes, atomic_write_text
from . import behaviours, compression, figures, joint_stats, pca, summary_images, synergies, twist_swing
from .corpus import POSE_BONES, CorpusError, iter_clips, pose_vectors, trial_files
from .png import write_png

#: Behaviours compared with the whole set: Fig. 4.3 (angle histograms) and Fig. 4.13/4.14 (synergies).
HISTOGRAM_BEHAVIOURS = ("walk", "run", "salsa")
SYNERGY_SETS = {"all": 6, "forward_walk": 4, "forward_jump": 4}  # name -> normalized-cut groups
COMPRESSION_SETS = ("all", "salsa", "salsa_clip")  # Fig. 4.11: database, behaviour, one sequence
SUMMARY_BEHAVIOURS = ("walk", "run", "forward_jump", "salsa")  # Fig. 4.16


@dataclass
class Results:
    name: str
    trials: list[str]
    frames: int
    joint: joint_stats.JointStats
    range_of_motion: dict
    pca: pca.PCA
    symmetry: list[dict]
    synergies: dict = field(default_factory=dict)  # set -> {"trials", "frames", "matrix", "labels", "groups", "ncut"}
    behaviour_stats: dict = field(default_factory=dict)  # behaviour -> JointStats
    compression: dict = field(default_factory=dict)  # set -> {"trials", "errors": {rep: array}}
    timings: dict = field(default_factory=dict)
    estimator: str = "binned"
    rom_accumulator: twist_swing.RangeOfMotionAccumulator | None = field(default=None, repr=False)  # histograms
    joint_30hz: joint_stats.JointStats | None = None  # derivatives at the thesis's 30 Hz working rate
    clip_extremes: dict = field(default_factory=dict)  # "min"/"max" -> (clips, 42) angle extremes per clip
    summaries: dict = field(default_factory=dict)  # set -> summary_images.SummaryAccumulator
    estimator_check: dict = field(default_factory=dict)  # the other estimator on the whole set, compared
    pose_images: dict = field(default_factory=dict)  # Blender renders (stats --render-eigenposes): name -> file, engine


def run_analysis(data_dir, subset: str | None = None, trials=None, *, estimator: str = "binned",
                 comparisons: bool = True, compression_frames: int = 1000, summary_step: int | None = None,
                 summary_size: int = 256, summary_maker=None, log=None) -> Results:
    """Everything the report shows. ``subset``: a behaviour name; ``trials``: an explicit list (overrides).

    ``summary_step``: make summary images (every step-th frame) of the set and, for the whole corpus, of
    the behaviours; None skips them. ``summary_maker``: frame -> what draws one set's summary while the clips
    stream past (``add(skeleton, motion, step)``, and ``result()`` giving the counts if it renders them later,
    as ``blender.summary_render.SummaryRenderer`` does); default the NumPy ``SummaryAccumulator``. One pass
    over the corpus either way: each clip is parsed once.
    """
    log = log or (lambda message: None)
    t0 = time.perf_counter()
    available = trial_files(data_dir)
    descriptions = behaviours.read_descriptions(data_dir)
    if trials is None:
        trials = behaviours.select(subset, descriptions, available) if subset else sorted(available)
    trials = list(trials)
    if not trials:
        raise CorpusError(f"expected some trials for subset {subset!r}, found none")
    joint_acc = joint_stats.JointStatsAccumulator()
    joint_acc_30 = joint_stats.JointStatsAccumulator(step=4)
    lows, highs = [], []
    rom = twist_swing.RangeOfMotionAccumulator()
    cov = pca.CovarianceAccumulator(42)
    poses, skeleton = {}, None
    summary_sets = {}
    if summary_step:
        summary_sets = {"all": set(trials)}
        if comparisons and subset is None:
            summary_sets.update({b: set(behaviours.select(b, descriptions, trials)) for b in SUMMARY_BEHAVIOURS})
    summary_maker = summary_maker or summary_images.SummaryAccumulator
    summaries = {name: summary_maker(summary_images.Frame(size=summary_size))
                 for name, members in summary_sets.items() if members}
    for clip in iter_clips(data_dir, trials):
        p = pose_vectors(clip.skeleton, clip.motion)
        joint_acc.add(p, clip.motion.frame_rate)
        joint_acc_30.add(p, clip.motion.frame_rate)
        lows.append(p.min(axis=0))
        highs.append(p.max(axis=0))
        rom.add(clip.skeleton, clip.motion)
        cov.add(p)
        poses[clip.trial] = p
        for name, acc in summaries.items():
            if clip.trial in summary_sets[name]:
                acc.add(clip.skeleton, clip.motion, summary_step)
        skeleton = skeleton or clip.skeleton  # the reference skeleton (mirror signs, compression FK)
    summaries = {name: acc.result() if hasattr(acc, "result") else acc for name, acc in summaries.items()}
    summaries = {name: acc for name, acc in summaries.items() if acc.frames}
    timings = {"load_and_accumulate": time.perf_counter() - t0}
    log(f"loaded {len(trials)} clips, {cov.n} frames in {timings['load_and_accumulate']:.1f} s")
    t = time.perf_counter()
    joint = joint_acc.finish()
    model = pca.pca_from_covariance(*cov.finish())
    results = Results(subset or "all", trials, cov.n, joint, rom.summary(), model,
                      pca.mean_pose_symmetry(model.mean, skeleton), estimator=estimator, rom_accumulator=rom,
                      joint_30hz=joint_acc_30.finish(), clip_extremes={"min": np.array(lows), "max": np.array(highs)},
                      summaries=summaries)
    timings["joint_rom_pca"] = time.perf_counter() - t

    sets = {"all": trials}
    if comparisons and subset is None:
        for name in set(HISTOGRAM_BEHAVIOURS) | set(SYNERGY_SETS) | {"salsa"}:
            if name != "all":
                sets[name] = behaviours.select(name, descriptions, poses)
    t = time.perf_counter()
    for name in HISTOGRAM_BEHAVIOURS if comparisons and subset is None else ():
        if sets.get(name):
            results.behaviour_stats[name] = joint_stats.joint_statistics([poses[k] for k in sets[name]])
    for name, groups in SYNERGY_SETS.items():
        if name not in sets or not sets[name]:
            continue
        if name == "all" and subset is not None:
            groups = SYNERGY_SETS.get(subset, 4)  # a behaviour: the thesis's four groups (walking, jumping)
        x = np.concatenate([poses[k] for k in sets[name]])
        m = synergies.mutual_information_matrix(x, estimator)
        labels = synergies.normalized_cut(m, groups)
        results.synergies[name] = {"trials": len(sets[name]), "frames": int(len(x)), "matrix": m,
                                   "labels": labels, "groups": groups, "ncut": synergies.ncut_value(m, labels)}
        log(f"synergies {name}: {len(x)} frames")
        if name == "all" and comparisons:
            results.estimator_check = _cross_check(x, m, labels, groups, estimator)
    timings["behaviours_and_synergies"] = time.perf_counter() - t
    t = time.perf_counter()
    if comparisons:
        comp_sets = {"all": sets["all"]}
        if subset is None and sets.get("salsa"):
            comp_sets["salsa"] = sets["salsa"]
            by_length = sorted(sets["salsa"], key=lambda k: (len(poses[k]), k))
            comp_sets["salsa_clip"] = [by_length[len(by_length) // 2]]  # the median-length sequence
        for name, names in comp_sets.items():
            x = np.concatenate([poses[k] for k in names])
            results.compression[name] = {"trials": names if len(names) == 1 else len(names),
                                         "errors": compression.compression_errors(skeleton, x, 42, compression_frames)}
            log(f"compression {name}: {len(x)} frames")
    timings["compression"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    results.timings = timings
    return results


def _cross_check(x, matrix, labels, groups, estimator) -> dict:
    """The other MI estimator on the same frames: how well the pair values and the groups agree."""
    from scipy.stats import spearmanr
    from sklearn.metrics import adjusted_rand_score

    other = "ksg" if estimator == "binned" else "binned"
    m = synergies.mutual_information_matrix(x, other)
    iu = np.triu_indices(matrix.shape[0], 1)
    return {"estimator": other, "pearson": float(np.corrcoef(matrix[iu], m[iu])[0, 1]),
            "spearman": float(spearmanr(matrix[iu], m[iu]).correlation),
            "mean_ratio": float(m[iu].mean() / max(matrix[iu].mean(), 1e-12)),
            "adjusted_rand": float(adjusted_rand_score(labels, synergies.normalized_cut(m, groups)))}


# --------------------------------------------------------------------------------------- writing
def _npz_bytes(**arrays) -> bytes:
    import io

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def write_outputs(results: Results, out_dir) -> list[Path]:
    """CSV/JSON tables, NPZ arrays and PNG figures into ``out_dir``; returns the files written."""
    from .report import markdown_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def text(name, content):
        atomic_write_text(out / name, content)
        written.append(out / name)

    def image(name, array):
        write_png(out / name, array)
        written.append(out / name)

    def arrays(name, **data):
        atomic_write_bytes(out / name, _npz_bytes(**data))
        written.append(out / name)

    j = results.joint
    text("joint_stats.csv", joint_stats.csv_text(j))
    text("joint_stats.jsonl", joint_stats.json_lines(j))
    if results.joint_30hz is not None:
        text("joint_stats_30hz.csv", joint_stats.csv_text(results.joint_30hz))
    hist = {}
    for q in joint_stats.QUANTITIES:
        counts, edges = j.histogram(q)
        hist[f"{q}_counts"], hist[f"{q}_edges"] = counts, edges
        # the picture spans the 0.01th..99.99th percentile of all DOFs (Euler flips in a few clips make
        # accelerations of 10^4 rad/s^2 that would stretch it to thousands of rows); the arrays span it all
        width = joint_stats.BIN_WIDTHS[q]
        lo, hi = np.percentile(j.samples[q], [0.01, 99.99])
        lo, hi = np.floor(lo / width) * width, np.ceil(hi / width) * width
        image(f"hist_{q}.png", figures.log_density_columns(j.histogram(q, lo=lo, hi=hi)[0]))
    arrays("joint_histograms.npz", **hist)
    behaviour_hist = {}
    for name, stats in results.behaviour_stats.items():
        text(f"joint_stats_{name}.csv", joint_stats.csv_text(stats))
        counts, edges = stats.histogram("angle", 0.03, lo=-np.pi, hi=np.pi)
        behaviour_hist[f"{name}_angle_counts"], behaviour_hist["angle_edges"] = counts, edges
        image(f"hist_angle_{name}.png", figures.log_density_columns(counts))
    if behaviour_hist:
        arrays("behaviour_histograms.npz", **behaviour_hist)

    text("range_of_motion.json", json.dumps(results.range_of_motion, indent=1))
    rom = results.rom_accumulator
    twist = np.stack([rom.twist_histogram(b)[0] for b in POSE_BONES], axis=1)
    swings = [rom.swing_histogram(b)[0] for b in POSE_BONES]
    arrays("range_of_motion_histograms.npz", twist_counts=twist, twist_edges=rom.twist_histogram(POSE_BONES[0])[1],
           swing_counts=np.stack(swings), swing_edges=rom.swing_histogram(POSE_BONES[0])[1],
           bones=np.array(POSE_BONES))
    image("twist.png", figures.log_density_columns(twist, column_width=12))
    image("swing.png", figures.tile([figures.swing_image(s) for s in swings], columns=5))

    m = results.pca
    text("pca.json", json.dumps({
        "frames": m.frames, "mean_pose": m.mean.tolist(), "variances": m.variances.tolist(),
        "explained": m.explained.tolist(), "cumulative": m.cumulative.tolist(),
        "dims_95": m.dims_for(0.95), "dims_99": m.dims_for(0.99), "six_eigenposes": float(m.cumulative[5]),
        "components": m.components.tolist(),
        "eigenposes": {"sigmas": [-2, -1, 0, 1, 2], "poses": m.eigenposes(6).tolist()},
        "symmetry": results.symmetry}, indent=1))
    image("pca_bases.png", figures.enlarge(figures.colormap(np.abs(m.components) / np.abs(m.components).max()), 8, 8))
    image("pca_variance.png", figures.line_plot([m.cumulative], ymin=0.0, ymax=1.0))

    for name, s in results.synergies.items():
        header = ",".join(f"d{i + 1}" for i in range(42))
        text(f"synergies_{name}.csv", header + "\n" + "\n".join(",".join(f"{v:.5f}" for v in row) for row in s["matrix"]) + "\n")
        image(f"synergies_{name}.png", figures.matrix_image(s["matrix"], s["labels"]))
    text("synergies.json", json.dumps({name: {"labels": s["labels"].tolist(), "groups": s["groups"], "ncut": s["ncut"],
                                              "trials": s["trials"], "frames": s["frames"], "estimator": results.estimator}
                                       for name, s in results.synergies.items()}, indent=1))

    for name, c in results.compression.items():
        reps = list(c["errors"])
        rows = ["k," + ",".join(reps)] + [f"{k + 1}," + ",".join(f"{c['errors'][r][k]:.6g}" for r in reps)
                                          for k in range(len(c["errors"][reps[0]]))]
        text(f"compression_{name}.csv", "\n".join(rows) + "\n")
        # log10 of the error in metres, floored at 0.1 mm so the exact full reconstructions stay on the plot
        image(f"compression_{name}.png", figures.line_plot([np.log10(np.maximum(c["errors"][r], 1e-4)) for r in reps]))

    means = {}
    for name, acc in results.summaries.items():
        for view in acc.views:
            image(f"summary_{name}_{view}.png", acc.image(view))
            means[f"{name}_{view}"] = acc.mean(view)
    if means:
        arrays("summary_means.npz", **means)

    text("report.md", markdown_report(results))
    return written
