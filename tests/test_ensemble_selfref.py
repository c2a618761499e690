"""The "selfref" score rule (ensemble module docstring): toy members by hand, old files, thresholds."""
import copy
import json

import numpy as np
import pytest

from naturalness_addon import ensemble, training
from tests.test_ensemble import features_from_values, small_method, toy_method  # noqa: F401 (fixture)

STEP_VALUES = [0.0, 0.0, 0.0, 0.0, 4.0, 4.0, 4.0, 4.0]  # windows of 4 every 2: means 0, 2, 4; clip mean 2


def selfref_toy():
    method = toy_method([0.0, -3.0], ["rfemur", "right_leg"], window_length=4, window_step=2,
                        combination="selfref")
    a, b = method.members
    a.window_mean, a.window_std, b.window_mean, b.window_std = 1.0, 2.0, -1.0, 1.0
    a.val_clip_mean, a.val_clip_std, a.selfref_mean, a.selfref_std = 1.0, 0.5, -0.5, 0.25
    b.val_clip_mean, b.val_clip_std, b.selfref_mean, b.selfref_std = 0.0, 1.0, -1.0, 2.0
    return method


def test_selfref_combination_by_hand():
    method = selfref_toy()
    raw = method.raw_scores(features_from_values([STEP_VALUES]))
    np.testing.assert_allclose(raw.windows, [[0.0, 2.0, 4.0], [-3.0, -1.0, 1.0]])
    # member a: z windows (-0.5, 0.5, 1.5), worst - median = -1; member b: (-2, 0, 2) -> -2
    np.testing.assert_allclose(method.self_referenced(raw), [-1.0, -2.0])
    combined, z_windows = method.combine(raw)
    # a: clip term (2 - 1) / 0.5 = 2, selfref term (-1 + 0.5) / 0.25 = -2 -> -2
    # b: clip term (-1 - 0) / 1 = -1, selfref term (-2 + 1) / 2 = -0.5 -> -1
    np.testing.assert_allclose(combined, [-2.0, -1.0])
    np.testing.assert_allclose(z_windows, method.normalise(raw)[1])  # windows as under the thesis rule


def test_selfref_with_one_window_uses_the_clip_term_alone():
    method = selfref_toy()
    raw = method.raw_scores(features_from_values([[0.0, 0.0, 4.0, 4.0]]))  # one window
    assert raw.windows.shape[1] == 1 and method.self_referenced(raw) is None
    np.testing.assert_allclose(method.combine(raw)[0], [(2.0 - 1.0) / 0.5, (-1.0 - 0.0) / 1.0])


def test_thesis_rule_is_the_normalised_score():
    method = selfref_toy()
    method.combination = "thesis"
    raw = method.raw_scores(features_from_values([STEP_VALUES]))
    np.testing.assert_array_equal(method.combine(raw)[0], method.normalise(raw)[0])


def test_selfref_file_round_trip(small_method, tmp_path):
    method, train = small_method
    method = copy.deepcopy(method)
    naturals = [method.raw_scores(features_from_values([s[:, 0]])) for s in train]
    method.set_selfref_statistics(naturals)
    method.combination = "selfref"
    loaded = ensemble.load(method.save(tmp_path / "naive_bayes.npz"))
    assert loaded.combination == "selfref"
    for a, b in zip(method.members, loaded.members):
        assert [getattr(a, f) for f in ensemble.SELFREF_FIELDS] == [getattr(b, f) for f in ensemble.SELFREF_FIELDS]
    np.testing.assert_array_equal(loaded.combine(naturals[0])[0], method.combine(naturals[0])[0])
    assert not np.array_equal(method.combine(naturals[0])[0], method.normalise(naturals[0])[0])


def _strip_new_fields(arrays):
    header = json.loads(arrays["header"].tobytes())
    header.pop("combination")
    for m in header["members"]:
        for f in ensemble.SELFREF_FIELDS:
            m.pop(f, None)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)


def test_old_file_without_the_new_fields_scores_exactly_as_before(small_method, tmp_path):
    from tests.test_ensemble import _rewrite

    method, train = small_method
    path = method.save(tmp_path / "naive_bayes.npz")
    old = _rewrite(path, tmp_path / "old.npz", _strip_new_fields)
    with np.load(old, allow_pickle=False) as npz:
        assert "combination" not in json.loads(npz["header"].tobytes())
    loaded = ensemble.load(old)
    assert loaded.combination == "thesis" and all(m.selfref_mean is None for m in loaded.members)
    raw = loaded.raw_scores(features_from_values([train[1][:, 0]]))
    z_clip, z_windows = method.normalise(method.raw_scores(features_from_values([train[1][:, 0]])))
    combined, windows = loaded.combine(raw)
    np.testing.assert_array_equal(combined, z_clip)
    np.testing.assert_array_equal(windows, z_windows)
    assert loaded.threshold == method.threshold


def test_selfref_file_without_its_statistics_is_refused(small_method, tmp_path):
    from tests.test_ensemble import _rewrite, _set_header

    method, _ = small_method
    path = method.save(tmp_path / "naive_bayes.npz")
    bad = _rewrite(path, tmp_path / "bad.npz", lambda a: _set_header(a, combination="selfref"))
    with pytest.raises(ensemble.MethodFileError, match="selfref"):
        ensemble.load(bad)
    bad = _rewrite(path, tmp_path / "bad2.npz", lambda a: _set_header(a, combination="median"))
    with pytest.raises(ensemble.MethodFileError, match="combination"):
        ensemble.load(bad)


def test_thresholds_are_recomputed_on_the_selfref_scale():
    rng = np.random.default_rng(4)
    method = toy_method([0.0, -1.0], ["rfemur", "full_body"], window_length=4, window_step=2)

    def item(kind, values):
        return training.ValidationItem(f"{kind}{len(items)}", kind, features_from_values([values]), ["rfemur"],
                                       (1, len(values)))

    items = []
    for _ in range(30):
        items.append(item("natural", rng.normal(size=12)))
        items.append(item("noise", rng.normal(size=12) * 3.0 - 0.5))
    method.set_statistics([method.raw_scores(i.features) for i in items if i.kind == "natural"])
    thesis = training.set_thresholds(method, items)
    thesis_threshold = method.threshold
    training.set_combination(method, items, "selfref")
    assert method.combination == "selfref"
    naturals = [method.raw_scores(i.features) for i in items if i.kind == "natural"]
    for k, m in enumerate(method.members):  # statistics from the natural items only
        assert (m.val_clip_mean, m.val_clip_std) == ensemble.trimmed_mean_std([r.clip[k] for r in naturals])
        assert (m.selfref_mean, m.selfref_std) == ensemble.trimmed_mean_std(
            [method.self_referenced(r)[k] for r in naturals])
    results = training.set_thresholds(method, items)
    scores = {k: [float(method.combine(method.raw_scores(i.features))[0].min()) for i in items if i.kind == k]
              for k in ("natural", "noise")}
    expected, _ = ensemble.equal_error_threshold(scores["natural"], scores["noise"])
    assert method.threshold == pytest.approx(expected) and method.threshold != pytest.approx(thesis_threshold)
    assert results["combination"] == "selfref" and thesis["combination"] == "thesis"
    assert results["auc"] == pytest.approx(ensemble.roc_auc(scores["natural"], scores["noise"]))


def test_default_rule_is_selfref_for_ensembles_only():
    assert training.default_combination("ens-hmm") == "thesis"  # as it ships (THESIS_RULE_ENSEMBLES)
    assert training.default_combination("ens-slds") == "selfref"
    assert training.default_combination("ens-mog") == "selfref"
    assert training.default_combination("hmm") == "thesis"
    assert training.default_combination("naive_bayes") == "thesis"


def test_score_motion_uses_the_methods_rule(cmu_dir):
    from naturalness_addon import scoring
    from naturalness_addon.features.quaternion_features import clip_features
    from tests.conftest import load_trial
    from tests.tiny_method import NATURAL, tiny_method

    method = copy.deepcopy(tiny_method("ens-hmm"))
    skeleton, motion = load_trial(NATURAL)
    raw = method.raw_scores(clip_features(skeleton, motion, method.reference))
    thesis = scoring.score_motion(method, skeleton, motion)
    method.set_selfref_statistics([raw])
    method.combination = "selfref"
    result = scoring.score_motion(method, skeleton, motion)
    combined, z_windows = method.combine(raw)
    assert result.models == pytest.approx(dict(zip(method.groups, combined)))
    assert result.score == pytest.approx(combined.min()) and result.score != pytest.approx(thesis.score)
    np.testing.assert_allclose(result.curve, thesis.curve, equal_nan=True)  # windows keep the thesis rule
    assert result.window_score == thesis.window_score
