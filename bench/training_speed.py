"""Training speed of the whole HMM ensemble (25 group models of 60 states, one full-body model of 180).

Ours: ``models.parallel.fit_many`` over all 26 models on ``--jobs`` cores (one BLAS thread each), k-means
initialisation on a 20k-frame subsample, the NumPy EM engine (all sequences advance together), early
stopping at a relative gain of ``--tol``. Peer: hmmlearn's plain ``GaussianHMM(n_components, "diag",
n_iter).fit(X, lengths)`` for the same models, run sequentially, in the same run.

hmmlearn's plain fit of the whole ensemble takes hours (k-means with 10 restarts on every frame, then its
log-space recursion), so by default the peer is *measured* on three representative models (a joint, a
limb and the full body): its initialisation and one EM iteration, timed separately, then extrapolated to
all 26 models at ``--n-iter`` iterations each (its ``tol`` is absolute, 1e-2, which a log-likelihood of
order 1e6 does not reach before n_iter). The measured per-model figures are printed beside ours for the
same models; ``--full-peer`` runs the real sequential fit of all 26 instead (slow).

Data: synthetic by default (``--frames`` 150k, about the corpus at 30 Hz, in ``--sequences`` clips of
varied length), at the feature sizes of the PCA'd groups; ``--cmu`` uses the real corpus's features from
``naturalness_addon.features`` (all trials of ../shared/data/cmu, PCA per group as in §3.2).

    python -m bench training_speed [--frames 150000] [--jobs 2] [--n-iter 20] [--tol 1e-4] [--cmu] [--full-peer]

Runtime: dominated by measuring hmmlearn on the full-body model (k-means with 10 restarts and one
log-space EM iteration of 180 states): several minutes at 150k frames; ``--frames 50000`` is quicker.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

TARGET_SECONDS = 20 * 60

# PCA'd feature sizes of the 26 groups, as the corpus gives them (joints of 8-D -> about 6; limbs 24-D ->
# about 14; torso with root 31-D -> 18; full-body pose 72-D at 99% -> about 25).
SYNTHETIC_DIMS = {**{f"joint{i:02d}": 6 for i in range(18)}, "root": 6,
                  **{f"limb{i}": 14 for i in range(5)}, "torso_root": 18, "full_body": 25}


def synthetic_groups(frames: int, n_sequences: int, seed: int = 0) -> dict[str, list[np.ndarray]]:
    """Per group, ``n_sequences`` clips (lengths varying 0.2x-3x the mean) of regime-switching smooth motion."""
    rng = np.random.default_rng(seed)
    lengths = rng.lognormal(0.0, 0.6, size=n_sequences)
    lengths = np.maximum(10, np.round(lengths / lengths.sum() * frames)).astype(int)
    out = {}
    for name, d in SYNTHETIC_DIMS.items():
        centres = rng.normal(size=(12, d))
        clips = []
        for n in lengths:
            regime = np.repeat(rng.integers(0, 12, size=n // 30 + 1), 30)[:n]
            t = np.arange(n)[:, None] / 30.0
            wobble = 0.3 * np.sin(2 * np.pi * rng.uniform(0.3, 2.0, size=(1, d)) * t + rng.uniform(0, 6, size=(1, d)))
            clips.append(centres[regime] + wobble + 0.05 * rng.normal(size=(n, d)))
        out[name] = clips
    return out


def cmu_groups(cmu: Path) -> dict[str, list[np.ndarray]]:
    """Per group, PCA'd feature segments of every trial of the corpus (thesis §3.1-3.2)."""
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf
    from naturalness_addon.core.cmu import GROUPS
    from naturalness_addon.features import groups as fgroups
    from naturalness_addon.features import pca as fpca
    from naturalness_addon.features import quaternion_features as qf

    clips = []
    for asf in sorted((cmu / "subjects").glob("*/*.asf")):
        skeleton = parse_asf(asf)
        for amc in sorted(asf.parent.glob(asf.stem + "_*.amc*")):
            clips.append((skeleton, parse_amc(amc, skeleton)))
    print(f"  read {len(clips)} trials", flush=True)
    reference = qf.reference_orientations([qf.joint_quaternions(s, qf.to_feature_rate(m)[0]) for s, m in clips])
    segments = [seg for s, m in clips for seg in qf.clip_features(s, m, reference).segments if len(seg) >= 3]
    out = {}
    for group in GROUPS:
        data = [fgroups.select(seg, group) for seg in segments]
        share = fpca.FULL_BODY_VARIANCE if group == "full_body" else fpca.GROUP_VARIANCE
        p = fpca.PCA.fit(np.concatenate(data), share)
        out[group] = [p.transform(x) for x in data]
    return out


def _peer_model(k: int, n_iter: int):
    from hmmlearn.hmm import GaussianHMM

    return GaussianHMM(n_components=k, covariance_type="diag", n_iter=n_iter, random_state=0)


def peer_init_and_iteration(data: list[np.ndarray], k: int) -> tuple[float, float]:
    """hmmlearn's plain fit split into its two costs: its initialisation, and one EM iteration."""
    X, lengths = np.concatenate(data), np.array([len(x) for x in data])
    model = _peer_model(k, 1)
    start = time.perf_counter()
    model._init(X, lengths)
    model._check()
    init = time.perf_counter() - start
    start = time.perf_counter()
    stats, _ = model._do_estep(X, lengths)
    model._do_mstep(stats)
    return init, time.perf_counter() - start


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench training_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150_000)
    parser.add_argument("--sequences", type=int, default=300)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--n-iter", type=int, default=20)
    parser.add_argument("--tol", type=float, default=1e-4)
    parser.add_argument("--cmu", action="store_true", help="features of the real corpus (../shared/data/cmu)")
    parser.add_argument("--full-peer", action="store_true", help="run hmmlearn's fit of all 26 models (hours)")
    args = parser.parse_args(argv)

    from threadpoolctl import threadpool_limits

    from naturalness_addon.models import GaussianHMM
    from naturalness_addon.models.parallel import fit_many

    if args.cmu:
        cmu = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cmu"
        print(f"computing features of {cmu} ...", flush=True)
        groups = cmu_groups(cmu)
    else:
        groups = synthetic_groups(args.frames, args.sequences)
    names = list(groups)
    states = [180 if name == "full_body" else 60 for name in names]
    n_frames = sum(len(x) for x in groups[names[0]])
    dims = [groups[n][0].shape[1] for n in names]
    print(f"HMM ensemble: {len(names)} models ({', '.join(f'{n}:{d}' for n, d in zip(names, dims))}), "
          f"{n_frames} frames in {len(groups[names[0]])} sequences, n_iter {args.n_iter}")

    done = []
    start = time.perf_counter()
    fitted = fit_many([GaussianHMM(n_components=k, n_iter=args.n_iter, tol=args.tol) for k in states],
                      [groups[n] for n in names], n_jobs=args.jobs,
                      progress=lambda i, total: done.append((i, time.perf_counter() - start)))
    ours_total = time.perf_counter() - start
    iterations = [len(m.monitor_history_) for m in fitted]
    print(f"  ours: {ours_total:7.1f} s for all {len(names)} models on {args.jobs} cores "
          f"(EM iterations used: min {min(iterations)}, median {int(np.median(iterations))}, max {max(iterations)})")

    sample = [names.index(n) for n in (names[0], names[19] if len(names) > 19 else names[-1], "full_body")
              if n in names]
    print("  per model, one core: ours (init + EM to convergence) | hmmlearn measured: init, one EM iteration")
    peer_estimate = 0.0
    per_kind = {}
    with threadpool_limits(limits=1):
        for i in sample:
            t0 = time.perf_counter()
            ours = GaussianHMM(n_components=states[i], n_iter=args.n_iter, tol=args.tol).fit(groups[names[i]])
            ours_time = time.perf_counter() - t0
            ours_iter = len(ours.monitor_history_)
            if args.full_peer:
                init = iteration = float("nan")
            else:
                init, iteration = peer_init_and_iteration(groups[names[i]], states[i])
            per_kind[states[i], dims[i]] = (init, iteration)
            print(f"    {names[i]:<11} K={states[i]:<3} D={dims[i]:<3} ours {ours_time:6.1f} s ({ours_iter} it, "
                  f"{ours_time / max(ours_iter, 1):.2f} s/it incl. init) | hmmlearn init {init:6.1f} s, "
                  f"{iteration:6.2f} s/it -> {init + args.n_iter * iteration:7.1f} s at {args.n_iter} it")
    if args.full_peer:
        start = time.perf_counter()
        for name, k in zip(names, states):
            data = groups[name]
            _peer_model(k, args.n_iter).fit(np.concatenate(data), np.array([len(x) for x in data]))
        peer_estimate = time.perf_counter() - start
        label = "measured"
    else:
        # Every model is costed like the sampled model of its state count and the nearest feature size.
        for k, d in zip(states, dims):
            candidates = [(abs(dd - d), kk, dd) for kk, dd in per_kind if kk == k]
            _, kk, dd = min(candidates)
            init, iteration = per_kind[kk, dd]
            peer_estimate += (init + args.n_iter * iteration) * (d / dd if d != dd else 1.0)
        label = "extrapolated from the measured models above"
    print(f"  hmmlearn plain fit, sequential: {peer_estimate:7.1f} s ({label})")
    print(f"  ratio hmmlearn / ours: x{peer_estimate / ours_total:.1f}")
    verdict = "met" if ours_total <= TARGET_SECONDS else "NOT met"
    print(f"  target <= {TARGET_SECONDS // 60} min for the ensemble: {verdict} ({ours_total / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
