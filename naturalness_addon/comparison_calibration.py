"""The comparison's threshold recorded in a method file (`train --comparison-only`; `train` for hybrid and
hybrid120; `train --thresholds-only` again where a file had one).

``compare`` calls an edit worse than its original where a member's score fell by more than a threshold.
That threshold belongs to the method's members and their normalisation, so it is measured per file, as the
clip thresholds are: on accuracy suites of the file's own validation subjects (``evaluation.suite``, three
seeds, ``SUITE_SEEDS``), each altered clip compared with its natural source. The drops of the harmless edits
(invisible noise, good transitions) and of the defects, and their equal error threshold, go into the file's
header (``operating_point.recorded_comparison``); ``operating_point.drop_threshold`` reads them, at the file's
operating point or a share of false alarms. No model is refitted. Pure Python and NumPy, no bpy.
"""
from __future__ import annotations

import dataclasses
import sys
import tempfile
from collections import Counter
from pathlib import Path

from . import operating_point
from .core.errors import NaturalnessError
from .evaluation import benchmark
from .evaluation import suite as suite_mod
from .scoring import score_motion
from .training import method_file

#: Methods whose files ``train`` gives the comparison's threshold: the default and its capture-rate variant;
#: any other with `train --comparison-only`.
COMPARISON_METHODS = ("hybrid", "hybrid120")
#: The suites' seeds: three draws of the validation subjects' suite (130 harmless edits and 612 defects for
#: subjects 29 and 61), so that a share of false alarms of a few percent is a few edits, not a fraction of one.
SUITE_SEEDS = (suite_mod.DEFAULT_SEED, 2008, 2009)


def record_comparison(models_dir, data_dir, methods, *, config=None, log, progress=None) -> None:
    """``calibrate_comparison`` where the data lets a suite be built; else the log says why (the files are
    complete without it: their comparisons use the shipped hybrid's threshold, and say so)."""
    try:
        calibrate_comparison(models_dir, data_dir, methods, suite_config=config, log=log, progress=progress)
    except NaturalnessError as exc:
        log(f"the comparison's threshold is not recorded ({exc}); comparisons with {', '.join(methods)} use the "
            f"shipped hybrid's")


def calibrate_comparison(models_dir, data_dir, methods, *, suite_config=None, seeds=SUITE_SEEDS, suite_dirs=(),
                         log=None, progress=None) -> dict[str, dict]:
    """Record in trained method files the comparison's threshold (``compare``; ``operating_point.drop_threshold``):
    the accuracy suites of each file's own validation subjects are built (``evaluation.suite``, one per seed of
    ``seeds``, in a temporary folder: their clips derive from the corpus), every clip scored and each altered
    clip compared with its natural source; the drops of the harmless edits (invisible noise, good transitions)
    and of the defects, and their equal error threshold, go into the file's header (rewritten atomically; no
    model is refitted). ``suite_config``: an ``evaluation.suite.SuiteConfig`` (its subjects are the file's,
    its seed each of ``seeds``); ``suite_dirs``: suites already built (`bench accuracy --out`) to use for
    the seeds they hold, which must be of those subjects."""
    log = log or (lambda message: print(message, file=sys.stderr, flush=True))
    base = suite_config or suite_mod.SuiteConfig()
    built_suites = [suite_mod.load_manifest(d) for d in suite_dirs]
    out = {}
    with tempfile.TemporaryDirectory(prefix="naturalness-comparison-") as tmp:
        manifests: dict[tuple[str, ...], list[dict]] = {}
        for name in methods:
            path, method, subjects = method_file(models_dir, name)
            for m in built_suites:
                if tuple(m["subjects"]) != subjects:  # never the test subjects: they would be calibrated on
                    raise NaturalnessError(f"{path}: expected a suite of its validation subjects "
                                           f"{', '.join(subjects)}, found one of {', '.join(m['subjects'])} ({m['_root']})")
            if subjects not in manifests:
                given = {m["config"]["seed"]: m for m in built_suites}
                manifests[subjects] = [given.pop(seed) if seed in given else
                                       _built(data_dir, Path(tmp), dataclasses.replace(base, subjects=subjects, seed=seed),
                                              log, progress)
                                       for seed in (seeds or tuple(given))] + list(given.values())
            compared = []
            for manifest in manifests[subjects]:
                records = benchmark.score_suite(manifest, {name: lambda sk, mo, m=method: score_motion(m, sk, mo)},
                                                progress=progress)[name]
                entries = {c["id"]: c for c in manifest["clips"]}
                compared += [(r["against"]["drop"], entries[r["id"]]) for r in records if r.get("against")]
            harmless = [d for d, c in compared if c["natural"]]
            defects = [d for d, c in compared if not c["natural"]]
            if not harmless or not defects:
                raise NaturalnessError(f"{name}: expected harmless edits and defects compared with their sources, "
                                       f"found {len(harmless)} and {len(defects)}")
            counts = Counter(c["kind"] for _, c in compared if c["natural"])
            suite_info = {"subjects": list(subjects), "seeds": [m["config"]["seed"] for m in manifests[subjects]],
                          "harmless": dict(counts), "defects": len(defects)}
            method.info.setdefault("validation", {})["comparison"] = operating_point.recorded_comparison(
                harmless, defects, suite_info)
            method.save(path)
            out[name] = method.info["validation"]["comparison"]
            log(f"{name}: comparison threshold {out[name]['threshold']:.3f} ({len(defects)} defects against "
                f"{len(harmless)} harmless edits, accuracy {out[name]['eer_accuracy']:.3f})")
    return out


def _built(data_dir, tmp: Path, config, log, progress) -> dict:
    """A suite of ``config`` built under ``tmp``, its manifest loaded."""
    log(f"building the accuracy suite of the validation subjects {', '.join(config.subjects)} (seed {config.seed})")
    folder = tmp / f"suite-{'-'.join(config.subjects)}-{config.seed}"
    suite_mod.generate_suite(data_dir, folder, config, progress=progress)
    return suite_mod.load_manifest(folder)
