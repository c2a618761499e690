"""Classification and localisation metrics of the accuracy benchmark (thesis §3.3, Table 3.1).

Convention throughout: the label is 1 for a natural clip (the positive class) and 0 for an unnatural one,
and a higher score means more natural, so a clip is called natural when ``score >= threshold``.

- :func:`roc_curve` and :func:`roc_auc` match ``sklearn.metrics.roc_curve(drop_intermediate=False)`` and
  ``roc_auc_score`` (ties between a natural and an unnatural clip count one half).
- :func:`equal_error_rate` finds where the false-rejection rate (natural called unnatural) equals the
  false-acceptance rate (unnatural called natural) by linear interpolation between ROC points, and the
  score threshold at that point (interpolated between the two neighbouring thresholds).
- Localisation: :func:`bone_hit`, :func:`bone_recall`, :func:`frames_iou` on sets of bones and on frame
  ranges ``[(first, last), ...]`` (inclusive, the clip's own 1-based frame numbers).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import NaturalnessError


class MetricsError(NaturalnessError, ValueError):
    """Labels or scores that the metrics cannot use as given."""


def _check(labels, scores) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(labels).ravel()
    s = np.asarray(scores, dtype=np.float64).ravel()
    if y.shape != s.shape:
        raise MetricsError(f"expected one label per score, found {y.size} labels and {s.size} scores")
    if not np.all((y == 0) | (y == 1)):
        raise MetricsError(f"expected labels 0 (unnatural) or 1 (natural), found {sorted(set(y.tolist()))[:5]}")
    if np.isnan(s).any():
        raise MetricsError(f"expected scores without NaN, found {int(np.isnan(s).sum())} NaN")
    y = y.astype(np.int64)
    if y.sum() == 0 or y.sum() == y.size:
        raise MetricsError(f"expected both natural and unnatural clips, found {int(y.sum())} natural "
                           f"and {int(y.size - y.sum())} unnatural")
    return y, s


def roc_curve(labels, scores) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(fpr, tpr, thresholds), one point per distinct score plus (0, 0) at threshold +inf.

    ``tpr[i]`` is the share of natural clips with ``score >= thresholds[i]``, ``fpr[i]`` the share of
    unnatural ones; thresholds decrease. Equal to scikit-learn's ``roc_curve(..., drop_intermediate=False)``.
    """
    y, s = _check(labels, scores)
    order = np.argsort(-s, kind="mergesort")
    s_sorted, y_sorted = s[order], y[order]
    last_of_run = np.r_[np.flatnonzero(np.diff(s_sorted)), y.size - 1]
    tps = np.cumsum(y_sorted)[last_of_run]
    fps = (last_of_run + 1) - tps
    tpr = np.r_[0.0, tps / tps[-1]]
    fpr = np.r_[0.0, fps / fps[-1]]
    thresholds = np.r_[np.inf, s_sorted[last_of_run]]
    return fpr, tpr, thresholds


def roc_auc(labels, scores) -> float:
    """Area under the ROC curve (trapezoids; a tie between classes counts one half)."""
    fpr, tpr, _ = roc_curve(labels, scores)
    return float(np.trapz(tpr, fpr))


def bootstrap_auc_interval(labels, scores, *, resamples: int = 1000, level: float = 0.95,
                           seed: int = 0) -> tuple[float, float]:
    """A percentile bootstrap interval of the AUC, resampling natural and unnatural clips separately."""
    y, s = _check(labels, scores)
    pos, neg = s[y == 1], s[y == 0]
    rng = np.random.default_rng(seed)
    values = np.empty(resamples)
    for i in range(resamples):
        p = pos[rng.integers(0, pos.size, pos.size)]
        n = neg[rng.integers(0, neg.size, neg.size)]
        values[i] = _mann_whitney(p, n)
    lo, hi = np.quantile(values, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def _mann_whitney(pos: np.ndarray, neg: np.ndarray) -> float:
    neg_sorted = np.sort(neg)
    below = np.searchsorted(neg_sorted, pos, side="left")
    equal = np.searchsorted(neg_sorted, pos, side="right") - below
    return float((below.sum() + 0.5 * equal.sum()) / (pos.size * neg.size))


@dataclass(frozen=True)
class EqualErrorPoint:
    rate: float  # the equal error rate: false rejections = false acceptances
    threshold: float  # score threshold at that point (score >= threshold: natural)
    fpr: float  # = rate
    tpr: float  # = 1 - rate

    @property
    def accuracy(self) -> float:
        return 1.0 - self.rate


def equal_error_rate(labels, scores) -> EqualErrorPoint:
    """The point on the ROC curve where the false-positive rate equals the false-negative rate.

    Between two ROC points the curve is taken as a straight line (as the trapezoid AUC does), and the
    crossing of ``fpr = 1 - tpr`` is found on it. The threshold is interpolated linearly between the two
    points' thresholds with the same fraction (the first point's +inf is replaced by the highest score
    plus the score range, so a perfect separation still gives a finite threshold).
    """
    fpr, tpr, thr = roc_curve(labels, scores)
    gap = fpr - (1.0 - tpr)  # rises from -1 to +1 along the curve
    k = int(np.flatnonzero(gap >= 0)[0])
    if gap[k] == 0 or k == 0:
        rate = float(fpr[k])
        threshold = _finite_threshold(thr, k)
        return EqualErrorPoint(rate, threshold, rate, 1.0 - rate)
    a = -gap[k - 1] / (gap[k] - gap[k - 1])  # fraction of the way from point k-1 to point k
    rate = float(fpr[k - 1] + a * (fpr[k] - fpr[k - 1]))
    t0, t1 = _finite_threshold(thr, k - 1), _finite_threshold(thr, k)
    return EqualErrorPoint(rate, float(t0 + a * (t1 - t0)), rate, 1.0 - rate)


def _finite_threshold(thr: np.ndarray, k: int) -> float:
    if np.isfinite(thr[k]):
        return float(thr[k])
    finite = thr[np.isfinite(thr)]
    span = float(finite.max() - finite.min()) or 1.0
    return float(finite.max() + span)


def accuracy_at(labels, scores, threshold: float) -> float:
    """Share classified correctly at ``threshold`` (natural: ``score >= threshold``)."""
    y = np.asarray(labels).ravel().astype(bool)
    s = np.asarray(scores, dtype=np.float64).ravel()
    if y.size == 0:
        return float("nan")
    return float(np.mean((s >= threshold) == y))


# ------------------------------------------------------------------------------------------ localisation
def frame_set(ranges) -> set[int]:
    """The frames of inclusive ranges ``[(first, last), ...]`` (windows as dicts with start/end work too)."""
    out: set[int] = set()
    for r in ranges:
        first, last = (r["start"], r["end"]) if isinstance(r, dict) else r
        if last < first:
            raise MetricsError(f"expected a frame range with first <= last, found ({first}, {last})")
        out.update(range(int(first), int(last) + 1))
    return out


def frames_iou(flagged_ranges, true_ranges) -> float:
    """|flagged ∩ true| / |flagged ∪ true| over frames; 0 when nothing is flagged (nothing found)."""
    flagged, true = frame_set(flagged_ranges), frame_set(true_ranges)
    union = flagged | true
    if not union:
        raise MetricsError("expected altered frames to compare the flagged windows with, found none")
    return len(flagged & true) / len(union)


def frames_overlap(flagged_ranges, true_ranges) -> bool:
    """Whether any flagged frame is an altered frame."""
    return bool(frame_set(flagged_ranges) & frame_set(true_ranges))


def bone_hit(flagged_bones, true_bones) -> bool:
    """Whether at least one altered bone is among the flagged bones."""
    return bool(set(_bone_names(flagged_bones)) & set(true_bones))


def bone_recall(flagged_bones, true_bones) -> float:
    """The share of the altered bones that are flagged."""
    true = set(true_bones)
    if not true:
        raise MetricsError("expected at least one altered bone, found none")
    return len(true & set(_bone_names(flagged_bones))) / len(true)


def bone_precision(flagged_bones, true_bones) -> float:
    """The share of flagged bones that were altered (NaN when nothing is flagged)."""
    flagged = set(_bone_names(flagged_bones))
    if not flagged:
        return float("nan")
    return len(flagged & set(true_bones)) / len(flagged)


def _bone_names(bones) -> list[str]:
    return [b["bone"] if isinstance(b, dict) else b for b in bones]
