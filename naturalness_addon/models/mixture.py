"""Mixture of spherical Gaussians (thesis §3.2.1: 500 components for the full body).

Fitted with scikit-learn's ``GaussianMixture(covariance_type="spherical")``, its means initialised by
k-means on a subsample of at most ``init_samples`` frames (k-means on all 150k frames x 500 centres is
most of the fitting time otherwise). Scored in NumPy alone: log sum_k w_k N(x | mu_k, v_k I), with the
log-sum-exp by hand; tests check it against ``GaussianMixture.score_samples``.
"""
from __future__ import annotations

import warnings

import numpy as np

from . import serialization as ser
from .base import FrameIndependentModel, ModelInputError, check_sequences
from .forward import log_spherical_gaussian, logsumexp


class MixtureOfGaussians(FrameIndependentModel):
    KIND = "mog"

    def __init__(self, *, n_components: int = 500, random_state: int = 0, n_iter: int = 100, tol: float = 1e-3,
                 reg_covar: float = 1e-6, init_samples: int = 20000):
        self.n_components = n_components
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.init_samples = init_samples

    def fit(self, sequences) -> "MixtureOfGaussians":
        from sklearn.cluster import KMeans
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.mixture import GaussianMixture

        X = np.concatenate(check_sequences(sequences, self.MIN_FRAMES, "MixtureOfGaussians"))
        k = int(self.n_components)
        if k < 1 or X.shape[0] < k:
            raise ModelInputError(f"MixtureOfGaussians: expected at least n_components={k} frames in total (and "
                                  f"n_components >= 1), found {X.shape[0]}")
        rng = np.random.default_rng(self.random_state)
        sample = X if X.shape[0] <= self.init_samples else X[rng.choice(X.shape[0], int(self.init_samples),
                                                                        replace=False)]
        centres = KMeans(n_clusters=k, n_init=1, random_state=self.random_state, max_iter=100).fit(sample)
        gm = GaussianMixture(n_components=k, covariance_type="spherical", max_iter=int(self.n_iter), tol=self.tol,
                             reg_covar=self.reg_covar, means_init=centres.cluster_centers_,
                             random_state=self.random_state)
        with warnings.catch_warnings():
            # Non-convergence within n_iter is recorded in ``converged_`` rather than warned about.
            warnings.filterwarnings("ignore", category=ConvergenceWarning)
            gm.fit(X)
        self.converged_ = bool(gm.converged_)
        self.weights_ = np.array(gm.weights_)
        self.means_ = np.array(gm.means_)
        self.variances_ = np.array(gm.covariances_)
        self.n_features_ = X.shape[1]
        return self

    def to_sklearn(self):
        """This model as a fitted-looking sklearn GaussianMixture (for checks against the library)."""
        from sklearn.mixture import GaussianMixture

        gm = GaussianMixture(n_components=self.weights_.shape[0], covariance_type="spherical")
        gm.weights_ = self.weights_.copy()
        gm.means_ = self.means_.copy()
        gm.covariances_ = self.variances_.copy()
        gm.precisions_cholesky_ = 1.0 / np.sqrt(self.variances_)
        gm.precisions_ = 1.0 / self.variances_
        gm.converged_ = True
        gm.n_features_in_ = self.n_features_
        return gm

    def _log_density(self, X):
        return logsumexp(np.log(self.weights_) + log_spherical_gaussian(X, self.means_, self.variances_), axis=1)

    @property
    def n_parameters(self) -> int:
        k, d = self.means_.shape
        return k * d + k + (k - 1)   # means, one variance each, weights

    def _parameter_arrays(self):
        return {"weights": self.weights_, "means": self.means_, "variances": self.variances_}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        means = ser.array(arrays, "means", (None, None))
        k, d = means.shape
        if k < 1 or d < 1:
            raise ser.ModelFormatError(f"expected 'means' of shape (K >= 1, D >= 1), found {means.shape}")
        model = cls(n_components=k)
        model.weights_ = ser.distribution(arrays, "weights", (k,))
        if not np.all(model.weights_ > 0):
            raise ser.ModelFormatError("expected positive 'weights', found a zero weight")
        model.means_ = means
        model.variances_ = ser.array(arrays, "variances", (k,), positive=True)
        model.n_features_ = d
        return model
