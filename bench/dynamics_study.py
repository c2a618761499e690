"""Dynamics study: the hybrid method's AUC on a validation suite and on the test suite, for variants of the
dynamics members' parameters, each refitted on the training subjects and composed with the shipped ens-slds.

    python -m bench dynamics_study [--variants low=2,5,10,20 tail=98,99.5 contact=0.03,0.05]

Design decisions are taken on the VALIDATION suite (the accuracy suite's generators applied to the
validation subjects 29 and 61, generated into ``--val-suite`` if missing) and only reported on the test
suite (the default accuracy suite of the test subjects, ``--test-suite``). The score rule's statistics
are fitted on natural 6 s clips of the validation subjects, as in training. The shipped configuration
(``features.dynamics``: LOW_PERCENTILE 10, TAIL_PERCENTILE 99.5, CONTACT_HEIGHT_M 0.05) is the first row.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_TEST_SUITE = Path("/tmp/acc_suite")
DEFAULT_VAL_SUITE = Path("/tmp/acc_val_suite")
PARAMETERS = {"low": "LOW_PERCENTILE", "tail": "TAIL_PERCENTILE", "contact": "CONTACT_HEIGHT_M"}


def _features(manifest, folder, reference):
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf
    from naturalness_addon.features import quaternion_features as qf

    out, skeletons = [], {}
    for entry in manifest["clips"]:
        asf = folder / entry["asf"]
        if asf not in skeletons:
            skeletons[asf] = parse_asf(asf)
        motion = parse_amc(folder / entry["file"], skeletons[asf])
        out.append((bool(entry["natural"]), qf.clip_features(skeletons[asf], motion, reference)))
    return out


def _auc(method, items) -> float:
    from naturalness_addon.ensemble import roc_auc

    scores = np.array([method.combine(method.raw_scores(f))[0].min() for _, f in items])
    natural = np.array([n for n, _ in items])
    return roc_auc(scores[natural], scores[~natural])


def main(argv) -> int:
    from naturalness_addon import scoring, training
    from naturalness_addon.evaluation import suite as suite_mod
    from naturalness_addon.features import dynamics
    from naturalness_addon.features import quaternion_features as qf

    p = argparse.ArgumentParser(prog="python -m bench dynamics_study", description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, default=(REPO / ".." / "shared" / "data" / "cmu").resolve())
    p.add_argument("--test-suite", type=Path, default=DEFAULT_TEST_SUITE)
    p.add_argument("--val-suite", type=Path, default=DEFAULT_VAL_SUITE)
    p.add_argument("--variants", nargs="*", default=["low=5,20"],
                   help="NAME=V1,V2 with NAME among " + ", ".join(PARAMETERS) + " (each value one row)")
    args = p.parse_args(argv)
    started = time.time()
    slds = scoring.load_method("ens-slds")
    split = slds.info["split"]
    for folder, subjects in ((args.test_suite, None), (args.val_suite, tuple(split["validation"]))):
        if not (folder / "manifest.json").is_file():
            print(f"generating the accuracy suite in {folder} ...", file=sys.stderr, flush=True)
            suite_mod.generate_suite(args.data, folder, suite_mod.SuiteConfig(subjects=subjects))
    suites = {name: _features(suite_mod.load_manifest(folder), folder, slds.reference)
              for name, folder in (("validation", args.val_suite), ("test", args.test_suite))}
    clips = training.discover(args.data / "subjects")
    train = [qf.clip_features(c.skeleton, c.motion, slds.reference)
             for c in training.load_clips([c for c in clips if c.subject in split["train"]])]
    calibration = [qf.clip_features(c.skeleton, m, slds.reference)
                   for c in training.load_clips([c for c in clips if c.subject in split["validation"]])
                   for _, m in training.excerpts(c.motion, 6.0)]
    rows = [("shipped", {})]
    for spec in args.variants:
        name, _, values = spec.partition("=")
        if name not in PARAMETERS or not values:
            raise SystemExit(f"expected NAME=V1,V2 with NAME among {', '.join(PARAMETERS)}, found {spec!r}")
        rows += [(f"{name}={v}", {PARAMETERS[name]: float(v)}) for v in values.split(",")]
    shipped = {k: getattr(dynamics, k) for k in PARAMETERS.values()}
    print(f"hybrid = shipped ens-slds + dynamics refitted on {len(train)} training clips; AUC (higher is better)")
    print(f"{'variant':24s} {'validation suite':>17s} {'test suite':>11s}")
    try:
        for label, change in rows:
            for k, v in {**shipped, **change}.items():
                setattr(dynamics, k, v)
            dyn = training.fit_method("dynamics", train, slds.reference, jobs=1)
            method = training.compose("hybrid", [slds, dyn])
            method.set_selfref_statistics([method.raw_scores(f) for f in calibration])
            method.combination = "val-z"
            print(f"{label:24s} {_auc(method, suites['validation']):17.3f} {_auc(method, suites['test']):11.3f}",
                  flush=True)
    finally:
        for k, v in shipped.items():
            setattr(dynamics, k, v)
    print(f"({time.time() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
