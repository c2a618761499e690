"""Scoring a suite with every method and summarising the scores into the benchmark's figures.

A *scorer* is any callable ``scorer(skeleton, motion) -> result`` whose result has the attributes of
``scoring.ScoreResult`` that the benchmark uses: ``score`` (higher is more natural), ``threshold`` (the
method's shipped one), ``models`` (member -> normalised score), ``flagged_bones`` ([{bone, score}]) and
``windows`` ([{start, end, score, bones}], 1-based clip frames). ``method_scorers`` builds them from the
trained model files; tests pass their own.

``summarise`` computes, per method: the ROC curve, AUC (with a bootstrap interval) and the equal-error
point over the whole suite; the share of each category and each defect kind classified correctly at the
EER threshold (as Table 3.1 does) and at the shipped threshold; the AUC of each kind and severity against
all positives; and localisation — over the negatives whose defect is local in bones, the share where an
altered bone is among the flagged bones (and the mean share of altered bones flagged), and over those
local in time, the IoU of the flagged windows with the altered frames. Localisation uses what the method
reports to a user (bones and windows flagged at its shipped thresholds). Each altered clip is also judged
against its own natural source clip as ``score --against`` judges an edit (``compare``, with the frames the
edit changed): the AUC of the comparison's statistic, the share caught at its threshold, and where it says.
"""
from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ..core.cmu import JOINTS
from ..core.errors import NaturalnessError
from . import defects as dfx
from . import metrics as mx
from .suite import iter_clips

#: The bones the models observe (the 18 joints and the root): localisation is judged on these.
OBSERVED_BONES = frozenset(JOINTS) | {"root"}
#: Methods in the order of Table 3.1, and the cheap ones for the quick form.
METHOD_ORDER = ("naive_bayes", "mog", "ens-mog", "hmm", "ens-hmm", "slds", "ens-slds", "dynamics", "hybrid",
                "dynamics120", "hybrid120")
QUICK_METHODS = ("naive_bayes", "mog", "ens-mog", "hybrid")  # the cheap ones and the default


class BenchmarkError(NaturalnessError, ValueError):
    """Nothing to benchmark (no methods, no scorable clips)."""


def available_methods(models_dir=None) -> list[str]:
    """Methods (in Table 3.1 order) whose trained file exists in ``models_dir``."""
    from .. import ensemble, scoring

    folder = scoring.default_models_dir() if models_dir is None else models_dir
    return [m for m in METHOD_ORDER if m in ensemble.METHODS and ensemble.method_path(folder, m).is_file()]


#: The shares of natural validation clips failed at which the report also measures each method (None: the
#: file's own thresholds, at the validation's equal error rate); ``operating_point``.
REPORTED_FALSE_ALARMS = (None, 0.01, 0.02, 0.05, 0.1, 0.2)
#: Bands of how far a defect moves a joint (its ground truth's ``largest_displacement_m``, in cm): how
#: visible it is. The lowest starts at the suite's visibility threshold (``defects.INVISIBLE_DISPLACEMENT_M``).
SIZE_BANDS_CM = (1.0, 3.0, 10.0, 30.0)


def operating_points(method) -> list[dict]:
    """The method's clip thresholds at ``REPORTED_FALSE_ALARMS`` with what they do on its validation clips
    (natural ones failed, defective ones caught); [] for a file without the recorded scores."""
    from .. import operating_point as op

    points = []
    for share in REPORTED_FALSE_ALARMS:
        try:
            moved = op.at_false_alarms(method, share)
        except op.OperatingPointError:
            return []
        points.append({"false_alarms": share, "threshold": moved.threshold,
                       "validation_natural_failed": op.natural_failed(moved), "validation_caught": op.caught(moved)})
    return points


def method_scorers(names, models_dir=None, *, false_alarms: float | None = None) -> dict[str, tuple[Callable, dict]]:
    """name -> (scorer, info) for trained methods, scoring at their files' thresholds or at ``false_alarms``
    (``operating_point``); info has ``n_parameters``, ``threshold`` and ``operating_points``."""
    from .. import operating_point, scoring

    out = {}
    for name in names:
        method = scoring.load_method(name, models_dir)
        moved = operating_point.at_false_alarms(method, false_alarms)

        def scorer(skeleton, motion, _method=moved):
            return scoring.score_motion(_method, skeleton, motion)

        out[name] = (scorer, {"n_parameters": getattr(method, "n_parameters", None),
                              "threshold": float(moved.threshold), "groups": list(method.groups),
                              "operating_points": operating_points(method)})
    return out


def score_suite(manifest: dict, scorers: dict[str, Callable], progress=None,
                frame_rate: float | None = None) -> dict[str, list[dict]]:
    """method -> one record per clip (manifest order): score, threshold, models, flagged bones, windows,
    seconds, or the error that stopped it (a clip too short for the models, say). ``frame_rate``: bring
    every clip to that rate first (``core.resample.to_rate``; a 24 fps scene, say): frame numbers stay the
    source's, so the ground truth still applies."""
    from ..compare import changes
    from ..core.resample import to_rate

    results: dict[str, list[dict]] = {name: [] for name in scorers}
    total = len(manifest["clips"])
    sources: dict[tuple, tuple] = {}  # a natural clip's source key -> (its motion, {method: its result})
    for done, (entry, skeleton, motion) in enumerate(iter_clips(manifest), start=1):
        if frame_rate:
            motion = to_rate(motion, frame_rate)
        source = sources.get(_source_key(entry)) if entry["kind"] != "natural" else None
        changed = None
        if entry["kind"] == "natural":
            sources[_source_key(entry)] = (motion, {})
        elif source is not None:  # the suite writes every natural clip before the clips altered from it
            changed = changes(skeleton, motion, source[0])
        for name, scorer in scorers.items():
            started = time.perf_counter()
            try:
                r = scorer(skeleton, motion)
            except NaturalnessError as exc:
                results[name].append({"id": entry["id"], "error": str(exc)})
                continue
            curve = np.asarray(getattr(r, "curve", np.zeros(0)), dtype=np.float64)
            window_score = float(np.nanmin(curve)) if curve.size and np.isfinite(curve).any() else None
            results[name].append({
                "id": entry["id"], "error": None, "score": float(r.score), "threshold": float(r.threshold),
                "window_score": window_score, "window_threshold": _float_or_none(getattr(r, "window_threshold", None)),
                "models": {g: float(v) for g, v in r.models.items()},
                "flagged_bones": [{"bone": b["bone"], "score": float(b["score"])} for b in r.flagged_bones],
                "windows": [{"start": int(w["start"]), "end": int(w["end"]), "score": float(w["score"]),
                             "bones": list(w["bones"]), "member": w.get("member")} for w in r.windows],
                "score_without_jumps": _float_or_none(getattr(r, "score_without_jumps", None)),
                "seconds": time.perf_counter() - started})
            if hasattr(r, "window_scores"):  # a ScoreResult: comparable with its source's (``compare``)
                if entry["kind"] == "natural":
                    sources[_source_key(entry)][1][name] = r
                elif source is not None and name in source[1]:
                    results[name][-1]["against"] = _against(r, source[1][name], changed)
        if progress:
            progress(done, total, "scoring the suite")
    return results


def _float_or_none(x):
    return None if x is None else float(x)


def _against(result, source_result, changed) -> dict:
    """What a record keeps of ``compare.compare(result, source_result, changed=changed)``."""
    from ..compare import compare

    c = compare(result, source_result, changed=changed)
    return {"drop": float(c.drop), "worse": bool(c.worse), "threshold": float(c.threshold),
            "bones": [b["bone"] for b in c.bones], "windows": [{"start": int(w["start"]), "end": int(w["end"])}
                                                               for w in c.windows]}


#: Suffix of the windowed variant of a method: the clip's score is its worst 2 s window (thesis §3.4).
WINDOWS_SUFFIX = "@windows"


def with_window_variants(results: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """``results`` plus, for every method whose records carry window scores, a variant ``NAME@windows``
    whose clip score is the minimum over its sliding windows (the §3.4 suggestion: short errors are not
    averaged away), compared with the shipped window threshold. Records without windows (a clip shorter
    than one window) keep an error."""
    out: dict[str, list[dict]] = {}
    for name, records in results.items():
        out[name] = records
        if name.endswith(WINDOWS_SUFFIX) or not any(r.get("window_score") is not None for r in records):
            continue
        variant = []
        for r in records:
            if r.get("error") is None and r.get("window_score") is None:
                variant.append({"id": r["id"], "error": "no complete window to score"})
            elif r.get("error") is None:
                variant.append(dict(r, score=r["window_score"], threshold=r.get("window_threshold") or r["threshold"]))
            else:
                variant.append(r)
        out[name + WINDOWS_SUFFIX] = variant
    return out


def _finite_scores(values) -> np.ndarray:
    s = np.asarray(values, dtype=np.float64)
    finite = s[np.isfinite(s)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 0.0)
    return np.nan_to_num(s, nan=lo - 2.0, posinf=hi + 1.0, neginf=lo - 1.0)


def _share(mask) -> float | None:
    mask = np.asarray(mask, dtype=bool)
    return float(mask.mean()) if mask.size else None


def summarise(manifest: dict, results: dict[str, list[dict]], *, infos: dict | None = None,
              bootstrap: int = 1000, seed: int = 0) -> dict:
    """method -> figures (see the module docstring). Methods that scored too few clips are reported
    with an ``error`` instead."""
    entries = {e["id"]: e for e in manifest["clips"]}
    out = {}
    for name, records in results.items():
        ok = [r for r in records if r.get("error") is None]
        errors = [r for r in records if r.get("error") is not None]
        labels = np.array([int(entries[r["id"]]["natural"]) for r in ok], dtype=np.int64)
        summary = {"n_scored": len(ok), "n_errors": len(errors),
                   "errors": [{"id": r["id"], "error": r["error"]} for r in errors[:20]],
                   "info": (infos or {}).get(name, {})}
        if len(ok) < 2 or labels.min() == labels.max():
            summary["error"] = (f"expected natural and unnatural clips scored, found {int(labels.sum())} natural and "
                                f"{int(len(labels) - labels.sum())} unnatural ({len(errors)} errors)")
            out[name] = summary
            continue
        scores = _finite_scores([r["score"] for r in ok])
        fpr, tpr, _ = mx.roc_curve(labels, scores)
        eer = mx.equal_error_rate(labels, scores)
        auc = mx.roc_auc(labels, scores)
        lo, hi = mx.bootstrap_auc_interval(labels, scores, resamples=bootstrap, seed=seed) if bootstrap else (None, None)
        shipped = float(np.median([r["threshold"] for r in ok]))
        kinds = np.array([entries[r["id"]]["kind"] for r in ok])
        cats = np.array([entries[r["id"]]["category"] for r in ok])
        sev = np.array([entries[r["id"]]["severity"] for r in ok])
        natural_call = scores >= eer.threshold
        correct = natural_call == labels.astype(bool)
        correct_shipped = (scores >= shipped) == labels.astype(bool)
        summary.update({
            "auc": auc, "auc_interval": [lo, hi], "eer": eer.rate, "eer_threshold": eer.threshold,
            "accuracy_at_eer": float(correct.mean()), "shipped_threshold": shipped,
            "accuracy_at_shipped": float(correct_shipped.mean()),
            "roc": {"fpr": fpr.tolist(), "tpr": tpr.tolist()},
            "by_category": {}, "by_kind": {},
            "seconds_per_clip": float(np.mean([r["seconds"] for r in ok])),
        })
        positives = scores[labels == 1]

        def against_natural(m):  # the clips of mask ``m`` against all natural clips
            return {"n": int(m.sum()), "auc": _auc(positives, scores[m]), "accuracy_at_eer": _share(correct[m])}

        for cat in dfx.CATEGORIES:
            m = cats == cat
            if m.any():
                summary["by_category"][cat] = {"n": int(m.sum()), "accuracy_at_eer": _share(correct[m]),
                                               "accuracy_at_shipped": _share(correct_shipped[m]),
                                               "auc": None if cat == dfx.CATEGORY_POSITIVE else _auc(positives, scores[m])}
        for kind in dfx.DEFECTS:
            m = kinds == kind
            if not m.any():
                continue
            natural = dfx.DEFECTS[kind].natural
            item = {"n": int(m.sum()), "category": dfx.DEFECTS[kind].category,
                    "accuracy_at_eer": _share(correct[m]), "accuracy_at_shipped": _share(correct_shipped[m]),
                    "auc": None if natural else _auc(positives, scores[m]), "by_severity": {}}
            if not natural:
                for s in sorted(set(sev[m].tolist())):
                    item["by_severity"][str(s)] = against_natural(m & (sev == s))
            summary["by_kind"][kind] = item
        # every kind of defect at one severity against all natural clips: how the AUC grows with the dose
        defective = labels == 0
        summary["by_severity"] = {str(s): against_natural(defective & (sev == s))
                                  for s in dfx.SEVERITIES if (defective & (sev == s)).any()}
        bands = _size_bands(ok, entries, labels)
        summary["by_size"] = {b: against_natural(bands == b) for b in SIZE_BAND_ORDER if (bands == b).any()}
        subjects = np.array([entries[r["id"]]["subject"] for r in ok])
        summary["by_subject"] = {
            subj: {"n_natural": int(((subjects == subj) & (labels == 1)).sum()),
                   "n_unnatural": int(((subjects == subj) & (labels == 0)).sum()),
                   "auc": _auc(scores[(subjects == subj) & (labels == 1)], scores[(subjects == subj) & (labels == 0)]),
                   "natural_median_score": float(np.median(scores[(subjects == subj) & (labels == 1)]))
                   if ((subjects == subj) & (labels == 1)).any() else None}
            for subj in sorted(set(subjects.tolist()))}
        if "@" not in name:  # a windowed variant's scores are its worst window's, not on the clip thresholds' scale
            summary["operating_points"] = [
                dict(p, natural_failed=float(np.mean(positives < p["threshold"])),
                     caught=float(np.mean(scores[labels == 0] < p["threshold"])))
                for p in summary["info"].get("operating_points", [])]
        summary["paired"] = _paired(ok, entries)
        if "@" not in name:
            summary["against_source"] = _against_source(ok, entries)
        summary["limiting_members_natural"] = _limiting_members(ok, entries)
        summary["localisation"] = _localisation(ok, entries)
        summary["members"] = _member_rocs(ok, labels)
        out[name] = summary
    return out


def size_band(moved_m: float) -> str:
    """The ``SIZE_BANDS_CM`` label of a defect whose largest displacement is ``moved_m`` metres."""
    cm = 100.0 * moved_m
    edges = SIZE_BANDS_CM
    if cm < edges[0]:
        return f"under {edges[0]:g} cm"  # not in a suite (``make_defect`` refuses it); other callers
    for lo, hi in zip(edges, edges[1:]):
        if cm < hi:
            return f"{lo:g}-{hi:g} cm"
    return f"{edges[-1]:g} cm and more"


#: The bands' labels, smallest first.
SIZE_BAND_ORDER = tuple([size_band(0.0)] + [size_band(e / 100.0) for e in SIZE_BANDS_CM])


def _size_bands(ok, entries, labels) -> np.ndarray:
    """Each scored clip's ``size_band``: "" for a natural clip, or a defect whose ground truth does not
    record how far it moves a joint (suites written before the record)."""
    moved = [entries[r["id"]].get("truth", {}).get("params", {}).get("largest_displacement_m") for r in ok]
    return np.array([size_band(m) if m is not None and y == 0 else "" for m, y in zip(moved, labels)])


def _auc(positives: np.ndarray, negatives: np.ndarray) -> float | None:
    if positives.size == 0 or negatives.size == 0:
        return None
    return mx.roc_auc(np.r_[np.ones(positives.size), np.zeros(negatives.size)], np.r_[positives, negatives])


def _source_key(entry: dict) -> tuple:
    return entry["source_trial"], tuple(entry["source_frames"])


def _paired(records: list[dict], entries: dict) -> dict:
    """Each altered clip against its own natural source clip. Free of the spread between natural clips
    (people, behaviours), it says whether a method sees a defect at all: the share of altered clips that
    score lower than their source, the share that score exactly the same (the defect changed nothing the
    clip score looks at: e.g. eq. 3.2's minimum is set by a member the defect does not touch), and, for
    defects on a few joints, the share where the altered joints' own members score lower."""
    natural = {_source_key(entries[r["id"]]): r for r in records if entries[r["id"]]["kind"] == "natural"}
    lower: dict[str, list[bool]] = {}
    same, member_lower = [], []
    for r in records:
        e = entries[r["id"]]
        source = natural.get(_source_key(e))
        if e["kind"] == "natural" or source is None:
            continue
        lower.setdefault(e["kind"], []).append(r["score"] < source["score"])
        if e["natural"]:
            continue
        same.append(r["score"] == source["score"])
        members = [b for b in e["truth"]["bones"] if b in r["models"] and b in source["models"]]
        if e["truth"]["localised_bones"] and members and len(r["models"]) > 1:
            member_lower.append(min(r["models"][b] - source["models"][b] for b in members) < 0)
    negatives = [x for k, v in lower.items() if not dfx.DEFECTS[k].natural for x in v]
    mean = lambda v: float(np.mean(v)) if len(v) else None  # noqa: E731
    return {"n": len(negatives), "share_below_source": mean(negatives), "share_same_as_source": mean(same),
            "altered_members_lower": mean(member_lower), "altered_members_cases": len(member_lower),
            "by_kind": {k: float(np.mean(v)) for k, v in lower.items()}}


def _against_source(records: list[dict], entries: dict) -> dict | None:
    """The suite's clips judged against their own natural source clips (``compare``; the records' ``against``):
    positives are the natural kinds (invisible noise, good transitions), negatives the defects."""
    pairs = [(r, entries[r["id"]]) for r in records if r.get("against")]
    defects = [(r, e) for r, e in pairs if not e["natural"]]
    if not defects:
        return None
    drop = lambda items: np.array([r["against"]["drop"] for r, _ in items], dtype=np.float64)  # noqa: E731
    mean = lambda v: float(np.mean(v)) if len(v) else None  # noqa: E731
    noise = [(r, e) for r, e in pairs if e["kind"] == "small_noise"]
    positives = [(r, e) for r, e in pairs if e["natural"]]
    ious, hits, precisions, positive_frames, flagged_frames = [], [], [], 0, 0
    for r, e in defects:
        truth = e["truth"]
        if truth["localised_frames"] and truth["frames"]:
            ious.append(mx.frames_iou(r["against"]["windows"], truth["frames"]))
        observed = set(truth["bones"]) & OBSERVED_BONES
        if truth["localised_bones"] and observed:
            named = set(r["against"]["bones"])
            hits.append(bool(named & observed))
            if named:
                precisions.append(len(named & observed) / len(named))
    for r, e in positives:
        positive_frames += e["frames"]
        flagged_frames += len(mx.frame_set(r["against"]["windows"]))
    kinds = sorted({e["kind"] for _, e in defects})

    def roc(natural):  # the comparison's ROC curve: its drop as the score, natural clips positive
        if not natural:
            return None
        fpr, tpr, _ = mx.roc_curve(np.r_[np.ones(len(natural)), np.zeros(len(defects))],
                                   np.r_[drop(natural), drop(defects)])
        return {"fpr": fpr.tolist(), "tpr": tpr.tolist()}

    return {
        "roc_against_noise": roc(noise), "roc_against_positives": roc(positives),
        "threshold": float(defects[0][0]["against"]["threshold"]), "n_defects": len(defects),
        "n_noise": len(noise), "n_positives": len(positives),
        "auc_against_noise": _auc(drop(noise), drop(defects)),
        "auc_against_positives": _auc(drop(positives), drop(defects)),
        "defects_caught": mean([r["against"]["worse"] for r, _ in defects]),
        "positives_flagged_by_kind": {k: mean([r["against"]["worse"] for r, e in positives if e["kind"] == k])
                                      for k in sorted({e["kind"] for _, e in positives})},
        "auc_against_noise_by_kind": {k: _auc(drop(noise), drop([(r, e) for r, e in defects if e["kind"] == k]))
                                      for k in kinds},
        "window_iou": mean(ious), "bone_hit_rate": mean(hits), "bone_precision": mean(precisions),
        "positive_frames_flagged": flagged_frames / positive_frames if positive_frames else None,
    }


def _limiting_members(records: list[dict], entries: dict) -> dict[str, float]:
    """On natural clips, how often each member gives the clip's (minimum) score: the members that decide
    a natural clip's verdict, most often first."""
    counts: dict[str, int] = {}
    natural = [r for r in records if entries[r["id"]]["natural"] and len(r["models"]) > 1]
    for r in natural:
        worst = min(r["models"], key=lambda g: r["models"][g])
        counts[worst] = counts.get(worst, 0) + 1
    return {g: c / len(natural) for g, c in sorted(counts.items(), key=lambda kv: -kv[1])}


def _coloured_bones(record: dict) -> list[str]:
    """The bones a result colours (``colours.result_bone_colours``): its flagged bones, or else those of its
    worst flagged range (none without either)."""
    if record["flagged_bones"]:
        return [b["bone"] for b in record["flagged_bones"]]
    if not record["windows"]:
        return []
    return list(min(record["windows"], key=lambda w: w["score"])["bones"])


def _localisation(records: list[dict], entries: dict) -> dict:
    hits, recalls, precisions, hits_detected, coloured_hits, kinds_coloured = [], [], [], [], [], {}
    ious, ious_flagged, overlaps, kinds_bone, kinds_time = [], [], [], {}, {}
    false_frames, positive_frames, false_by_member = 0, 0, {}
    passes: dict[str, list[int]] = {}  # kind -> [called unnatural, of which pass with their jumps interpolated]
    for r in records:
        e = entries[r["id"]]
        truth = e["truth"]
        if r["score"] < r["threshold"]:
            count = passes.setdefault(e["kind"], [0, 0])
            count[0] += 1
            count[1] += int(r.get("score_without_jumps") is not None and r["score_without_jumps"] >= r["threshold"])
        if e["natural"]:
            flagged = mx.frame_set(r["windows"])
            false_frames += len(flagged)
            positive_frames += e["frames"]
            for member in {w.get("member") or "?" for w in r["windows"]}:  # what the false alarms rest on
                frames = mx.frame_set([w for w in r["windows"] if (w.get("member") or "?") == member])
                false_by_member[member] = false_by_member.get(member, 0) + len(frames)
            continue
        if truth["localised_bones"]:
            observed = sorted(set(truth["bones"]) & OBSERVED_BONES)
            if observed:
                hit = mx.bone_hit(r["flagged_bones"], observed)
                hits.append(hit)
                recalls.append(mx.bone_recall(r["flagged_bones"], observed))
                p = mx.bone_precision(r["flagged_bones"], observed)
                if np.isfinite(p):
                    precisions.append(p)
                if r["flagged_bones"]:
                    hits_detected.append(hit)
                kinds_bone.setdefault(e["kind"], []).append(hit)
                coloured = _coloured_bones(r)
                coloured_hits.append(bool(set(coloured) & set(observed)))
                kinds_coloured.setdefault(e["kind"], []).append(coloured_hits[-1])
        if truth["localised_frames"] and truth["frames"]:
            iou = mx.frames_iou(r["windows"], truth["frames"])
            ious.append(iou)
            if r["windows"]:  # how well it says when, where it says anything
                ious_flagged.append(iou)
            overlaps.append(mx.frames_overlap(r["windows"], truth["frames"]))
            kinds_time.setdefault(e["kind"], []).append(iou)
    mean = lambda v: float(np.mean(v)) if len(v) else None  # noqa: E731
    return {
        "bone_cases": len(hits), "bone_hit_rate": mean(hits), "bone_recall": mean(recalls),
        "bone_precision": mean(precisions), "bone_hit_rate_when_flagged": mean(hits_detected),
        "time_cases": len(ious), "window_iou": mean(ious), "window_iou_when_flagged": mean(ious_flagged),
        "window_overlap_rate": mean(overlaps),
        "natural_frames_flagged": (false_frames / positive_frames) if positive_frames else None,
        # member ("?": a result that does not say) -> share of natural frames in ranges resting on it
        "natural_frames_flagged_by_member": {g: n / positive_frames for g, n in
                                             sorted(false_by_member.items(), key=lambda kv: -kv[1])}
        if positive_frames else {},
        # what an animator sees coloured: the flagged bones, or else the worst range's (``colours``)
        "coloured_bone_hit_rate": mean(coloured_hits),
        "coloured_bone_hit_rate_by_kind": {k: mean(v) for k, v in sorted(kinds_coloured.items())},
        "bone_hit_rate_by_kind": {k: mean(v) for k, v in sorted(kinds_bone.items())},
        "window_iou_by_kind": {k: mean(v) for k, v in sorted(kinds_time.items())},
        "pass_without_jumps_by_kind": {k: v for k, v in sorted(passes.items())},
    }


def _member_rocs(records: list[dict], labels: np.ndarray) -> dict:
    """Each member's own ROC and AUC (Fig. 3.3), for methods with more than one member."""
    groups = list(records[0]["models"]) if records else []
    if len(groups) < 2:
        return {}
    out = {}
    for g in groups:
        s = _finite_scores([r["models"].get(g, np.nan) for r in records])
        fpr, tpr, _ = mx.roc_curve(labels, s)
        out[g] = {"auc": mx.roc_auc(labels, s), "fpr": fpr.tolist(), "tpr": tpr.tolist()}
    return out
