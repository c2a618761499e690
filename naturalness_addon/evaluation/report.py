"""The accuracy report: Markdown laid out like Table 3.1 (the thesis's numbers beside ours), JSON with
every figure and every clip's scores, and PNG figures (ROC curves as Fig. 3.2/3.3, heat maps as Fig. 3.4).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..core.cmu import JOINTS, LIMBS
from ..core.fileio import atomic_write_text
from ..features import groups as fgroups
from . import defects as dfx
from . import plots

REPORT_SCHEMA = "naturalness.accuracy_report"
REPORT_SCHEMA_VERSION = 1

#: Table 3.1's row names for our method names.
METHOD_LABELS = {"naive_bayes": "Naive Bayes", "mog": "MoG", "ens-mog": "Ensemble MoG", "hmm": "HMM",
                 "ens-hmm": "Ensemble HMM", "slds": "SLDS", "ens-slds": "Ensemble SLDS",
                 "dynamics": "Dynamics (ours)", "hybrid": "Ensemble SLDS + dynamics (ours)",
                 "dynamics120": "Dynamics at 120 Hz (ours)", "hybrid120": "Hybrid + dynamics at 120 Hz (ours)"}
#: Table 3.1's columns (share classified correctly at the equal-error point), then ours beyond it.
THESIS_COLUMNS = (dfx.CATEGORY_POSITIVE, dfx.CATEGORY_BAD_CAPTURE, dfx.CATEGORY_EDITED, dfx.CATEGORY_KEYFRAMED,
                  dfx.CATEGORY_NOISE, dfx.CATEGORY_TRANSITION)
EXTRA_COLUMNS = (dfx.CATEGORY_SLOWED, dfx.CATEGORY_OTHER)
#: The thesis's test-set sizes per column (Table 3.1's header).
THESIS_COUNTS = {dfx.CATEGORY_POSITIVE: 261, dfx.CATEGORY_BAD_CAPTURE: 37, dfx.CATEGORY_EDITED: 60,
                 dfx.CATEGORY_KEYFRAMED: 11, dfx.CATEGORY_NOISE: 30, dfx.CATEGORY_TRANSITION: 32}
#: Table 3.1 of Ren (2006), transcribed: per column share correct, then AUC and number of parameters.
THESIS_TABLE_3_1: dict[str, dict] = {
    "Naive Bayes": {"Positive": 0.69, "Bad Motion Capture": 0.75, "Edited": 0.73, "Keyframed": 0.80,
                    "Noise": 0.76, "Transition": 0.40, "auc": 0.75, "parameters": 45600},
    "MoG": {"Positive": 0.71, "Bad Motion Capture": 0.86, "Edited": 0.97, "Keyframed": 1.00,
            "Noise": 0.37, "Transition": 0.28, "auc": 0.78, "parameters": 76000},
    "Ensemble MoG": {"Positive": 0.74, "Bad Motion Capture": 0.89, "Edited": 0.80, "Keyframed": 1.00,
                     "Noise": 0.80, "Transition": 0.40, "auc": 0.88, "parameters": 201000},
    "HMM": {"Positive": 0.72, "Bad Motion Capture": 0.78, "Edited": 1.00, "Keyframed": 1.00,
            "Noise": 0.53, "Transition": 0.22, "auc": 0.78, "parameters": 21087},
    "Ensemble HMM": {"Positive": 0.82, "Bad Motion Capture": 0.89, "Edited": 0.78, "Keyframed": 1.00,
                     "Noise": 0.83, "Transition": 0.75, "auc": 0.91, "parameters": 43272},
    "SLDS": {"Positive": 0.76, "Bad Motion Capture": 0.78, "Edited": 0.75, "Keyframed": 1.00,
             "Noise": 0.43, "Transition": 1.00, "auc": 0.87, "parameters": 333150},
    "Ensemble SLDS": {"Positive": 0.82, "Bad Motion Capture": 0.76, "Edited": 0.82, "Keyframed": 1.00,
                      "Noise": 0.67, "Transition": 0.97, "auc": 0.90, "parameters": 159340},
    "Human Subjects": {"Positive": 0.93, "Bad Motion Capture": 0.75, "Edited": 1.00, "Keyframed": 0.81,
                       "Noise": 1.00, "Transition": 0.92, "auc": 0.97, "parameters": None},
}
#: Rows of the Fig. 3.4 heat map: this many natural clips, then this many per defect category.
HEAT_MAP_POSITIVES = 6
HEAT_MAP_PER_CATEGORY = 2


def method_label(name: str) -> str:
    """Table 3.1's row name; a windowed variant (``NAME@windows``) is named after its method."""
    base, _, variant = name.partition("@")
    label = METHOD_LABELS.get(base, base)
    return f"{label}, windows" if variant == "windows" else label


def _pct(x) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f}%"


def _pct1(x) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}%"


def _num(x, digits=2) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _params(x) -> str:
    return "—" if x is None else f"{int(x):,}"


def member_columns(groups) -> tuple[list[str], list[tuple[str, int, int]]]:
    """Members in Fig. 3.4's order (A joints and root, B limbs, C full body), then ours (D: joint dynamics,
    foot contacts, mirror-copy checks, gravity in flight, oscillation, hinge ranges and twists, limb roughness,
    kinks), and the bands."""
    d = [g for g in groups if g.endswith(fgroups.DYNAMICS_SUFFIX) or fgroups.is_contact(g) or fgroups.is_capture_rate(g)
         or fgroups.is_symmetry(g) or fgroups.is_flight(g) or fgroups.is_oscillation(g)
         or fgroups.is_range_of_motion(g) or fgroups.is_roughness(g)]
    a = [g for g in groups if g in JOINTS or g == "root"]
    b = [g for g in groups if g in LIMBS]
    c = [g for g in groups if g not in a and g not in b and g not in d]
    bands, start = [], 0
    for name, part in (("A", a), ("B", b), ("C", c), ("D", d)):
        if part:
            bands.append((name, start, len(part)))
            start += len(part)
    return a + b + c + d, bands


def heat_map_sample(manifest: dict, records: list[dict]) -> list[dict]:
    """The clips of the heat map: the first natural clips, then per category the most severe defects."""
    scored = {r["id"] for r in records if r.get("error") is None}
    clips = [e for e in manifest["clips"] if e["id"] in scored]
    rows = [e for e in clips if e["kind"] == "natural"][:HEAT_MAP_POSITIVES]
    rows += [e for e in clips if e["kind"] == "small_noise"][:1]
    for cat in dfx.CATEGORIES[1:]:
        group = sorted((e for e in clips if e["category"] == cat), key=lambda e: (-e["severity"], e["kind"], e["id"]))
        seen, picked = set(), []
        for e in group:  # one per kind first, so a category shows its variety
            if e["kind"] not in seen and len(picked) < HEAT_MAP_PER_CATEGORY:
                picked.append(e)
                seen.add(e["kind"])
        rows += picked
    return rows


def write_report(out_dir, manifest: dict, results: dict, summary: dict, meta: dict) -> dict[str, Path]:
    """Write report.md, report.json and the PNG figures into ``out_dir``; returns their paths by role."""
    from ..stats.png import write_png

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    scored = [m for m in summary if "error" not in summary[m]]
    if scored:
        curves = [{"label": f"{method_label(m)} ({summary[m]['auc']:.2f})",
                   "fpr": summary[m]["roc"]["fpr"], "tpr": summary[m]["roc"]["tpr"],
                   "eer": (summary[m]["eer"], 1 - summary[m]["eer"])} for m in scored]
        paths["roc"] = out_dir / "roc.png"
        write_png(paths["roc"], plots.roc_figure(curves, title="ROC: natural vs unnatural clips"))
    against = [(m, summary[m]["against_source"]) for m in scored if summary[m].get("against_source")]
    curves = [{"label": f"{method_label(m)}, {which} ({a[key]:.2f})", "fpr": a[roc]["fpr"],
               "tpr": a[roc]["tpr"], "width": width}
              for m, a in against
              for which, key, roc, width in (("noise", "auc_against_noise", "roc_against_noise", 2),
                                             ("noise + good transitions", "auc_against_positives",
                                              "roc_against_positives", 1)) if a.get(roc)]
    if curves:
        paths["roc_against_source"] = out_dir / "roc_against_source.png"
        write_png(paths["roc_against_source"],
                  plots.roc_figure(curves, title="ROC: each clip judged against its source clip", width=960))
    for m in scored:
        members = summary[m].get("members") or {}
        if members and "@" not in m:  # a windowed variant has its method's members
            order, _ = member_columns(list(members))
            curves = []
            for g in order:
                level_colour = (214, 39, 40) if g in JOINTS or g == "root" else (44, 160, 44) if g in LIMBS else (31, 119, 180)
                curves.append({"label": "", "fpr": members[g]["fpr"], "tpr": members[g]["tpr"],
                               "color": level_colour, "width": 1})
            curves.append({"label": f"{method_label(m)} ({summary[m]['auc']:.2f}); joints red, "
                                    "limbs green, body blue",
                           "fpr": summary[m]["roc"]["fpr"], "tpr": summary[m]["roc"]["tpr"], "color": (0, 0, 0),
                           "eer": (summary[m]["eer"], 1 - summary[m]["eer"])})
            # only the ensemble's own line gets a legend entry (members have empty labels)
            image = plots.roc_figure(curves, title=f"{method_label(m)} and its members (Fig. 3.3)",
                                     width=960, height=760)
            paths[f"roc_members_{m}"] = out_dir / f"roc_members_{m}.png"
            write_png(paths[f"roc_members_{m}"], image)
            sample = heat_map_sample(manifest, results[m])
            by_id = {r["id"]: r for r in results[m]}
            columns, bands = member_columns(list(by_id[sample[0]["id"]]["models"])) if sample else ([], [])
            if sample and columns:
                z = np.array([[by_id[e["id"]]["models"].get(g, np.nan) for g in columns] for e in sample])
                labels = [f"{e['kind']} s{e['severity']}" if not e["natural"] or e["kind"] != "natural"
                          else f"natural {e['source_trial']}" for e in sample]
                image = plots.heat_map_figure(z, labels, columns, bands, summary[m]["eer_threshold"],
                                              title=f"{method_label(m)}: member scores (Fig. 3.4)")
                paths[f"heatmap_{m}"] = out_dir / f"heatmap_{m}.png"
                write_png(paths[f"heatmap_{m}"], image)
    report = {"schema": REPORT_SCHEMA, "schema_version": REPORT_SCHEMA_VERSION, "meta": meta,
              "suite": {k: manifest[k] for k in ("config", "subjects", "subjects_from", "skipped", "left_out_sources")
                        if k in manifest},
              "thesis_table_3_1": THESIS_TABLE_3_1, "summary": summary, "clips": results,
              "figures": {k: p.name for k, p in paths.items()}}
    paths["json"] = out_dir / "report.json"
    atomic_write_text(paths["json"], json.dumps(report, indent=1, default=_json_default))
    paths["markdown"] = out_dir / "report.md"
    atomic_write_text(paths["markdown"], render_markdown(manifest, summary, meta, {k: p.name for k, p in paths.items()}))
    return paths


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _group_rows(scored: dict, names: list[str], key: str, groups: list[str]) -> list[str]:
    """Table rows "| group | n | AUC (accuracy at the EER) | ..." of each method's ``summary[key][group]``."""
    rows = []
    for g in groups:
        items = [scored[m].get(key, {}).get(g) for m in names]
        n = max((it["n"] for it in items if it), default=0)
        if n:
            rows.append(f"| {g} | {n} | " + " | ".join(
                f"{_num(it['auc'])} ({_pct(it['accuracy_at_eer'])})" if it else "—" for it in items) + " |")
    return rows


def render_markdown(manifest: dict, summary: dict, meta: dict, figures: dict) -> str:
    clips = manifest["clips"]
    n_pos = sum(1 for c in clips if c["natural"])
    counts = {cat: sum(1 for c in clips if c["category"] == cat) for cat in dfx.CATEGORIES}
    seconds = sum(c["frames"] for c in clips) / 120.0
    lines = [
        "# Accuracy benchmark: natural vs unnatural motion (thesis Table 3.1)", "",
        f"Command: `{meta.get('command', '')}`  ", f"Generated: {meta.get('date', '')}, in {meta.get('seconds', 0):.0f} s.", "",
        *([f"Scored at thresholds moved to fail {100 * meta['false_alarms']:g}% of each method's natural validation "
           "clips (`--false-alarms`): the shipped thresholds below, the flagged bones and the frame ranges are "
           "those; the AUC does not depend on them.", ""] if meta.get("false_alarms") else []),
        f"Suite: {len(clips)} clips ({n_pos} natural, {len(clips) - n_pos} unnatural; {seconds / 60:.1f} minutes at "
        f"120 Hz), seed {manifest['config']['seed']}, held-out subjects {', '.join(manifest['subjects'])} "
        f"({manifest['subjects_from']}). Each clip is {manifest['config']['clip_seconds']:g} s cut from a held-out "
        "trial; the natural clips are never used for training. The thesis's own test clips are not available, so "
        "its numbers come from a different (hand-made) test set: compare the shape of the results, not the digits.",
        "",
        "## Table 3.1, measured",
        "",
        "Share of each category classified correctly at the equal-error-rate threshold of each method over this "
        "suite (ours), with the thesis's row beneath (thesis). Slowed and Other edits are beyond the thesis's test "
        "set. Clip counts in parentheses (the thesis's in the second header row).", "",
    ]
    cols = THESIS_COLUMNS + EXTRA_COLUMNS
    header = "| Method | | " + " | ".join(f"{c} ({counts.get(c, 0)})" for c in cols) + " | AUC [95% CI] | EER | Parameters |"
    lines += [header, "|" + "---|" * (len(cols) + 5),
              "| *(thesis test set)* | | " + " | ".join(f"({THESIS_COUNTS[c]})" if c in THESIS_COUNTS else "—"
                                                    for c in cols) + " | | | |"]
    # every method of Table 3.1 appears: ours where it was run (with its windowed variant), else a dash
    rows = list(summary)
    for name in METHOD_LABELS:
        if not any(r.partition("@")[0] == name for r in rows):
            rows.append(name)
    rows.sort(key=lambda r: (list(METHOD_LABELS).index(r.partition("@")[0]) if r.partition("@")[0] in METHOD_LABELS
                             else len(METHOD_LABELS), r))
    for m in rows:
        s = summary.get(m)
        label = method_label(m)
        if s is None:
            lines.append(f"| {label} | ours | " + " | ".join("—" for _ in cols) + " | not run (not trained or not asked for) | | |")
        elif "error" in s:
            lines.append(f"| {label} | ours | " + " | ".join("—" for _ in cols) + f" | not scored: {s['error']} | | |")
        else:
            ci = s["auc_interval"]
            ci_text = f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci and ci[0] is not None else ""
            cells = [_pct((s["by_category"].get(c) or {}).get("accuracy_at_eer")) for c in cols]
            lines.append(f"| **{label}** | ours | " + " | ".join(cells) +
                         f" | **{s['auc']:.3f}**{ci_text} | {100 * s['eer']:.1f}% | {_params(s['info'].get('n_parameters'))} |")
        t = THESIS_TABLE_3_1.get(label)
        if t:
            lines.append(f"| {label} | thesis | " + " | ".join(_pct(t.get(c)) for c in cols) +
                         f" | {t['auc']:.2f} | | {_params(t['parameters'])} |")
    t = THESIS_TABLE_3_1["Human Subjects"]
    lines.append("| Human Subjects | thesis | " + " | ".join(_pct(t.get(c)) for c in cols) + f" | {t['auc']:.2f} | | — |")
    lines += ["", "Goal (issue 4): ensemble AUC at least 0.95, aiming for the human subjects' 0.97.", ""]
    if "roc" in figures:
        lines += [f"![ROC curves]({figures['roc']})", ""]

    scored = {m: s for m, s in summary.items() if "error" not in s}
    if scored:
        lines += ["## Per defect kind", "",
                  "AUC of each kind of defect against all natural clips (accuracy at the EER threshold in "
                  "parentheses), then AUC by severity 1 / 2 / 3.", ""]
        names = list(scored)
        lines += ["| Kind | Category | n | " + " | ".join(method_label(m) for m in names) + " |",
                  "|" + "---|" * (len(names) + 3)]
        for kind, spec in dfx.DEFECTS.items():
            n = sum(1 for c in clips if c["kind"] == kind)
            if not n:
                continue
            cells = []
            for m in names:
                k = scored[m]["by_kind"].get(kind)
                if not k:
                    cells.append("—")
                elif spec.natural:
                    cells.append(f"({_pct(k['accuracy_at_eer'])} natural)")
                else:
                    sev = " / ".join(_num(k["by_severity"].get(str(s), {}).get("auc")) for s in dfx.SEVERITIES)
                    cells.append(f"{_num(k['auc'])} ({_pct(k['accuracy_at_eer'])}); {sev}")
            lines.append(f"| {kind} | {spec.category} | {n} | " + " | ".join(cells) + " |")
        lines += ["", "Every kind of defect at one severity (subtle 1 to gross 3) against all natural clips: AUC "
                  "(accuracy at the EER threshold in parentheses).", "",
                  "| Severity | n | " + " | ".join(method_label(m) for m in names) + " |",
                  "|" + "---|" * (len(names) + 2)]
        lines += _group_rows(scored, names, "by_severity", [str(sv) for sv in dfx.SEVERITIES])
        bands = list(dict.fromkeys(b for m in names for b in scored[m].get("by_size", {})))
        if bands:
            lines += ["", "Every defect by how far it moves a joint on some frame (forward kinematics against its "
                      f"natural source; a defect that moves none by more than {100 * dfx.INVISIBLE_DISPLACEMENT_M:g} "
                      "cm, the invisible noise's bound, is not made): AUC (accuracy at the EER threshold in "
                      "parentheses).", "",
                      "| Largest displacement | n | " + " | ".join(method_label(m) for m in names) + " |",
                      "|" + "---|" * (len(names) + 2)]
            lines += _group_rows(scored, names, "by_size", bands)
        lines += ["", "Defects (the generators of `naturalness_addon/evaluation/defects.py`):", ""]
        for kind, spec in dfx.DEFECTS.items():
            lines.append(f"- `{kind}` ({spec.category}): {spec.description}")
        lines += ["", "## Diagnostics", "",
                  "Paired: the share of altered clips that score below their own natural source clip (a method "
                  "that sees a defect at all lowers the score, whatever the clip); Same: the share whose clip "
                  "score is exactly their source's (nothing the score looks at changed); Members: for defects on "
                  "a few joints, the share where those joints' own members score lower. Limiting members: on natural "
                  "clips, the members whose score is the clip's minimum (eq. 3.2), most often first; a member that "
                  "limits many natural clips of unseen subjects sets the false-alarm rate.", "",
                  "| Method | Paired, all defects | Same | Members | Paired by kind | Limiting members on natural clips |",
                  "|---|---|---|---|---|---|"]
        for m, s in scored.items():
            paired = s.get("paired") or {}
            by_kind = ", ".join(f"{k} {_pct(v)}" for k, v in (paired.get("by_kind") or {}).items())
            limiting = ", ".join(f"{g} {_pct(v)}" for g, v in list((s.get("limiting_members_natural") or {}).items())[:6])
            lines.append(f"| {method_label(m)} | {_pct(paired.get('share_below_source'))} | "
                         f"{_pct(paired.get('share_same_as_source'))} | {_pct(paired.get('altered_members_lower'))} | {by_kind or '—'} "
                         f"| {limiting or '—'} |")
        subjects = sorted({subj for s in scored.values() for subj in s.get("by_subject", {})})
        if subjects:
            lines += ["", "Within each held-out subject (that subject's natural clips against its altered ones; the "
                          "median natural score in parentheses): a method that separates within subjects but not "
                          "across them is thrown by differences between people or behaviours.", "",
                      "| Method | " + " | ".join(f"subject {x}" for x in subjects) + " |", "|" + "---|" * (len(subjects) + 1)]
            for m, s in scored.items():
                cells = []
                for x in subjects:
                    b = s.get("by_subject", {}).get(x)
                    cells.append("—" if not b else f"{_num(b['auc'])} ({_num(b['natural_median_score'])})")
                lines.append(f"| {method_label(m)} | " + " | ".join(cells) + " |")
        lines += ["", "## At the shipped thresholds", "",
                  "The thresholds that ship with each method (set on validation subjects at training time), "
                  "rather than the EER point of this suite: what a user of the add-on gets.", "",
                  "| Method | Threshold | Accuracy | Natural kept | Unnatural caught | Seconds per clip |", "|---|---|---|---|---|---|"]
        for m, s in scored.items():
            pos = s["by_category"].get(dfx.CATEGORY_POSITIVE, {}).get("accuracy_at_shipped")
            neg_n = sum(v["n"] for c, v in s["by_category"].items() if c != dfx.CATEGORY_POSITIVE)
            neg = (sum((v["accuracy_at_shipped"] or 0) * v["n"] for c, v in s["by_category"].items()
                       if c != dfx.CATEGORY_POSITIVE) / neg_n) if neg_n else None
            lines.append(f"| {method_label(m)} | {_num(s['shipped_threshold'])} | {_pct(s['accuracy_at_shipped'])} "
                         f"| {_pct(pos)} | {_pct(neg)} | {s['seconds_per_clip']:.3f} |")
        chosen = {m: s["operating_points"] for m, s in scored.items() if s.get("operating_points")}
        if chosen:
            lines += ["", "## At other shares of false alarms", "",
                      "Thresholds moved to fail a chosen share of the natural clips of each method's validation "
                      "subjects (`--false-alarms PCT`; in Blender, False Alarms), from the scores its file records: "
                      "what they do there, and on this suite (natural: its positives; caught: its defects).", "",
                      "| Method | Chosen on validation | Threshold | Validation: natural failed | caught | "
                      "This suite: natural failed | caught |", "|---|---|---|---|---|---|---|"]
            for m, points in chosen.items():
                for p in points:
                    which = "the file's (EER)" if p["false_alarms"] is None else f"{100 * p['false_alarms']:g}%"
                    lines.append(f"| {method_label(m)} | {which} | {_num(p['threshold'])} | "
                                 f"{_pct1(p['validation_natural_failed'])} | {_pct1(p['validation_caught'])} | "
                                 f"{_pct1(p['natural_failed'])} | {_pct1(p['caught'])} |")
        lines += ["", "## Localisation: which bones, and when", "",
                  "Over the unnatural clips whose defect touches a few bones: the share where at least one altered "
                  "bone is among the flagged bones (hit), or among the bones an animator sees coloured (the flagged "
                  "bones, or else the worst flagged range's, as Blender colours them), "
                  "the mean share of altered bones flagged (recall) and of "
                  "flagged bones that were altered (precision). Over those whose defect covers part of the clip: "
                  "the mean IoU of the flagged frame ranges with the altered frames (over all of them, and over those "
                  "with a range flagged at all), and the share with any overlap. "
                  "Natural frames flagged: the share of natural clips' frames inside a flagged range (false alarms). "
                  "Bones and windows are those each method reports at its shipped thresholds.", "",
                  "| Method | Bone cases | Hit | Hit when anything flagged | Hit by the coloured bones | Recall | Precision | "
                  "Time cases | Window IoU | IoU when anything flagged | Overlap | Natural frames flagged |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for m, s in scored.items():
            if "@" in m:
                continue  # a variant flags the same bones and windows as its method
            loc = s["localisation"]
            lines.append(f"| {method_label(m)} | {loc['bone_cases']} | {_pct(loc['bone_hit_rate'])} | "
                         f"{_pct(loc['bone_hit_rate_when_flagged'])} | {_pct(loc.get('coloured_bone_hit_rate'))} | "
                         f"{_pct(loc['bone_recall'])} | "
                         f"{_pct(loc['bone_precision'])} | {loc['time_cases']} | {_num(loc['window_iou'])} | "
                         f"{_num(loc.get('window_iou_when_flagged'))} | "
                         f"{_pct(loc['window_overlap_rate'])} | {_pct(loc['natural_frames_flagged'])} |")
        lines.append("")
        located = [m for m in scored if "@" not in m]
        kinds = sorted({k for m in located for key in ("bone_hit_rate_by_kind", "window_iou_by_kind")
                        for k in (scored[m]["localisation"].get(key) or {})})
        if kinds:
            lines += ["Per defect kind: bone hit / window IoU (— where the kind records no such truth).", "",
                      "| Kind | " + " | ".join(method_label(m) for m in located) + " |",
                      "|---|" + "---|" * len(located)]
            for k in kinds:
                cells = []
                for m in located:
                    loc = scored[m]["localisation"]
                    hit = (loc.get("bone_hit_rate_by_kind") or {}).get(k)
                    iou = (loc.get("window_iou_by_kind") or {}).get(k)
                    cells.append(f"{_pct(hit) if hit is not None else '—'} / {_num(iou) if iou is not None else '—'}")
                lines.append(f"| {k} | " + " | ".join(cells) + " |")
            lines.append("")
        for m in located:
            by_member = scored[m]["localisation"].get("natural_frames_flagged_by_member") or {}
            if by_member:
                named = ", ".join(f"{g} {100 * v:.1f}%" for g, v in list(by_member.items())[:8])
                lines += [f"{method_label(m)}: natural frames flagged, by the member whose evidence the range rests "
                          f"on (`windows[].member`; a frame in two ranges counts for both): {named}", ""]
        for m in located:
            passes = scored[m]["localisation"].get("pass_without_jumps_by_kind") or {}
            named = ", ".join(f"{k} {n} of {total}" for k, (total, n) in passes.items() if n)
            if passes:
                lines += [f"{method_label(m)}: of the clips called unnatural at the shipped threshold, those that "
                          f"pass with their jumps interpolated (`score_without_jumps`): {named or 'none'}"
                          f"{'; no other kind' if named else ''}.", ""]
        against = {m: scored[m]["against_source"] for m in located if scored[m].get("against_source")}
        if against:
            lines += ["## Judged against the source clip (`score --against`)", "",
                      "Each altered clip scored beside the natural clip it was made from, as `score --against` and "
                      "Blender's Compare judge an edit: the statistic is the lowest change of any member's score "
                      "(edit less original), worse below the method's threshold (its model file's: the equal error "
                      "rate of its validation subjects' suite, or, at a share of false alarms, where that share of "
                      "that suite's harmless edits fall; `train --comparison-only`); bones and frames are the "
                      "comparison's, cut to what the edit changed. Another question than the clip's own score (is "
                      "this natural, with nothing to compare it to): the AUC here does not count toward the "
                      "suite's. Positives: invisible noise alone, then with the good transitions (whose motion "
                      "after the transition is another clip's).", "",
                      "| Method | Defects | AUC against invisible noise | AUC with good transitions | Threshold | "
                      "Caught | Positives flagged | Window IoU | Bone hit | Bone precision | Positive frames flagged |",
                      "|---|---|---|---|---|---|---|---|---|---|---|"]
            for m, a in against.items():
                flagged = ", ".join(f"{k} {_pct1(v)}" for k, v in a["positives_flagged_by_kind"].items()) or "—"
                lines.append(f"| {method_label(m)} | {a['n_defects']} | {_num(a['auc_against_noise'], 3)} | "
                             f"{_num(a['auc_against_positives'], 3)} | {_num(a['threshold'])} | "
                             f"{_pct1(a['defects_caught'])} | {flagged} | "
                             f"{_num(a['window_iou'], 3)} | {_pct(a['bone_hit_rate'])} | {_pct(a['bone_precision'])} | "
                             f"{_pct1(a['positive_frames_flagged'])} |")
            if "roc_against_source" in figures:
                lines += ["", f"![ROC against the source clip]({figures['roc_against_source']})", "",
                          "*Each altered clip judged against its source clip: natural clips beside their source "
                          "positive, the drop as the score.*"]
            lines += ["", "Per defect kind, AUC against invisible noise:", "",
                      "| Kind | " + " | ".join(method_label(m) for m in against) + " |", "|---|" + "---|" * len(against)]
            for k in sorted({k for a in against.values() for k in a["auc_against_noise_by_kind"]}):
                lines.append(f"| {k} | " + " | ".join(_num(a["auc_against_noise_by_kind"].get(k))
                                                      for a in against.values()) + " |")
            lines.append("")
        for m in (m for m in scored if "@" not in m):
            for key, caption in ((f"roc_members_{m}", "members' ROC curves (Fig. 3.3)"),
                                 (f"heatmap_{m}", "member scores on a sample of clips (Fig. 3.4: black natural, "
                                                  "red to yellow more and more unnatural, at the EER threshold)")):
                if key in figures:
                    lines += [f"![{method_label(m)} {caption}]({figures[key]})", "",
                              f"*{method_label(m)}: {caption}.*", ""]
    notes = []
    for m, s in summary.items():
        if s.get("n_errors"):
            first = s["errors"][0]["error"] if s["errors"] else ""
            notes.append(f"- {method_label(m)}: {s['n_errors']} clips could not be scored (first: {first}).")
    left_out = manifest.get("left_out_sources", [])
    if left_out:
        where = "; ".join(f"{x['trial']} frames {x['first']}-{x['last']}: {x['reason']}" for x in left_out[:3])
        notes.append(f"- Windows of the held-out trials not cut as natural clips, being badly cleaned capture "
                     f"({len(left_out)}): {where}{' ...' if len(left_out) > 3 else ''}.")
    skipped = manifest.get("skipped", [])
    for item in (x for x in skipped if x.get("source") is None):
        notes.append(f"- {item['kind']} severity {item['severity']}: {item['reason']}.")
    retried = [x for x in skipped if x.get("source") is not None]
    if retried:
        reasons = sorted({x["reason"].split(",")[0] for x in retried})
        notes.append(f"- {len(retried)} clips could not take a defect and the next clip was used instead "
                     f"({'; '.join(reasons[:3])}{' ...' if len(reasons) > 3 else ''}).")
    if notes:
        lines += ["## Notes", ""] + notes + [""]
    return "\n".join(lines)
