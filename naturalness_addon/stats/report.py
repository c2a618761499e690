"""The Markdown report: our chapter 4 numbers beside the thesis's (Tables 4.2-4.4, §4.3), and why they differ."""
from __future__ import annotations

import numpy as np

from ..core.cmu import TABLE_4_1
from . import joint_stats, pca
from .thesis_tables import THESIS

_UNITS = {"angle": "rad", "velocity": "rad/s", "acceleration": "rad/s^2"}
_FIGURES = [
    ("hist_angle.png, hist_velocity.png, hist_acceleration.png",
     "Fig. 4.2: one column per DOF (Table 4.1 order, left to right), value upwards, colour = log(1 + count) "
     "(jet: dark blue empty, dark red the fullest bin); bins 0.015 rad, 0.165 rad/s, 3 rad/s^2, "
     "drawn over the 0.01th-99.99th percentile of all DOFs (arrays over the full range: joint_histograms.npz)"),
    ("hist_angle_<behaviour>.png", "Fig. 4.3: joint angles of a behaviour, bins 0.03 rad over [-pi, pi] "
     "(arrays: behaviour_histograms.npz)"),
    ("twist.png", "Fig. 4.4-4.7 twist: one column per joint (the 20 Table 4.1 bones), bins 0.03 rad over [-pi, pi]"),
    ("swing.png", "Fig. 4.4-4.7 swing: one 2-D histogram per joint (rows of five, Table 4.1 order), e1 (X) to "
     "the right, e2 (Z) upwards, [-pi, pi]^2, bins 0.05 rad"),
    ("pca_bases.png", "Fig. 4.9: |coefficient| of the 42 components (rows, by decreasing variance) over the 42 DOFs"),
    ("pca_variance.png", "cumulative explained variance against the number of components (0 to 1)"),
    ("synergies_<set>.png", "Fig. 4.12-4.14: the MI matrix (diagonal painted at the maximum) and the groups "
     "as a colour bar underneath"),
    ("compression_<set>.png", "Fig. 4.11: log10 mean marker error (m, floored at 0.1 mm) against eigenposes 1..42; curves in order "
     "markers (red), Euler (blue), normalised Euler (green), exponential map (purple), quaternion (orange)"),
]


def _f(x, digits=2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _dof_name(j: int) -> str:
    _id, _group, name, bone, dof = TABLE_4_1[j]
    return f"{name} {dof[1].upper()}"


def _joint_table(stats: joint_stats.JointStats, quantity: str) -> list[str]:
    t, th = stats.table[quantity], THESIS[quantity]
    digits = 2 if quantity != "acceleration" else 1
    lines = ["| id | DOF | min | p1 | p99 | max | mean | sigma |", "|---:|---|---|---|---|---|---|---|"]
    for j in range(42):
        cells = [f"{_f(t[s][j], digits)} ({_f(th[s][j], digits)})" for s in ("min", "p1", "p99", "max", "mean", "sigma")]
        lines.append(f"| {j + 1} | {_dof_name(j)} | " + " | ".join(cells) + " |")
    return lines


def _agreement(stats: joint_stats.JointStats) -> list[str]:
    """How far our Table 4.2/4.3 figures are from the thesis's, per joint group."""
    lines = ["| quantity | group | median |ours - thesis| of p1, p99 | median ratio of our sigma to the thesis's |",
             "|---|---|---|---|"]
    groups = {}
    for j, (_id, group, *_rest) in enumerate(TABLE_4_1):
        groups.setdefault(group, []).append(j)
    for q in joint_stats.QUANTITIES:
        t, th = stats.table[q], THESIS[q]
        for group, idx in groups.items():
            diff = np.abs(np.concatenate([t["p1"][idx] - np.array(th["p1"])[idx], t["p99"][idx] - np.array(th["p99"])[idx]]))
            ratio = t["sigma"][idx] / np.maximum(np.array(th["sigma"])[idx], 1e-9)
            lines.append(f"| {q} ({_UNITS[q]}) | {group} | {np.median(diff):.3g} | {np.median(ratio):.2f} |")
    return lines


def _rate_sensitivity(results) -> list[str]:
    """Velocity/acceleration sigma and p99 at 120 Hz and at 30 Hz beside the thesis, per joint group."""
    lines = ["| quantity | group | sigma 120 Hz / thesis | sigma 30 Hz / thesis | p99 120 Hz / thesis | p99 30 Hz / thesis |",
             "|---|---|---|---|---|---|"]
    groups = {}
    for j, (_id, group, *_rest) in enumerate(TABLE_4_1):
        groups.setdefault(group, []).append(j)
    for q in ("velocity", "acceleration"):
        th = THESIS[q]
        for group, idx in groups.items():
            cells = []
            for stat in ("sigma", "p99"):
                ref = np.maximum(np.abs(np.array(th[stat])[idx]), 1e-9)
                for s in (results.joint, results.joint_30hz):
                    cells.append(f"{np.median(np.abs(s.table[q][stat][idx]) / ref):.2f}")
            lines.append(f"| {q} | {group} | " + " | ".join(cells) + " |")
    return lines


def _outlier_clips(results, limit: int = 12) -> list[str]:
    """DOFs whose angle limit is far beyond the thesis's, and the clip that sets it."""
    if not results.clip_extremes:
        return []
    rows = []
    for side, sign in (("min", -1), ("max", 1)):
        per_clip = results.clip_extremes[side]
        ours, theirs = results.joint.table["angle"][side], np.array(THESIS["angle"][side])
        for j in range(42):
            excess = sign * (ours[j] - theirs[j])
            if excess > 0.5:
                k = int(np.argmin(per_clip[:, j]) if side == "min" else np.argmax(per_clip[:, j]))
                rows.append((excess, j, side, ours[j], theirs[j], results.trials[k]))
    rows.sort(reverse=True)
    if not rows:
        return []
    lines = ["", f"Angle limits more than 0.5 rad beyond the thesis's ({len(rows)} of 84), largest first, and the clip "
             "that sets each (the 1st/99th percentiles are the robust figures):", "",
             "| DOF | limit | ours | thesis | set by clip |", "|---|---|---|---|---|"]
    for excess, j, side, o, t, trial in rows[:limit]:
        lines.append(f"| {_dof_name(j)} | {side} | {o:.2f} | {t:.2f} | {trial} |")
    return lines


def markdown_report(results) -> str:
    j, m = results.joint, results.pca
    hours = results.frames / 120.0 / 3600.0
    out = [f"# Statistics of natural human motion: {results.name}", "",
           f"{len(results.trials)} clips, {results.frames} frames ({hours:.2f} h at 120 Hz). Thesis numbers "
           "(Ren 2006, chapter 4, whole CMU database) in parentheses. Generated by "
           "`python -m naturalness_addon stats`; timings (s): "
           + ", ".join(f"{k} {v:.1f}" for k, v in results.timings.items()) + ".", "",
           "## Why the numbers differ from the thesis", "",
           "- **Different data.** The thesis used more than four hours from 34 subjects (42% locomotion); the "
           "shared corpus is 1.2 h from 20 subjects with its own behaviour mix (many salsa, ballet-like dance and "
           "playground clips, long trials of some subjects missing). Limits (min/max) are the statistic most "
           "sensitive to this: one unusual clip sets them.",
           "- **Derivatives.** As specified, central differences at 120 Hz after a five-frame centred moving average; "
           "angles are unwrapped before differencing and only frames whose whole stencil lies in the clip count. "
           "Our 120 Hz velocity sigmas are about 1.6-2x the thesis's and acceleration sigmas 4-8x. Differencing at "
           "30 Hz (every fourth frame, the rate the thesis says its data were downsampled to) brings both within "
           "about 1.1-1.5x (table below): the thesis's derivative tables are most likely computed at 30 Hz, where a "
           "five-frame window spans 1/6 s instead of 1/24 s. High-frequency capture noise dominates accelerations "
           "at 120 Hz.",
           "- **Percentiles.** p1/p99 are the 1st/99th percentiles of all samples (linear interpolation, samples kept as "
           "float32, so about 7 significant digits); sigma is the maximum-likelihood fit (ddof 0).",
           "- **Eigen-analysis.** PCA of the 42 Euler angles (not normalised), population covariance of every frame; "
           "the number of dimensions for 95%/99% depends on the behaviour mix, so it is expected to move with the corpus.",
           "- **Angles wrapped.** Angles are taken into (-pi, pi] before any statistic (some CMU clips carry the "
           "same rotation as angles of several turns; raw, one clip would dominate every variance).",
           "", "## Joint statistics (Tables 4.2 and 4.3)", "",
           "Agreement with the thesis, per joint group:", ""] + _agreement(j) + _outlier_clips(results)
    if results.joint_30hz is not None:
        out += ["", "### Which frame rate do the thesis's derivatives match?", "",
                "Median over each group's DOFs of |ours| / |thesis|, with derivatives at 120 Hz (five-frame moving "
                "average, as specified) and at 30 Hz (every fourth frame, then the same five-frame filter and "
                "differences at 30 Hz, the thesis's working rate; `joint_stats_30hz.csv`):", ""] + _rate_sensitivity(results)
    for q in joint_stats.QUANTITIES:
        out += ["", f"### {q.capitalize()} ({_UNITS[q]}): ours (thesis)", ""] + _joint_table(j, q)
    if results.behaviour_stats:
        out += ["", "## Behaviour subsets (Fig. 4.3)", "",
                "| subset | frames | angle range p1..p99 summed over DOFs (rad) | arms only | legs only |", "|---|---|---|---|---|"]
        rows = [("all", j)] + list(results.behaviour_stats.items())
        arm = [i for i, r in enumerate(TABLE_4_1) if r[1] == "Arm"]
        leg = [i for i, r in enumerate(TABLE_4_1) if r[1] == "Leg"]
        for name, s in rows:
            span = s.table["angle"]["p99"] - s.table["angle"]["p1"]
            out.append(f"| {name} | {s.counts['angle']} | {span.sum():.2f} | {span[arm].sum():.2f} | {span[leg].sum():.2f} |")
        out += ["", "The thesis finds each behaviour's range smaller than the whole database's, the legs similar across "
                "behaviours and the arms different (widest in dancing)."]

    out += ["", "## Range of motion in twist-swing form (Fig. 4.4-4.7)", "",
            f"Parametrisation: {results.range_of_motion['parametrisation']}. Full per-joint Gaussians and "
            "percentiles (the input for soft joint limits) are in `range_of_motion.json`.", "",
            "| joint | dofs | twist mean ± sigma | twist p1..p99 | swing mean (e1, e2) | swing sigma (e1, e2) |",
            "|---|---|---|---|---|---|"]
    for bone, r in results.range_of_motion["joints"].items():
        cov = np.array(r["swing"]["covariance"])
        out.append(f"| {bone} | {' '.join(r['dofs'])} | {r['twist']['mean']:.2f} ± {r['twist']['sigma']:.2f} | "
                   f"{r['twist']['p1']:.2f}..{r['twist']['p99']:.2f} | {r['swing']['mean'][0]:.2f}, {r['swing']['mean'][1]:.2f} | "
                   f"{np.sqrt(cov[0, 0]):.2f}, {np.sqrt(cov[1, 1]):.2f} |")

    six = float(m.cumulative[5])
    out += ["", "## Dimensionality reduction (§4.3)", "",
            "| | ours | thesis |", "|---|---|---|",
            f"| dimensions for 95% of the variance | {m.dims_for(0.95)} | {pca.THESIS_DIMS_95} |",
            f"| dimensions for 99% of the variance | {m.dims_for(0.99)} | {pca.THESIS_DIMS_99} |",
            f"| variance of the first six eigenposes | {100 * six:.0f}% | {100 * pca.THESIS_SIX_EIGENPOSES:.0f}% |",
            "", "Explained variance of the first ten components: "
            + ", ".join(f"{100 * v:.1f}%" for v in m.explained[:10]) + ".",
            "The mean pose is `pca.json` `mean_pose` (Table 4.1 order); the six eigenposes at -2, -1, 0, 1, 2 sigma are "
            "`eigenposes`.", "", "### Symmetry of the mean pose (Table 4.4)", "",
            "Left angles are mapped onto the right by the mirror in the sagittal plane, sign per local axis from the ASF "
            "axes (CMU: X kept, Y and Z negated), then |right - mirrored left|.", "",
            "| joint | dof | right | left | difference | thesis |", "|---|---|---|---|---|---|"]
    for r in results.symmetry:
        out.append(f"| {r['joint']} | {r['dof'][1].upper()} | {r['right']:.3f} | {r['left']:.3f} | {r['difference']:.3f} | {_f(r['thesis'], 3)} |")
    images = getattr(results, "pose_images", None) or {}
    if images:  # rendered by Blender: stats --render-eigenposes
        sigmas = ", ".join(f"{s:+g}" for s in images.get("sigmas", (-2, -1, 0, 1, 2)))
        out += ["", "### Mean pose and eigenposes (Fig. 4.8, 4.10)", "",
                f"Rendered by Blender ({images.get('engine', 'workbench')}) on the project's reference skeleton "
                "(`synth.demo_skeleton`, CMU bones and axes), every channel outside Table 4.1 zero (root, clavicles, "
                "fingers, toes); right limbs warm, left limbs cool.", "",
                f"![mean pose, front and side]({images['mean_pose']})", "",
                f"`{images['mean_pose']}`: the mean pose from the front and from the figure's right side.", "",
                f"![eigenposes]({images['eigenposes']})", "",
                f"`{images['eigenposes']}`: one row per eigenpose (1 to {len(m.explained[:6])}: "
                + ", ".join(f"{100 * v:.1f}%" for v in m.explained[:6]) + f" of the variance), columns at {sigmas} "
                "sigma along it (at 0: the mean pose), seen three-quarter from the figure's right front, "
                "one camera for the whole sheet."]

    if results.compression:
        out += ["", "### Compression by representation (Fig. 4.11)", "",
                "Mean virtual-marker error in cm after reconstructing from k eigenposes (PCA in each representation):", ""]
        ks = [1, 3, 6, 10, 15, 20, 25, 30, 35, 42]
        for name, c in results.compression.items():
            name = results.name if name == "all" else name
            out += [f"**{name}** ({c['trials']} clips)" if not isinstance(c["trials"], list) else f"**{name}** (clip {c['trials'][0]})",
                    "", "| representation | " + " | ".join(f"k={k}" for k in ks) + " |", "|---|" + "---|" * len(ks)]
            for rep, e in c["errors"].items():
                out.append(f"| {rep} | " + " | ".join(f"{100 * e[k - 1]:.2f}" for k in ks) + " |")
            best = {}
            for k in ks:
                low = min(c["errors"][r][k - 1] for r in c["errors"])
                best[k] = "/".join(r for r in c["errors"] if c["errors"][r][k - 1] <= low + 5e-5)  # ties within 0.05 mm
            out += ["", "Best per k: " + ", ".join(f"k={k}: {r}" for k, r in best.items()) + ".", ""]
        out += ["The thesis: virtual markers compress best below about 35 eigenposes, normalised Euler angles worst, "
                "Euler angles, exponential maps and quaternions close to each other."]

    if results.synergies:
        out += ["", "## Synergies (§4.4, Fig. 4.12-4.14)", "",
                f"Mutual information estimator: `{results.estimator}` (see `stats/synergies.py`). Normalized cut "
                "(Shi and Malik) on the MI matrix; the thesis chose the number of groups by hand: six for the whole "
                "database, four for walking and forward jumping.", ""]
        check = getattr(results, "estimator_check", None)
        if check:
            out += [f"Cross-check with the `{check['estimator']}` estimator on the whole set: Pearson correlation of "
                    f"the 861 pair values {check['pearson']:.3f} (Spearman {check['spearman']:.3f}), its mean MI "
                    f"{check['mean_ratio']:.2f}x ours, adjusted Rand index of the two normalized cuts "
                    f"{check['adjusted_rand']:.2f} (1 = the same groups).", ""]
        for name, s in results.synergies.items():
            name = results.name if name == "all" else name
            out += [f"**{name}**: {s['trials']} clips, {s['frames']} frames, ncut {s['ncut']:.3f}", ""]
            for g in range(s["groups"]):
                members = [_dof_name(i) for i in np.flatnonzero(s["labels"] == g)]
                out.append(f"- group {g + 1}: " + ", ".join(members))
            off = s["matrix"][np.triu_indices(42, 1)]
            top = np.argsort(off)[::-1][:5]
            iu = np.triu_indices(42, 1)
            out += ["", "Strongest pairs: " + "; ".join(f"{_dof_name(iu[0][t])} - {_dof_name(iu[1][t])} {off[t]:.2f} nats"
                                                        for t in top) + ".", ""]
    if results.summaries:
        out += ["", "## Summary images (§4.5, Fig. 4.15-4.16)", "",
                "Every pose without global translation and yaw, one capsule per bone, orthographic front and side "
                "views, the per-pixel mean over frames shown as log intensity (NumPy rasteriser, "
                "`stats/summary_images.py`; the means are in `summary_means.npz`):", ""]
        for name, acc in results.summaries.items():
            out.append(f"- {name}: {acc.frames} frames: " + ", ".join(f"`summary_{name}_{v}.png`" for v in acc.views))
    out += ["", "## Files", ""] + [f"- `{name}`: {what}" for name, what in _FIGURES]
    return "\n".join(out) + "\n"
