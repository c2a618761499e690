"""``blender -b [file.blend] -c naturalness validate [options] [INPUT...]`` (``bpy.utils.register_cli_command``).

Without INPUT the actions of the open file are scored; INPUTs are folders, clips or other .blend files as
for ``python -m naturalness_addon validate``, with the same report and exit status (0 all natural, 1 some
unnatural, 2 errors). ``--originals DIR`` compares each action with the clip of its name under DIR. Files are
only read: nothing is saved.

The bpy module (no Blender binary) cannot parse ``-c``; ``python -m naturalness_addon.blender.cli_command
[file.blend] validate ...`` runs the same callback the same way for scripts and tests.

``-c naturalness stats [options]`` runs ``python -m naturalness_addon stats`` (thesis chapter 4) inside Blender,
where ``--render-eigenposes`` can render the mean pose and eigenposes and ``--summary-engine
workbench|eevee|cycles`` draws the summary images (thesis 4.5) with Blender instead of the NumPy rasteriser.
"""
from __future__ import annotations

import argparse
import sys

import bpy

from .stdout import stdout_to_stderr

COMMAND = "naturalness"
_handle = None


def _actions_of(obj) -> list:
    """Actions that animate bones of armature ``obj``: the active one first, then those keyed on its bones."""
    names = {b.name for b in obj.data.bones}
    active = obj.animation_data.action if obj.animation_data else None
    found = [active] if active is not None else []
    for action in bpy.data.actions:
        if action in found:
            continue
        for layer in action.layers:
            for strip in layer.strips:
                for bag in strip.channelbags:
                    bones = {c.data_path.split('"')[1] for c in bag.fcurves if c.data_path.startswith("pose.bones[")}
                    if bones and bones <= names:
                        found.append(action)
                        break
                if action in found:
                    break
            if action in found:
                break
    return found


def current_file_items(label: str | None = None) -> list:
    """Every (armature, action) of the open file as validation items, read now (loaders return the copy)."""
    from ..core.cmu import JOINTS
    from ..validation import Item
    from .action_source import action_source, bone_map, is_imported

    label = label or (bpy.data.filepath or "<unsaved>")
    items = []
    for obj in bpy.data.objects:
        if obj.type != "ARMATURE":
            continue
        if not is_imported(obj) and not any(j in bone_map(obj) for j in JOINTS):
            continue  # not a CMU skeleton at all: nothing to say about it
        for action in _actions_of(obj):
            name = f"{obj.name}/{action.name}"
            try:
                source = action_source(obj, action)
                pair = (source.skeleton, source.motion)
                items.append(Item(name, f"{label}:{name}", "action", lambda pair=pair: pair, key=action.name))
            except Exception as exc:  # noqa: BLE001 - one bad action is an error entry, not the end
                items.append(Item(name, f"{label}:{name}", "action", _raiser(exc), key=action.name))
    return items


def _raiser(exc):
    def load():
        raise exc
    return load


def open_blend(path) -> None:
    with stdout_to_stderr():
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)


def blend_items(path) -> list:
    """Items of every action in the .blend at ``path`` (opened read-only: never saved)."""
    from ..core.errors import NaturalnessError

    try:
        open_blend(path)
    except RuntimeError as exc:
        raise NaturalnessError(f"{path}: expected a .blend file Blender can open, found: {exc}") from None
    return current_file_items(str(path))


def execute(argv) -> int:
    """The ``-c naturalness`` callback: ``argv`` are the arguments after the command id."""
    from ..cli import validate

    parser = argparse.ArgumentParser(prog=f"blender -b [file.blend] -c {COMMAND}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("validate", help=validate.HELP, description=validate.HELP)
    validate.add_arguments(p)
    p._actions[[a.dest for a in p._actions].index("inputs")].nargs = "*"  # the open file when none given
    from . import summary_ops  # summary images (thesis 4.5)

    summary_ops.add_arguments(sub.add_parser("summary", help=summary_ops.HELP, description=summary_ops.HELP))
    from ..cli import stats as stats_cli  # chapter 4 statistics, as `python -m naturalness_addon stats`

    stats_cli.add_arguments(sub.add_parser("stats", help=stats_cli.HELP, description=stats_cli.HELP))
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 2
    if args.command == "summary":
        return summary_ops.run(args)
    if args.command == "stats":
        return stats_cli.run(args)
    from .. import validation

    common = dict(method_name=args.method, models_dir=args.models, asf=args.asf, report_path=args.report,
                  as_json=args.json, frame_rate=args.frame_rate, false_alarms=args.false_alarms,
                  originals=args.originals)
    if not args.inputs:
        if not bpy.data.filepath and not bpy.data.actions:
            print("error: expected a .blend file (blender -b FILE -c naturalness validate) or INPUTs, found "
                  "neither", file=sys.stderr)
            return 2
        opened = bpy.data.filepath or "<unsaved>"
        return validation.run([opened], items=current_file_items(opened), **common)
    return validation.run(args.inputs, blend_items=blend_items, **common)


class NATURALNESS_OT_validate_file(bpy.types.Operator):
    """Score every action of every CMU armature in this file and write a JSON report beside it"""

    bl_idname = "naturalness.validate_file"
    bl_label = "Validate All Actions"
    bl_options = {"REGISTER"}

    filepath: bpy.props.StringProperty(subtype="FILE_PATH", default="//naturalness_report.json")
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})
    originals: bpy.props.StringProperty(
        name="Originals", subtype="DIR_PATH", default="",
        description="Folder of the clips these actions were edited from, under the actions' names: each action is "
                    "then judged by what it changed against its original (empty: the panel's Originals)")

    @classmethod
    def poll(cls, context):
        if not bpy.data.actions:
            cls.poll_message_set("No actions in this file")
            return False
        return True

    def invoke(self, context, event):  # the panel's button: where to write the report
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from .. import validation
        from .scoring_ops import _fail, false_alarm_share, load_panel_method, models_dir, settings

        try:
            from ..originals import Originals

            s = settings(context)  # My Models without a folder is refused, as Score and Compare refuse it
            method = load_panel_method(s.method, models_dir(s), false_alarms=false_alarm_share(s))
            folder = self.originals or s.validate_originals
            originals = Originals(bpy.path.abspath(folder)) if folder else None
            report = validation.score_items(method, current_file_items(), originals=originals)
            path = validation.write_report(bpy.path.abspath(self.filepath), report)
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        summary = report["summary"]
        compared = f", {summary['worse']} of {summary['compared']} worse than their originals" if originals is not None else ""
        self.report({"INFO"}, f"{summary['natural']} natural, {summary['unnatural']} unnatural, "
                              f"{summary['errors']} errors{compared} -> {path}")
        return {"FINISHED"}

    @classmethod
    def register(cls):  # the CLI command lives as long as the add-on is registered
        global _handle
        if _handle is None:
            _handle = bpy.utils.register_cli_command(COMMAND, execute)

    @classmethod
    def unregister(cls):
        global _handle
        if _handle is not None:
            bpy.utils.unregister_cli_command(_handle)
            _handle = None


CLASSES = (NATURALNESS_OT_validate_file,)


def main(argv=None) -> int:
    """``python -m naturalness_addon.blender.cli_command [file.blend] validate ...``: what Blender does for
    ``blender -b [file.blend] -c naturalness validate ...`` (open the file, register, run the callback)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0].lower().endswith(".blend"):
        open_blend(argv.pop(0))
    import naturalness_addon

    naturalness_addon.register()
    return execute(argv)


if __name__ == "__main__":
    sys.exit(main())
