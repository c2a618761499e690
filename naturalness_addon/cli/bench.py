"""`python -m naturalness_addon bench accuracy`: generate the unnatural-motion suite and report accuracy.

    python -m naturalness_addon bench accuracy [--quick] [--out DIR] [--methods M ...] [--seed N]

Generates the suite from the held-out subjects (one seeded command), writes its clips as AMC with a
manifest.json into OUT/suite (the clips are derived from CMU data: OUT must lie outside the repository),
scores every clip with every trained method, and writes OUT/report.md, OUT/report.json and PNG figures.
``--quick`` is the short form for CI (a few short clips, the cheapest methods).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from . import false_alarm_share, positive_rate

HELP = "benchmarks: `bench accuracy` builds the unnatural-motion suite and reports Table 3.1 measured"
DEFAULT_DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "cmu"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    p = sub.add_parser("accuracy", help="accuracy on a generated suite of natural and unnatural clips (issue 4)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="a short suite and the cheapest methods (for CI)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: <temp>/naturalness-accuracy[-quick]); must be outside the repository")
    p.add_argument("--methods", nargs="+", default=None,
                   help="methods to score with (default: every trained one; --quick: the cheapest trained ones)")
    p.add_argument("--seed", type=int, default=None, help="the suite's seed (default 2006)")
    p.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the CMU corpus folder (default ../shared/data/cmu)")
    p.add_argument("--models-dir", type=Path, default=None, help="folder of trained method files (default: models/)")
    p.add_argument("--subjects", nargs="+", default=None,
                   help="held-out subjects (default: the test split recorded in the model files)")
    p.add_argument("--clips", type=int, default=None, help="natural clips to cut (default 60, quick 6)")
    p.add_argument("--per-kind", type=int, default=None, help="defective clips per kind and severity (default 4, quick 1)")
    p.add_argument("--clip-seconds", type=float, default=None, help="length of each clip (default 6, quick 4.5)")
    p.add_argument("--suite", type=Path, default=None,
                   help="score an existing suite (a folder with manifest.json) instead of generating one")
    p.add_argument("--no-windows", action="store_true",
                   help="do not report the windowed variant of each method (clip score = worst 2 s window, §3.4)")
    p.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples for the AUC interval (0: none)")
    p.add_argument("--frame-rate", type=positive_rate, default=None, metavar="HZ",
                   help="score every clip brought to this rate first (24: as in a 24 fps Blender scene; default: the "
                        "clips' 120 Hz)")
    p.add_argument("--false-alarms", type=false_alarm_share, default=None, metavar="PCT",
                   help="score at thresholds that fail PCT%% of each method's natural validation clips (the verdicts "
                        "and flagged ranges a user of --false-alarms gets; the AUC does not depend on it)")


def _repository_root() -> Path:
    return Path(__file__).resolve().parents[2]


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def _progress(done: int, total: int, label: str = "") -> None:
    if sys.stderr.isatty() or done == total:
        end = "\n" if done == total else "\r"
        print(f"  {label}: {done}/{total}", end=end, file=sys.stderr, flush=True)


def run(args) -> int:
    if getattr(args, "benchmark", None) != "accuracy":
        print("usage: python -m naturalness_addon bench accuracy [--quick] [--out DIR] [--methods M ...]", file=sys.stderr)
        return 2
    import datetime
    import time

    from ..core.errors import NaturalnessError
    from ..evaluation import benchmark, report, suite

    started = time.time()
    out = args.out or Path(tempfile.gettempdir()) / ("naturalness-accuracy-quick" if args.quick else "naturalness-accuracy")
    if _inside(out, _repository_root()):
        print(f"error: expected an output folder outside the repository ({_repository_root()}): the suite's clips "
              f"are derived from CMU data, found {out}", file=sys.stderr)
        return 2
    try:
        available = benchmark.available_methods(args.models_dir)
        if args.methods:
            unknown = [m for m in args.methods if m not in benchmark.METHOD_ORDER]
            missing = [m for m in args.methods if m in benchmark.METHOD_ORDER and m not in available]
            if unknown or missing:
                raise NaturalnessError(
                    f"expected methods among {', '.join(benchmark.METHOD_ORDER)} with a trained file "
                    f"(trained: {', '.join(available) or 'none'}), found "
                    + ", ".join([f"{m} (unknown)" for m in unknown] + [f"{m} (not trained)" for m in missing]))
            methods = list(args.methods)
        elif args.quick:
            methods = [m for m in benchmark.QUICK_METHODS if m in available] or available[:1]
        else:
            methods = available
        if not methods:
            raise NaturalnessError("expected trained method files to benchmark, found none (train them with "
                                   "`python -m naturalness_addon train`, or pass --models-dir)")
        scorers = benchmark.method_scorers(methods, args.models_dir, false_alarms=args.false_alarms)  # before any suite
        overrides = {k: v for k, v in (("seed", args.seed), ("n_sources", args.clips),
                                       ("per_kind_severity", args.per_kind), ("clip_seconds", args.clip_seconds),
                                       ("subjects", tuple(args.subjects) if args.subjects else None))
                     if v is not None}
        config = suite.SuiteConfig.quick(**overrides) if args.quick else suite.SuiteConfig(**overrides)
        if args.suite:
            manifest = suite.load_manifest(args.suite)
            print(f"scoring the existing suite {args.suite}", file=sys.stderr)
        else:
            print(f"generating the suite into {out / 'suite'} ...", file=sys.stderr)
            suite.generate_suite(args.data, out / "suite", config, models_dir=args.models_dir, progress=_progress)
            manifest = suite.load_manifest(out / "suite")
            refused = [x for x in manifest["skipped"] if x.get("source") is not None]
            print(f"  {len(manifest['clips'])} clips written ({len(refused)} clips could not take a defect, "
                  f"see the manifest's 'skipped')", file=sys.stderr)
        print(f"scoring {len(manifest['clips'])} clips with {', '.join(methods)} ...", file=sys.stderr)
        results = benchmark.score_suite(manifest, {m: s for m, (s, _) in scorers.items()}, progress=_progress,
                                        frame_rate=args.frame_rate)
        if not args.no_windows:
            results = benchmark.with_window_variants(results)
        infos = {m: i for m, (_, i) in scorers.items()}
        infos.update({m: infos[m.split("@")[0]] for m in results if "@" in m})
        summary = benchmark.summarise(manifest, results, infos=infos,
                                      bootstrap=args.bootstrap, seed=manifest["config"]["seed"])
        command = "python -m naturalness_addon bench accuracy" + "".join(f" {a}" for a in sys.argv[3:]) \
            if sys.argv[1:3] == ["bench", "accuracy"] else "python -m naturalness_addon bench accuracy"
        meta = {"command": command, "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                "seconds": time.time() - started, "methods": methods, "false_alarms": args.false_alarms,
                "models_dir": str(args.models_dir) if args.models_dir else None}
        paths = report.write_report(out, manifest, results, summary, meta)
    except NaturalnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for m, s in summary.items():
        if "error" in s:
            print(f"{m:20s} not scored: {s['error']}")
        else:
            loc = s["localisation"]
            print(f"{m:20s} AUC {s['auc']:.3f}  EER {100 * s['eer']:.1f}%  bone hit {report._pct(loc['bone_hit_rate'])}"
                  f"  window IoU {report._num(loc['window_iou'])}  ({s['n_scored']} clips, {s['n_errors']} errors)")
    print(f"report: {paths['markdown']}  ({time.time() - started:.0f} s)")
    return 0
