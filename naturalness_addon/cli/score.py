"""`python -m naturalness_addon score [--method M] [--models DIR] [--asf FILE] [--frame-rate HZ] [--json] CLIP...`

Exit status: 0 when every clip is natural, 1 when any is not, 2 when any clip (or the method) could not be
scored (each error on stderr; the other clips are still scored and reported).
"""
from __future__ import annotations

from . import add_method_arguments, method_or_error

HELP = "score clips (.amc, .amc.gz, .amc.xz) for naturalness: which bones and which frames look wrong"


def add_arguments(parser) -> None:
    parser.add_argument("clips", nargs="+", metavar="CLIP", help="AMC clips; the ASF beside each (NN.asf for NN_TT.amc)")
    add_method_arguments(parser)
    parser.add_argument("--json", action="store_true", help="one JSON object per clip per line")


def _table_line(result) -> str:
    verdict = "natural" if result.natural else "UNNATURAL"
    bones = ", ".join(b["bone"] for b in result.flagged_bones[:6]) or "-"
    frames = result.frames_text()
    notes = "".join(f" (note: {n})" for n in result.notes)
    at = "" if result.false_alarms is None else f" at {result.false_alarms:.0%} false alarms"
    return (f"{result.clip}: {verdict} score {result.score:.2f} (threshold {result.threshold:.2f}{at}); bones: {bones}; "
            f"frames: {frames}{notes}")


def run(args) -> int:
    import json
    import sys

    from ..core.errors import NaturalnessError
    from ..scoring import score_file

    method = method_or_error(args)
    if method is None:
        return 2
    status = 0
    for clip in args.clips:
        try:
            result = score_file(method, clip, args.asf, frame_rate=args.frame_rate)
        except (NaturalnessError, OSError) as exc:
            message = str(exc) if str(clip) in str(exc) else f"{clip}: {exc}"
            print(f"error: {message}", file=sys.stderr)
            status = 2
            continue
        if args.json:
            print(json.dumps(result.to_json()), flush=True)
        else:
            print(_table_line(result), flush=True)
        if not result.natural and status == 0:
            status = 1
    return status
