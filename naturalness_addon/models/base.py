"""The interface every estimator shares, and the input checks they all use.

Fitting takes a list of (T_i, D) arrays of natural motion (one per clip or clip piece); scoring takes one
(T, D) array. ``frame_log_likelihood`` gives log p(x_t | x_1..x_{t-1}) per frame, so that it sums to
log P(X | theta); ``score`` is thesis eq. 3.1 (that sum divided by T); ``score_windows`` scores
sub-sequences as independent clips (the §3.4 suggestion, used to say *when* a motion goes wrong).
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..core.errors import NaturalnessError


class ModelInputError(NaturalnessError, ValueError):
    """Data that a model cannot be fitted on or score: wrong shape, non-finite values, too few frames."""


class NotFittedModelError(NaturalnessError, RuntimeError):
    """A model used before ``fit`` (or ``from_arrays``) gave it parameters."""


def check_sequences(sequences, min_frames: int, model: str) -> list[np.ndarray]:
    """``sequences`` as a list of float64 (T_i, D) arrays with the same D, all finite, T_i >= min_frames."""
    if isinstance(sequences, np.ndarray):
        raise ModelInputError(f"{model}.fit: expected a list of (T, D) arrays (one per clip), found a single "
                              f"array of shape {sequences.shape}; wrap it in a list")
    if not isinstance(sequences, Sequence) or len(sequences) == 0:
        found = "an empty list" if isinstance(sequences, Sequence) else type(sequences).__name__
        raise ModelInputError(f"{model}.fit: expected a non-empty list of (T, D) arrays, found {found}")
    out = []
    n_features = None
    for i, seq in enumerate(sequences):
        arr = np.asarray(seq)
        if arr.dtype.kind not in "fiu":
            raise ModelInputError(f"{model}.fit: expected numeric arrays, found dtype {arr.dtype} in sequence {i}")
        if arr.ndim != 2 or arr.shape[1] == 0:
            raise ModelInputError(f"{model}.fit: expected (T, D) arrays with D >= 1, found shape {arr.shape} "
                                  f"in sequence {i}")
        if n_features is None:
            n_features = arr.shape[1]
        elif arr.shape[1] != n_features:
            raise ModelInputError(f"{model}.fit: expected every sequence to have {n_features} features (as "
                                  f"sequence 0), found {arr.shape[1]} in sequence {i}")
        if arr.shape[0] < min_frames:
            raise ModelInputError(f"{model}.fit: expected at least {min_frames} frames per sequence, found "
                                  f"{arr.shape[0]} in sequence {i}")
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ModelInputError(f"{model}.fit: expected finite values, found {arr[tuple(bad)]} in sequence {i} "
                                  f"at frame {bad[0]}, feature {bad[1]}")
        out.append(arr)
    return out


class SequenceModel:
    """Base class of the estimators; subclasses set ``KIND``, ``MIN_FRAMES`` and the abstract methods."""

    KIND: str = ""
    #: The fewest frames a sequence may have, for fitting and for scoring.
    MIN_FRAMES: int = 1

    n_features_: int

    # -- to override --------------------------------------------------------------------------------------
    def fit(self, sequences) -> "SequenceModel":
        raise NotImplementedError

    def _frame_log_likelihood(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _window_log_likelihood(self, X: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
        """Total log-likelihood of each window X[s:s+length] scored as an independent sequence."""
        raise NotImplementedError

    @property
    def n_parameters(self) -> int:
        raise NotImplementedError

    def _parameter_arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @classmethod
    def _from_checked_arrays(cls, arrays: Mapping[str, np.ndarray]) -> "SequenceModel":
        raise NotImplementedError

    # -- shared -------------------------------------------------------------------------------------------
    @property
    def is_fitted(self) -> bool:
        return hasattr(self, "n_features_")

    def check_input(self, X) -> np.ndarray:
        """X as a float64 (T, D) array fit for scoring by this model, or a ModelInputError saying why not."""
        name = type(self).__name__
        if not self.is_fitted:
            raise NotFittedModelError(f"{name}: expected a fitted model (call fit or from_arrays first)")
        arr = np.asarray(X)
        if arr.dtype.kind not in "fiu":
            raise ModelInputError(f"{name}: expected a numeric (T, D) array, found dtype {arr.dtype}")
        if arr.ndim != 2 or arr.shape[1] != self.n_features_:
            raise ModelInputError(f"{name}: expected an array of shape (T, {self.n_features_}), found {arr.shape}")
        if arr.shape[0] < self.MIN_FRAMES:
            raise ModelInputError(f"{name}: expected at least {self.MIN_FRAMES} frames, found {arr.shape[0]}")
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ModelInputError(f"{name}: expected finite values, found {arr[tuple(bad)]} at frame {bad[0]}, "
                                  f"feature {bad[1]}")
        return arr

    def frame_log_likelihood(self, X) -> np.ndarray:
        """(T,) log p(x_t | x_1..x_{t-1}) under the model; it sums to log P(X | theta)."""
        return self._frame_log_likelihood(self.check_input(X))

    def score(self, X) -> float:
        """Thesis eq. 3.1: log P(X | theta) / T."""
        ll = self.frame_log_likelihood(X)
        return float(ll.sum() / ll.shape[0])

    def window_starts(self, n_frames: int, length: int, step: int) -> np.ndarray:
        if not (isinstance(length, (int, np.integer)) and isinstance(step, (int, np.integer))):
            raise ModelInputError(f"expected integer window length and step, found {length!r} and {step!r}")
        if length < self.MIN_FRAMES or length > n_frames:
            raise ModelInputError(f"{type(self).__name__}: expected a window length between {self.MIN_FRAMES} "
                                  f"and the clip's {n_frames} frames, found {length}")
        if step < 1:
            raise ModelInputError(f"expected a window step >= 1, found {step}")
        return np.arange(0, n_frames - length + 1, step, dtype=np.intp)

    def score_windows(self, X, length: int, step: int) -> np.ndarray:
        """(n_windows,) eq. 3.1 score of each window X[s:s+length], s in range(0, T-length+1, step), each
        scored as an independent sequence (the recursion restarts from the initial distribution)."""
        X = self.check_input(X)
        starts = self.window_starts(X.shape[0], length, step)
        return self._window_log_likelihood(X, starts, int(length)) / length

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The model as plain numeric arrays (plus the ``kind`` string), for an .npz without pickles."""
        if not self.is_fitted:
            raise NotFittedModelError(f"{type(self).__name__}: expected a fitted model to serialise")
        from .serialization import header

        out = header(self.KIND)
        out.update({k: np.array(v, copy=True, order="C") for k, v in self._parameter_arrays().items()})
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> "SequenceModel":
        """A model from ``to_arrays`` output; shapes, dtypes and values are checked (ModelFormatError)."""
        from .serialization import check_header

        check_header(arrays, cls.KIND)
        return cls._from_checked_arrays(arrays)


class WindowStatisticModel(SequenceModel):
    """Models that judge windows of ``window_length`` rows every ``window_step`` by a statistic of each
    (``window_log_density``, per row): their clip score is their worst window (``WINDOWS_ONLY``), and a
    frame's term is the mean density of the windows covering it."""

    WINDOWS_ONLY = True
    window_length: int
    window_step: int

    def window_log_density(self, X: np.ndarray, starts, length: int) -> np.ndarray:
        raise NotImplementedError

    def _starts(self, n: int) -> tuple[np.ndarray, int]:
        length = min(int(self.window_length), n)
        return np.arange(0, n - length + 1, max(int(self.window_step), 1), dtype=np.intp), length

    def _window_log_likelihood(self, X, starts, length):
        return self.window_log_density(X, starts, length) * length

    def _frame_log_likelihood(self, X):
        starts, length = self._starts(len(X))
        density = self.window_log_density(X, starts, length)
        total, count = np.zeros(len(X)), np.zeros(len(X))
        for s, v in zip(starts, density):
            total[s: s + length] += v
            count[s: s + length] += 1
        return np.where(count > 0, total / np.maximum(count, 1), density.mean()) / length


class FrameIndependentModel(SequenceModel):
    """Models whose per-frame term depends on that frame alone (naive Bayes, mixture of Gaussians)."""

    def _frame_log_likelihood(self, X: np.ndarray) -> np.ndarray:
        return self._log_density(X)

    def _log_density(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _window_log_likelihood(self, X, starts, length):
        # With no dependence between frames, a window's log-likelihood is a difference of a cumulative sum.
        cumulative = np.concatenate([[0.0], np.cumsum(self._log_density(X))])
        return cumulative[starts + length] - cumulative[starts]


class MarkovSwitchingModel(SequenceModel):
    """Models with a hidden Markov chain (HMM, SLDS): scored by the forward recursion of ``forward.py``.

    Subclasses give ``startprob_`` (K,), ``transmat_`` (K, K) and ``_step_log_emissions(X)`` returning
    ``(first, rest)``: a window starting at frame s begins with emission row ``first[s]`` and its step
    j >= 1 uses ``rest[s + j - 1]``; a window of ``length`` frames has ``_n_steps(length)`` steps.
    """

    def _step_log_emissions(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _n_steps(self, length: int) -> int:
        return length

    def _steps_to_frames(self, X: np.ndarray, step_ll: np.ndarray) -> np.ndarray:
        """Per-frame log p(x_t | x_<t) from the per-step ones of the whole sequence."""
        return step_ll

    def _frame_log_likelihood(self, X):
        from .forward import forward_log_normalizers

        first, rest = self._step_log_emissions(X)
        n_steps = self._n_steps(X.shape[0])
        step_ll = forward_log_normalizers(self.startprob_[None], self.transmat_[None], first[None, :1],
                                          rest[:, None, :].copy(), np.zeros(1, dtype=np.intp), n_steps)[:, 0, 0]
        return self._steps_to_frames(X, step_ll)

    def _window_log_likelihood(self, X, starts, length):
        from .forward import forward_log_normalizers

        first, rest = self._step_log_emissions(X)
        step_ll = forward_log_normalizers(self.startprob_[None], self.transmat_[None], first[None, starts],
                                          rest[:, None, :].copy(), starts, self._n_steps(length))
        return step_ll[:, 0, :].sum(axis=0)
