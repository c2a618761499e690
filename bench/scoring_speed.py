"""Scoring speed of a whole HMM ensemble: one minute of motion (1800 frames at 30 Hz) on one core.

The ensemble is the thesis's shape: 25 group models of 60 states on 5-20-D (PCA) features and one
full-body model of 180 states on 25-D, fitted briefly (one EM iteration) on synthetic data: their values
do not matter for speed. Printed side by side, all measured in this run (best of ``--repeat``):
- ours, batched: ``frame_log_likelihood_many`` (one step loop per state count, all models at once);
- ours, one model at a time: ``frame_log_likelihood`` in a Python loop over the 26 models;
- hmmlearn's ``score`` for the same 26 models (its default log-space recursion, and the scaled one);
- ours, sliding windows: ``score_windows_many`` for all windows of ``--window`` frames every ``--step``.
Target (issue 3): the whole ensemble in at most 0.25 s on one core.

    python -m bench scoring_speed [--frames 1800] [--repeat 5] [--window 60] [--step 15]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

TARGET_SECONDS = 0.25


def synthetic(rng, n_frames: int, d: int) -> np.ndarray:
    """Smooth, correlated trajectories with noise (a stand-in for PCA features of motion)."""
    t = np.arange(n_frames)[:, None] / 30.0
    freq = rng.uniform(0.2, 2.0, size=(1, d))
    phase = rng.uniform(0, 2 * np.pi, size=(1, d))
    mix = rng.normal(size=(d, d)) / np.sqrt(d)
    return (np.sin(2 * np.pi * freq * t + phase) + 0.1 * rng.normal(size=(n_frames, d))) @ mix


def build_ensemble(rng, n_train: int = 3000):
    from naturalness_addon.models import GaussianHMM

    dims = [int(d) for d in rng.integers(5, 21, size=25)] + [25]
    states = [60] * 25 + [180]
    models = []
    for d, k in zip(dims, states):
        data = [synthetic(rng, n_train, d)]
        models.append(GaussianHMM(n_components=k, n_iter=1, init_samples=n_train).fit(data))
    return models, dims


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench scoring_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1800)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--window", type=int, default=60)
    parser.add_argument("--step", type=int, default=15)
    args = parser.parse_args(argv)

    from threadpoolctl import threadpool_limits

    from naturalness_addon.models import frame_log_likelihood_many, score_windows_many

    rng = np.random.default_rng(0)
    with threadpool_limits(limits=1):
        print("fitting a synthetic ensemble (25 x 60 states, 1 x 180 states) ...", flush=True)
        models, dims = build_ensemble(rng)
        inputs = [synthetic(rng, args.frames, d) for d in dims]
        references = [m.to_hmmlearn() for m in models]
        scaled = [m.to_hmmlearn() for m in models]
        for r in scaled:
            r.implementation = "scaling"

        t_batched, ours = best_of(lambda: frame_log_likelihood_many(models, inputs), args.repeat)
        t_loop, _ = best_of(lambda: [m.frame_log_likelihood(x) for m, x in zip(models, inputs)], args.repeat)
        t_hmmlearn, theirs = best_of(lambda: [r.score(x) for r, x in zip(references, inputs)], args.repeat)
        t_scaling, _ = best_of(lambda: [r.score(x) for r, x in zip(scaled, inputs)], args.repeat)
        t_windows, windows = best_of(lambda: score_windows_many(models, inputs, args.window, args.step),
                                     args.repeat)
        t_both, _ = best_of(lambda: (frame_log_likelihood_many(models, inputs),
                                     score_windows_many(models, inputs, args.window, args.step)), args.repeat)

    worst = max(abs(o.sum() - t) / abs(t) for o, t in zip(ours, theirs))
    n_windows = len(windows[0])
    print(f"HMM ensemble: 26 models, {args.frames} frames ({args.frames / 30:.0f} s at 30 Hz), one core, "
          f"best of {args.repeat}")
    rows = [
        ("ours, batched over models (frame_log_likelihood_many)", t_batched),
        ("ours, one model at a time (frame_log_likelihood)", t_loop),
        ("hmmlearn score, log (its default)", t_hmmlearn),
        ("hmmlearn score, scaling", t_scaling),
        (f"ours, {n_windows} windows of {args.window} every {args.step} (score_windows_many)", t_windows),
        ("ours, per-frame + windows together", t_both),
    ]
    for name, seconds in rows:
        print(f"  {name:<72} {seconds * 1000:8.1f} ms   x{t_hmmlearn / seconds:6.1f} vs hmmlearn")
    print(f"  max relative difference of log P(X), ours vs hmmlearn: {worst:.1e}")
    verdict = "met" if t_batched <= TARGET_SECONDS else "NOT met"
    print(f"  target <= {TARGET_SECONDS} s for the ensemble: {verdict} ({t_batched:.3f} s; with windows "
          f"{t_both:.3f} s)")
    return 0 if worst < 1e-6 else 1
