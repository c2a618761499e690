"""The benchmark's metrics: ROC and AUC against scikit-learn, EER on constructed cases, localisation by hand."""
from __future__ import annotations

import numpy as np
import pytest
from sklearn import metrics as skm

from naturalness_addon.evaluation import metrics as m


def _random_case(seed, n, ties):
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 2, n)
    labels[:2] = [0, 1]
    scores = rng.normal(size=n) + 0.7 * labels
    if ties:
        scores = np.round(scores * 2) / 2  # a handful of distinct values: many ties, across classes too
    return labels, scores


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("ties", [False, True])
def test_roc_curve_and_auc_match_sklearn(seed, ties):
    labels, scores = _random_case(seed, 40 + 30 * seed, ties)
    fpr, tpr, thr = m.roc_curve(labels, scores)
    sk_fpr, sk_tpr, sk_thr = skm.roc_curve(labels, scores, drop_intermediate=False)
    np.testing.assert_allclose(fpr, sk_fpr)
    np.testing.assert_allclose(tpr, sk_tpr)
    np.testing.assert_array_equal(thr[1:], sk_thr[1:])  # sklearn's first threshold varies by version
    assert np.isinf(thr[0])
    assert m.roc_auc(labels, scores) == pytest.approx(skm.roc_auc_score(labels, scores), abs=1e-12)


def test_auc_all_tied_is_one_half():
    labels = np.array([0, 1, 0, 1, 1])
    assert m.roc_auc(labels, np.zeros(5)) == pytest.approx(0.5)
    assert skm.roc_auc_score(labels, np.zeros(5)) == pytest.approx(0.5)


def test_bootstrap_interval_brackets_auc():
    labels, scores = _random_case(3, 200, False)
    auc = m.roc_auc(labels, scores)
    lo, hi = m.bootstrap_auc_interval(labels, scores, resamples=300, seed=1)
    assert lo < auc < hi
    assert hi - lo < 0.3
    assert (lo, hi) == m.bootstrap_auc_interval(labels, scores, resamples=300, seed=1)


def test_eer_perfect_separation():
    labels = [1, 1, 1, 0, 0, 0]
    scores = [5.0, 4.0, 3.0, 2.0, 1.0, 0.0]
    point = m.equal_error_rate(labels, scores)
    assert point.rate == 0.0
    assert point.accuracy == 1.0
    assert 2.0 < point.threshold <= 3.0
    assert m.accuracy_at(labels, scores, point.threshold) == 1.0


def test_eer_interpolates_between_roc_points():
    # positives 3, 1; negatives 2, 0. ROC: (0,0) (0,.5) (.5,.5) (.5,1) (1,1): fpr = 1 - tpr at .5 exactly
    point = m.equal_error_rate([1, 0, 1, 0], [3.0, 2.0, 1.0, 0.0])
    assert point.rate == pytest.approx(0.5)
    # a case where the crossing lies strictly inside a segment: 1 positive below 2 negatives of 4
    labels = [1, 1, 1, 0, 0, 1]
    scores = [6.0, 5.0, 4.0, 3.5, 3.0, 2.0]
    # ROC points: (0,.25) (0,.5) (0,.75) (.5,.75) (1,.75) (1,1); fnr=.25 reached at fpr=.25 on the
    # segment (0,.75)-(.5,.75), halfway: the threshold is halfway between 4.0 and 3.5
    point = m.equal_error_rate(labels, scores)
    assert point.rate == pytest.approx(0.25)
    assert point.threshold == pytest.approx(3.75)


def test_eer_symmetric_overlap_matches_brute_force():
    rng = np.random.default_rng(7)
    pos, neg = rng.normal(1.0, 1.0, 4000), rng.normal(-1.0, 1.0, 4000)
    labels = np.r_[np.ones(4000), np.zeros(4000)]
    point = m.equal_error_rate(labels, np.r_[pos, neg])
    # Two unit Gaussians 2 apart: EER = Phi(-1) = 0.1587, threshold near 0
    assert point.rate == pytest.approx(0.1587, abs=0.01)
    assert abs(point.threshold) < 0.05
    frr = np.mean(pos < point.threshold)
    far = np.mean(neg >= point.threshold)
    assert frr == pytest.approx(point.rate, abs=2e-3) and far == pytest.approx(point.rate, abs=2e-3)


def test_metric_input_errors_are_clear():
    with pytest.raises(m.MetricsError, match="both natural and unnatural"):
        m.roc_curve([1, 1], [0.0, 1.0])
    with pytest.raises(m.MetricsError, match="one label per score"):
        m.roc_curve([1, 0], [0.0])
    with pytest.raises(m.MetricsError, match="NaN"):
        m.roc_curve([1, 0], [0.0, np.nan])


def test_frames_iou_by_hand():
    assert m.frames_iou([(1, 10)], [(6, 15)]) == pytest.approx(5 / 15)
    assert m.frames_iou([{"start": 1, "end": 4}, {"start": 8, "end": 9}], [(3, 8)]) == pytest.approx(3 / 9)
    assert m.frames_iou([], [(3, 8)]) == 0.0
    assert m.frames_iou([(3, 8)], [(3, 8)]) == 1.0
    assert m.frames_overlap([(1, 2)], [(2, 3)]) and not m.frames_overlap([(1, 2)], [(3, 4)])
    with pytest.raises(m.MetricsError):
        m.frames_iou([], [])


def test_bone_hit_recall_precision_by_hand():
    flagged = [{"bone": "rtibia", "score": -5.0}, {"bone": "head", "score": -3.0}]
    assert m.bone_hit(flagged, ["rfemur", "rtibia"])
    assert not m.bone_hit(flagged, ["lfemur"])
    assert m.bone_recall(flagged, ["rfemur", "rtibia"]) == 0.5
    assert m.bone_precision(flagged, ["rfemur", "rtibia"]) == 0.5
    assert np.isnan(m.bone_precision([], ["rfemur"]))
