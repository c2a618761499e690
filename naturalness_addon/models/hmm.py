"""Hidden Markov model with diagonal Gaussian states (thesis §3.2.2: 180 states full body, 60 per group).

EM starts from a k-means initialisation on a subsample (means, per-cluster variances, and transition counts
of the k-means labels, so EM starts near a good solution instead of at hmmlearn's random transition
matrix); a variance floor is applied after every M-step (``min_covar`` times each feature's variance over
the training data: PCA'd features differ in scale by orders of magnitude, so hmmlearn's absolute floor
would flatten the small ones), and EM stops when the log-likelihood
gain falls below ``tol`` relative to the log-likelihood.

Two engines run the same EM (hmmlearn's M-step formulas with its default priors, except that
``covars_prior`` (1e-2) is, like the floor, relative to each feature's variance):
``engine="hmmlearn"`` is hmmlearn's ``GaussianHMM(covariance_type="diag")`` fit; ``engine="numpy"`` (the
default) is ``forward.forward_backward``, which advances all training sequences together with one matrix
product per time step and never underflows. Tests check that one EM iteration of each gives the same
parameters. Scoring is NumPy alone (``forward.py``); tests check it against hmmlearn's ``score``.
"""
from __future__ import annotations

import functools

import numpy as np

from . import serialization as ser
from .base import MarkovSwitchingModel, ModelInputError, check_sequences
from .forward import _TINY, TimeMajorLayout, Workspace, forward_backward, log_diag_gaussian

#: Transition and start probabilities are kept at least this large, so that no frame is impossible.
PROBABILITY_FLOOR = 1e-10


def floor_distribution(p: np.ndarray, floor: float = PROBABILITY_FLOOR) -> np.ndarray:
    p = np.maximum(p, floor)
    return p / p.sum(axis=-1, keepdims=True)


def kmeans_labels(X: np.ndarray, n_clusters: int, n_samples: int, random_state) -> tuple[np.ndarray, np.ndarray]:
    """(centres, labels of every row of X): k-means fitted on a random subsample of ``n_samples`` rows."""
    from sklearn.cluster import KMeans

    rng = np.random.default_rng(random_state)
    sample = X if X.shape[0] <= n_samples else X[rng.choice(X.shape[0], n_samples, replace=False)]
    km = KMeans(n_clusters=n_clusters, n_init=1, random_state=random_state, max_iter=100).fit(sample)
    centres = km.cluster_centers_
    # Nearest centre for every row, in chunks (the full data can be 150k rows).
    labels = np.empty(X.shape[0], dtype=np.intp)
    c2 = (centres * centres).sum(axis=1)
    for lo in range(0, X.shape[0], 65536):
        chunk = X[lo:lo + 65536]
        labels[lo:lo + 65536] = np.argmin(c2 - 2.0 * chunk @ centres.T, axis=1)
    return centres, labels


def chain_from_labels(labels: np.ndarray, lengths: np.ndarray, n_states: int) -> tuple[np.ndarray, np.ndarray]:
    """(startprob, transmat) counted from a label sequence per clip, with one pseudo-count everywhere."""
    ends = np.cumsum(lengths)
    begins = ends - lengths
    start = np.bincount(labels[begins], minlength=n_states) + 1.0
    keep = np.ones(labels.shape[0] - 1, dtype=bool)
    keep[ends[:-1] - 1] = False                      # no transition across clip boundaries
    pairs = labels[:-1][keep] * n_states + labels[1:][keep]
    trans = np.bincount(pairs, minlength=n_states * n_states).reshape(n_states, n_states) + 1.0
    return start / start.sum(), trans / trans.sum(axis=1, keepdims=True)


def variance_floor(X: np.ndarray, relative: float) -> np.ndarray:
    """(D,) ``relative`` times each feature's variance over X (at least 1e-12: constant features)."""
    return np.maximum(relative * X.var(axis=0), 1e-12)


def relative_monitor(tol: float, n_iter: int):
    """An hmmlearn ConvergenceMonitor that stops when the gain is below ``tol * |log-likelihood|``."""
    from hmmlearn.base import ConvergenceMonitor

    class RelativeMonitor(ConvergenceMonitor):
        @property
        def converged(self):
            if self.iter >= self.n_iter:
                return True
            if len(self.history) < 2:
                return False
            return self.history[-1] - self.history[-2] < self.tol * abs(self.history[-2])

    return RelativeMonitor(tol, n_iter, False)


@functools.lru_cache(maxsize=None)
def _floored_hmmlearn_class():
    from hmmlearn.hmm import GaussianHMM as _GaussianHMM

    class FlooredGaussianHMM(_GaussianHMM):
        """hmmlearn's GaussianHMM with the variance and probability floors applied after each M-step."""

        def _do_mstep(self, stats):
            super()._do_mstep(stats)
            self._covars_ = np.maximum(self._covars_, self.variance_floor_)
            self.transmat_ = floor_distribution(self.transmat_)
            self.startprob_ = floor_distribution(self.startprob_)

    return FlooredGaussianHMM


class GaussianHMM(MarkovSwitchingModel):
    KIND = "hmm"

    def __init__(self, *, n_components: int = 60, random_state: int = 0, n_iter: int = 30, tol: float = 1e-4,
                 min_covar: float = 1e-3, covars_prior: float = 1e-2, init_samples: int = 20000,
                 engine: str = "numpy", implementation: str = "scaling"):
        self.n_components = n_components
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.min_covar = min_covar
        self.covars_prior = covars_prior
        self.init_samples = init_samples
        self.engine = engine
        self.implementation = implementation

    # -- fitting ------------------------------------------------------------------------------------------
    def fit(self, sequences) -> "GaussianHMM":
        seqs = check_sequences(sequences, self.MIN_FRAMES, "GaussianHMM")
        k = int(self.n_components)
        X = np.concatenate(seqs)
        lengths = np.array([len(s) for s in seqs])
        if k < 1 or X.shape[0] < k:
            raise ModelInputError(f"GaussianHMM: expected at least n_components={k} frames in total (and "
                                  f"n_components >= 1), found {X.shape[0]}")
        if self.engine not in ("numpy", "hmmlearn"):
            raise ModelInputError(f"GaussianHMM: expected engine 'numpy' or 'hmmlearn', found {self.engine!r}")
        self.variance_floor_ = variance_floor(X, self.min_covar)
        self.covars_prior_ = self.covars_prior * X.var(axis=0)
        initial = self.initial_parameters(X, lengths)
        if self.engine == "numpy":
            return self._fit_numpy(X, lengths, initial)
        model = self._hmmlearn_model(X, lengths, initial=initial)
        try:
            model.fit(X, lengths)
        except ValueError as exc:
            if "underflow" not in str(exc) or self.implementation == "log":
                raise
            # hmmlearn's scaled recursion underflows on a frame far from every state: redo it in log space.
            model = self._hmmlearn_model(X, lengths, initial=initial, implementation="log")
            model.fit(X, lengths)
        self.monitor_history_ = list(model.monitor_.history)
        self.startprob_ = floor_distribution(model.startprob_)
        self.transmat_ = floor_distribution(model.transmat_)
        self.means_ = np.array(model.means_)
        self.variances_ = np.maximum(np.array(model._covars_), self.variance_floor_)
        self.n_features_ = X.shape[1]
        return self

    def _fit_numpy(self, X, lengths, initial: dict) -> "GaussianHMM":
        startprob, transmat = initial["startprob"], initial["transmat"]
        means, variances = initial["means"], initial["variances"]
        history: list[float] = []
        layout = TimeMajorLayout(lengths)
        X = X[layout.order]
        x2 = X * X
        design = np.concatenate([x2, X], axis=1)
        ws = Workspace(X.shape[0], means.shape[0])
        for _ in range(int(self.n_iter)):
            emission = log_diag_gaussian(X, means, variances, out=ws.emission, design=design)
            post = forward_backward(startprob, transmat, emission, layout, ws)
            history.append(post.log_likelihood)
            startprob = floor_distribution(post.start / post.start.sum())
            transmat = floor_distribution(post.trans / np.maximum(post.trans.sum(axis=1, keepdims=True), _TINY))
            weight = post.gamma.sum(axis=0)[:, None]
            obs = post.gamma.T @ X
            means = obs / np.maximum(weight, _TINY)
            spread = post.gamma.T @ x2 - 2.0 * means * obs + means * means * weight
            variances = np.maximum((self.covars_prior_ + spread) / np.maximum(weight, 1e-5), self.variance_floor_)
            if len(history) >= 2 and history[-1] - history[-2] < self.tol * abs(history[-2]):
                break
        self.monitor_history_ = history
        self.startprob_, self.transmat_ = startprob, transmat
        self.means_, self.variances_ = means, variances
        self.n_features_ = X.shape[1]
        return self

    def initial_parameters(self, X: np.ndarray, lengths: np.ndarray) -> dict[str, np.ndarray]:
        """k-means start: centres, per-cluster variances (floored), chain counted from the labels."""
        k = int(self.n_components)
        centres, labels = kmeans_labels(X, k, int(self.init_samples), self.random_state)
        counts = np.bincount(labels, minlength=k).astype(float)
        sums = np.zeros((k, X.shape[1]))
        np.add.at(sums, labels, X)
        sq = np.zeros((k, X.shape[1]))
        np.add.at(sq, labels, X * X)
        overall = X.var(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = sums / counts[:, None]
            var = sq / counts[:, None] - mean * mean
        # Clusters of fewer than 2 frames borrow the overall variance.
        var = np.where(counts[:, None] >= 2, var, overall)
        var = np.maximum(var, self.variance_floor_)
        startprob, transmat = chain_from_labels(labels, lengths, k)
        return {"startprob": startprob, "transmat": transmat, "means": centres, "variances": var}

    def _hmmlearn_model(self, X, lengths, *, initial: dict | None = None, implementation: str | None = None):
        """An hmmlearn model set to our initial parameters (EM done by hmmlearn)."""
        init = self.initial_parameters(X, lengths) if initial is None else initial
        model = _floored_hmmlearn_class()(
            n_components=int(self.n_components), covariance_type="diag", min_covar=self.min_covar,
            n_iter=int(self.n_iter), tol=self.tol, random_state=self.random_state, init_params="",
            covars_prior=self.covars_prior_,
            implementation=implementation or self.implementation)
        model.monitor_ = relative_monitor(self.tol, int(self.n_iter))
        model.variance_floor_ = self.variance_floor_
        model.startprob_ = init["startprob"]
        model.transmat_ = init["transmat"]
        model.means_ = init["means"]
        model.covars_ = init["variances"]
        return model

    def to_hmmlearn(self):
        """This model as an hmmlearn GaussianHMM (for checks against the library; needs hmmlearn)."""
        from hmmlearn.hmm import GaussianHMM as _GaussianHMM

        model = _GaussianHMM(n_components=self.startprob_.shape[0], covariance_type="diag", init_params="")
        model.startprob_ = self.startprob_.copy()
        model.transmat_ = self.transmat_.copy()
        model.means_ = self.means_.copy()
        model.covars_ = self.variances_.copy()
        model.n_features = self.n_features_
        return model

    # -- scoring ------------------------------------------------------------------------------------------
    def log_emissions(self, X: np.ndarray) -> np.ndarray:
        """(T, K) log N(x_t | state k)."""
        return log_diag_gaussian(X, self.means_, self.variances_)

    def _step_log_emissions(self, X):
        e = self.log_emissions(X)
        return e, e[1:]

    @property
    def n_parameters(self) -> int:
        k, d = self.means_.shape
        return (k - 1) + k * (k - 1) + 2 * k * d

    def _parameter_arrays(self):
        return {"startprob": self.startprob_, "transmat": self.transmat_, "means": self.means_,
                "variances": self.variances_}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        means = ser.array(arrays, "means", (None, None))
        k, d = means.shape
        if k < 1 or d < 1:
            raise ser.ModelFormatError(f"expected 'means' of shape (K >= 1, D >= 1), found {means.shape}")
        model = cls(n_components=k)
        model.startprob_ = ser.distribution(arrays, "startprob", (k,))
        model.transmat_ = ser.distribution(arrays, "transmat", (k, k))
        model.means_ = means
        model.variances_ = ser.array(arrays, "variances", (k, d), positive=True)
        model.n_features_ = d
        return model
