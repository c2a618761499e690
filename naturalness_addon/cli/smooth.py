"""`python -m naturalness_addon smooth --out DIR [--method M] [--models DIR] [--asf FILE] [--frame-rate HZ] CLIP...`

Each clip is scored; the jumps its score finds (pops, flipped keys, capture glitches: the ranges that rest
on ``evidence.JUMP``) are bridged (``key_repair.smoothed_motion``, half a 30 Hz row either side:
``key_repair.repair_margin``) and the clip is written to DIR under its
own name, then scored again. A clip without jumps is not written. Inputs are never overwritten.
Exit status: 0 when every clip is natural (smoothed, or without jumps to smooth), 1 when any is not, 2 when
any clip could not be read, scored or written (each error on stderr; the other clips are still done).
"""
from __future__ import annotations

from pathlib import Path

from . import add_method_arguments, clip_error, method_or_error

HELP = "bridge the jumps a clip's score finds (pops, flipped keys, capture glitches) and write it to a folder"


def add_arguments(parser) -> None:
    parser.add_argument("clips", nargs="+", metavar="CLIP", help="AMC clips; the ASF beside each (NN.asf for NN_TT.amc)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the smoothed clips")
    add_method_arguments(parser)


def _out_path(clip: Path, out: Path) -> Path:
    from ..core.fileio import without_compression

    name = without_compression(clip.name)
    return out / (name if name.lower().endswith(".amc") else name + ".amc")


def run(args) -> int:
    import sys

    from ..core.amc import parse_amc, write_amc
    from ..core.asf import parse_asf
    from ..core.errors import NaturalnessError
    from ..evidence import JUMP
    from ..key_repair import repair_margin, smoothed_motion
    from ..scoring import find_asf, score_motion

    method = method_or_error(args)
    if method is None:
        return 2
    status = 0
    for clip in map(Path, args.clips):
        try:
            target = _out_path(clip, args.out)
            if target.resolve() == clip.resolve():
                raise NaturalnessError(f"expected --out to be another folder than the clip's own, found {args.out} "
                                       f"(the input would be overwritten)")
            skeleton = parse_asf(Path(args.asf) if args.asf else find_asf(clip))
            motion = parse_amc(clip, skeleton, frame_rate=args.frame_rate)
            before = score_motion(method, skeleton, motion, clip=str(clip))
            jumps = [(w["bones"][0], w["start"], w["end"]) for w in before.windows if w.get("member") == JUMP]
            if not jumps:
                print(f"{clip}: no jumps to smooth ({'natural' if before.natural else 'UNNATURAL'} score "
                      f"{before.score:.2f}); not written", flush=True)
                status = max(status, 0 if before.natural else 1)
                continue
            smoothed = smoothed_motion(motion, jumps, repair_margin(motion.frame_rate))
            args.out.mkdir(parents=True, exist_ok=True)
            write_amc(target, smoothed)
            after = score_motion(method, skeleton, smoothed, clip=str(target))
        except (NaturalnessError, OSError) as exc:
            print(f"error: {clip_error(clip, exc)}", file=sys.stderr)
            status = 2
            continue
        where = ", ".join(f"{bone} {a}-{b}" for bone, a, b in jumps)
        print(f"{clip}: {len(jumps)} jump(s) bridged ({where}) -> {target}: "
              f"{'natural' if after.natural else 'UNNATURAL'} score {after.score:.2f} (was {before.score:.2f}, "
              f"threshold {after.threshold:.2f})", flush=True)
        if not after.natural and status == 0:
            status = 1
    return status
