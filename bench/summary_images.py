"""Summary images (thesis §4.5): Blender renders beside the pure NumPy rasteriser, same poses, same run.

- blender: ``blender.summary_render``. Eevee (``--engine``, the default for the corpus): poses stacked in
  cells of a 4096-pixel render, one object per layer, each counted once per pixel by Eevee's per-object
  depth prepass, up to 49 cells x 1024 layers per render. Workbench (``--clip-engines``): exact binary
  silhouettes, three per cell of 2048-pixel atlases.
- numpy: ``stats.summary_images.SummaryAccumulator``, the scan-line rasteriser (each capsule's run of
  pixels per row in closed form, a frame's runs merged, +1/-1 into a difference image): exact, the same
  pixel test as the per-pixel reference ``silhouette``.

Three jobs: a clip (CMU 02_01, 343 frames, every frame, front and side; each of --clip-engines), the whole
corpus (353 clips, 516k frames at 120 Hz) every --step-th frame (default 24, 5 Hz) with both, and the whole
corpus at 30 Hz (--fine-step 4: every pose of the thesis's 30 Hz data) with NumPy, then how the 5 Hz
image differs from it. The corpus is parsed once (timed on its own: every method needs it) and each
method's time is its own plus the parse. Each Blender row is followed by its agreement with the NumPy
image (IoU of the supports, correlation of log densities, L1: the share of the count mass that differs).

``python -m bench summary_images [--size 512] [--step 24] [--fine-step 4] [--engine eevee]
[--clip-engines workbench,eevee] [--skip-numpy]``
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


def l1(a, b) -> float:
    """Sum of |a - b| over the sum of b: the share of the count mass that differs."""
    return float(np.abs(a - b).sum() / max(b.sum(), 1))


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


def _job(title, clips, size, step, engines, skip_numpy, parse_seconds=0.0):
    print(f"{title}: {size}x{size}, every {step} frame(s), front and side" +
          (f" (+ {parse_seconds:.1f} s parsing in each total)" if parse_seconds else ""), flush=True)
    reference = None
    if not skip_numpy:
        reference, seconds = _numpy(clips, size, step)
        _row("numpy rasteriser (peer)", reference.frames, seconds + parse_seconds)
    results = []
    for engine in engines:
        result, stats = _blender(clips, size, step, engine)
        how = "stacked layers" if engine == "eevee" else "atlases"
        _row(f"blender {engine} ({stats.renders} renders)", result.frames, stats.seconds + parse_seconds,
             f"{how}: rendering {stats.render_seconds:.1f} s, " +
             (f"meshes {stats.mesh_seconds:.1f} s, " if stats.mesh_seconds else "") +
             f"{stats.figures / max(stats.renders, 1):.0f} silhouettes/render, "
             f"{stats.ambiguous_pixels} ambiguous pixels")
        if reference is not None:
            print("    vs numpy: " + "; ".join(
                f"{v} IoU {i:.4f}, log corr {c:.4f}, L1 {l1(result.counts[v], reference.counts[v]):.4f}"
                for v in reference.views for i, c in [agreement(result.counts[v], reference.counts[v])]), flush=True)
        results.append(result)
    return results[0]


def _subsampling(coarse, fine, step, compare_step):
    """How every step-th frame changes the image against every compare_step-th."""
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
    p.add_argument("--step", type=int, default=24,
                   help="corpus frame step for NumPy and Blender side by side (default 24, 5 Hz: the whole corpus in "
                        "1.2 minutes here with eevee; every 4th frame took 5.3 minutes)")
    p.add_argument("--fine-step", type=int, default=4,
                   help="corpus frame step for the NumPy rasteriser alone (default 4: 30 Hz; 1: every frame at "
                        "120 Hz; 0 skips it)")
    p.add_argument("--clip-step", type=int, default=1)
    p.add_argument("--engine", default="eevee", choices=("workbench", "eevee", "cycles"), help="for the corpus")
    p.add_argument("--clip-engines", default="workbench,eevee", help="comma-separated engines for the clip")
    p.add_argument("--skip-numpy", action="store_true", help="leave out the NumPy peer (it is slow on the corpus)")
    p.add_argument("--skip-corpus", action="store_true")
    p.add_argument("--out", type=Path, help="also write the Blender summary images (PNG) here")
    args = p.parse_args(argv)
    import bpy  # noqa: F401 - Blender as a module

    from naturalness_addon.stats import corpus

    from naturalness_addon.blender.summary_render import write_summary_images

    clip = list(corpus.iter_clips(CMU, [CLIP]))
    engines = [e.strip() for e in args.clip_engines.split(",") if e.strip()]
    unknown = [e for e in engines if e not in ("workbench", "eevee", "cycles")]
    if unknown or not engines:
        p.error(f"expected --clip-engines among workbench, eevee, cycles, found {args.clip_engines!r}")
    result = _job(f"clip {CLIP} ({clip[0].motion.n_frames} frames)", clip, args.size, args.clip_step, engines, False)
    if args.out:
        write_summary_images(result, args.out, f"{CLIP}_{engines[0]}")
    if args.skip_corpus:
        return 0
    t = time.perf_counter()
    clips = list(corpus.iter_clips(CMU))
    parse = time.perf_counter() - t
    frames = sum(c.motion.n_frames for c in clips)
    result = _job(f"corpus ({len(clips)} clips, {frames} frames)", clips, args.size, args.step, [args.engine],
                  args.skip_numpy, parse)
    if args.out:
        write_summary_images(result, args.out, f"all_step{args.step}_{args.engine}")
    if args.fine_step:
        print(f"corpus every {args.fine_step} frame(s), {args.size}x{args.size}, front and side "
              f"(+ {parse:.1f} s parsing in the total)", flush=True)
        fine, seconds = _numpy(clips, args.size, args.fine_step)
        _row("numpy rasteriser", fine.frames, seconds + parse)
        _subsampling(result, fine, args.step, args.fine_step)
        if args.out:
            write_summary_images(fine, args.out, f"all_step{args.fine_step}_numpy")
    return 0
