"""Statistical models of natural motion (thesis §3.2): naive Bayes, mixture of Gaussians, HMM, SLDS;
and, beyond the thesis, a Gaussian over window statistics of a joint's or a foot's dynamics.

Every estimator shares ``base.SequenceModel``'s interface::

    model = GaussianHMM(n_components=60).fit([X1, X2, ...])  # (T_i, D) arrays of natural motion
    model.frame_log_likelihood(X)         # (T,) log p(x_t | x_<t), sums to log P(X)
    model.score(X)                        # eq. 3.1: log P(X) / T
    model.score_windows(X, length, step)  # each window scored as an independent clip
    frame_log_likelihood_many(models, inputs), score_windows_many(models, inputs, length, step)
                                          # the same for a whole ensemble, recursions batched across models
    arrays = model.to_arrays(); load_model(arrays)   # plain arrays, no pickles

Fitting needs scikit-learn / hmmlearn (imported inside ``fit``); scoring needs NumPy alone.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .base import ModelInputError, NotFittedModelError, SequenceModel
from .flight_gravity import FlightGravity
from .forward import frame_log_likelihood_many, score_windows_many
from .hmm import GaussianHMM
from .mixture import MixtureOfGaussians
from .naive_bayes import NaiveBayes
from .range_of_motion import RangeOfMotion
from .serialization import SCHEMA_VERSION, ModelFormatError, read_kind
from .slds import SLDS
from .window_gaussian import WindowGaussian

#: kind -> estimator class.
MODEL_KINDS: dict[str, type[SequenceModel]] = {
    cls.KIND: cls for cls in (NaiveBayes, MixtureOfGaussians, GaussianHMM, SLDS, WindowGaussian, FlightGravity,
                RangeOfMotion)
}


def load_model(arrays: Mapping[str, np.ndarray]) -> SequenceModel:
    """The model that ``to_arrays`` wrote, whatever its kind (ModelFormatError if not one of ours)."""
    kind = read_kind(arrays)
    if kind not in MODEL_KINDS:
        raise ModelFormatError(f"expected a model kind among {sorted(MODEL_KINDS)}, found {kind!r}")
    return MODEL_KINDS[kind].from_arrays(arrays)


__all__ = ["MODEL_KINDS", "SCHEMA_VERSION", "FlightGravity", "GaussianHMM", "MixtureOfGaussians", "ModelFormatError",
           "ModelInputError", "NaiveBayes", "NotFittedModelError", "RangeOfMotion", "SLDS", "SequenceModel", "WindowGaussian", "frame_log_likelihood_many",
           "load_model", "score_windows_many"]
