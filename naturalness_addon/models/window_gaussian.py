"""A Gaussian over window statistics (``features.dynamics``): a model of a joint's or a foot's motion
texture, fitted on natural motion only.

Unlike the thesis's models, it scores windows, not frames: a window of ``length`` rows is reduced to a few
statistics (``statistic="joint"``: six, from the joint's orientation quaternion, columns 0-3 of its group;
``"joint_fine"``: the same six at the capture rate, from the four 120 Hz quaternions in each row's 16
columns; ``"resampling"``: four, the traces of a retiming in the whole body's acceleration floor at the
capture rate (``features.resampling``), from every joint's 16 such columns, each window judged on the
``context`` rows about its centre; ``"contact"``: one, from a foot's height and horizontal speed;
``"symmetry"``: one, from the quaternions of a joint and its mirror image in columns 0-3 and 4-7;
``"oscillation"``: one, whether two of a limb's channels swing at unrelated frequencies
(``features.oscillation``), from its three joints' quaternions in columns 0-11, each window judged on the
``context`` rows about its centre; ``"roughness"``: three, how roughly a limb's three segment ends move in the
pelvis's frame for their speed (``features.roughness``), from their positions in columns 0-8; ``"kink"``: one,
the sharpest step of the whole body's velocities at the capture rate (``features.kinks``), from the four
``log F`` in each row) and
scored by their log density under one full-covariance Gaussian (one-sided for contacts, where only a foot
sliding faster than usual counts against a window, for symmetry, where only two sides more alike than
usual do, for resampling, where only a floor more periodic than usual does, for oscillation, for
roughness, where only a limb rougher than usual does, and for kinks, where only a sharper step does). A
statistic that never varies over the training windows is refused (its Gaussian would be singular).

A two-sided model may be judged ``given`` some of its statistics: a window then scores the log density of
the other statistics conditioned on those (the full density less the marginal of the given ones); with
``given_squared`` the Gaussian is over the statistics and the squares of the given ones, and a window is
judged given both, so that what the others are expected to be is quadratic in the given ones, not linear.
The joint members at 30 Hz are judged given their mean speed and its square: how much a joint moves is
what the person is doing (a seated knee hardly moves), the texture of its accelerations and jerks at that
speed is what makes the motion look captured, and near the capture's noise floor that texture stops
falling with the speed (``docs/accuracy-notes.md``, session 11). The capture-rate members are not: at 120 Hz
jitter raises the mean speed itself, and judged given it they would see jitter barely better than the
30 Hz members do, which is what they are for. Roughness is one-sided and judged given its speed and its square
too: a window's accelerations are compared with what the Gaussian conditioned on the speed expects, and only
the excess counts (``_one_sided_given``).

A one-sided model may have a ``dead_zone``: a window whose one-sided deviation lies within that Mahalanobis
distance of the mean is not judged, so that the model becomes a check natural motion never fails
(symmetry: natural windows stay within 6 of the mean, exact copies lie 19 and more away). Beyond it a
window scores the Gaussian's log density relative to the dead zone's edge, ``-0.5 (m^2 - dead_zone^2)``: a
failure counts with the full weight of how improbable it is (files written before this rule was recorded,
without ``dead_zone_rule``, shift the deviation by the dead zone per statistic instead, and keep doing so).
Natural scores are then all alike, and ``min_spread`` tells the ensemble to measure failures in
log-density units. A contact model keeps the percentile of the planted speeds it was fitted on
(``contact_percentile``; files from before it was recorded used the median) and how many planted rows a
window needs (``contact_min_rows``; older files needed 3). The covariance is Ledoit-Wolf
shrunk (scikit-learn) so that six numbers estimated from a few thousand windows stay well conditioned. A
statistic that is undefined in a window (a foot that never touches the ground) is replaced by its mean:
the window is judged on the rest.

``score_windows`` gives each window's log density (the base class divides the total by the length, so the
total is that density times the length). ``frame_log_likelihood`` spreads the windows' densities over
their rows (each row: the mean over the ``window_step``-spaced windows covering it, divided by the window
length, so that its sum over a clip is comparable across clip lengths). Methods use these members'
windows only (``ensemble``: their clip score is their worst window).
"""
from __future__ import annotations

import numpy as np

from ..core.cmu import JOINTS
from ..features import dynamics, kinks, oscillation, resampling, roughness
from . import serialization as ser
from .base import ModelInputError, WindowStatisticModel, check_sequences

STATISTICS = ("joint", "joint_fine", "resampling", "contact", "symmetry", "oscillation", "roughness", "kink")
#: Statistics whose deviations count on one side only: +1 above the mean, -1 below it.
ONE_SIDED = {"contact": 1.0, "symmetry": -1.0, "resampling": 1.0, "oscillation": 1.0, "roughness": 1.0, "kink": 1.0}
#: One-sided statistics that may be judged given some of their statistics (the side applies to the others').
ONE_SIDED_GIVEN = ("roughness",)
#: Statistics that judge each window on ``context`` rows about its centre.
CONTEXT_STATISTICS = ("resampling", "oscillation")
#: How a dead zone scores the windows beyond it (module docstring): "edge" since it was recorded, "shift" before.
DEAD_ZONE_RULES = ("edge", "shift")
FINE_PER_ROW = 4  # capture frames per 30 Hz row for "joint_fine" and "resampling" (120 Hz)
#: Input columns of each statistic's rows (the rest read the first columns of wider rows, see ``_min_width``).
WIDTHS = {"joint": 4, "joint_fine": 4 * FINE_PER_ROW, "resampling": len(JOINTS) * 4 * FINE_PER_ROW, "symmetry": 8,
          "oscillation": 12, "roughness": roughness.COLUMNS_PER_LIMB, "kink": kinks.PER_ROW}
#: Output statistics of each.
N_STATISTICS = {"contact": len(dynamics.CONTACT_STATISTICS), "symmetry": len(dynamics.SYMMETRY_STATISTICS),
                "resampling": len(resampling.RESAMPLING_STATISTICS),
                "oscillation": len(oscillation.OSCILLATION_STATISTICS),
                "roughness": len(roughness.ROUGHNESS_STATISTICS), "kink": len(kinks.KINK_STATISTICS)}


def window_statistics(X: np.ndarray, starts, length: int, statistic: str,
                      contact_percentile: float = dynamics.CONTACT_PERCENTILE, context: int = 0,
                      contact_min_rows: int = dynamics.MIN_CONTACT_ROWS) -> np.ndarray:
    if statistic == "joint":
        return dynamics.joint_statistics(X[:, :4], starts, length)
    if statistic == "joint_fine":  # rows of 4 quaternions: the 120 Hz series, windows of 4x the rows
        k = FINE_PER_ROW
        q = np.asarray(X)[:, : 4 * k].reshape(-1, 4)
        return dynamics.joint_statistics(q, np.asarray(starts) * k, length * k, rate=30.0 * k)
    if statistic == "resampling":  # rows of every joint's 4 quaternions: the whole body at 120 Hz
        starts, length = _with_context(len(X), starts, length, context)
        k = FINE_PER_ROW
        x = np.asarray(X)[:, : WIDTHS["resampling"]]
        q = x.reshape(len(x), len(JOINTS), k, 4).transpose(0, 2, 1, 3).reshape(-1, len(JOINTS), 4)
        return resampling.resampling_statistics(q, np.asarray(starts) * k, length * k, rate=30.0 * k)
    if statistic == "contact":
        return dynamics.contact_statistics(X[:, :2], starts, length, contact_percentile, contact_min_rows)
    if statistic == "symmetry":
        return dynamics.symmetry_statistics(X[:, :4], X[:, 4:8], starts, length)
    if statistic == "oscillation":  # a limb's three joints, each window judged on the context about its centre
        starts, length = _with_context(len(X), starts, length, context)
        return oscillation.oscillation_statistics(np.asarray(X)[:, : WIDTHS["oscillation"]], starts, length)
    if statistic == "roughness":  # a limb's three segment ends in the pelvis's frame
        return roughness.roughness_statistics(X, starts, length)
    if statistic == "kink":  # log F at each row's four capture frames
        return kinks.kink_statistics(X, starts, length)
    raise ModelInputError(f"expected a statistic among {', '.join(STATISTICS)}, found {statistic!r}")


def _with_context(n: int, starts, length: int, context: int) -> tuple[np.ndarray, int]:
    """Windows widened to ``context`` rows about their centres, shifted to stay inside the ``n`` rows: a
    statistic that needs more rows than the method's windows still gives one value per window."""
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    wide = min(max(int(context), int(length)), n)
    if wide <= length:
        return starts, length
    return np.clip(starts + (length - wide) // 2, 0, n - wide), wide


class WindowGaussian(WindowStatisticModel):
    KIND = "window_gaussian"
    MIN_FRAMES = dynamics.MIN_ROWS

    def __init__(self, *, statistic: str = "joint", window_length: int = 60, window_step: int = 15,
                 dead_zone: float = 0.0, contact_percentile: float = dynamics.CONTACT_PERCENTILE, context: int = 0,
                 contact_min_rows: int = dynamics.MIN_CONTACT_ROWS, given: tuple[int, ...] = (),
                 given_squared: bool = False):
        self.statistic = statistic
        self.given = tuple(int(i) for i in given)
        self.given_squared = bool(given_squared)
        self.window_length = window_length
        self.window_step = window_step
        self.dead_zone = dead_zone
        self.contact_percentile = contact_percentile
        self.context = context
        self.contact_min_rows = contact_min_rows
        self.dead_zone_rule = "edge"

    @property
    def min_spread(self) -> float:
        """The least spread of natural scores the ensemble normalises with (see the module docstring)."""
        return 1.0 if self.dead_zone > 0 else 0.0

    # ----------------------------------------------------------------------------------------- fitting
    def _min_width(self) -> int:
        return WIDTHS.get(self.statistic, 2)

    def fit(self, sequences) -> "WindowGaussian":
        if self.statistic not in STATISTICS:
            raise ModelInputError(f"WindowGaussian: expected a statistic among {', '.join(STATISTICS)}, "
                                  f"found {self.statistic!r}")
        one_sided_only = self.dead_zone > 0 and self.statistic not in ONE_SIDED
        if not (np.isfinite(self.dead_zone) and self.dead_zone >= 0) or one_sided_only:
            raise ModelInputError(f"WindowGaussian: expected a dead zone >= 0, and 0 unless the statistic is one "
                                  f"of the one-sided {', '.join(ONE_SIDED)}; found {self.dead_zone!r} for "
                                  f"{self.statistic!r}")
        if not 0 <= self.contact_percentile <= 100:
            raise ModelInputError(f"WindowGaussian: expected a contact percentile in 0..100, "
                                  f"found {self.contact_percentile!r}")
        if int(self.contact_min_rows) < 1:
            raise ModelInputError(f"WindowGaussian: expected a contact window to need at least 1 planted row, "
                                  f"found {self.contact_min_rows!r}")
        problem = _given_problem(self.given, self.given_squared, self.statistic)
        if problem:
            raise ModelInputError(f"WindowGaussian: {problem}")
        if int(self.context) < 0 or (int(self.context) > 0 and self.statistic not in CONTEXT_STATISTICS):
            raise ModelInputError(f"WindowGaussian: expected a context of 0 rows, or more for the statistics "
                                  f"{', '.join(CONTEXT_STATISTICS)} only; found {self.context!r} for {self.statistic!r}")
        if int(self.window_length) < self.MIN_FRAMES or int(self.window_step) < 1:
            raise ModelInputError(f"WindowGaussian: expected window_length >= {self.MIN_FRAMES} and window_step >= 1, "
                                  f"found {self.window_length} and {self.window_step}")
        sequences = check_sequences(sequences, self.MIN_FRAMES, "WindowGaussian")
        if sequences[0].shape[1] < self._min_width():
            raise ModelInputError(f"WindowGaussian({self.statistic!r}): expected at least {self._min_width()} "
                                  f"columns, found {sequences[0].shape[1]}")
        stats = np.concatenate([self._statistics(x, *self._starts(len(x))) for x in sequences])
        stats = stats[np.all(np.isfinite(stats), axis=1)]
        if len(stats) < 2 * stats.shape[1] + 2:
            raise ModelInputError(f"WindowGaussian({self.statistic!r}): expected at least {2 * stats.shape[1] + 2} "
                                  f"windows with defined statistics to fit on, found {len(stats)}")
        from sklearn.covariance import LedoitWolf

        lw = LedoitWolf().fit(stats)
        spread = np.sqrt(np.clip(np.diag(lw.covariance_), 0.0, None))
        flat = [int(k) for k in np.flatnonzero(spread <= 1e-9 * np.maximum(1.0, np.abs(lw.location_)))]
        if flat:
            raise ModelInputError(f"WindowGaussian({self.statistic!r}): expected every statistic to vary over the "
                                  f"{len(stats)} training windows, found statistic(s) {flat} constant at "
                                  f"{lw.location_[flat]} (train on more varied natural clips)")
        self.mean_ = np.asarray(lw.location_, dtype=np.float64)
        self.precision_ = np.asarray(lw.precision_, dtype=np.float64)
        self.n_features_ = sequences[0].shape[1]
        self.n_windows_ = int(len(stats))
        return self

    # ----------------------------------------------------------------------------------------- scoring
    def _log_density(self, stats: np.ndarray) -> np.ndarray:
        stats = np.where(np.isfinite(stats), stats, self.mean_)
        d = stats - self.mean_
        side = ONE_SIDED.get(self.statistic)
        if side is not None and self.given:
            return self._one_sided_given(d, side)
        edge = 0.0
        if side is not None:  # a stiller planted foot, two sides less alike than usual: no defect
            if self.dead_zone_rule == "shift":  # files from before the edge rule
                sd = np.sqrt(np.diag(np.linalg.inv(self.precision_)))
                d = np.maximum(d * side - self.dead_zone * sd, 0.0)
            else:
                d, edge = np.maximum(d * side, 0.0), self.dead_zone ** 2
        sign, logdet = np.linalg.slogdet(self.precision_)
        squared = np.einsum("wi,ij,wj->w", d, self.precision_, d)
        full = 0.5 * (logdet - d.shape[1] * np.log(2 * np.pi)) - 0.5 * np.maximum(squared - edge, 0.0)
        if not self.given:
            return full
        g = self._conditioned()  # two-sided: the conditional is the full density less the marginal
        cov = np.linalg.inv(self.precision_)[np.ix_(g, g)]
        dg = d[:, g]
        marginal = -0.5 * (len(g) * np.log(2 * np.pi) + np.linalg.slogdet(cov)[1]
                           + np.einsum("wi,ij,wj->w", dg, np.linalg.inv(cov), dg))
        return full - marginal

    def _one_sided_given(self, d: np.ndarray, side: float) -> np.ndarray:
        """(W,) log density of the judged statistics under the Gaussian conditioned on the given ones, their
        deviation from the conditional mean counted on the statistic's side only (a limb smoother than its
        speed leads to expect is no defect)."""
        g = self._conditioned()
        o = [i for i in range(d.shape[1]) if i not in g]
        p_oo = self.precision_[np.ix_(o, o)]  # the conditional's precision
        p_og = self.precision_[np.ix_(o, g)]
        r = d[:, o] + np.linalg.solve(p_oo, p_og @ d[:, g].T).T  # deviation from the conditional mean
        r = np.maximum(r * side, 0.0)
        squared = np.einsum("wi,ij,wj->w", r, p_oo, r)
        return (0.5 * (np.linalg.slogdet(p_oo)[1] - len(o) * np.log(2 * np.pi))
                - 0.5 * np.maximum(squared - self.dead_zone ** 2, 0.0))

    def upper_level(self, sds: float) -> np.ndarray:
        """Each statistic's value ``sds`` of its (marginal) standard deviations above its mean, under the fitted
        Gaussian."""
        return self.mean_ + sds * np.sqrt(np.diag(np.linalg.inv(self.precision_)))

    def window_log_density(self, X, starts, length: int) -> np.ndarray:
        """(W,) the log density of each window's statistics."""
        return self._log_density(self._statistics(X, starts, length))

    def _statistics(self, X, starts, length: int) -> np.ndarray:
        stats = window_statistics(X, starts, length, self.statistic, self.contact_percentile, int(self.context),
                                  int(self.contact_min_rows))
        return np.c_[stats, stats[:, list(self.given)] ** 2] if self.given_squared else stats

    def _conditioned(self) -> list[int]:
        """The columns a window is judged given: the given statistics, and their squares after the others."""
        width = N_STATISTICS.get(self.statistic, len(dynamics.JOINT_STATISTICS))
        return list(self.given) + (list(range(width, width + len(self.given))) if self.given_squared else [])

    # -------------------------------------------------------------------------------------------- files
    @property
    def n_parameters(self) -> int:
        d = self.mean_.shape[0]
        return d + d * (d + 1) // 2

    def _parameter_arrays(self):
        return {"mean": self.mean_, "precision": self.precision_,
                "statistic": np.array(self.statistic), "n_features": np.array(self.n_features_, dtype=np.int64),
                "window_length": np.array(self.window_length, dtype=np.int64),
                "window_step": np.array(self.window_step, dtype=np.int64),
                "dead_zone": np.array(float(self.dead_zone)), "dead_zone_rule": np.array(self.dead_zone_rule),
                "given": np.array(self.given, dtype=np.int64), "given_squared": np.array(self.given_squared),
                **({"contact_percentile": np.array(float(self.contact_percentile)),
                    "contact_min_rows": np.array(int(self.contact_min_rows), dtype=np.int64)}
                   if self.statistic == "contact" else {}),
                **({"context": np.array(int(self.context), dtype=np.int64)}
                   if self.statistic in CONTEXT_STATISTICS else {})}

    @classmethod
    def _from_checked_arrays(cls, arrays):
        statistic = np.asarray(arrays.get("statistic", np.array("")))
        if statistic.dtype.kind != "U" or statistic.shape != () or str(statistic) not in STATISTICS:
            raise ser.ModelFormatError(f"expected 'statistic' among {', '.join(STATISTICS)}, found {statistic!r}")
        width = N_STATISTICS.get(str(statistic), len(dynamics.JOINT_STATISTICS))
        model = cls(statistic=str(statistic), window_length=ser.integer(arrays, "window_length", minimum=cls.MIN_FRAMES),
                    window_step=ser.integer(arrays, "window_step", minimum=1),
                    dead_zone=_dead_zone(arrays, str(statistic)), contact_percentile=ser.number(
                        arrays, "contact_percentile", minimum=0.0, maximum=100.0, default=50.0),
                    contact_min_rows=ser.integer(arrays, "contact_min_rows", minimum=1)
                    if "contact_min_rows" in arrays else 3,
                    context=ser.integer(arrays, "context", minimum=0) if str(statistic) in CONTEXT_STATISTICS else 0)
        rule = np.asarray(arrays.get("dead_zone_rule", np.array("shift")))
        if rule.dtype.kind != "U" or rule.shape != () or str(rule) not in DEAD_ZONE_RULES:
            raise ser.ModelFormatError(f"expected 'dead_zone_rule' among {', '.join(DEAD_ZONE_RULES)}, "
                                       f"found {rule!r}")
        model.dead_zone_rule = str(rule)
        model.given, model.given_squared = _given(arrays, str(statistic))
        width += len(model.given) if model.given_squared else 0  # the squares of the given statistics
        model.mean_ = ser.array(arrays, "mean", (width,))
        precision = ser.array(arrays, "precision", (width, width))
        if not np.allclose(precision, precision.T, atol=1e-9 * max(1.0, float(np.abs(precision).max()))):
            raise ser.ModelFormatError("expected a symmetric 'precision' matrix, found an asymmetric one")
        if np.linalg.eigvalsh(precision).min() <= 0:
            raise ser.ModelFormatError("expected a positive definite 'precision' matrix, found one that is not")
        model.precision_ = precision
        model.n_features_ = ser.integer(arrays, "n_features", minimum=model._min_width())
        return model


def _given(arrays, statistic: str) -> tuple[tuple[int, ...], bool]:
    """The statistics the file's windows are judged given, and whether their squares too; none in files
    written before there were any."""
    if "given" not in arrays:
        return (), False
    given = np.asarray(arrays["given"])
    if given.dtype.kind not in "iu" or given.ndim != 1:
        raise ser.ModelFormatError(f"expected 'given' as a 1-D array of integers, found {given.dtype} of shape "
                                   f"{given.shape}")
    squared = np.asarray(arrays.get("given_squared", np.array(False)))
    if squared.dtype.kind != "b" or squared.shape != ():
        raise ser.ModelFormatError(f"expected 'given_squared' as one boolean, found {squared.dtype} of shape "
                                   f"{squared.shape}")
    out = tuple(int(i) for i in given)
    problem = _given_problem(out, bool(squared), statistic)
    if problem:
        raise ser.ModelFormatError(f"'given': {problem}")
    return out, bool(squared)


def _given_problem(given: tuple[int, ...], squared: bool, statistic: str) -> str | None:
    """What is wrong with judging ``statistic``'s windows given the statistics ``given`` (and their squares
    when ``squared``), or None."""
    width = N_STATISTICS.get(statistic, len(dynamics.JOINT_STATISTICS))
    if given and ((statistic in ONE_SIDED and statistic not in ONE_SIDED_GIVEN) or len(set(given)) != len(given)
                  or len(given) >= width
                  or not all(0 <= i < width for i in given)):
        return (f"expected the statistics a window is judged given to be distinct indices below {width}, leaving "
                f"some judged, of a two-sided statistic or one of {', '.join(ONE_SIDED_GIVEN)}; found {given} "
                f"for {statistic!r}")
    if squared and not given:
        return "expected the squares of given statistics only where some are given, found none given"
    return None


def _dead_zone(arrays, statistic: str) -> float:
    """The file's dead zone; 0 in files written before there was one."""
    value = ser.number(arrays, "dead_zone", minimum=0.0, default=0.0)
    if value > 0 and statistic not in ONE_SIDED:
        raise ser.ModelFormatError(f"expected no dead zone for the two-sided statistic {statistic!r}, "
                                   f"found {value}")
    return value
