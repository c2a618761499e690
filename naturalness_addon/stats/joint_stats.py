"""Joint statistics of thesis §4.2: limits, percentiles, Gaussian fits and 1-D log-density histograms.

For each of the 42 DOFs (Table 4.1 order) and for three quantities:

- ``angle``: the AMC Euler angle itself, every frame, radians (wrapped into (-pi, pi] by
  :func:`.corpus.pose_vectors`);
- ``velocity`` and ``acceleration``: central differences at the clip's frame rate (120 Hz) after a
  five-frame moving-average low-pass (the thesis's "low-pass filter with a five frame window"), in
  rad/s and rad/s^2. Angles are unwrapped along time first so a +-pi crossing is not a huge velocity.
  Only frames where the whole stencil lies inside the clip are used (a clip of n frames gives n - 6
  derivative samples), so no edge is estimated one-sidedly.

Statistics are accumulated clip by clip: min, max, mean and variance are combined exactly (Chan et al.'s
pairwise update, in float64); the samples themselves are kept as float32 (4 bytes x 42 x 3 per frame,
about 260 MB for the 516k-frame corpus) so the 1st/99th percentiles and histograms are exact.
Sigma is the maximum-likelihood Gaussian fit (ddof=0).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..core.cmu import TABLE_4_1
from ..core.resample import smooth
from .corpus import CorpusError

QUANTITIES = ("angle", "velocity", "acceleration")
STATISTICS = ("min", "max", "p1", "p99", "mean", "sigma")
LOW_PASS_WINDOW = 5
#: The thesis's histogram bin sizes (Fig. 4.2): rad, rad/s, rad/s^2.
BIN_WIDTHS = {"angle": 0.015, "velocity": 0.165, "acceleration": 3.0}


def low_pass(values: np.ndarray, window: int = LOW_PASS_WINDOW) -> np.ndarray:
    """``core.resample.smooth`` (centred moving average), kept only where the full window fits:
    (n - window + 1, ...). Its shrunken windows at the ends would bias the end frames' derivatives."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape[0] < window:
        return values[:0]
    half = window // 2
    return smooth(values, window)[half:values.shape[0] - half]


def derivatives(angles: np.ndarray, frame_rate: float, window: int = LOW_PASS_WINDOW, step: int = 1):
    """(velocity, acceleration), each (m - window - 1, dofs): central differences of the low-passed angles.

    ``step`` > 1 first keeps every step-th frame (m = ceil(n / step)) and differences at frame_rate / step:
    ``step=4`` is the thesis's 30 Hz working rate (see the report on which rate its Table 4.2 matches).
    """
    unwrapped = np.unwrap(np.asarray(angles, dtype=np.float64), axis=0)[::step]
    smooth = low_pass(unwrapped, window)
    if smooth.shape[0] < 3:
        empty = smooth[:0, ...]
        return empty, empty.copy()
    h = step / frame_rate
    velocity = (smooth[2:] - smooth[:-2]) / (2 * h)
    acceleration = (smooth[2:] - 2 * smooth[1:-1] + smooth[:-2]) / (h * h)
    return velocity, acceleration


@dataclass
class _Moments:
    """Count, mean, M2 (sum of squared deviations), min and max per column, combined exactly."""

    n: int = 0
    mean: np.ndarray | None = None
    m2: np.ndarray | None = None
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None

    def add(self, x: np.ndarray) -> None:
        if x.shape[0] == 0:
            return
        nb, mb = x.shape[0], x.mean(axis=0)
        m2b = ((x - mb) ** 2).sum(axis=0)
        if self.n == 0:
            self.n, self.mean, self.m2, self.lo, self.hi = nb, mb, m2b, x.min(axis=0), x.max(axis=0)
            return
        n = self.n + nb
        delta = mb - self.mean
        self.mean = self.mean + delta * nb / n
        self.m2 = self.m2 + m2b + delta ** 2 * self.n * nb / n
        self.lo, self.hi = np.minimum(self.lo, x.min(axis=0)), np.maximum(self.hi, x.max(axis=0))
        self.n = n


@dataclass
class JointStats:
    """Per-quantity tables: ``table[quantity][statistic]`` is an array over the DOFs."""

    table: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]  # samples per quantity
    samples: dict[str, np.ndarray] = field(repr=False, default_factory=dict)  # quantity -> (n, dofs) float32
    clips: int = 0

    @property
    def n_dofs(self) -> int:
        return int(self.table["angle"]["mean"].shape[0])

    def histogram(self, quantity: str, bin_width: float | None = None, lo=None, hi=None):
        """(counts (bins, dofs), edges (bins + 1,)) on one grid for all DOFs, covering [min, max] by default."""
        width = BIN_WIDTHS[quantity] if bin_width is None else bin_width
        x = self.samples[quantity]
        lo = float(np.floor(np.min(self.table[quantity]["min"]) / width) * width) if lo is None else lo
        hi = float(np.ceil(np.max(self.table[quantity]["max"]) / width) * width) if hi is None else hi
        bins = max(1, int(round((hi - lo) / width)))
        edges = lo + width * np.arange(bins + 1)
        counts = np.stack([np.histogram(x[:, j], bins=edges)[0] for j in range(x.shape[1])], axis=1)
        return counts, edges


class JointStatsAccumulator:
    """Add clips one by one (``add``), then ``finish()`` for a :class:`JointStats`."""

    def __init__(self, n_dofs: int = 42, window: int = LOW_PASS_WINDOW, step: int = 1):
        self.n_dofs, self.window, self.step = n_dofs, window, step
        self._moments = {q: _Moments() for q in QUANTITIES}
        self._chunks: dict[str, list[np.ndarray]] = {q: [] for q in QUANTITIES}
        self.clips = 0

    def add(self, angles: np.ndarray, frame_rate: float = 120.0) -> None:
        angles = np.asarray(angles, dtype=np.float64)
        if angles.ndim != 2 or angles.shape[1] != self.n_dofs:
            raise CorpusError(f"expected angles of shape (frames, {self.n_dofs}), found {angles.shape}")
        if not np.all(np.isfinite(angles)):
            raise CorpusError("expected finite joint angles, found NaN or infinity")
        velocity, acceleration = derivatives(angles, frame_rate, self.window, self.step)
        for q, x in zip(QUANTITIES, (angles, velocity, acceleration)):
            self._moments[q].add(x)
            if x.shape[0]:
                self._chunks[q].append(x.astype(np.float32))
        self.clips += 1

    def finish(self) -> JointStats:
        table, counts, samples = {}, {}, {}
        for q in QUANTITIES:
            m = self._moments[q]
            if m.n == 0:
                raise CorpusError(f"expected at least {self.window + 2} frames in some clip for {q}, found none")
            x = np.concatenate(self._chunks[q], axis=0)
            p1, p99 = np.percentile(x, [1, 99], axis=0)
            table[q] = {"min": m.lo, "max": m.hi, "p1": p1.astype(np.float64), "p99": p99.astype(np.float64),
                        "mean": m.mean, "sigma": np.sqrt(m.m2 / m.n)}
            counts[q], samples[q] = m.n, x
        return JointStats(table, counts, samples, self.clips)


def joint_statistics(angle_clips, frame_rate: float = 120.0, step: int = 1) -> JointStats:
    """Convenience: statistics of an iterable of (frames, 42) angle arrays."""
    acc = None
    for angles in angle_clips:
        angles = np.asarray(angles)
        if acc is None:
            acc = JointStatsAccumulator(angles.shape[1], step=step)
        acc.add(angles, frame_rate)
    if acc is None:
        raise CorpusError("expected at least one clip, found none")
    return acc.finish()


def dof_records(stats: JointStats) -> list[dict]:
    """One JSON-serialisable dict per Table 4.1 DOF: id, bone, dof and the three quantities' statistics."""
    if stats.n_dofs != len(TABLE_4_1):
        raise CorpusError(f"expected {len(TABLE_4_1)} DOFs (Table 4.1), found {stats.n_dofs}")
    out = []
    for j, (ident, _group, _name, bone, dof) in enumerate(TABLE_4_1):
        record = {"id": ident, "bone": bone, "dof": dof}
        for q in QUANTITIES:
            record[q] = {s: float(stats.table[q][s][j]) for s in STATISTICS}
        out.append(record)
    return out


def json_lines(stats: JointStats) -> str:
    return "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in dof_records(stats))


def csv_text(stats: JointStats) -> str:
    """The per-DOF table as CSV: id, group, joint, bone, dof, then quantity_statistic columns."""
    header = ["id", "group", "joint", "bone", "dof"] + [f"{q}_{s}" for q in QUANTITIES for s in STATISTICS]
    rows = [",".join(header)]
    for j, (ident, group, name, bone, dof) in enumerate(TABLE_4_1):
        values = [f"{stats.table[q][s][j]:.6g}" for q in QUANTITIES for s in STATISTICS]
        rows.append(",".join([str(ident), group, f'"{name}"', bone, dof] + values))
    return "\n".join(rows) + "\n"
