"""Mutual information against the closed form for Gaussians; normalized cut recovers known blocks."""
import numpy as np
import pytest
from sklearn.cluster import SpectralClustering

from naturalness_addon.stats import synergies as syn


def gaussian_pair(rho, n, seed):
    return np.random.default_rng(seed).multivariate_normal([0, 0], [[1, rho], [rho, 1]], size=n)


@pytest.mark.parametrize("rho", [0.3, 0.6, 0.9])
def test_gaussian_pair_matches_closed_form(rho):
    z = gaussian_pair(rho, 20000, 8)
    truth = -0.5 * np.log(1 - rho ** 2)
    assert syn.mi_binned(z[:, 0], z[:, 1]) == pytest.approx(truth, rel=0.05, abs=0.005)
    assert syn.mi_ksg(z[:5000, 0], z[:5000, 1]) == pytest.approx(truth, rel=0.05, abs=0.015)


def test_independence_is_near_zero_and_a_function_is_high():
    rng = np.random.default_rng(9)
    x, y = rng.normal(size=20000), rng.uniform(size=20000)
    assert abs(syn.mi_binned(x, y)) < 0.005 and abs(syn.mi_ksg(x[:5000], y[:5000])) < 0.02
    f = np.sin(3 * x)  # deterministic but not monotone: a correlation coefficient would miss much of it
    assert syn.mi_binned(x, f) > 1.5 and syn.mi_ksg(x[:5000], f[:5000]) > 1.5
    # invariant to a monotone map: the binned estimate is exactly unchanged
    assert syn.mi_binned(np.exp(x), f) == pytest.approx(syn.mi_binned(x, f), abs=1e-12)


def test_ties_do_not_invent_information():
    rng = np.random.default_rng(10)
    a = np.where(rng.uniform(size=10000) < 0.7, 0.0, rng.normal(size=10000))  # mostly resting at 0
    b = np.where(rng.uniform(size=10000) < 0.7, 0.0, rng.normal(size=10000))
    assert abs(syn.mi_binned(a, b)) < 0.005


def test_matrix_of_correlated_blocks_is_symmetric_and_ordered():
    rng = np.random.default_rng(11)
    base = rng.normal(size=(8000, 2))
    x = np.column_stack([base[:, 0], base[:, 0] + 0.5 * rng.normal(size=8000), base[:, 1],
                         base[:, 1] + 0.5 * rng.normal(size=8000), rng.normal(size=8000)])
    for estimator in ("binned", "ksg"):
        m = syn.mutual_information_matrix(x, estimator, max_samples=3000)
        assert np.allclose(m, m.T) and np.all(np.diag(m) == 0) and np.all(m >= 0)
        truth = -0.5 * np.log(1 - 1 / 1.25)  # rho^2 = 1 / (1 + 0.25)
        assert m[0, 1] == pytest.approx(truth, rel=0.1) and m[2, 3] == pytest.approx(truth, rel=0.1)
        assert max(m[0, 2], m[1, 3], m[0, 4], m[3, 4]) < 0.03
    with pytest.raises(syn.CorpusError, match="estimator"):
        syn.mutual_information_matrix(x, "pearson")


def test_normalized_cut_recovers_blocks():
    rng = np.random.default_rng(12)
    sizes = [5, 9, 4, 7]
    truth = np.repeat(np.arange(4), sizes)
    w = np.where(truth[:, None] == truth[None, :], 1.0, 0.05) * rng.uniform(0.7, 1.0, (25, 25))
    w = (w + w.T) / 2
    perm = rng.permutation(25)
    w, truth = w[np.ix_(perm, perm)], truth[perm]
    labels = syn.normalized_cut(w, 4)
    same = truth[:, None] == truth[None, :]
    assert np.array_equal(labels[:, None] == labels[None, :], same)
    sk = SpectralClustering(4, affinity="precomputed", random_state=0).fit_predict(w)
    assert np.array_equal(sk[:, None] == sk[None, :], same)
    assert syn.ncut_value(w, labels) < syn.ncut_value(w, rng.permutation(labels))
    with pytest.raises(syn.CorpusError, match="symmetric"):
        syn.normalized_cut(np.triu(w), 2)
