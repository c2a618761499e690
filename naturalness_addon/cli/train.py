"""`python -m naturalness_addon train [--data DIR] [--methods M ...] [--out DIR] [--jobs N] [--quick]`

Trains on natural ASF/AMC clips (default: the shared CMU corpus), split by subject with a fixed seed;
writes one model file per method and a progress bar on stderr.
"""
from __future__ import annotations

HELP = "train the naturalness methods on a folder of natural ASF/AMC clips"


def add_arguments(parser) -> None:
    from pathlib import Path

    here = Path(__file__).resolve().parents[2]
    parser.add_argument("--data", default=str(here.parent / "shared" / "data" / "cmu"), metavar="DIR",
                        help="folder of ASF/AMC clips (searched recursively; default ../shared/data/cmu)")
    parser.add_argument("--methods", nargs="+", default=["naive_bayes", "mog", "ens-mog", "hmm", "ens-hmm", "slds",
                                                         "ens-slds", "dynamics", "hybrid", "dynamics120", "hybrid120"],
                        help="methods to train (default: all eleven: the thesis's seven, dynamics and hybrid, and "
                             "their capture-rate variants dynamics120 and hybrid120)")
    parser.add_argument("--out", default=str(here / "models"), metavar="DIR", help="where model files go (default models/)")
    parser.add_argument("--jobs", type=int, default=-1, help="parallel fits (default: all cores)")
    parser.add_argument("--profile", default=None, choices=["thesis", "default", "quick"],
                        help="model sizes: thesis (§3.2), default (reduced to fit this machine), quick (tests)")
    parser.add_argument("--quick", action="store_true", help="tiny models on 2 clips per subject (a smoke test)")
    parser.add_argument("--seed", type=int, default=None, help="split and model seed (default 20061)")
    parser.add_argument("--model-card", action="store_true", help="rewrite MODEL_CARD.md in --out afterwards")
    parser.add_argument("--thresholds-only", action="store_true",
                        help="do not fit: recompute the thresholds of the method files already in --out")
    parser.add_argument("--comparison-only", action="store_true",
                        help="do not fit: record the comparison's threshold (score --against) in the method files "
                             "already in --out, on three accuracy suites of their validation subjects")
    parser.add_argument("--suite", nargs="+", default=None, metavar="DIR",
                        help="with --comparison-only: suites of the validation subjects already built (bench "
                             "accuracy --subjects ... --seed N --out) to record it on, instead of building three")


def run(args) -> int:
    import sys

    from ..core.errors import NaturalnessError
    from .. import training

    profile = args.profile or ("quick" if args.quick else "default")
    if args.suite and not args.comparison_only:
        print(f"error: expected --suite with --comparison-only (the suites it records the comparison on), found it "
              f"without: {' '.join(args.suite)}", file=sys.stderr)
        return 2
    if args.comparison_only and args.thresholds_only:
        print("error: expected one of --thresholds-only and --comparison-only, found both (run them one after the "
              "other; --thresholds-only records the comparison again where a file had one)", file=sys.stderr)
        return 2
    try:
        if args.thresholds_only:
            training.rethreshold(args.out, args.data, args.methods, seed=args.seed)
        elif args.comparison_only:
            from ..comparison_calibration import SUITE_SEEDS, calibrate_comparison

            # given suites stand for the seeds: none is built beside them
            calibrate_comparison(args.out, args.data, args.methods, suite_dirs=args.suite or (),
                                 seeds=() if args.suite else SUITE_SEEDS)
        else:
            training.train(args.data, args.methods, args.out, jobs=args.jobs, profile=profile,
                           seed=training.DEFAULT_SEED if args.seed is None else args.seed,
                           max_clips_per_subject=2 if args.quick else None)
        if args.model_card:
            training.write_model_card(args.out)
    except NaturalnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
