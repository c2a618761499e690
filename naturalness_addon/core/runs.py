"""Runs of True in a boolean mask: the one place the project finds stretches (flagged windows, joints held
still, flights), so that all of them agree on where a run starts and stops."""
from __future__ import annotations

import numpy as np


def true_runs(mask) -> list[tuple[int, int]]:
    """(start, stop) half-open index pairs of every run of True in the 1-D ``mask``, in order."""
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 1:
        raise ValueError(f"expected a 1-D mask, found shape {m.shape}")
    edges = np.flatnonzero(np.diff(np.r_[0, m.astype(np.int8), 0]))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]
