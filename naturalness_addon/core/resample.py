"""Changing a clip's frame rate, and the short low-pass filter the joint statistics use.

The thesis captures at 120 Hz and works at 30 Hz (§3.1, §4.1) by keeping every fourth frame; we do
the same (plain decimation, no interpolation, so every kept frame is a real captured pose with its
original frame number). Only rates that divide the source rate exactly are offered.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .amc import Motion
from .errors import NaturalnessError


class ResampleError(NaturalnessError, ValueError):
    """A frame rate, step or window that cannot be used as asked."""


def decimate(motion: Motion, step: int) -> Motion:
    """Every ``step``-th frame from the first, at ``frame_rate / step``; frame numbers are kept."""
    if isinstance(step, bool) or not isinstance(step, numbers.Integral) or step < 1:
        raise ResampleError(f"expected a whole-number step of 1 or more, found {step!r}")
    step = int(step)
    return motion.take(slice(None, None, step), frame_rate=motion.frame_rate / step)


def resample(motion: Motion, target_rate: float) -> Motion:
    """The clip at ``target_rate`` Hz, which must divide the clip's rate (120 -> 60, 40, 30, 24, ...)."""
    source = float(motion.frame_rate)
    try:
        target = float(target_rate)
    except (TypeError, ValueError):
        raise ResampleError(f"expected a frame rate in Hz, found {target_rate!r}") from None
    if not math.isfinite(target) or target <= 0:
        raise ResampleError(f"expected a positive frame rate, found {target_rate!r}")
    ratio = source / target
    step = round(ratio)
    if step < 1 or abs(ratio - step) > 1e-9 * max(ratio, 1.0):
        divisors = [source / k for k in range(1, 13) if (source / k) == int(source / k)]
        examples = ", ".join(f"{d:g}" for d in divisors[:8])
        raise ResampleError(f"expected a target rate that divides the source rate {source:g} Hz exactly "
                            f"({examples}, ...), found {target:g} Hz")
    return decimate(motion, step)


def smooth(values, window: int = 5) -> np.ndarray:
    """Centred moving average along axis 0 over ``window`` (odd) frames.

    Near the ends the window shrinks symmetrically (frame 0 is itself, frame 1 averages frames 0-2, ...)
    so that no value is invented: constants and straight lines pass through unchanged, and the result
    has the input's shape. Thesis §4.2 filters with a five-frame window before differentiating.
    """
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1 or window % 2 == 0:
        raise ResampleError(f"expected an odd whole-number window of 1 or more, found {window!r}")
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 0:
        raise ResampleError("expected values with a frame axis (shape (frames, ...)), found a scalar")
    n = values.shape[0]
    half = window // 2
    # half-width that fits at each frame
    reach = np.minimum(np.minimum(np.arange(n), np.arange(n)[::-1]), half)
    total = values.copy()
    for k in range(1, half + 1):
        if 2 * k >= n:
            break  # no frame has k neighbours on both sides
        use = (reach[k:n - k] >= k).reshape((-1,) + (1,) * (values.ndim - 1))
        total[k:n - k] += np.where(use, values[:n - 2 * k] + values[2 * k:], 0.0)
    count = (2 * reach + 1).reshape((-1,) + (1,) * (values.ndim - 1))
    return total / count
