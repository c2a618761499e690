"""A check that a hinge joint (a knee, an elbow) stays within the range natural motion reaches: a knee bent
backwards, or folded further than any person folds it, is a pose no amount of texture makes natural.

The statistical models judge a joint's orientation by its density, and a Gaussian spread over a knee's 0-150
degrees of flexion puts 20 degrees of hyperextension only a little further from the mean than full
flexion, so none of them saw it (docs/accuracy-notes.md, session 9: the default scored knees and elbows
bent 30 degrees backwards as natural as the clips they came from, AUC 0.50). The check learns the range
from the data instead of a shape: the hinge angle is the joint's rotation about its hinge axis (the
twist of its quaternion about the axis the training rotations turn about, signed so that the training
data's median flexion is positive), and the range is ``[lo, hi]``, where ``lo`` is the ``support``-th
lowest of the training sequences' smallest angles and ``hi`` the ``support``-th highest of their largest
(each sequence's angles first median-filtered over 3 rows; training passes one sequence per clip): a limit
counts only when at least two clips reach it for at least two rows, so that one clip's capture glitch does
not widen it (one
training clip, 60_08, holds a knee 12 degrees backwards for 54 rows; every other row of every knee and
elbow lies within 3 degrees of straight).
Rotations off the hinge axis are not judged: the CMU knees and elbows have none, and a rig whose knee
turns a little about the shin is not unnatural for it.

The same check judges a shoulder's or a hip's twist about the upper arm or thigh (``axis`` given: the
bone's own axis, +y of CMU's dof frames): a limb turned over, so that the elbow or knee below bends the
wrong way (a marker swap or an Euler flip in the solve), twists it half a turn beyond anything natural.
The training data holds such flips itself: subject 05's right femur turns over (172-180 degrees from one
30 Hz row to the next) in 9 of its 20 clips, and 01_06's, 01_12's and 60_08's femurs jump by 120-180
degrees, so twist limits take ``support=3`` clips (docs/accuracy-notes.md, session 10).

A window's statistic is the largest excess of its (filtered) angles beyond the range; its score is
``-0.5 * (max(excess - tolerance, 0) / scale) ** 2``: 0 within ``tolerance`` (5 degrees) of the range,
about -6 at 15 degrees backwards (the shipped default's threshold is -5.8), about -28 at 25. Natural windows all
score 0, so ``min_spread`` tells the ensemble to measure failures in the score's own units.
"""
from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.ndimage import median_filter

from ..core.rotations import quat_to_expmap
from ..core.windows import window_starts, windows_problem
from . import serialization as ser
from .base import ModelInputError, WindowStatisticModel, check_sequences

TOLERANCE_DEG = 5.0
SCALE_DEG = 2.5
SUPPORT = 2  # training sequences that must reach a limit
FILTER_ROWS = 3  # a reach counts when it lasts two of three rows
#: A shoulder's or hip's twist: about the bone's own axis (+y of CMU's humerus and femur dof frames, the
#: bone pointing along -y), its limits reached by three training sequences (module docstring).
TWIST_AXIS = (0.0, 1.0, 0.0)
TWIST_SUPPORT = 3


def hinge_angles(quaternions: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(T,) degrees: the twist of unit quaternions (T, 4), w first, about the unit ``axis``, in (-180, 180]."""
    q = np.asarray(quaternions, dtype=np.float64)
    along = q[:, 1:4] @ np.asarray(axis, dtype=np.float64)
    return np.degrees(2.0 * np.arctan2(along, q[:, 0]))


def _wrapped(degrees: np.ndarray) -> np.ndarray:
    return (degrees + 180.0) % 360.0 - 180.0


def _filtered(angles: np.ndarray) -> np.ndarray:
    return median_filter(angles, size=FILTER_ROWS, mode="nearest") if len(angles) >= FILTER_ROWS else angles


def hinge_axis(sequences) -> np.ndarray:
    """The axis the training rotations turn about: the principal direction of their rotation vectors, signed
    so that the median hinge angle is positive (flexion)."""
    q = np.concatenate([np.asarray(x, dtype=np.float64)[:, :4] for x in sequences])
    _, _, vt = np.linalg.svd(quat_to_expmap(q), full_matrices=False)
    axis = vt[0] / np.linalg.norm(vt[0])
    if np.median(_wrapped(hinge_angles(q, axis))) < 0:
        axis = -axis
    return axis


class RangeOfMotion(WindowStatisticModel):
    KIND = "range_of_motion"
    MIN_FRAMES = 1
    min_spread = 1.0
    ROW_CHECK = True  # a window's score is its worst row's: segments shorter than a window are judged too

    def __init__(self, *, window_length: int = 60, window_step: int = 15, tolerance: float = TOLERANCE_DEG,
                 scale: float = SCALE_DEG, support: int = SUPPORT, axis=None):
        self.window_length = window_length
        self.window_step = window_step
        self.tolerance = tolerance
        self.scale = scale
        self.support = support
        self.axis = axis  # None: the hinge axis the training rotations turn about (``hinge_axis``)

    def _check_parameters(self) -> None:
        if not (np.isfinite(self.tolerance) and self.tolerance >= 0 and np.isfinite(self.scale) and self.scale > 0):
            raise ModelInputError(f"RangeOfMotion: expected a tolerance >= 0 and a scale > 0 (degrees), found "
                                  f"{self.tolerance!r} and {self.scale!r}")
        if int(self.support) != self.support or self.support < 1:
            raise ModelInputError(f"RangeOfMotion: expected a support of at least 1 sequence, found {self.support!r}")
        if self.axis is not None:
            axis = np.asarray(self.axis, dtype=np.float64)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
                raise ModelInputError(f"RangeOfMotion: expected the axis as a non-zero 3-vector (or None for the "
                                      f"hinge axis of the data), found {self.axis!r}")

    def fit(self, sequences) -> "RangeOfMotion":
        self._check_parameters()
        sequences = check_sequences(sequences, self.MIN_FRAMES, "RangeOfMotion")
        if sequences[0].shape[1] < 4:
            raise ModelInputError(f"RangeOfMotion: expected rows holding a quaternion (4 columns), found "
                                  f"{sequences[0].shape[1]}")
        if len(sequences) < self.support:
            raise ModelInputError(f"RangeOfMotion: expected at least {self.support} training sequences (a limit "
                                  f"must be reached in {self.support}), found {len(sequences)}")
        self.axis_ = hinge_axis(sequences) if self.axis is None else \
            np.asarray(self.axis, dtype=np.float64) / np.linalg.norm(self.axis)
        angles = [_filtered(self._angles(x, centre=0.0)) for x in sequences]
        lows = np.sort([a.min() for a in angles])
        highs = np.sort([a.max() for a in angles])[::-1]
        self.low_, self.high_ = float(lows[self.support - 1]), float(highs[self.support - 1])
        self.n_sequences_ = len(sequences)
        self.n_features_ = sequences[0].shape[1]
        return self

    def _angles(self, X, centre: float | None = None) -> np.ndarray:
        # wrapped about the range's centre, so that a knee folded past 180 is not read as bent backwards
        centre = 0.5 * (self.low_ + self.high_) if centre is None else centre
        return centre + _wrapped(hinge_angles(np.asarray(X)[:, :4], self.axis_) - centre)

    # ----------------------------------------------------------------------------------------- scoring
    def excess(self, X) -> np.ndarray:
        """(T,) degrees each row's (filtered) hinge angle lies beyond the natural range; 0 within it."""
        angles = _filtered(self._angles(X))
        return np.maximum(np.maximum(self.low_ - angles, angles - self.high_), 0.0)

    def window_log_density(self, X, starts, length: int) -> np.ndarray:
        """(W,) each window's score (module docstring): 0 unless its worst excess beats the tolerance."""
        excess = self.excess(X)
        starts = window_starts(starts)
        problem = windows_problem(len(excess), starts, length)
        if problem:
            raise ModelInputError(f"RangeOfMotion: {problem}")
        worst = sliding_window_view(excess, length)[starts].max(axis=1) if starts.size else np.zeros(0)
        return -0.5 * (np.maximum(worst - self.tolerance, 0.0) / self.scale) ** 2

    # -------------------------------------------------------------------------------------------- files
    @property
    def n_parameters(self) -> int:
        return 5  # axis (3), low, high

    def _parameter_arrays(self):
        return {"axis": np.asarray(self.axis_, dtype=np.float64), "low": np.array(self.low_),
                "high": np.array(self.high_), "tolerance": np.array(float(self.tolerance)),
                "scale": np.array(float(self.scale)), "support": np.array(int(self.support), dtype=np.int64),
                "n_sequences": np.array(self.n_sequences_, dtype=np.int64),
                "n_features": np.array(self.n_features_, dtype=np.int64),
                "window_length": np.array(self.window_length, dtype=np.int64),
                "window_step": np.array(self.window_step, dtype=np.int64)}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        model = cls(window_length=ser.integer(arrays, "window_length", minimum=1),
                    window_step=ser.integer(arrays, "window_step", minimum=1),
                    tolerance=ser.number(arrays, "tolerance", minimum=0.0), scale=ser.number(arrays, "scale", above=0.0),
                    support=ser.integer(arrays, "support", minimum=1))
        axis = ser.array(arrays, "axis", (3,))
        if not np.isclose(np.linalg.norm(axis), 1.0, atol=1e-6):
            raise ser.ModelFormatError(f"expected 'axis' to be a unit vector, found length {np.linalg.norm(axis):.6g}")
        model.axis_ = axis
        model.low_, model.high_ = ser.number(arrays, "low"), ser.number(arrays, "high")
        if not model.low_ <= model.high_:
            raise ser.ModelFormatError(f"expected 'low' <= 'high' (degrees), found {model.low_} and {model.high_}")
        model.n_sequences_ = ser.integer(arrays, "n_sequences", minimum=1)
        model.n_features_ = ser.integer(arrays, "n_features", minimum=4)
        return model
