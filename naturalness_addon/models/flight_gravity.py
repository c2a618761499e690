"""A check that flights fall with gravity (``features.ballistics``): a clip played faster than it was
captured makes its jumps fall faster than g.

Unlike the other models it learns no shape from the data, because gravity is known: a window's score is
``-0.5 * (excess / scale) ** 2``, where ``excess`` is how far the log of its strongest flight's gravity (in
g) lies above ``log(tolerance)``, and 0 for a window without a flight or with flights up to the tolerance.
The tolerance (1.4 g) lies above the strongest natural flight of the CMU subjects (1.31 g) and below what
a clip played 1.25 times faster gives at the median (1.5 g); with the scale log(1.1), a clip played 1.5
times faster (jumps at about 2.2 g) scores about -11, twice as fast (4 g) about -60. ``fit`` checks the
natural training rows and records how many flights they hold and the strongest one's gravity (the model
card's evidence that the tolerance holds for them). Natural windows all score 0, so ``min_spread`` tells
the ensemble to measure failures in the score's own units.
"""
from __future__ import annotations

import numpy as np

from ..features import ballistics
from . import serialization as ser
from .base import ModelInputError, WindowStatisticModel, check_sequences

TOLERANCE_G = 1.4
SCALE = float(np.log(1.1))


class FlightGravity(WindowStatisticModel):
    KIND = "flight_gravity"
    MIN_FRAMES = 6
    min_spread = 1.0

    def __init__(self, *, window_length: int = 60, window_step: int = 15, tolerance: float = TOLERANCE_G,
                 scale: float = SCALE, rate: float = 30.0):
        self.window_length = window_length
        self.window_step = window_step
        self.tolerance = tolerance
        self.scale = scale
        self.rate = rate

    def _check_parameters(self) -> None:
        if not (np.isfinite(self.tolerance) and self.tolerance > 0 and np.isfinite(self.scale) and self.scale > 0
                and np.isfinite(self.rate) and self.rate > 0):
            raise ModelInputError(f"FlightGravity: expected a tolerance, scale and rate > 0, found "
                                  f"{self.tolerance!r}, {self.scale!r} and {self.rate!r}")

    def fit(self, sequences) -> "FlightGravity":
        self._check_parameters()
        sequences = check_sequences(sequences, self.MIN_FRAMES, "FlightGravity")
        if sequences[0].shape[1] < 2:
            raise ModelInputError(f"FlightGravity: expected ground rows with 2 columns, found {sequences[0].shape[1]}")
        gravities = [g for x in sequences for _, _, g in ballistics.flights(x[:, :2], self.rate)]
        self.n_flights_ = len(gravities)
        self.strongest_ = float(max(gravities)) if gravities else 0.0
        self.n_features_ = sequences[0].shape[1]
        return self

    # ----------------------------------------------------------------------------------------- scoring
    def window_log_density(self, X, starts, length: int) -> np.ndarray:
        """(W,) each window's score (module docstring): 0 unless its strongest flight beats the tolerance."""
        stats = ballistics.flight_statistics(np.asarray(X)[:, :2], starts, length, self.rate)[:, 0]
        excess = np.maximum(np.nan_to_num(stats, nan=-np.inf) - np.log(self.tolerance), 0.0)
        return -0.5 * (excess / self.scale) ** 2

    # -------------------------------------------------------------------------------------------- files
    @property
    def n_parameters(self) -> int:
        return 2

    def _parameter_arrays(self):
        return {"tolerance": np.array(float(self.tolerance)), "scale": np.array(float(self.scale)),
                "rate": np.array(float(self.rate)), "n_features": np.array(self.n_features_, dtype=np.int64),
                "window_length": np.array(self.window_length, dtype=np.int64),
                "window_step": np.array(self.window_step, dtype=np.int64),
                "n_flights": np.array(self.n_flights_, dtype=np.int64), "strongest": np.array(self.strongest_)}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        model = cls(window_length=ser.integer(arrays, "window_length", minimum=cls.MIN_FRAMES),
                    window_step=ser.integer(arrays, "window_step", minimum=1),
                    **{key: ser.number(arrays, key, above=0.0) for key in ("tolerance", "scale", "rate")})
        model.n_features_ = ser.integer(arrays, "n_features", minimum=2)
        model.n_flights_ = ser.integer(arrays, "n_flights", minimum=0)
        model.strongest_ = ser.number(arrays, "strongest")
        return model
