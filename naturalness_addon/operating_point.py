"""Thresholds at a chosen share of false alarms, from the validation scores a method file records.

A method's shipped thresholds sit at the equal error rate on its validation subjects' excerpts against
simple corruptions (thesis §3.3), which are easier than the accuracy suite's defects: the hybrid's fail
4.5% of the natural validation excerpts and 3.8% of the test suite's natural clips, and catch 55% of its
defects (docs/accuracy-notes.md, session 15). A batch check in a pipeline, which stops a build for every
clip it fails, may want fewer natural clips failed still; an animator looking for anything worth a second
look, more defects caught. ``at_false_alarms(method, 0.05)`` is the same method with both thresholds moved: the clip threshold
where 5% of the natural validation clips score lower, the window threshold where 5% of their 2 s windows
do (fewer flagged ranges on natural motion too). What it costs is said with it: the share of the
validation defects still caught (``caught``). The comparison of an edit with its original moves with it:
its threshold (``drop_threshold``) goes to where that share of the validation suite's harmless edits (invisible
noise, good transitions) are called worse than their sources, from the drops a file records (`train
--comparison-only`). Pure NumPy, no bpy.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .core.errors import NaturalnessError

#: The quantiles of the natural validation windows' scores a method file records (thousands of windows).
WINDOW_QUANTILES = np.linspace(0.0, 1.0, 1001)
#: The shares the Blender panel offers: None is the method file's own thresholds (its validation's equal
#: error rate, where about 5% of the natural validation clips fail).
PRESETS = {"DEFAULT": None, "FEW": 0.01, "MORE": 0.2}


class OperatingPointError(NaturalnessError, ValueError):
    """A share of false alarms out of range, or a method file without the scores to choose one."""


def recorded(natural, defects, natural_windows) -> dict:
    """What ``at_false_alarms`` needs, for a method file's header: the validation clips' scores, natural and
    defective, sorted, and the natural windows' scores at every ``WINDOW_QUANTILES`` quantile."""
    windows = np.asarray(natural_windows, dtype=np.float64).ravel()
    return {"natural_clip_scores": sorted(map(float, natural)), "defect_clip_scores": sorted(map(float, defects)),
            "natural_window_quantiles": np.quantile(windows, WINDOW_QUANTILES).tolist() if windows.size else []}


def _recorded(method) -> dict:
    """The validation scores ``method``'s file records ({} for a file without them)."""
    return (method.info.get("validation") or {}).get("operating") or {}


def _scores(method) -> dict:
    scores = _recorded(method)
    if len(scores.get("natural_clip_scores", ())) < 2 or not scores.get("natural_window_quantiles"):
        raise OperatingPointError(
            f"expected method {method.name}'s file to record the validation scores behind its thresholds, found "
            f"none (a file trained before they were recorded: `python -m naturalness_addon train --thresholds-only "
            f"--methods {method.name} --out DIR` records them)")
    return scores


def clip_threshold(natural_scores, share: float) -> float:
    """The threshold below which ``share`` of ``natural_scores`` lie (rounded to whole clips), halfway between
    two of them so that it does not sit on a validation clip."""
    s = np.sort(np.asarray(natural_scores, dtype=np.float64))
    k = int(round(share * s.size))
    if k == 0:
        return float(s[0] - (s[1] - s[0]) / 2.0)
    return float((s[k - 1] + s[k]) / 2.0) if k < s.size else float(s[-1] + 1.0)


def at_false_alarms(method, share: float | None):
    """``method`` (an ``ensemble.Method``) with its thresholds at ``share`` of false alarms on its validation
    subjects (0 < share < 0.5, e.g. 0.05), or itself for None; the copy's ``false_alarms`` says which."""
    if share is None:
        return method
    if not (isinstance(share, (int, float)) and 0.0 < float(share) < 0.5):
        raise OperatingPointError(f"expected a share of natural clips to fail between 0 and 0.5 (0.05 for 5%), "
                                  f"found {share!r}")
    scores = _scores(method)
    share = float(share)
    threshold = clip_threshold(scores["natural_clip_scores"], share)
    window_threshold = float(np.interp(share, WINDOW_QUANTILES, scores["natural_window_quantiles"]))
    return dataclasses.replace(method, threshold=threshold, window_threshold=window_threshold, false_alarms=share)


def caught(method) -> float | None:
    """The share of ``method``'s validation defects its clip threshold fails (None without recorded scores)."""
    defects = _recorded(method).get("defect_clip_scores")
    if not defects:
        return None
    return float(np.mean(np.asarray(defects, dtype=np.float64) < method.threshold))


def natural_failed(method) -> float | None:
    """The share of ``method``'s natural validation clips its clip threshold fails (None without scores)."""
    natural = _recorded(method).get("natural_clip_scores")
    if not natural:
        return None
    return float(np.mean(np.asarray(natural, dtype=np.float64) < method.threshold))


# ------------------------------------------------------------------------ the comparison with an original
def recorded_comparison(harmless, defects, suite: dict) -> dict:
    """What ``drop_threshold`` needs, for a method file's header: the comparison's statistic (``compare``: the
    lowest change of a member's score, edit less original) of the validation subjects' accuracy suite, for
    its harmless edits (invisible noise, good transitions) and its defects, each against its own source
    clip, sorted; their equal error threshold; and which suite (``suite``: subjects, seed, counts)."""
    from .ensemble import equal_error_threshold

    threshold, accuracy = equal_error_threshold(harmless, defects)
    return {"harmless_drops": sorted(map(float, harmless)), "defect_drops": sorted(map(float, defects)),
            "threshold": threshold, "eer_accuracy": accuracy, "suite": dict(suite)}


def _comparison(method) -> dict:
    return (method.info.get("validation") or {}).get("comparison") or {}


def drop_threshold(method) -> float | None:
    """The comparison's threshold for results of ``method``: the equal error rate its file records, or, for
    a method at a share of false alarms (``at_false_alarms``), the drop below which that share of the
    harmless edits fall (rounded to whole edits). None for a file that records no comparison."""
    recorded = _comparison(method)
    if not recorded.get("harmless_drops"):
        return None
    if method.false_alarms is None:
        return float(recorded["threshold"])
    return clip_threshold(recorded["harmless_drops"], method.false_alarms)


def comparison_caught(method) -> float | None:
    """The share of the validation suite's defects the comparison calls worse than their sources at
    ``method``'s threshold (None for a file that records no comparison)."""
    threshold = drop_threshold(method)
    if threshold is None:
        return None
    return float(np.mean(np.asarray(_comparison(method)["defect_drops"], dtype=np.float64) < threshold))
