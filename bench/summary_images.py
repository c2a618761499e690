"""Summary images (thesis §4.5): Blender renders beside the pure NumPy rasteriser, same poses, same run.

- blender: ``blender.summary_render`` (exact binary silhouettes, one cell per pose and view in atlases of
  2048 pixels, one render per atlas; Workbench unless --engine says otherwise).
- numpy: ``stats.summary_images.SummaryAccumulator`` (the stats engineer's capsule rasteriser).

Two jobs: a clip (CMU 02_01, 343 frames, every frame, front and side) and the whole corpus (353 clips,
516k frames at 120 Hz) every --step-th frame. The corpus is parsed once (timed on its own: both methods
need it) and each method's time is its own plus the parse. Each row also gives the agreement of the two
images (IoU of the supports, correlation of log densities). ``--compare-step N`` also rasterises the
corpus with NumPy every N-th frame at 128 pixels, to say how the subsampling changes the image.

``python -m bench summary_images [--size 512] [--step 96] [--engine workbench] [--skip-numpy]``
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CMU = REPO.parent / "shared" / "data" / "cmu"
CLIP = "02_01"


def agreement(a, b) -> tuple[float, float]:
    """(IoU of the non-zero supports, correlation of log counts where both are non-zero)."""
    union = ((a > 0) | (b > 0)).sum()
    both = (a > 0) & (b > 0)
    corr = np.corrcoef(np.log(a[both]), np.log(b[both]))[0, 1] if both.sum() > 2 else float("nan")
    return float(both.sum() / union) if union else 1.0, float(corr)


def _numpy(clips, size, step):
    from naturalness_addon.stats import summary_images as si

    acc = si.SummaryAccumulator(si.Frame(size=size))
    t = time.perf_counter()
    for c in clips:
        acc.add(c.skeleton, c.motion, step)
    return acc, time.perf_counter() - t


def _blender(clips, size, step, engine):
    from naturalness_addon.blender import summary_render as sr

    result, stats = sr.render_summary(clips, engine=engine, size=size, step=step)
    return result, stats


def _row(name, poses, seconds, extra=""):
    rate = poses / seconds if seconds > 0 else float("inf")
    print(f"  {name:<34} {poses:>7} poses {seconds:>8.1f} s {rate:>8.0f} poses/s  {extra}", flush=True)


def _job(title, clips, size, step, engine, skip_numpy, parse_seconds=0.0):
    print(f"{title}: {size}x{size}, every {step} frame(s), front and side" +
          (f" (+ {parse_seconds:.1f} s parsing in each total)" if parse_seconds else ""), flush=True)
    result, stats = _blender(clips, size, step, engine)
    _row(f"blender {engine} ({stats.renders} renders)", result.frames, stats.seconds + parse_seconds,
         f"rendering {stats.render_seconds:.1f} s, {stats.figures / max(stats.renders, 1):.0f} silhouettes/render, "
         f"{stats.ambiguous_pixels} ambiguous pixels")
    if not skip_numpy:
        reference, seconds = _numpy(clips, size, step)
        agree = " ".join(f"{v}: IoU {i:.4f} corr {c:.4f}" for v in reference.views
                         for i, c in [agreement(result.counts[v], reference.counts[v])])
        _row("numpy rasteriser (peer)", reference.frames, seconds + parse_seconds, agree)
    return result


def _subsampling(clips, step, compare_step):
    """How every step-th frame changes the image against every compare_step-th (NumPy, 128 pixels)."""
    coarse, _ = _numpy(clips, 128, step)
    fine, _ = _numpy(clips, 128, compare_step)
    for v in coarse.views:
        a, b = coarse.mean(v), fine.mean(v)
        iou, corr = agreement(a, b)
        both = (a > 0) & (b > 0)
        lost = ((b > 0) & (a == 0)).sum() / (b > 0).sum()
        print(f"  subsampling {v}: every {step} vs every {compare_step}: IoU {iou:.4f}, log-density corr {corr:.4f}, "
              f"median |log ratio| {np.median(np.abs(np.log(a[both] / b[both]))):.3f}, "
              f"{100 * lost:.2f}% of the finer support missing", flush=True)


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="python -m bench summary_images")
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--step", type=int, default=96, help="corpus frame step (default 96: the whole corpus in under 2 minutes here)")
    p.add_argument("--clip-step", type=int, default=1)
    p.add_argument("--engine", default="workbench", choices=("workbench", "eevee", "cycles"))
    p.add_argument("--skip-numpy", action="store_true", help="leave out the NumPy peer (it is slow on the corpus)")
    p.add_argument("--skip-corpus", action="store_true")
    p.add_argument("--compare-step", type=int, default=0, help="also measure the subsampling's effect (NumPy)")
    p.add_argument("--out", type=Path, help="also write the Blender summary images (PNG) here")
    args = p.parse_args(argv)
    import bpy  # noqa: F401 - Blender as a module

    from naturalness_addon.stats import corpus

    from naturalness_addon.blender.summary_render import write_summary_images

    clip = list(corpus.iter_clips(CMU, [CLIP]))
    result = _job(f"clip {CLIP} ({clip[0].motion.n_frames} frames)", clip, args.size, args.clip_step, args.engine, False)
    if args.out:
        write_summary_images(result, args.out, f"{CLIP}_{args.engine}")
    if args.skip_corpus:
        return 0
    t = time.perf_counter()
    clips = list(corpus.iter_clips(CMU))
    parse = time.perf_counter() - t
    frames = sum(c.motion.n_frames for c in clips)
    result = _job(f"corpus ({len(clips)} clips, {frames} frames)", clips, args.size, args.step, args.engine,
                  args.skip_numpy, parse)
    if args.out:
        write_summary_images(result, args.out, f"all_step{args.step}_{args.engine}")
    if args.compare_step:
        _subsampling(clips, args.step, args.compare_step)
    return 0
