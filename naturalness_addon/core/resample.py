"""Changing a clip's frame rate, and the short low-pass filter the joint statistics use.

The thesis captures at 120 Hz and works at 30 Hz (§3.1, §4.1) by keeping every fourth frame; we do
the same (plain decimation, no interpolation, so every kept frame is a real captured pose with its
original frame number): ``resample`` offers only rates that divide the source rate exactly. A clip at
another rate (Blender's default 24 fps, 25, 50...) goes through ``interpolate`` (cubic splines) instead.
"""
from __future__ import annotations

import dataclasses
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


def interpolate(motion: Motion, target_rate: float) -> Motion:
    """The clip at ``target_rate`` Hz by cubic-spline interpolation of every channel over time, for rates
    that do not divide the clip's (24 fps to 30 Hz). Rotation channels are unwrapped first, so a turn
    through +-180 degrees stays a turn; each new frame keeps the number of the source frame nearest in time.
    The clip's duration is kept (the last sample at or before its last frame)."""
    from scipy.interpolate import CubicSpline

    source, target = float(motion.frame_rate), float(target_rate)
    if not (math.isfinite(target) and target > 0 and math.isfinite(source) and source > 0):
        raise ResampleError(f"expected positive frame rates, found {source:g} Hz to {target_rate!r}")
    n = motion.n_frames
    if n < 2:
        raise ResampleError(f"expected at least 2 frames to interpolate, found {n}")
    m = int(math.floor((n - 1) / source * target + 1e-9)) + 1
    t_source, t = np.arange(n) / source, np.arange(m) / target
    period = 360.0 if motion.angle_unit == "deg" else 2.0 * math.pi
    channels = {}
    for bone, values in motion.channels.items():
        values = np.array(values, dtype=np.float64)
        rotation = motion.rotation_columns(bone)
        if rotation:
            values[:, rotation] = np.unwrap(values[:, rotation], period=period, axis=0)
        channels[bone] = CubicSpline(t_source, values, axis=0)(t) if values.shape[1] else np.zeros((m, 0))
    nearest = np.clip(np.rint(t * source).astype(np.int64), 0, n - 1)
    return dataclasses.replace(motion, channels=channels, dofs=dict(motion.dofs), comments=list(motion.comments),
                               frame_numbers=motion.frame_numbers[nearest], frame_rate=target)


def to_rate(motion: Motion, target_rate: float) -> Motion:
    """The clip at ``target_rate`` Hz: every n-th frame where the rate divides the clip's (``resample``),
    else interpolated (``interpolate``)."""
    try:
        return resample(motion, target_rate)
    except ResampleError:
        return interpolate(motion, target_rate)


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
