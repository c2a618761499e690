"""Synergies (thesis §4.4): the pairwise mutual-information matrix of the 42 DOFs and its normalized cut.

Estimator. The default is a binned estimator on a copula (equal-frequency) grid with the Miller-Madow
bias correction, in nats:

    I = H(X) + H(Y) - H(X, Y),  H = -sum p log p + (non-empty bins - 1) / (2 N)

Why: mutual information does not change under monotone maps of X or Y, so binning each DOF at its own
quantiles (32 bins, fewer below 20,000 samples: ``bins_for``) loses little and makes the estimate insensitive to the very different ranges of the
DOFs; it costs one ``bincount`` per pair, so all 861 pairs of the 516k-frame corpus take seconds and use
every frame, deterministically. Ties (a DOF resting at one value) stay in one bin. Its known weakness
is a slight downward bias for strong dependence (the grid cannot resolve a near-deterministic relation
finer than a bin): on 20,000 samples of a Gaussian pair it gives 0.218 for the true 0.223 nats at
rho = 0.6, 0.80 for 0.83 at rho = 0.9 and 1.85 for 1.96 at rho = 0.99 (KSG on 5000 of them: 0.225,
0.80, 2.00). For grouping DOFs only the ordering of the pairs matters, and that it keeps.

The alternative ``"ksg"`` is Kraskov-Stogbauer-Grassberger's k-nearest-neighbour estimator as
scikit-learn implements it (``mutual_info_regression``, k = 3); it is nearly unbiased but its cost grows
as N log N per pair, so it runs on a random subsample (``max_samples``, default 5000 frames) and its
answer depends on the seed. ``tests/test_stats_synergies.py`` compares both with the closed form
I = -0.5 log(1 - rho^2) for bivariate Gaussians.

The diagonal (the self-information of a continuous variable is unbounded) is set to zero; figures paint
it at the matrix's maximum.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from .corpus import CorpusError

DEFAULT_BINS = 32


def bins_for(n: int) -> int:
    """Grid size for n samples: 32, or fewer so each of the bins^2 joint cells expects >= 20 samples
    (below that the Miller-Madow correction no longer removes the plug-in estimator's upward bias)."""
    return int(min(DEFAULT_BINS, max(4, np.sqrt(n / 20.0))))


def quantile_codes(x: np.ndarray, bins: int = DEFAULT_BINS) -> np.ndarray:
    """(n, d) integer bin of each value on its column's equal-frequency grid; ties share a bin."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1], axis=0)  # (bins - 1, d)
    return np.stack([np.searchsorted(edges[:, j], x[:, j], side="right") for j in range(x.shape[1])], axis=1)


def _entropy(counts: np.ndarray, n: int) -> float:
    c = counts[counts > 0]
    p = c / n
    return float(-(p * np.log(p)).sum() + (c.size - 1) / (2.0 * n))


def mi_binned_codes(a: np.ndarray, b: np.ndarray, bins: int) -> float:
    n = a.size
    joint = np.bincount(a * bins + b, minlength=bins * bins)
    return _entropy(np.bincount(a, minlength=bins), n) + _entropy(np.bincount(b, minlength=bins), n) - _entropy(joint, n)


def mi_binned(x, y, bins: int | None = None) -> float:
    """Binned copula estimate (nats) of I(X; Y) with the Miller-Madow correction."""
    bins = bins_for(np.size(x)) if bins is None else bins
    codes = quantile_codes(np.stack([np.ravel(x), np.ravel(y)], axis=1), bins)
    return mi_binned_codes(codes[:, 0], codes[:, 1], bins)


def mi_ksg(x, y, n_neighbors: int = 3, seed: int = 0) -> float:
    """Kraskov (KSG) estimate (nats) of I(X; Y), scikit-learn's ``mutual_info_regression``."""
    from sklearn.feature_selection import mutual_info_regression

    return float(mutual_info_regression(np.ravel(x)[:, None], np.ravel(y), n_neighbors=n_neighbors,
                                        random_state=seed)[0])


def mutual_information_matrix(x: np.ndarray, estimator: str = "binned", *, bins: int | None = None,
                              max_samples: int | None = None, seed: int = 0) -> np.ndarray:
    """(d, d) symmetric pairwise mutual information (nats) of the columns of ``x``, zero diagonal."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 100:
        raise CorpusError(f"expected samples of shape (frames >= 100, dofs), found {x.shape}")
    if estimator not in ("binned", "ksg"):
        raise CorpusError(f"expected estimator 'binned' or 'ksg', found {estimator!r}")
    if max_samples is None and estimator == "ksg":
        max_samples = 5000
    if max_samples is not None and x.shape[0] > max_samples:
        x = x[np.sort(np.random.default_rng(seed).choice(x.shape[0], max_samples, replace=False))]
    d = x.shape[1]
    m = np.zeros((d, d))
    if estimator == "binned":
        bins = bins_for(x.shape[0]) if bins is None else bins
        codes = quantile_codes(x, bins)
        for i in range(d):
            for j in range(i + 1, d):
                m[i, j] = mi_binned_codes(codes[:, i], codes[:, j], bins)
    else:
        from sklearn.feature_selection import mutual_info_regression

        for j in range(1, d):
            m[:j, j] = mutual_info_regression(x[:, :j], x[:, j], n_neighbors=3, random_state=seed)
    m = np.maximum(np.triu(m, 1), 0.0)
    return m + m.T


def normalized_cut(affinity: np.ndarray, groups: int, seed: int = 0) -> np.ndarray:
    """Labels (0..groups-1, numbered by first appearance) of Shi and Malik's multiclass normalized cut.

    Solves the generalized eigenproblem (D - W) y = lambda D y (``scipy.linalg.eigh``), keeps the
    ``groups`` smallest eigenvectors, normalises each node's row and clusters the rows with k-means
    (Yu and Shi / Ng, Jordan and Weiss), which is scikit-learn's SpectralClustering on a precomputed
    affinity in other words.
    """
    from sklearn.cluster import KMeans

    w = np.asarray(affinity, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] != w.shape[1] or not np.allclose(w, w.T) or np.any(w < 0):
        raise CorpusError(f"expected a symmetric non-negative square affinity, found shape {w.shape}")
    n = w.shape[0]
    if not 1 <= groups <= n:
        raise CorpusError(f"expected between 1 and {n} groups, found {groups}")
    degree = w.sum(axis=1) + 1e-12 * max(w.max(), 1e-300)  # an isolated node must not make D singular
    _, y = eigh(np.diag(degree) - w, np.diag(degree), subset_by_index=[0, groups - 1])
    y /= np.linalg.norm(y, axis=1, keepdims=True) + 1e-300
    labels = KMeans(groups, n_init=20, random_state=seed).fit_predict(y)
    first = {}
    for lab in labels:
        first.setdefault(lab, len(first))
    return np.array([first[lab] for lab in labels])


def ncut_value(affinity: np.ndarray, labels: np.ndarray) -> float:
    """Sum over groups of cut(A, rest) / assoc(A, all): what the normalized cut minimises."""
    w = np.asarray(affinity, dtype=np.float64)
    total = 0.0
    for g in np.unique(labels):
        inside = labels == g
        assoc = w[inside].sum()
        total += w[np.ix_(inside, ~inside)].sum() / assoc if assoc > 0 else 0.0
    return float(total)
