"""`python -m naturalness_addon stats`: the statistics of thesis chapter 4 on a motion corpus."""
from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

HELP = "statistics of natural human motion (thesis chapter 4): tables, PNG figures and a Markdown report"
SUMMARY_ENGINES = ("numpy", "workbench", "eevee", "cycles")
DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "cmu"


def add_arguments(parser) -> None:
    from ..stats.behaviours import BEHAVIOURS

    parser.add_argument("--data", type=Path, default=DEFAULT_DATA,
                        help=f"corpus folder with subjects/NN/NN.asf and NN_TT.amc[.xz] (default {DEFAULT_DATA})")
    parser.add_argument("--subset", choices=sorted(BEHAVIOURS), help="only the trials of one behaviour")
    parser.add_argument("--trials", help="comma-separated trials (e.g. 02_01,02_03) instead of a subset")
    parser.add_argument("--out", type=Path, help="write tables, figures and report.md here")
    parser.add_argument("--json", action="store_true",
                        help="print the per-DOF table as JSON lines (one per Table 4.1 DOF) on stdout")
    parser.add_argument("--estimator", choices=("binned", "ksg"), default="binned",
                        help="mutual-information estimator for the synergies (default binned)")
    parser.add_argument("--summary-step", type=int, default=0, metavar="N",
                        help="also draw summary images (Fig. 4.15-4.16) from every N-th frame (0: none; the NumPy "
                             "rasteriser draws the whole corpus at 512 pixels every 4th frame, 30 Hz, in under a "
                             "minute; eevee every 24th in under two minutes)")
    parser.add_argument("--summary-engine", choices=SUMMARY_ENGINES, default="numpy",
                        help="who draws the summary images: the NumPy scan-line rasteriser (default, the fastest) or "
                             "a Blender render engine (needs the bpy module; eevee stacks many poses per render)")
    parser.add_argument("--summary-size", type=int, default=256, help="summary image size in pixels (default 256)")
    parser.add_argument("--no-comparisons", action="store_true",
                        help="skip the behaviour comparisons and the compression study (faster)")
    parser.add_argument("--render-eigenposes", action="store_true",
                        help="also render the mean pose (Fig. 4.8) and the first six eigenposes (Fig. 4.10) with "
                             "Blender (needs the bpy module): mean_pose.png and eigenposes.png in --out")
    parser.add_argument("--engine", choices=("workbench", "eevee", "cycles"), default="workbench",
                        help="Blender render engine for --render-eigenposes (default workbench)")
    parser.add_argument("--pose-size", type=int, default=128, metavar="PX",
                        help="pixels per pose tile for --render-eigenposes (default 128)")


def _joint_only(args, trials):
    from ..stats import behaviours, joint_stats
    from ..stats.corpus import iter_clips, pose_vectors, trial_files

    if trials is None:
        available = trial_files(args.data)
        trials = (behaviours.select(args.subset, behaviours.read_descriptions(args.data), available)
                  if args.subset else sorted(available))
    acc = joint_stats.JointStatsAccumulator()
    for clip in iter_clips(args.data, trials):
        acc.add(pose_vectors(clip.skeleton, clip.motion), clip.motion.frame_rate)
    return acc.finish()


def _pose_render():
    """``blender.pose_render``, imported only when poses are to be rendered; None (said on stderr) without bpy."""
    try:
        from ..blender import pose_render
    except ImportError as exc:
        if (exc.name or "").split(".")[0] not in ("bpy", "bpy_extras", "mathutils"):
            raise
        print("stats: --render-eigenposes renders with Blender: expected its Python module bpy (pip install "
              "bpy==5.0.1, or run `blender -b -c naturalness stats ...`), found none", file=sys.stderr)
        return None
    return pose_render


def _summary_render():
    """``blender.summary_render``, imported only when a Blender engine draws the summaries; None (said on stderr)
    without bpy."""
    try:
        from ..blender import summary_render
    except ImportError as exc:
        if (exc.name or "").split(".")[0] not in ("bpy", "bpy_extras", "mathutils"):
            raise
        print("stats: --summary-engine workbench/eevee/cycles renders with Blender: expected its Python module bpy "
              "(pip install bpy==5.0.1, or run `blender -b -c naturalness stats ...`), found none; "
              "--summary-engine numpy needs nothing more", file=sys.stderr)
        return None
    return summary_render


def run(args) -> int:
    from ..core.errors import NaturalnessError
    from ..stats import joint_stats

    trials = [t.strip() for t in args.trials.split(",") if t.strip()] if args.trials else None
    log = lambda message: print(message, file=sys.stderr)  # noqa: E731 - progress goes to stderr, JSON to stdout
    render_poses = getattr(args, "render_eigenposes", False)
    pose_render = _pose_render() if render_poses else None  # before the analysis: fail fast without bpy
    if render_poses and pose_render is None:
        return 1
    summary_engine = getattr(args, "summary_engine", "numpy")
    blender_summaries = bool(args.summary_step) and summary_engine != "numpy"
    summary_render = _summary_render() if blender_summaries else None  # fail fast without bpy
    if blender_summaries and summary_render is None:
        return 1
    try:
        if args.out is None and args.json and not render_poses:
            stats = _joint_only(args, trials)  # the table alone: no figures, no report
        else:
            from ..stats.analysis import run_analysis, write_outputs

            out = args.out or Path("naturalness-stats")
            start = time.perf_counter()
            with contextlib.ExitStack() as renderers:  # Blender's summary scenes go, whatever happens
                maker = None
                if blender_summaries:
                    maker = lambda frame: renderers.enter_context(  # noqa: E731
                        summary_render.SummaryRenderer(summary_engine, frame))
                results = run_analysis(args.data, args.subset, trials, estimator=args.estimator,
                                       comparisons=not args.no_comparisons, summary_step=args.summary_step or None,
                                       summary_size=args.summary_size, summary_maker=maker, log=log)
            if blender_summaries:
                log(f"summary images of {', '.join(results.summaries)} rendered by {summary_engine} every "
                    f"{args.summary_step} frames, in the same pass as the statistics")
            rendered = []
            if render_poses:
                images = pose_render.render_pca_poses(results.pca, out, engine=args.engine, size=args.pose_size, log=log)
                results.pose_images = {"engine": args.engine, **{k: p.name for k, p in images.items()}}
                rendered = list(images.values())
            written = write_outputs(results, out) + rendered
            m = results.pca
            log(f"{results.frames} frames, {len(results.trials)} clips: 95% in {m.dims_for(0.95)} dims, "
                f"99% in {m.dims_for(0.99)}, six eigenposes {100 * m.cumulative[5]:.0f}%; "
                f"{len(written)} files in {out} ({time.perf_counter() - start:.1f} s)")
            stats = results.joint
    except NaturalnessError as exc:
        print(f"stats: {exc}", file=sys.stderr)
        return 1
    if args.json:
        sys.stdout.write(joint_stats.json_lines(stats))
    return 0
