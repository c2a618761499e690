"""The README demo: a walk and a broken copy, scored by the shipped models, rendered headless.

Needs nothing outside the repository: the subject and the walk are made by ``naturalness_addon.synth``.
Writes into ``--out``: the ASF and both AMC clips, ``report.json`` (the scoring CLI's JSON per clip plus
the ground truth of what was broken), ``demo.png`` (the broken clip at its worst flagged frame, offending
bones red to yellow, beside the natural one) and ``demo.blend``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

HELP = "make a walk and a broken copy, score both, colour and render the offending bones"


def add_arguments(parser):
    parser.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    parser.add_argument("--method", default="ens-hmm",
                        help="scoring method (default: ens-hmm, pose-only: the demo's walk is procedural, and the "
                             "dynamics members of the default scoring method rightly flag procedural motion as too "
                             "smooth to be captured)")
    parser.add_argument("--models", default=None, help="folder of trained models (default: the shipped models/)")
    parser.add_argument("--engine", default="workbench", choices=("workbench", "eevee", "cycles"),
                        help="render engine (default: workbench; eevee compiles shaders for ~30 s on first use)")
    parser.add_argument("--no-render", action="store_true", help="score only; skip Blender")


def run(args) -> int:
    from .. import scoring, synth
    from ..core.amc import write_amc
    from ..core.asf import write_asf
    from ..core.errors import NaturalnessError
    from ..core.fileio import atomic_write_text

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    skeleton = synth.demo_skeleton()
    natural = synth.walk(skeleton, seconds=8.0)
    broken, truth = synth.break_motion(natural, start=420, end=600)
    asf = out / "demo.asf"
    clips = {"natural": out / "demo_walk.amc", "broken": out / "demo_walk_broken.amc"}
    write_asf(asf, skeleton)
    write_amc(clips["natural"], natural)
    write_amc(clips["broken"], broken)
    try:
        method = scoring.load_method(args.method, args.models)
        results = {k: scoring.score_file(method, path, asf) for k, path in clips.items()}
    except NaturalnessError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    report = {"method": args.method, "ground_truth": {"clip": str(clips["broken"]), **truth},
              "clips": [results[k].to_json() for k in ("natural", "broken")]}
    atomic_write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    for key in ("natural", "broken"):
        r = results[key]
        bones = ", ".join(b["bone"] for b in r.flagged_bones[:5]) or "-"
        frames = r.frames_text(4)
        print(f"{clips[key].name:24s} score {r.score:8.2f} (threshold {r.threshold:.2f}) "
              f"{'natural' if r.natural else 'UNNATURAL':9s} bones: {bones}; frames: {frames}")
    print(f"truth: {truth['bones']} broken in frames {truth['frames'][0]}-{truth['frames'][1]}")
    if not args.no_render:
        from ..blender import demo_render

        png = demo_render.render_demo(asf, clips, results, out, engine=args.engine)
        print(f"rendered {png}")
    print(f"report: {out / 'report.json'}")
    return 0
