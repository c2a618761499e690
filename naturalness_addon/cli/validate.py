"""`python -m naturalness_addon validate [--method M] [--models DIR] [--asf FILE] [--report FILE] [--json]
[--originals DIR] INPUT...`

INPUT: folders (every clip under them), clips (.amc, .amc.gz, .amc.xz) or .blend files (every action of an
armature, read with the bpy module; the file is never saved). A short table on stdout (or, with --json, the
JSON report), progress on stderr. Exit status: 0 all natural, 1 some unnatural, 2 any error. With
``--originals DIR``, each input is also judged against the clip of its name under DIR (``originals``,
``compare``): an item compared passes when it is no worse than its original.
"""
from __future__ import annotations

from . import add_method_arguments

HELP = "score every clip in folders (or every action in .blend files): one JSON report and a short table"


def add_arguments(parser) -> None:
    parser.add_argument("inputs", nargs="+", metavar="INPUT", help="folders, clips or .blend files")
    add_method_arguments(parser)
    parser.add_argument("--report", default=None, metavar="FILE", help="write the JSON report here")
    parser.add_argument("--json", action="store_true", help="print the JSON report on stdout instead of the table")
    parser.add_argument("--originals", default=None, metavar="DIR",
                        help="folder of the clips the inputs were edited from, under the same names (or the same "
                             "paths): judge each edit by what it changed against its original, which catches "
                             "subtler edits; an edit then passes when it is no worse than its original")


def _blend_items():
    """The .blend reader, only when the bpy module is there (a plain Python without Blender refuses .blend)."""
    try:
        import bpy  # noqa: F401
    except ImportError:
        return None
    from ..blender.cli_command import blend_items

    return blend_items


def run(args) -> int:
    from .. import validation

    needs_blend = any(str(p).lower().endswith(".blend") for p in args.inputs)
    return validation.run(args.inputs, method_name=args.method, models_dir=args.models, asf=args.asf,
                          frame_rate=args.frame_rate,
                          false_alarms=args.false_alarms, originals=args.originals,
                          report_path=args.report, as_json=args.json,
                          blend_items=_blend_items() if needs_blend else None)
