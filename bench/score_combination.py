"""Score combination study: AUC on the accuracy suite for the thesis's recipe and for alternatives.

    python -m bench score_combination [--suite DIR] [--methods ens-hmm ens-slds naive_bayes]

Uses the SHIPPED models unchanged; only how member scores are normalised and combined differs.
Every member's raw eq. 3.1 scores (clip and 2 s windows) are computed once for the suite clips and for
natural 6 s clips cut from the VALIDATION subjects (the split recorded in the model files, never the
test subjects), and cached in ``--cache`` (default /tmp/score_combination_cache). Combinations
(higher = more natural):

- ``thesis``: trimmed mean/std of training clips, min over members (eq. 3.2; the shipped score);
- ``thesis@windows``: worst window, training window statistics, min over members;
- ``val-z``: z-scores with the trimmed mean/std of each member's scores on validation clips, min;
- ``val-robust``: median/MAD of validation clips, min;
- ``val-p-min``: empirical-CDF p-value on validation clips, min over members (Bonferroni: K * min p);
- ``val-fisher``: Fisher's sum of log p (Gaussian p of the val-z), all members' evidence pooled;
- ``val-mean``: mean of the val-z over members;
- ``val-z-drop``: val-z min without the members whose validation spread exceeds 2x their training spread;
- ``selfref``: per member, worst window minus median window of the same clip, val-z'd, min over members;
- ``selfref+val-z``: min over members of both the val-z clip score and the val-z self-referenced score;
- ``selfref+val-fisher``: Fisher over both statistics of every member;
- ``val-window``: worst window with validation window statistics (per member), min;
- ``val-2sided``: minus the largest |val-z| (too likely, e.g. too smooth, is flagged as well as too unlikely);
- ``val-chi2``: minus the sum of squared val-z over members;
- ``2sided+selfref``: min over members of -|val-z| and the val-z self-referenced score;
- ``mahal``: minus the Mahalanobis distance of the member val-z vector to the validation clips'
  (Ledoit-Wolf shrunk covariance); ``mahal+selfref``: the same over val-z and self-referenced scores;
- ``fuse(...)``: a combination of several methods: each method's score val-z'd, then averaged.

Validation clips are used to fit the calibration only; AUCs are over the suite (held-out subjects).
"""
from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np
from scipy.special import log_ndtr

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SUITE = Path("/tmp/acc_suite")
DEFAULT_CACHE = Path("/tmp/score_combination_cache")
DEFAULT_METHODS = ("ens-hmm", "ens-slds", "naive_bayes")
CLIP_SECONDS = 6.0  # as the suite's clips
SKIP_SECONDS = 0.5
CMU_RATE = 120.0
DROP_SPREAD_RATIO = 2.0
BOOTSTRAP, BOOTSTRAP_SEED = 200, 2006  # paired, stratified bootstrap of the AUC difference
FUSED = ("thesis", "selfref+val-z", "val-2sided", "2sided+selfref", "mahal", "mahal+selfref")


def _data_dir() -> Path:
    return (REPO / ".." / "shared" / "data" / "cmu").resolve()


# ------------------------------------------------------------------------------------------ raw scores
def _raw_of(method, skeleton, motion):
    from naturalness_addon.features.quaternion_features import clip_features

    raw = method.raw_scores(clip_features(skeleton, motion, method.reference))
    return raw.clip, raw.windows


def _pack(raws) -> dict:
    clips = np.stack([c for c, _ in raws])
    widths = np.array([w.shape[1] for _, w in raws], dtype=np.int64)
    windows = np.concatenate([w for _, w in raws], axis=1)
    return {"clip": clips, "widths": widths, "windows": windows}


def _unpack(arrays) -> list[tuple[np.ndarray, np.ndarray]]:
    out, at = [], 0
    for c, n in zip(arrays["clip"], arrays["widths"]):
        out.append((c, arrays["windows"][:, at: at + n]))
        at += n
    return out


def validation_clips(subjects, data_dir: Path):
    """(skeleton, motion) natural 6 s clips cut back to back from every trial of the validation subjects."""
    for *_, skeleton, motion in subject_clips(subjects, data_dir):
        yield skeleton, motion


def subject_clips(subjects, data_dir: Path):
    """(subject, trial, first, last, skeleton, motion) for the 6 s clips of ``subjects`` (0-based frames)."""
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf
    from naturalness_addon.evaluation.suite import trials_of

    n, skip = int(CLIP_SECONDS * CMU_RATE), int(SKIP_SECONDS * CMU_RATE)
    for s in subjects:
        skeleton = parse_asf(data_dir / "subjects" / s / f"{s}.asf")
        for amc in trials_of(data_dir, s):
            motion = parse_amc(amc, skeleton)
            for first in range(skip, motion.n_frames - n + 1, n):
                m = motion.take(slice(first, first + n))
                m.frame_numbers = np.arange(1, n + 1, dtype=np.int64)
                yield s, amc.name.split(".")[0], first, first + n - 1, skeleton, m


def subject_reference(method, name, subjects, data_dir: Path, cache: Path):
    """(table of (subject, trial, first, last), raws) of natural 6 s clips of the suite's subjects."""
    from naturalness_addon import scoring
    from naturalness_addon.ensemble import method_path

    model_file = method_path(scoring.default_models_dir(), name)
    key = hashlib.sha1(f"{model_file.stat().st_mtime}|subjects|{','.join(subjects)}".encode()).hexdigest()[:12]
    path = cache / f"{name}-subjects-{key}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        return [tuple(r) for r in arrays.pop("table").tolist()], _unpack(arrays)
    table, raws = [], []
    for s, trial, first, last, sk, mo in subject_clips(subjects, data_dir):
        table.append((s, trial, str(first), str(last)))
        raws.append(_raw_of(method, sk, mo))
    cache.mkdir(parents=True, exist_ok=True)
    arrays = _pack(raws)
    arrays["table"] = np.array(table, dtype=str)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return table, raws


def subject_referenced(method, manifest, suite, table, ref) -> dict[str, np.ndarray]:
    """Scores with each member normalised by natural clips of the SAME subject, never from the clip's own
    source trial (a subject with one trial: only clips at least 6 s clear of the source's frames)."""
    wm = np.array([m.window_mean for m in method.members])
    ws = np.array([m.window_std for m in method.members])
    R = np.stack([c for c, _ in ref])
    rR = _selfref(ref, wm, ws)
    subj = np.array([t[0] for t in table])
    trial = np.array([t[1] for t in table])
    first = np.array([int(t[2]) for t in table])
    last = np.array([int(t[3]) for t in table])
    gap = int(CLIP_SECONDS * CMU_RATE)
    S = np.stack([c for c, _ in suite])
    rS = _selfref(suite, wm, ws)
    out = {k: np.full(len(suite), np.nan) for k in ("subject-z", "subject-z+selfref", "subject-2sided+selfref")}
    for i, entry in enumerate(manifest["clips"]):
        a, b = (int(x) - 1 for x in entry["source_frames"])
        same = subj == entry["subject"]
        use = same & (trial != entry["source_trial"])
        if use.sum() < 5:  # one trial: clips well clear of the source
            use = same & (trial == entry["source_trial"]) & ((last < a - gap) | (first > b + gap))
        if use.sum() < 5:
            continue
        m, sd = _tmean_std(R[use])
        rm, rs = _tmean_std(rR[use])
        z = (S[i] - m) / sd
        rz = (rS[i] - rm) / rs
        out["subject-z"][i] = z.min()
        out["subject-z+selfref"][i] = np.minimum(z, rz).min()
        out["subject-2sided+selfref"][i] = np.minimum(-np.abs(z), rz).min()
    return out


def raw_scores(method, name: str, manifest, subjects, data_dir: Path, cache: Path):
    """(suite raws, validation raws), each a list of (clip (K,), windows (K, W)), cached per method file."""
    from naturalness_addon import scoring
    from naturalness_addon.ensemble import method_path
    from naturalness_addon.evaluation.suite import iter_clips

    model_file = method_path(scoring.default_models_dir(), name)
    key = hashlib.sha1(f"{model_file.stat().st_mtime}|{manifest['_root']}|{len(manifest['clips'])}|"
                       f"{','.join(subjects)}".encode()).hexdigest()[:12]
    path = cache / f"{name}-{key}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as z:
            suite = {k[6:]: z[k] for k in z.files if k.startswith("suite.")}
            val = {k[4:]: z[k] for k in z.files if k.startswith("val.")}
        return _unpack(suite), _unpack(val)
    started = time.perf_counter()
    suite = [_raw_of(method, sk, mo) for _, sk, mo in iter_clips(manifest)]
    val = [_raw_of(method, sk, mo) for sk, mo in validation_clips(subjects, data_dir)]
    print(f"  {name}: raw scores of {len(suite)} suite clips and {len(val)} validation clips "
          f"in {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    cache.mkdir(parents=True, exist_ok=True)
    arrays = {f"suite.{k}": v for k, v in _pack(suite).items()}
    arrays.update({f"val.{k}": v for k, v in _pack(val).items()})
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return suite, val


# ---------------------------------------------------------------------------------------- combinations
def _tmean_std(x, axis=0):
    from naturalness_addon.ensemble import trimmed_mean_std

    x = np.asarray(x)
    stats = [trimmed_mean_std(x[:, k]) for k in range(x.shape[1])]
    return np.array([m for m, _ in stats]), np.array([s for _, s in stats])


def _median_mad(x):
    med = np.median(x, axis=0)
    mad = 1.4826 * np.median(np.abs(x - med), axis=0)
    return med, np.maximum(mad, 1e-9)


def _ecdf_p(values, reference):
    """Per column: (1 + #reference <= value) / (n + 1) (a conservative empirical p-value of a low score)."""
    ref = np.sort(reference, axis=0)
    return np.stack([(np.searchsorted(ref[:, k], values[:, k], side="right") + 1) / (ref.shape[0] + 1)
                     for k in range(values.shape[1])], axis=1)


def _selfref(raws, wm, ws):
    """(n, K): each member's worst window minus its median window (training-normalised windows)."""
    out = []
    for _, w in raws:
        z = (w - wm[:, None]) / ws[:, None]
        out.append(z.min(axis=1) - np.median(z, axis=1) if z.shape[1] else np.zeros(z.shape[0]))
    return np.stack(out)


def _worst_window(raws, mean, std):
    return np.stack([((w - mean[:, None]) / std[:, None]).min(axis=1) if w.shape[1] else np.full(w.shape[0], np.nan)
                     for _, w in raws])


def combinations(method, suite, val) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (suite scores (n,), validation scores (m,)); higher = more natural."""
    cm = np.array([m.clip_mean for m in method.members])
    cs = np.array([m.clip_std for m in method.members])
    wm = np.array([m.window_mean for m in method.members])
    ws = np.array([m.window_std for m in method.members])
    S = np.stack([c for c, _ in suite])
    V = np.stack([c for c, _ in val])
    out = {}
    both = lambda f: (f(S), f(V))  # noqa: E731
    out["thesis"] = both(lambda X: ((X - cm) / cs).min(axis=1))
    out["thesis@windows"] = (_worst_window(suite, wm, ws).min(axis=1), _worst_window(val, wm, ws).min(axis=1))
    vm, vs = _tmean_std(V)
    zS, zV = (S - vm) / vs, (V - vm) / vs
    out["val-z"] = (zS.min(axis=1), zV.min(axis=1))
    med, mad = _median_mad(V)
    out["val-robust"] = both(lambda X: ((X - med) / mad).min(axis=1))
    out["val-p-min"] = (_ecdf_p(S, V).min(axis=1), _ecdf_p(V, V).min(axis=1))
    out["val-fisher"] = (log_ndtr(zS).sum(axis=1), log_ndtr(zV).sum(axis=1))
    out["val-mean"] = (zS.mean(axis=1), zV.mean(axis=1))
    keep = vs / cs <= DROP_SPREAD_RATIO
    if keep.any() and not keep.all():
        out["val-z-drop"] = (zS[:, keep].min(axis=1), zV[:, keep].min(axis=1))
    rS, rV = _selfref(suite, wm, ws), _selfref(val, wm, ws)
    rm, rs = _tmean_std(rV)
    rzS, rzV = (rS - rm) / rs, (rV - rm) / rs
    out["selfref"] = (rzS.min(axis=1), rzV.min(axis=1))
    out["selfref+val-z"] = (np.minimum(zS, rzS).min(axis=1), np.minimum(zV, rzV).min(axis=1))
    out["selfref+val-fisher"] = ((log_ndtr(zS) + log_ndtr(rzS)).sum(axis=1), (log_ndtr(zV) + log_ndtr(rzV)).sum(axis=1))
    vw = np.concatenate([w for _, w in val], axis=1).T
    vwm, vws = _tmean_std(vw)
    out["val-window"] = (_worst_window(suite, vwm, vws).min(axis=1), _worst_window(val, vwm, vws).min(axis=1))
    # two-sided: a clip that is MORE likely than natural clips of unseen people (too smooth: keyframed,
    # slowed) is as suspicious as a less likely one
    out["val-2sided"] = (-np.abs(zS).max(axis=1), -np.abs(zV).max(axis=1))
    out["val-chi2"] = (-(zS ** 2).sum(axis=1), -(zV ** 2).sum(axis=1))
    out["2sided+selfref"] = (np.minimum(-np.abs(zS), rzS).min(axis=1), np.minimum(-np.abs(zV), rzV).min(axis=1))
    out["mahal"] = _mahalanobis(zS, zV)
    out["mahal+selfref"] = _mahalanobis(np.hstack([zS, rzS]), np.hstack([zV, rzV]))
    return out


def _mahalanobis(suite_x, val_x):
    """Minus the squared Mahalanobis distance to the validation clips' member-score vectors (Ledoit-Wolf)."""
    from sklearn.covariance import LedoitWolf

    fit = LedoitWolf().fit(val_x)
    return -fit.mahalanobis(suite_x), -fit.mahalanobis(val_x)


def fuse(per_method: dict[str, dict], names, combo: str):
    """Each method's ``combo`` score val-z'd on its own validation scores, averaged over ``names``."""
    zs_s, zs_v = [], []
    for n in names:
        s, v = per_method[n][combo]
        m, sd = _tmean_std(v[:, None])
        zs_s.append((s - m[0]) / sd[0])
        zs_v.append((v - m[0]) / sd[0])
    return np.mean(zs_s, axis=0), np.mean(zs_v, axis=0)


# --------------------------------------------------------------------------------------------- report
def auc_table(manifest, scores: dict[str, np.ndarray]) -> tuple[list[str], list[list[str]]]:
    from naturalness_addon.evaluation.metrics import roc_auc

    clips = manifest["clips"]
    natural = np.array([bool(c["natural"]) for c in clips])
    categories = sorted({c["category"] for c in clips if not c["natural"]})
    cat = np.array([c["category"] for c in clips])
    header = ["combination", "all", "all minus first row [95% CI]"] + categories
    rows = []
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    boots = [np.concatenate([rng.choice(np.flatnonzero(natural), natural.sum()),
                             rng.choice(np.flatnonzero(~natural), (~natural).sum())]) for _ in range(BOOTSTRAP)]
    first = None
    for name, s in scores.items():
        if first is None:
            first = np.where(np.isfinite(s), s, -1e300)
        if not name.startswith("subject-"):
            x = np.where(np.isfinite(s), s, -1e300)
            diffs = [roc_auc(natural[b].astype(int), x[b]) - roc_auc(natural[b].astype(int), first[b]) for b in boots]
            lo, hi = np.percentile(diffs, [2.5, 97.5])
            delta = f"{roc_auc(natural.astype(int), x) - roc_auc(natural.astype(int), first):+.3f} [{lo:+.3f}, {hi:+.3f}]"
        else:
            delta = "(other clips)"
        # subject-referenced scores are NaN where a clip has too few reference clips: left out
        keep = np.isfinite(s) if name.startswith("subject-") else np.ones(s.size, bool)
        s, nat, ca = np.where(np.isfinite(s), s, -1e300)[keep], natural[keep], cat[keep]
        row = [name, f"{roc_auc(nat.astype(int), s):.3f}", delta]
        for c in categories:
            m = nat | (ca == c)
            row.append(f"{roc_auc(nat[m].astype(int), s[m]):.3f}")
        rows.append(row)
    return header, rows


def paired_table(manifest, scores: dict[str, np.ndarray]) -> tuple[list[str], list[list[str]]]:
    """Per combination: how often a defective clip scores below its own natural source clip (ties half),
    and the median drop from source to defect in units of the natural clips' spread (robust std): the
    separation any calibration could reach if it knew the source."""
    clips = manifest["clips"]
    source = {(c["source_trial"], tuple(c["source_frames"])): i for i, c in enumerate(clips) if c["kind"] == "natural"}
    pairs = [(i, source[(c["source_trial"], tuple(c["source_frames"]))]) for i, c in enumerate(clips)
             if not c["natural"] and (c["source_trial"], tuple(c["source_frames"])) in source]
    natural = np.array([bool(c["natural"]) for c in clips])
    header = ["combination", "pairs", "defect below source", "tied with source", "median drop / natural spread"]
    rows = []
    for name, s in scores.items():
        ok = [(d, n) for d, n in pairs if np.isfinite(s[d]) and np.isfinite(s[n])]
        if not ok:
            continue
        d, n = np.array(ok).T
        drop = s[n] - s[d]
        nat = s[natural & np.isfinite(s)]
        spread = 1.4826 * np.median(np.abs(nat - np.median(nat)))
        rows.append([name, str(len(ok)), f"{np.mean(drop > 0):.0%}", f"{np.mean(drop == 0):.0%}",
                     f"{np.median(drop) / max(spread, 1e-12):.2f}"])
    return header, rows


def oracle_members(method, manifest, suite, val) -> tuple[list[str], list[list[str]]]:
    """An upper bound for localised defects: score each defective clip only with the joint members of its
    ALTERED bones (known from the ground truth), against natural clips scored with the same members;
    AUC per defect kind (mean over defects of the share of natural clips scoring higher, ties half)."""
    from naturalness_addon.features import groups as fgroups

    groups = method.groups
    joint = {fgroups.BONES[g][0]: k for k, g in enumerate(groups) if fgroups.group_level(g) == 0 and fgroups.BONES[g]}
    wm = np.array([m.window_mean for m in method.members])
    ws = np.array([m.window_std for m in method.members])
    S, V = np.stack([c for c, _ in suite]), np.stack([c for c, _ in val])
    vm, vs = _tmean_std(V)
    z = (S - vm) / vs
    rV, rS = _selfref(val, wm, ws), _selfref(suite, wm, ws)
    rm, rs = _tmean_std(rV)
    rz = (rS - rm) / rs
    clips = manifest["clips"]
    natural = np.array([bool(c["natural"]) for c in clips])
    by_kind: dict[str, list[tuple[float, float]]] = {}
    for i, c in enumerate(clips):
        truth = c.get("truth") or {}
        idx = [joint[b] for b in truth.get("bones") or [] if b in joint]
        if c["natural"] or not truth.get("localised_bones") or not idx:
            continue
        out = []
        for x in (z, np.minimum(z, rz)):
            mine, nat = x[i, idx].min(), x[natural][:, idx].min(axis=1)
            out.append(float(np.mean(nat > mine) + 0.5 * np.mean(nat == mine)))
        by_kind.setdefault(c["kind"], []).append(tuple(out))
    header = ["defect kind (localised)", "clips", "AUC altered joints' members, val-z", "same, with selfref"]
    rows = [[k, str(len(v)), f"{np.mean([a for a, _ in v]):.3f}", f"{np.mean([b for _, b in v]):.3f}"]
            for k, v in sorted(by_kind.items())]
    allv = [x for v in by_kind.values() for x in v]
    if allv:
        rows.append(["all localised", str(len(allv)), f"{np.mean([a for a, _ in allv]):.3f}",
                     f"{np.mean([b for _, b in allv]):.3f}"])
    return header, rows


def kind_table(manifest, scores: dict[str, np.ndarray]) -> tuple[list[str], list[list[str]]]:
    """AUC per defect kind (all natural clips against that kind's defective clips)."""
    from naturalness_addon.evaluation.metrics import roc_auc

    clips = manifest["clips"]
    natural = np.array([bool(c["natural"]) for c in clips])
    kind = np.array([c["kind"] for c in clips])
    kinds = sorted({c["kind"] for c in clips if not c["natural"]})
    header = ["defect kind"] + list(scores)
    rows = []
    for k in kinds:
        m = natural | (kind == k)
        rows.append([k] + [f"{roc_auc(natural[m].astype(int), np.where(np.isfinite(s), s, -1e300)[m]):.3f}"
                           for s in scores.values()])
    return header, rows


def _markdown(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv) -> int:
    from naturalness_addon import scoring
    from naturalness_addon.evaluation import suite as suite_mod

    p = argparse.ArgumentParser(prog="python -m bench score_combination", description=__doc__.split("\n")[0])
    p.add_argument("--suite", type=Path, default=DEFAULT_SUITE,
                   help=f"an accuracy suite folder (generated there with the default seed if missing; default {DEFAULT_SUITE})")
    p.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS))
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="where raw member scores are cached")
    p.add_argument("--data", type=Path, default=None, help="the CMU corpus (default <repo>/../shared/data/cmu)")
    p.add_argument("--subject-reference", action="store_true",
                   help="also normalise with natural clips of the same (test) subject from its other trials: "
                        "a different deployment (the user supplies known-good clips of the performer), "
                        "an upper bound on what calibration can do, not a held-out-subject result")
    args = p.parse_args(argv)
    data_dir = args.data or _data_dir()
    if not (args.suite / "manifest.json").is_file():
        print(f"generating the accuracy suite in {args.suite} ...", file=sys.stderr, flush=True)
        suite_mod.generate_suite(data_dir, args.suite)
    manifest = suite_mod.load_manifest(args.suite)
    per_method = {}
    for name in args.methods:
        method = scoring.load_method(name)
        subjects = [str(s) for s in (method.info.get("split") or {}).get("validation") or []]
        if not subjects:
            print(f"{name}: the model file records no validation subjects; skipped", file=sys.stderr)
            continue
        test = set((method.info.get("split") or {}).get("test") or [])
        if test & set(subjects):
            raise SystemExit(f"{name}: validation subjects overlap the test subjects {sorted(test)}")
        suite_raw, val_raw = raw_scores(method, name, manifest, subjects, data_dir, args.cache)
        per_method[name] = combinations(method, suite_raw, val_raw)
        scores = {k: v[0] for k, v in per_method[name].items()}
        if args.subject_reference:
            suite_subjects = sorted({c["subject"] for c in manifest["clips"]})
            table, ref = subject_reference(method, name, suite_subjects, data_dir, args.cache)
            scores.update(subject_referenced(method, manifest, suite_raw, table, ref))
        header, rows = auc_table(manifest, scores)
        print(f"\n### {name} (validation subjects {', '.join(subjects)}: {len(val_raw)} natural clips)\n")
        print(_markdown(header, rows), flush=True)
        keys = [k for k in ("thesis", "thesis@windows", "val-z", "selfref", "selfref+val-z", "val-chi2",
                            "2sided+selfref", "subject-z+selfref") if k in scores]
        header, rows = paired_table(manifest, {k: scores[k] for k in keys})
        print(f"\n{name}: defective clips against their own natural source\n")
        print(_markdown(header, rows), flush=True)
        keys = [k for k in ("thesis", "thesis@windows", "selfref+val-z", "2sided+selfref", "mahal+selfref") if k in scores]
        header, rows = kind_table(manifest, {k: scores[k] for k in keys})
        print(f"\n{name}: AUC per defect kind\n")
        print(_markdown(header, rows), flush=True)
        if len(method.members) > 1:
            header, rows = oracle_members(method, manifest, suite_raw, val_raw)
            print(f"\n{name}: upper bound, the altered joints' own members only (ground truth picks them)\n")
            print(_markdown(header, rows), flush=True)
    names = list(per_method)
    if len(names) >= 2:
        from naturalness_addon.evaluation.metrics import roc_auc

        labels = np.array([bool(c["natural"]) for c in manifest["clips"]]).astype(int)
        best = max(names, key=lambda n: roc_auc(labels, per_method[n]["thesis"][0]))
        fused = {f"{best} thesis (best single method, the reference row)": per_method[best]["thesis"][0]}
        for combo in FUSED:
            for i in range(len(names)):
                for j in range(i + 1, len(names)):
                    fused[f"fuse({names[i]},{names[j]}) {combo}"] = fuse(per_method, [names[i], names[j]], combo)[0]
            if len(names) > 2:
                fused[f"fuse(all) {combo}"] = fuse(per_method, names, combo)[0]
        header, rows = auc_table(manifest, fused)
        print("\n### method fusion (each method's score val-z'd, averaged)\n")
        print(_markdown(header, rows), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
