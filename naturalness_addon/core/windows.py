"""Windows of a sequence: the one check that windows of ``length`` rows from ``starts`` lie inside it, for
every window statistic (dynamics, oscillation, resampling traces, ranges of motion), so that all of them
refuse the same windows with the same words."""
from __future__ import annotations

import numpy as np


def window_starts(starts) -> np.ndarray:
    """``starts`` as a flat array of row indices."""
    return np.asarray(starts, dtype=np.intp).reshape(-1)


def windows_problem(n: int, starts: np.ndarray, length: int, *, minimum: int = 1, unit: str = "rows") -> str | None:
    """What is wrong with windows of ``length`` rows from ``starts`` over ``n`` rows, or None."""
    if length < minimum:
        return f"expected windows of at least {minimum} {unit}, found {length}"
    if starts.size and (starts.min() < 0 or starts.max() + length > n):
        return (f"expected windows of {length} {unit} inside the {n} {unit}, found starts "
                f"{starts.min()}..{starts.max()}")
    return None
