"""Fitting: input checks that name what was expected and found; recovery of known dynamics; fit_many."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.models import SLDS, GaussianHMM, MixtureOfGaussians, ModelInputError, NaiveBayes
from naturalness_addon.models.parallel import fit_many


def _walk(seed=0, n=3, t=60, d=3):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(t, d)), axis=0) for _ in range(n)]


@pytest.mark.parametrize("cls", [NaiveBayes, MixtureOfGaussians, GaussianHMM, SLDS])
def test_fit_input_errors_name_expected_and_found(cls):
    good = _walk()
    with pytest.raises(ModelInputError, match=r"list of \(T, D\) arrays .* found a single array of shape \(60, 3\)"):
        cls().fit(good[0])
    with pytest.raises(ModelInputError, match="non-empty list .* found an empty list"):
        cls().fit([])
    with pytest.raises(ModelInputError, match="3 features \\(as sequence 0\\), found 2 in sequence 1"):
        cls().fit([good[0], good[1][:, :2]])
    bad = good[1].copy()
    bad[7, 2] = np.nan
    with pytest.raises(ModelInputError, match="finite values, found nan in sequence 1 at frame 7, feature 2"):
        cls().fit([good[0], bad])
    with pytest.raises(ModelInputError, match=r"\(T, D\) arrays with D >= 1, found shape \(60,\)"):
        cls().fit([good[0][:, 0]])
    with pytest.raises(ModelInputError, match="numeric arrays, found dtype <U1"):
        cls().fit([np.array([["a"]])])


def test_too_short_or_too_little_data():
    with pytest.raises(ModelInputError, match="at least 3 frames per sequence, found 2 in sequence 1"):
        SLDS(n_components=2).fit([np.zeros((10, 2)), np.zeros((2, 2))])
    with pytest.raises(ModelInputError, match="at least n_components=60 frames in total .* found 50"):
        GaussianHMM(n_components=60).fit([np.zeros((50, 2))])
    with pytest.raises(ModelInputError, match="at least n_components=500 frames in total .* found 50"):
        MixtureOfGaussians().fit([np.zeros((50, 2))])
    with pytest.raises(ModelInputError, match="engine 'numpy' or 'hmmlearn', found 'c'"):
        GaussianHMM(n_components=2, engine="c").fit(_walk())


def test_score_input_errors():
    model = SLDS(n_components=2, n_iter=2).fit(_walk())
    with pytest.raises(ModelInputError, match=r"shape \(T, 3\), found \(10, 2\)"):
        model.score(np.zeros((10, 2)))
    with pytest.raises(ModelInputError, match="at least 3 frames, found 2"):
        model.score(np.zeros((2, 3)))
    X = np.zeros((10, 3))
    X[4, 1] = np.inf
    with pytest.raises(ModelInputError, match="finite values, found inf at frame 4, feature 1"):
        model.frame_log_likelihood(X)


def _two_regime_oscillator(rng, n_frames, stay=0.98):
    """Two switching regimes of a damped 2-D oscillator around different centres; returns (X, states)."""
    omega, radius = np.array([0.1, 0.5]), np.array([0.99, 0.9])
    centres = np.array([[-2.0, -2.0], [2.0, 2.0]])
    a, b = 2 * radius * np.cos(omega), -radius ** 2
    c = (1 - a - b)[:, None] * centres
    x = np.zeros((n_frames, 2))
    x[:2] = centres[0]
    s = np.zeros(n_frames, dtype=int)
    for t in range(2, n_frames):
        s[t] = s[t - 1] if rng.random() < stay else 1 - s[t - 1]
        x[t] = a[s[t]] * x[t - 1] + b[s[t]] * x[t - 2] + c[s[t]] + rng.normal(scale=0.05, size=2)
    return x, s, a, b


def test_slds_recovers_switching_ar_dynamics():
    rng = np.random.default_rng(3)
    data = [_two_regime_oscillator(rng, 400)[0] for _ in range(6)]
    _, _, a, b = _two_regime_oscillator(rng, 3)
    model = SLDS(n_components=2, n_iter=40, ridge=1e-6).fit(data)
    # Match fitted states to regimes by where their frames sit (regime 0 at -2, regime 1 at +2).
    d = 2
    for state, regime in zip(np.argsort([model.init_means_[k, 0] for k in range(2)]), (0, 1)):
        A = model.coefficients_[state, :d]
        B = model.coefficients_[state, d:2 * d]
        np.testing.assert_allclose(A, a[regime] * np.eye(2), atol=0.06)
        np.testing.assert_allclose(B, b[regime] * np.eye(2), atol=0.06)
        np.testing.assert_allclose(model.noise_variances_[state], 0.05 ** 2, rtol=0.3)
    assert np.all(np.diag(model.transmat_) > 0.9)
    held_out = _two_regime_oscillator(rng, 400)[0]
    shuffled = held_out[rng.permutation(len(held_out))]
    assert model.score(held_out) > model.score(shuffled) + 5.0


def test_hmm_recovers_two_regimes():
    rng = np.random.default_rng(4)
    means = np.array([[0.0, 0.0, 0.0], [3.0, -2.0, 1.0]])

    def sample(n):
        s = np.zeros(n, dtype=int)
        for t in range(1, n):
            s[t] = s[t - 1] if rng.random() < 0.95 else 1 - s[t - 1]
        return means[s] + rng.normal(scale=0.5, size=(n, 3))

    model = GaussianHMM(n_components=2, n_iter=50).fit([sample(300) for _ in range(5)])
    order = np.argsort(model.means_[:, 0])
    np.testing.assert_allclose(model.means_[order], means, atol=0.1)
    np.testing.assert_allclose(model.variances_[order], 0.25, rtol=0.2)
    np.testing.assert_allclose(np.diag(model.transmat_), 0.95, atol=0.02)
    held_out = sample(400)
    assert model.score(held_out) > model.score(held_out[rng.permutation(400)]) + 0.1
    assert model.n_parameters == 1 + 2 + 2 * 2 * 3


def test_naive_bayes_histogram_densities():
    rng = np.random.default_rng(5)
    n = 200000
    data = [rng.uniform(0.0, 2.0, size=(n, 2))]
    model = NaiveBayes(n_buckets=300).fit(data)
    # A uniform density on [0, 2] per feature: log(1/2) each.
    inside = model.frame_log_likelihood(np.array([[1.0, 1.0], [0.5, 1.5]]))
    np.testing.assert_allclose(inside, 2 * np.log(0.5), atol=0.1)
    # The densities integrate to one over the training range.
    width = (model.upper_ - model.lower_) / 300
    np.testing.assert_allclose((np.exp(model.log_density_) * width[:, None]).sum(axis=1), 1.0, rtol=1e-12)
    # Outside the range: the empty-bucket density (pseudo-count 0.5) divided by 10.
    outside = model.frame_log_likelihood(np.array([[5.0, 1.0], [1.0, -1.0]]))
    empty_bucket = np.log(0.5 / ((n + 0.5 * 300) * width))
    inside_1 = model.frame_log_likelihood(np.array([[1.0, 1.0]]))[0]
    index = np.floor((1.0 - model.lower_) / width).astype(int)
    bucket_1 = model.log_density_[np.arange(2), index]
    assert inside_1 == pytest.approx(bucket_1.sum(), rel=1e-12)
    assert outside[0] == pytest.approx(empty_bucket[0] - np.log(10.0) + bucket_1[1], rel=1e-12)
    assert outside[1] == pytest.approx(bucket_1[0] + empty_bucket[1] - np.log(10.0), rel=1e-12)
    assert model.n_parameters == 600


def test_fit_many_equals_sequential_fits():
    datasets = [_walk(seed=i, d=2 + i) for i in range(3)]
    estimators = [GaussianHMM(n_components=3, n_iter=5), SLDS(n_components=2, n_iter=4), NaiveBayes(n_buckets=10)]
    seen = []
    fitted = fit_many(estimators, datasets, n_jobs=2, progress=lambda done, total: seen.append((done, total)))
    assert seen[0] == (0, 3) and seen[-1] == (3, 3) and len(seen) == 4
    for model, data, kind in zip(fitted, datasets, ("hmm", "slds", "naive_bayes")):
        assert model.KIND == kind
        again = type(model)(**{k: v for k, v in vars(model).items() if not k.endswith("_")}).fit(data)
        # Equal up to BLAS summation order (the jobs run single-threaded BLAS).
        np.testing.assert_allclose(model.frame_log_likelihood(data[0]), again.frame_log_likelihood(data[0]),
                                   rtol=1e-9)
    with pytest.raises(ModelInputError, match="one dataset per estimator \\(3\\), found 2"):
        fit_many(estimators, datasets[:2])
