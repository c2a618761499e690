"""Principal component analysis in NumPy, keeping the fewest components that explain a share of variance.

Thesis §3.2: the HMM and SLDS groups are reduced with PCA keeping 99% of the variance for the full body
and 99.9% for the smaller groups. Scoring needs NumPy only; the tests check it against scikit-learn.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import NaturalnessError

FULL_BODY_VARIANCE = 0.99
GROUP_VARIANCE = 0.999


@dataclass
class PCA:
    mean: np.ndarray  # (D,)
    components: np.ndarray  # (k, D), rows orthonormal
    explained_variance: np.ndarray  # (k,)
    total_variance: float

    @classmethod
    def fit(cls, X: np.ndarray, variance: float = GROUP_VARIANCE) -> "PCA":
        """Fit on rows of ``X`` (N, D); keep the fewest components whose variance share is >= ``variance``."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] < 2:
            raise NaturalnessError(f"expected at least 2 rows of features to fit a PCA, found shape {X.shape}")
        if not 0.0 < variance <= 1.0:
            raise NaturalnessError(f"expected a variance share in (0, 1], found {variance}")
        mean = X.mean(axis=0)
        # the D x D covariance is cheap (D <= 151) and avoids an N x D SVD
        cov = np.cov(X - mean, rowvar=False, bias=False).reshape(X.shape[1], X.shape[1])
        values, vectors = np.linalg.eigh(cov)
        order = np.argsort(values)[::-1]
        values, vectors = np.clip(values[order], 0.0, None), vectors[:, order]
        total = float(values.sum())
        if total <= 0:
            k = 1
        else:
            share = np.cumsum(values) / total
            k = int(np.searchsorted(share, variance - 1e-12) + 1)
            k = min(max(k, 1), X.shape[1])
        components = vectors[:, :k].T
        # a deterministic sign per component (largest entry positive), so refits give identical files
        signs = np.sign(components[np.arange(k), np.argmax(np.abs(components), axis=1)])
        components = components * np.where(signs == 0, 1.0, signs)[:, None]
        return cls(mean=mean, components=components, explained_variance=values[:k], total_variance=total)

    @property
    def n_components(self) -> int:
        return int(self.components.shape[0])

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        return self.explained_variance / self.total_variance if self.total_variance > 0 else np.ones(1)

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.shape[-1] != self.mean.shape[0]:
            raise NaturalnessError(f"expected {self.mean.shape[0]} features for this PCA, found {X.shape[-1]}")
        return (X - self.mean) @ self.components.T

    def inverse_transform(self, Y: np.ndarray) -> np.ndarray:
        return np.asarray(Y) @ self.components + self.mean

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"mean": self.mean, "components": self.components,
                "explained_variance": self.explained_variance, "total_variance": np.array(self.total_variance)}

    @classmethod
    def from_arrays(cls, arrays) -> "PCA":
        try:
            mean = np.asarray(arrays["mean"], dtype=np.float64)
            components = np.asarray(arrays["components"], dtype=np.float64)
            explained = np.asarray(arrays["explained_variance"], dtype=np.float64)
            total = float(arrays["total_variance"])
        except (KeyError, TypeError, ValueError) as exc:
            raise NaturalnessError(f"expected PCA arrays mean, components, explained_variance, total_variance; "
                                   f"found a problem: {exc}") from None
        if mean.ndim != 1 or components.ndim != 2 or components.shape[1] != mean.shape[0] \
                or explained.shape != (components.shape[0],):
            raise NaturalnessError(f"expected consistent PCA shapes, found mean {mean.shape}, "
                                   f"components {components.shape}, explained_variance {explained.shape}")
        return cls(mean=mean, components=components, explained_variance=explained, total_variance=total)
