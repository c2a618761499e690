"""Switching linear dynamics (thesis §3.2.3): second-order autoregressive dynamics in feature space.

Model. A switching state s_t follows a Markov chain (``startprob_``, ``transmat_``). The first two frames
come from a Gaussian mixture over the pair [x_1, x_2] (component k = the state at frame 2, weights =
``startprob_``; diagonal covariance). After that, under state k,

    x_t = A_k x_{t-1} + B_k x_{t-2} + c_k + e_t,   e_t ~ N(0, diag(noise_variances_[k])).

There is no hidden continuous state (the thesis models the features directly), so this is an
autoregressive HMM and EM is exact: the E-step is the HMM forward-backward over the steps (pair, x_3, ...,
x_T); the M-step is a weighted least-squares fit per state with a ridge that shrinks towards "x_t = x_{t-1}"
(``ridge``, relative to the state's frame count and the data's mean square), and variance floors of
``min_covar`` times each feature's variance over the training data.

One deliberate departure: each state's pair Gaussian is estimated from *all* consecutive pairs weighted by
that state's posterior, not only from the first pair of each training clip. Training clips are few (a few
hundred starts for 50 states) and their starts are unrepresentative (clips are arbitrary cuts, and windows
restart mid-motion), so the start-only estimate overfits; this makes that one term a stationary estimate
rather than the exact maximiser (the rest of EM is exact; convergence is monitored on the true likelihood).

``diagonal=True`` restricts A_k and B_k to diagonal matrices (each feature its own 2nd-order AR, 3
numbers per feature and state instead of 2D+1): PCA features are decorrelated, and full matrices have
2D^2 parameters per state (the thesis's full-body SLDS had 333,150 parameters). Both are stored the same
way (full (2D+1, D) coefficient matrices), so scoring does not care.

Two engines run the same EM: ``engine="hmmlearn"`` subclasses hmmlearn's ``BaseHMM`` with these emissions
(its forward-backward in log space, our M-step); ``engine="numpy"`` (the default, several times faster)
uses ``forward.forward_backward``. Scoring is NumPy alone; tests check it, and one EM iteration of each
engine, against the hmmlearn-based computation.
"""
from __future__ import annotations

import functools

import numpy as np

from . import serialization as ser
from .base import MarkovSwitchingModel, ModelInputError, check_sequences
from .forward import _LOG_2PI, TimeMajorLayout, Workspace, forward_backward, log_diag_gaussian, logsumexp
from .hmm import chain_from_labels, floor_distribution, kmeans_labels, relative_monitor, variance_floor

#: Elements of the (rows x states x features) residuals formed at once: 8 MB, small enough for the
#: allocator to reuse (fresh large arrays cost page faults on every chunk otherwise).
_CHUNK_ELEMENTS = 2 ** 20


def lift(X: np.ndarray) -> np.ndarray:
    """(T-1, 3D) rows [x_{r+1}, x_r, x_{r-1}] of one sequence (x_{-1} = 0: row 0 is the initial pair)."""
    d = X.shape[1]
    out = np.zeros((X.shape[0] - 1, 3 * d))
    out[:, :d] = X[1:]
    out[:, d:2 * d] = X[:-1]
    out[1:, 2 * d:] = X[:-2]
    return out


def _regressors(rows: np.ndarray, d: int) -> np.ndarray:
    """(n, 2D+1) [x_{t-1}, x_{t-2}, 1] from lifted rows."""
    return np.concatenate([rows[:, d:], np.ones((rows.shape[0], 1))], axis=1)


def _pairs(rows: np.ndarray, d: int) -> np.ndarray:
    """(n, 2D) [x_{t-1}, x_t] from lifted rows (the frame pair ending at the row's frame)."""
    return np.concatenate([rows[:, d:2 * d], rows[:, :d]], axis=1)


def ar_log_emissions(current: np.ndarray, regressors: np.ndarray, coefficients: np.ndarray,
                     noise_variances: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """(n, K) log N(current | regressors @ coefficients[k], diag(noise_variances[k])), as matrix products."""
    k, p, d = coefficients.shape
    out = np.empty((current.shape[0], k)) if out is None else out
    precision = 1.0 / noise_variances                                        # (K, D)
    constant = -0.5 * (d * _LOG_2PI + np.log(noise_variances).sum(axis=1))  # (K,)
    flat = coefficients.transpose(1, 0, 2).reshape(p, k * d)
    chunk = max(16, _CHUNK_ELEMENTS // (k * d))
    for lo in range(0, current.shape[0], chunk):
        hi = lo + chunk
        residual = current[lo:hi, None, :] - (regressors[lo:hi] @ flat).reshape(-1, k, d)
        residual *= residual
        out[lo:hi] = constant - 0.5 * np.einsum("nkd,kd->nk", residual, precision)
    return out


class Design:
    """The data products EM uses every iteration, computed once per fit from lifted rows."""

    def __init__(self, rows: np.ndarray, d: int, diagonal: bool):
        self.d = d
        self.pair = _pairs(rows, d)
        self.pair_sq = self.pair * self.pair
        self.y = np.ascontiguousarray(rows[:, :d])
        self.y_sq = self.y * self.y
        if diagonal:
            x1, x2 = rows[:, d:2 * d], rows[:, 2 * d:]
            #: (i, j) -> the per-feature product of regressors i, j of [x_{t-1}, x_{t-2}, 1] (2 = the 1).
            self.products = {(0, 0): x1 * x1, (0, 1): x1 * x2, (1, 1): x2 * x2, (0, 2): np.ascontiguousarray(x1),
                             (1, 2): np.ascontiguousarray(x2)}
            self.with_y = (x1 * self.y, x2 * self.y)
        self.z = _regressors(rows, d)


def new_statistics(k: int, d: int, diagonal: bool) -> dict[str, np.ndarray]:
    p = 2 * d + 1
    stats = {"pair_weight": np.zeros(k), "pair_sum": np.zeros((k, 2 * d)), "pair_sq": np.zeros((k, 2 * d)),
             "ar_weight": np.zeros(k), "ar_yy": np.zeros((k, d))}
    if diagonal:
        # Per state and feature f, the moments of [x_{t-1,f}, x_{t-2,f}, 1] and of their products with y_f.
        stats.update(diag_zz=np.zeros((k, d, 3, 3)), diag_zy=np.zeros((k, d, 3)))
    else:
        stats.update(ar_zz=np.zeros((k, p, p)), ar_zy=np.zeros((k, p, d)))
    return stats


def accumulate_statistics(stats: dict, design: Design, gamma: np.ndarray, ar_rows) -> None:
    """Add the posterior-weighted moments of the rows in ``design`` to ``stats``. Every row's pair enters
    the pair Gaussians; only ``ar_rows`` (a slice or index array: rows that do not start a sequence) enter
    the AR moments."""
    stats["pair_weight"] += gamma.sum(axis=0)
    stats["pair_sum"] += gamma.T @ design.pair
    stats["pair_sq"] += gamma.T @ design.pair_sq
    g = gamma[ar_rows]
    y = design.y[ar_rows]
    stats["ar_weight"] += g.sum(axis=0)
    stats["ar_yy"] += g.T @ design.y_sq[ar_rows]
    if "diag_zz" in stats:
        for (i, j), v in design.products.items():
            m = g.T @ v[ar_rows]
            stats["diag_zz"][:, :, i, j] += m
            if i != j:
                stats["diag_zz"][:, :, j, i] += m
        stats["diag_zz"][:, :, 2, 2] += g.sum(axis=0)[:, None]
        stats["diag_zy"][:, :, 0] += g.T @ design.with_y[0][ar_rows]
        stats["diag_zy"][:, :, 1] += g.T @ design.with_y[1][ar_rows]
        stats["diag_zy"][:, :, 2] += g.T @ y
    else:
        z = design.z[ar_rows]
        chunk = max(256, 2 ** 20 // z.shape[1])   # weighted copies of 8 MB at most (no page-fault storms)
        for lo in range(0, z.shape[0], chunk):
            zc, gc, yc = z[lo:lo + chunk], g[lo:lo + chunk], y[lo:lo + chunk]
            for k in range(g.shape[1]):
                zg = zc * gc[:, k:k + 1]
                stats["ar_zz"][k] += zg.T @ zc
                stats["ar_zy"][k] += zg.T @ yc


def maximise(stats: dict, d: int, ridge: float, floor: np.ndarray, ridge_scale: float = 1.0) -> dict[str, np.ndarray]:
    """The M-step for the emissions: pair Gaussians, ridge-regularised AR coefficients, noise variances.

    ``floor`` (D,) bounds every variance from below; the ridge is ``ridge * ridge_scale`` per frame of the
    state (``ridge_scale`` = the data's mean square, so that the ridge does not depend on units)."""
    k = stats["pair_weight"].shape[0]
    p = 2 * d + 1
    w = np.maximum(stats["pair_weight"], 1e-10)[:, None]
    init_means = stats["pair_sum"] / w
    init_variances = np.maximum(stats["pair_sq"] / w - init_means ** 2, np.concatenate([floor, floor]))
    coefficients = np.zeros((k, p, d))
    noise = np.empty((k, d))
    for j in range(k):
        n = stats["ar_weight"][j]
        lam = ridge * ridge_scale * (n + 1.0)    # ridge towards persistence, x_t = x_{t-1}
        if "diag_zz" in stats:
            zz, zy = stats["diag_zz"][j], stats["diag_zy"][j]           # (D, 3, 3), (D, 3)
            target = np.zeros((d, 3))
            target[:, 0] = 1.0
            coef = np.linalg.solve(zz + lam * np.eye(3), (zy + lam * target)[..., None])[..., 0]  # (D, 3)
            rss = (stats["ar_yy"][j] - 2.0 * np.einsum("fi,fi->f", coef, zy)
                   + np.einsum("fi,fij,fj->f", coef, zz, coef))
            idx = np.arange(d)
            coefficients[j, idx, idx] = coef[:, 0]
            coefficients[j, d + idx, idx] = coef[:, 1]
            coefficients[j, 2 * d] = coef[:, 2]
        else:
            zz, zy = stats["ar_zz"][j], stats["ar_zy"][j]
            persistence = np.zeros((p, d))
            persistence[:d] = np.eye(d)
            coef = np.linalg.solve(zz + lam * np.eye(p), zy + lam * persistence)
            # Weighted residual sum of squares from the moments: y'y - 2 w'z'y + w'z'z w.
            rss = stats["ar_yy"][j] - 2.0 * np.einsum("pd,pd->d", coef, zy) + np.einsum("pd,pq,qd->d", coef, zz, coef)
            coefficients[j] = coef
        noise[j] = np.maximum(rss / max(n, 1e-10), floor)
    return {"coefficients": coefficients, "noise_variances": noise, "init_means": init_means,
            "init_variances": init_variances}


def log_emissions(design: Design, begins: np.ndarray, params: dict, *, out=None) -> np.ndarray:
    """(N, K) log emission of every lifted row: the pair Gaussian at ``begins``, the AR density elsewhere."""
    out = ar_log_emissions(design.y, design.z, params["coefficients"], params["noise_variances"], out=out)
    out[begins] = log_diag_gaussian(design.pair[begins], params["init_means"], params["init_variances"])
    return out


class SLDS(MarkovSwitchingModel):
    KIND = "slds"
    MIN_FRAMES = 3

    def __init__(self, *, n_components: int = 5, random_state: int = 0, n_iter: int = 30, tol: float = 1e-4,
                 min_covar: float = 1e-6, ridge: float = 1e-3, diagonal: bool = False, init_samples: int = 20000,
                 engine: str = "numpy"):
        self.n_components = n_components
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.min_covar = min_covar
        self.ridge = ridge
        self.diagonal = diagonal
        self.init_samples = init_samples
        self.engine = engine

    # -- fitting ------------------------------------------------------------------------------------------
    def fit(self, sequences) -> "SLDS":
        seqs = check_sequences(sequences, self.MIN_FRAMES, "SLDS")
        k = int(self.n_components)
        d = seqs[0].shape[1]
        rows = np.concatenate([lift(s) for s in seqs])
        lengths = np.array([len(s) - 1 for s in seqs])
        if k < 1 or rows.shape[0] < k:
            raise ModelInputError(f"SLDS: expected at least n_components={k} frame pairs in total (and "
                                  f"n_components >= 1), found {rows.shape[0]}")
        if self.engine not in ("numpy", "hmmlearn"):
            raise ModelInputError(f"SLDS: expected engine 'numpy' or 'hmmlearn', found {self.engine!r}")
        frames = np.concatenate(seqs)
        self.variance_floor_ = variance_floor(frames, self.min_covar)
        self.ridge_scale_ = float(np.mean(frames * frames)) or 1.0
        initial = self.initial_parameters(rows, lengths, d)
        if self.engine == "numpy":
            return self._fit_numpy(rows, lengths, d, initial)
        model = self._hmmlearn_model(d)
        for name, value in initial.items():
            setattr(model, name + "_", value)
        model.fit(rows, lengths)
        self.monitor_history_ = list(model.monitor_.history)
        self._take(model, d)
        return self

    def _fit_numpy(self, rows, lengths, d, initial) -> "SLDS":
        k = int(self.n_components)
        layout = TimeMajorLayout(lengths)
        rows = rows[layout.order]
        begins = np.arange(layout.n_sequences)    # block 0 of the layout: every sequence's pair row
        ar_rows = slice(layout.n_sequences, None)
        design = Design(rows, d, bool(self.diagonal))
        params = dict(initial)
        ws = Workspace(rows.shape[0], k)
        history: list[float] = []
        for _ in range(int(self.n_iter)):
            emission = log_emissions(design, begins, params, out=ws.emission)
            post = forward_backward(params["startprob"], params["transmat"], emission, layout, ws)
            history.append(post.log_likelihood)
            stats = new_statistics(k, d, bool(self.diagonal))
            accumulate_statistics(stats, design, post.gamma, ar_rows)
            params.update(maximise(stats, d, self.ridge, self.variance_floor_, self.ridge_scale_))
            params["startprob"] = floor_distribution(post.start / post.start.sum())
            params["transmat"] = floor_distribution(post.trans / np.maximum(post.trans.sum(axis=1, keepdims=True),
                                                                            1e-300))
            if len(history) >= 2 and history[-1] - history[-2] < self.tol * abs(history[-2]):
                break
        self.monitor_history_ = history
        self.startprob_, self.transmat_ = params["startprob"], params["transmat"]
        self.coefficients_, self.noise_variances_ = params["coefficients"], params["noise_variances"]
        self.init_means_, self.init_variances_ = params["init_means"], params["init_variances"]
        self.n_features_ = d
        return self

    def _hmmlearn_model(self, d: int):
        model = _hmmlearn_slds_class()(n_components=int(self.n_components), n_features_per_frame=d,
                                       n_iter=int(self.n_iter), tol=self.tol, ridge=self.ridge,
                                       min_covar=self.min_covar, diagonal=bool(self.diagonal))
        model.monitor_ = relative_monitor(self.tol, int(self.n_iter))
        model.variance_floor_ = getattr(self, "variance_floor_", np.full(d, 1e-12))
        model.ridge_scale_ = getattr(self, "ridge_scale_", 1.0)
        return model

    def initial_parameters(self, rows, lengths, d) -> dict[str, np.ndarray]:
        """k-means on (pose, velocity) of every frame, then one hard-assignment M-step."""
        k = int(self.n_components)
        pose_velocity = np.concatenate([rows[:, :d], rows[:, :d] - rows[:, d:2 * d]], axis=1)
        _, labels = kmeans_labels(pose_velocity, k, int(self.init_samples), self.random_state)
        startprob, transmat = chain_from_labels(labels, lengths, k)
        posteriors = np.zeros((rows.shape[0], k))
        posteriors[np.arange(rows.shape[0]), labels] = 1.0
        stats = new_statistics(k, d, bool(self.diagonal))
        ar_rows = np.ones(rows.shape[0], dtype=bool)
        ar_rows[np.cumsum(lengths) - lengths] = False
        accumulate_statistics(stats, Design(rows, d, bool(self.diagonal)), posteriors, ar_rows)
        params = maximise(stats, d, self.ridge, self.variance_floor_, self.ridge_scale_)
        params.update(startprob=startprob, transmat=transmat)
        return params

    def _take(self, model, d):
        self.startprob_ = floor_distribution(model.startprob_)
        self.transmat_ = floor_distribution(model.transmat_)
        self.coefficients_ = np.array(model.coefficients_)
        self.noise_variances_ = np.array(model.noise_variances_)
        self.init_means_ = np.array(model.init_means_)
        self.init_variances_ = np.array(model.init_variances_)
        self.n_features_ = d

    def to_hmmlearn(self):
        """This model as the hmmlearn-based estimator (scores lifted rows; for checks against the library)."""
        model = self._hmmlearn_model(self.n_features_)
        model.startprob_, model.transmat_ = self.startprob_.copy(), self.transmat_.copy()
        model.coefficients_ = self.coefficients_.copy()
        model.noise_variances_ = self.noise_variances_.copy()
        model.init_means_, model.init_variances_ = self.init_means_.copy(), self.init_variances_.copy()
        model.n_features = 3 * self.n_features_
        return model

    # -- scoring ------------------------------------------------------------------------------------------
    def _step_log_emissions(self, X):
        d = X.shape[1]
        pairs = np.concatenate([X[:-1], X[1:]], axis=1)
        first = log_diag_gaussian(pairs, self.init_means_, self.init_variances_)
        regressors = np.concatenate([X[1:-1], X[:-2], np.ones((X.shape[0] - 2, 1))], axis=1)
        rest = ar_log_emissions(X[2:], regressors, self.coefficients_, self.noise_variances_)
        return first, rest

    def _n_steps(self, length):
        return length - 1

    def _steps_to_frames(self, X, step_ll):
        d = X.shape[1]
        first_frame = logsumexp(np.log(self.startprob_) + log_diag_gaussian(
            X[:1], self.init_means_[:, :d], self.init_variances_[:, :d]), axis=1)[0]
        return np.concatenate([[first_frame, step_ll[0] - first_frame], step_ll[1:]])

    @property
    def n_parameters(self) -> int:
        k, p, d = self.coefficients_.shape
        dynamics = 3 * d if self.diagonal else p * d
        return (k - 1) + k * (k - 1) + k * (dynamics + d) + k * 4 * d

    def _parameter_arrays(self):
        return {"startprob": self.startprob_, "transmat": self.transmat_, "coefficients": self.coefficients_,
                "noise_variances": self.noise_variances_, "init_means": self.init_means_,
                "init_variances": self.init_variances_, "diagonal": np.array(int(bool(self.diagonal)))}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        coefficients = ser.array(arrays, "coefficients", (None, None, None))
        k, p, d = coefficients.shape
        if k < 1 or d < 1 or p != 2 * d + 1:
            raise ser.ModelFormatError(f"expected 'coefficients' of shape (K, 2D+1, D), found {coefficients.shape}")
        diagonal = ser.integer(arrays, "diagonal", minimum=0)
        model = cls(n_components=k, diagonal=bool(diagonal))
        model.startprob_ = ser.distribution(arrays, "startprob", (k,))
        model.transmat_ = ser.distribution(arrays, "transmat", (k, k))
        model.coefficients_ = coefficients
        model.noise_variances_ = ser.array(arrays, "noise_variances", (k, d), positive=True)
        model.init_means_ = ser.array(arrays, "init_means", (k, 2 * d))
        model.init_variances_ = ser.array(arrays, "init_variances", (k, 2 * d), positive=True)
        model.n_features_ = d
        return model


@functools.lru_cache(maxsize=None)
def _hmmlearn_slds_class():
    from hmmlearn.base import BaseHMM
    from scipy.stats import norm

    class HmmlearnSLDS(BaseHMM):
        """The SLDS as an hmmlearn model over lifted rows (see ``lift``); each sequence's row 0 is its pair.

        Its emission code is deliberately plain (a loop over states with scipy's normal log-density) so
        that it is an independent check of the vectorised scoring in ``SLDS``.
        """

        def __init__(self, n_components=5, n_features_per_frame=1, n_iter=30, tol=1e-4, ridge=1e-3,
                     min_covar=1e-6, diagonal=False, implementation="log"):
            super().__init__(n_components=n_components, n_iter=n_iter, tol=tol, params="sta", init_params="",
                             implementation=implementation)
            self.n_features_per_frame = n_features_per_frame
            self.ridge = ridge
            self.min_covar = min_covar
            self.diagonal = diagonal

        def _get_n_fit_scalars_per_param(self):
            k, d = self.n_components, self.n_features_per_frame
            return {"s": k - 1, "t": k * (k - 1), "a": k * ((3 if self.diagonal else 2 * d + 1) * d + 5 * d)}

        def _compute_log_likelihood(self, X):
            d = self.n_features_per_frame
            out = np.empty((X.shape[0], self.n_components))
            pair = _pairs(X[:1], d)
            regressors = _regressors(X[1:], d)
            for k in range(self.n_components):
                out[0, k] = norm.logpdf(pair, self.init_means_[k], np.sqrt(self.init_variances_[k])).sum()
                out[1:, k] = norm.logpdf(X[1:, :d], regressors @ self.coefficients_[k],
                                         np.sqrt(self.noise_variances_[k])).sum(axis=1)
            return out

        def _initialize_sufficient_statistics(self):
            stats = super()._initialize_sufficient_statistics()
            stats.update(new_statistics(self.n_components, self.n_features_per_frame, self.diagonal))
            return stats

        def _accumulate_sufficient_statistics(self, stats, X, lattice, posteriors, fwdlattice, bwdlattice):
            super()._accumulate_sufficient_statistics(stats, X, lattice, posteriors, fwdlattice, bwdlattice)
            design = Design(X, self.n_features_per_frame, self.diagonal)
            accumulate_statistics(stats, design, posteriors, slice(1, None))   # row 0 is the pair

        def _do_mstep(self, stats):
            super()._do_mstep(stats)
            self.transmat_ = floor_distribution(self.transmat_)
            self.startprob_ = floor_distribution(self.startprob_)
            for name, value in maximise(stats, self.n_features_per_frame, self.ridge, self.variance_floor_,
                                        self.ridge_scale_).items():
                setattr(self, name + "_", value)

    return HmmlearnSLDS
