"""Summary images (thesis §4.5) from the panel and the command line.

Panel: Naturalness > Summary Images: the active armature's action, a list of trials, a behaviour subset or
the whole corpus, rendered by the chosen engine; PNGs are written to a folder and loaded as images.
Command line: ``blender -b -c naturalness summary [options]`` (the hook in ``cli_command``), or, with
the bpy module, ``python -m naturalness_addon.blender.summary_ops [file.blend] summary [options]``.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, PointerProperty, StringProperty

from .panel import NaturalnessSubPanel

HELP = "summary images (thesis 4.5): every pose without translation and yaw, averaged, log intensity, rendered by Blender"
DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "cmu"
ENGINE_ITEMS = [("workbench", "Workbench", "One flat silhouette per atlas cell and colour channel, sampled at pixel centres (exact)"),
                ("eevee", "Eevee", "Many poses stacked per render, each counted once per pixel (the fastest for many poses)"),
                ("cycles", "Cycles", "Emission material, one sample per pixel (CPU)")]


def _subset_items(self, context):
    from ..stats.behaviours import BEHAVIOURS

    return [(b.name, b.name.replace("_", " ").title(), b.summary) for b in BEHAVIOURS.values()]


class NaturalnessSummarySettings(bpy.types.PropertyGroup):
    source: EnumProperty(name="Source", items=[
        ("ACTION", "Active Action", "The active armature's action"),
        ("TRIALS", "Trials", "Named trials of the corpus, e.g. 02_01,05_02"),
        ("SUBSET", "Behaviour", "Every trial of one behaviour (from the corpus index)"),
        ("CORPUS", "Whole Corpus", "Every trial of the corpus")], default="ACTION")
    data_dir: StringProperty(name="Corpus", subtype="DIR_PATH", default="",
                             description="Folder with subjects/NN/NN.asf and NN_TT.amc[.xz] (blank: ../shared/data/cmu)")
    trials: StringProperty(name="Trials", default="02_01", description="Comma-separated trials")
    subset: EnumProperty(name="Behaviour", items=_subset_items)
    engine: EnumProperty(name="Engine", items=ENGINE_ITEMS, default="workbench")
    size: IntProperty(name="Size", default=256, min=32, max=2048, description="Pixels per side")
    step: IntProperty(name="Every Nth Frame", default=4, min=1, max=10000,
                      description="Use every N-th frame (poses change little within a few frames at 120 Hz)")
    output_dir: StringProperty(name="Output", subtype="DIR_PATH", default="//summary_images",
                               description="Folder for summary_<name>_<view>.png")
    load_images: BoolProperty(name="Load Images", default=True, description="Load the PNGs into Blender")


def settings(context) -> NaturalnessSummarySettings:
    return context.scene.naturalness_summary


def data_dir_of(s) -> Path:
    return Path(bpy.path.abspath(s.data_dir)) if s.data_dir else DEFAULT_DATA


def clips_and_name(s, context):
    """(clips, name) for the settings' source."""
    from .summary_render import SummaryRenderError, corpus_clips

    if s.source == "ACTION":
        from .action_source import action_source, active_action

        obj = context.active_object
        if obj is None or obj.type != "ARMATURE":
            raise SummaryRenderError("expected an active armature with an action, found "
                                     f"{'nothing' if obj is None else obj.type.lower()}")
        action = active_action(obj)
        source = action_source(obj, action)
        return [(source.skeleton, source.motion)], bpy.path.clean_name(action.name)
    data = data_dir_of(s)
    if s.source == "TRIALS":
        trials = [t.strip() for t in s.trials.split(",") if t.strip()]
        if not trials:
            raise SummaryRenderError("expected trials such as 02_01,05_02, found none")
        return corpus_clips(data, trials=trials), "_".join(trials) if len(trials) <= 3 else f"{len(trials)}_trials"
    if s.source == "SUBSET":
        return corpus_clips(data, subset=s.subset), s.subset
    return corpus_clips(data), "all"


class NATURALNESS_OT_render_summary(bpy.types.Operator):
    """Render front and side summary images (thesis 4.5) of an action, trials, a behaviour or the corpus"""

    bl_idname = "naturalness.render_summary"
    bl_label = "Render Summary Images"
    bl_options = {"REGISTER"}

    def execute(self, context):
        from .scoring_ops import _fail
        from .summary_render import render_summary, write_summary_images

        s = settings(context)
        try:
            clips, name = clips_and_name(s, context)
            result, stats = render_summary(clips, engine=s.engine, size=s.size, step=s.step)
            paths = write_summary_images(result, bpy.path.abspath(s.output_dir), name)
        except Exception as exc:  # noqa: BLE001 - reported, nothing left behind (the renderer cleans up)
            return _fail(self, exc)
        if s.load_images:
            for path in paths:
                image = bpy.data.images.get(path.name)
                if image is not None and Path(bpy.path.abspath(image.filepath)) == path:
                    image.reload()
                else:
                    bpy.data.images.load(str(path), check_existing=False).name = path.name
        self.report({"INFO"}, f"{result.frames} poses, {stats.renders} renders, {stats.seconds:.1f} s -> "
                              f"{', '.join(p.name for p in paths)}")
        return {"FINISHED"}


class NATURALNESS_PT_summary(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_summary"
    bl_label = "Summary Images"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = settings(context)
        col = self.layout.column()
        col.prop(s, "source")
        if s.source == "TRIALS":
            col.prop(s, "trials")
        elif s.source == "SUBSET":
            col.prop(s, "subset")
        if s.source != "ACTION":
            col.prop(s, "data_dir")
        col.prop(s, "engine")
        row = col.row(align=True)
        row.prop(s, "size")
        row.prop(s, "step")
        col.prop(s, "output_dir")
        col.prop(s, "load_images")
        col.operator(NATURALNESS_OT_render_summary.bl_idname, icon="RENDER_STILL")


CLASSES = (NaturalnessSummarySettings, NATURALNESS_OT_render_summary, NATURALNESS_PT_summary)
PROPERTIES = (("Scene", "naturalness_summary", PointerProperty(type=NaturalnessSummarySettings)),)


# ---------------------------------------------------------------------------------------- command line
def add_arguments(parser) -> None:
    from ..stats.behaviours import BEHAVIOURS

    which = parser.add_mutually_exclusive_group()
    which.add_argument("--trials", help="comma-separated trials (e.g. 02_01,02_03)")
    which.add_argument("--subset", choices=sorted(BEHAVIOURS), help="every trial of one behaviour")
    which.add_argument("--all", action="store_true", help="the whole corpus")
    which.add_argument("--action", action="store_true",
                       help="every CMU armature's active action in the open .blend file")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help=f"corpus folder (default {DEFAULT_DATA})")
    parser.add_argument("--engine", choices=[e for e, _, _ in ENGINE_ITEMS], default="workbench")
    parser.add_argument("--size", type=int, default=256, help="pixels per side (default 256)")
    parser.add_argument("--step", type=int, default=4, help="use every N-th frame (default 4)")
    parser.add_argument("--atlas", type=int, default=None,
                        help="render size in pixels (default 2048 for Workbench/Cycles atlases, 4096 for Eevee's "
                             "stacked layers)")
    parser.add_argument("--name", help="name in the file names (default: from the source)")
    parser.add_argument("--out", type=Path, default=Path("summary_images"), help="output folder")


def run(args) -> int:
    """Render and write the summary images; prints the written paths on stdout. 0 done, 2 error."""
    from ..core.errors import NaturalnessError
    from .summary_render import corpus_clips, render_summary, write_summary_images

    log = lambda message: print(message, file=sys.stderr)  # noqa: E731 - progress on stderr
    try:
        if args.action:
            from .action_source import action_source, active_action

            clips = [action_source(o, active_action(o)) for o in bpy.data.objects
                     if o.type == "ARMATURE" and o.animation_data and o.animation_data.action]
            if not clips:
                raise NaturalnessError("expected armatures with actions in the open file, found none")
            name = args.name or "actions"
        elif args.subset:
            clips, name = corpus_clips(args.data, subset=args.subset), args.name or args.subset
        elif args.all or not args.trials:
            clips, name = corpus_clips(args.data), args.name or "all"
        else:
            trials = [t.strip() for t in args.trials.split(",") if t.strip()]
            clips, name = corpus_clips(args.data, trials=trials), args.name or "_".join(trials[:3])
        start = time.perf_counter()
        result, stats = render_summary(clips, engine=args.engine, size=args.size, step=args.step,
                                       atlas=args.atlas, log=log)
        paths = write_summary_images(result, args.out, name)
    except NaturalnessError as exc:
        print(f"summary: {exc}", file=sys.stderr)
        return 2
    log(f"summary: {result.frames} poses, {stats.renders} {args.engine} renders "
        f"({stats.render_seconds:.1f} s rendering), {time.perf_counter() - start:.1f} s in all")
    for path in paths:
        print(path)
    return 0


def main(argv=None) -> int:
    """``python -m naturalness_addon.blender.summary_ops [file.blend] summary ...`` (the bpy module cannot
    take ``-c``): the same as ``blender -b [file.blend] -c naturalness summary ...``."""
    import argparse

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0].lower().endswith(".blend"):
        from .cli_command import open_blend

        open_blend(argv.pop(0))
    if argv and argv[0] == "summary":
        argv.pop(0)
    parser = argparse.ArgumentParser(prog="blender -b [file.blend] -c naturalness summary", description=HELP)
    add_arguments(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
