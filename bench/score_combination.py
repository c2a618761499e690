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
- ``val-z-drop``: val-z min without the members whose validation spread exceeds 3x their training spread;
- ``selfref``: per member, worst window minus median window of the same clip, val-z'd, min over members;
- ``selfref+val-z``: min over members of both the val-z clip score and the val-z self-referenced score;
- ``selfref+val-fisher``: Fisher over both statistics of every member;
- ``val-window``: worst window with validation window statistics (per member), min;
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
DROP_SPREAD_RATIO = 3.0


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
                yield skeleton, m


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
    return out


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
    header = ["combination", "all"] + categories
    rows = []
    for name, s in scores.items():
        s = np.where(np.isfinite(s), s, -1e300)
        row = [name, f"{roc_auc(natural.astype(int), s):.3f}"]
        for c in categories:
            m = natural | (cat == c)
            row.append(f"{roc_auc(natural[m].astype(int), s[m]):.3f}")
        rows.append(row)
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
        header, rows = auc_table(manifest, {k: v[0] for k, v in per_method[name].items()})
        print(f"\n### {name} (validation subjects {', '.join(subjects)}: {len(val_raw)} natural clips)\n")
        print(_markdown(header, rows), flush=True)
    names = list(per_method)
    if len(names) >= 2:
        fused = {}
        for combo in ("thesis", "val-z", "selfref+val-z", "selfref+val-fisher", "val-fisher"):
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
