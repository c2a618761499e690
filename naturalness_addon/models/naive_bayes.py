"""Naive Bayes baseline (thesis §3.2.4): independent 1-D marginal histograms, one per feature.

Each feature's histogram has ``n_buckets`` (300) equal buckets over the training range [min, max]. Densities:
- a bucket holding ``n`` of the ``N`` training frames has density (n + a) / ((N + a * B) * width), with the
  pseudo-count ``a = pseudo_count`` (0.5) so that an empty bucket is unlikely but not impossible;
- a value outside the training range gets the density of an empty bucket divided by ``outside_factor``
  (10): rarer than anything seen, but a finite penalty, so that one wild feature cannot make the score -inf.
A feature that is constant in training gets a range of +-1e-6 (relative, at least 1e-9) around its value.
The score of a frame is the sum over features of log density.
"""
from __future__ import annotations

import numpy as np

from . import serialization as ser
from .base import FrameIndependentModel, ModelInputError, check_sequences


class NaiveBayes(FrameIndependentModel):
    KIND = "naive_bayes"

    def __init__(self, *, n_buckets: int = 300, pseudo_count: float = 0.5, outside_factor: float = 10.0):
        self.n_buckets = n_buckets
        self.pseudo_count = pseudo_count
        self.outside_factor = outside_factor

    def fit(self, sequences) -> "NaiveBayes":
        if int(self.n_buckets) < 1 or not self.pseudo_count > 0 or not self.outside_factor >= 1:
            raise ModelInputError(f"NaiveBayes: expected n_buckets >= 1, pseudo_count > 0, outside_factor >= 1; "
                                  f"found {self.n_buckets}, {self.pseudo_count}, {self.outside_factor}")
        X = np.concatenate(check_sequences(sequences, self.MIN_FRAMES, "NaiveBayes"))
        n, d = X.shape
        lo, hi = X.min(axis=0), X.max(axis=0)
        pad = np.where(hi > lo, 0.0, np.maximum(1e-6 * np.abs(lo), 1e-9))
        lo, hi = lo - pad, hi + pad
        b = int(self.n_buckets)
        index = self._bucket(X, lo, hi, b)
        counts = np.zeros((d, b))
        np.add.at(counts, (np.broadcast_to(np.arange(d), (n, d)), index), 1.0)
        width = (hi - lo) / b
        density = (counts + self.pseudo_count) / ((n + self.pseudo_count * b) * width[:, None])
        outside = self.pseudo_count / ((n + self.pseudo_count * b) * width) / self.outside_factor
        self.lower_, self.upper_ = lo, hi
        self.log_density_ = np.log(density)
        self.log_outside_ = np.log(outside)
        self.n_features_ = d
        return self

    @staticmethod
    def _bucket(X, lo, hi, b):
        scaled = (X - lo) / (hi - lo) * b
        return np.clip(np.floor(scaled), 0, b - 1).astype(np.intp)

    def _log_density(self, X):
        b = self.log_density_.shape[1]
        index = self._bucket(X, self.lower_, self.upper_, b)
        per_feature = np.take_along_axis(self.log_density_.T, index, axis=0)  # (T, D): [t, j] = table[j, index]
        outside = (X < self.lower_) | (X > self.upper_)
        per_feature = np.where(outside, self.log_outside_, per_feature)
        return per_feature.sum(axis=1)

    @property
    def n_parameters(self) -> int:
        # As Table 3.1 counts it (45,600 for 152 x 300): one height per bucket per feature.
        return int(self.log_density_.size)

    def _parameter_arrays(self):
        return {"lower": self.lower_, "upper": self.upper_, "log_density": self.log_density_,
                "log_outside": self.log_outside_}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        lower = ser.array(arrays, "lower", (None,))
        d = lower.shape[0]
        upper = ser.array(arrays, "upper", (d,))
        if not np.all(upper > lower):
            raise ser.ModelFormatError("expected 'upper' > 'lower' for every feature, found a bucket range of "
                                       "zero or negative width")
        log_density = ser.array(arrays, "log_density", (d, None))
        if log_density.shape[1] < 1:
            raise ser.ModelFormatError("expected at least one bucket per feature, found none")
        model = cls(n_buckets=log_density.shape[1])
        model.lower_, model.upper_ = lower, upper
        model.log_density_ = log_density
        model.log_outside_ = ser.array(arrays, "log_outside", (d,))
        model.n_features_ = d
        return model
