"""`python -m naturalness_addon score [--method M] [--models DIR] [--asf FILE] [--frame-rate HZ] [--json]
[--against ORIGINAL] CLIP...`

Exit status: 0 when every clip is natural, 1 when any is not, 2 when any clip (or the method) could not be
scored (each error on stderr; the other clips are still scored and reported). With ``--against``, each clip
is an edit judged against ORIGINAL, the clip it was made from (``compare``): 0 when none is worse than it,
1 when any is.
"""
from __future__ import annotations

from . import add_method_arguments, clip_error, method_or_error

HELP = "score clips (.amc, .amc.gz, .amc.xz) for naturalness: which bones and which frames look wrong"


def add_arguments(parser) -> None:
    parser.add_argument("clips", nargs="+", metavar="CLIP", help="AMC clips; the ASF beside each (NN.asf for NN_TT.amc)")
    add_method_arguments(parser)
    parser.add_argument("--json", action="store_true", help="one JSON object per clip per line")
    parser.add_argument("--against", default=None, metavar="ORIGINAL",
                        help="the clip the CLIPs were edited from: judge each edit by what it changed (did a member "
                             "score fall further than natural variation does?), which catches subtler edits than "
                             "scoring the edit alone (the exit status then says whether any edit is worse)")


def _table_line(result, comparison=None) -> str:
    verdict = "natural" if result.natural else "UNNATURAL"
    bones = ", ".join(b["bone"] for b in result.flagged_bones[:6]) or "-"
    frames = result.frames_text()
    notes = "".join(f" (note: {n})" for n in list(result.notes) + list(comparison.notes if comparison else []))
    at = "" if result.false_alarms is None else f" at {result.false_alarms:.0%} false alarms"
    against = "" if comparison is None else f"; {comparison.text()}"
    return (f"{result.clip}: {verdict} score {result.score:.2f} (threshold {result.threshold:.2f}{at}); bones: {bones}; "
            f"frames: {frames}{against}{notes}")


def run(args) -> int:
    import json
    import sys

    from ..compare import judge
    from ..core.errors import NaturalnessError
    from ..scoring import read_clip, score_motion

    method = method_or_error(args)
    if method is None:
        return 2
    original = None
    if args.against:
        try:
            original_skeleton, original_motion = read_clip(args.against, args.asf, frame_rate=args.frame_rate)
            original = score_motion(method, original_skeleton, original_motion, clip=str(args.against))
        except (NaturalnessError, OSError) as exc:
            print(f"error: the original: {clip_error(args.against, exc)}", file=sys.stderr)
            return 2
    status = 0
    for clip in args.clips:
        try:
            skeleton, motion = read_clip(clip, args.asf, frame_rate=args.frame_rate)
            result = score_motion(method, skeleton, motion, clip=str(clip))
        except (NaturalnessError, OSError) as exc:
            print(f"error: {clip_error(clip, exc)}", file=sys.stderr)
            status = 2
            continue
        comparison = None if original is None else judge(
            result, skeleton, motion, original, original_motion,
            lambda stretch: score_motion(method, original_skeleton, stretch, clip=str(args.against)))
        if args.json:
            out = result.to_json()
            if comparison is not None:
                out["against"] = comparison.to_json()
            print(json.dumps(out), flush=True)
        else:
            print(_table_line(result, comparison), flush=True)
        failed = comparison.worse if comparison is not None else not result.natural
        if failed and status == 0:
            status = 1
    return status
