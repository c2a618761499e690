"""Gravity in flight: while no foot touches the ground, the body's centre of mass falls freely, so its
height follows a parabola whose curvature is -g/2. No capture noise or style changes that; a clip played
``s`` times faster bends the parabola ``s**2`` times as much (1.5 times faster: 2.25 g), a slowed one less.

``ground_rows`` (from forward kinematics, per frame): the centre of mass's height and the lowest foot
point's height (ankle, ball or toe tip of either foot), both above the clip's ground (the 2nd percentile of
that lowest point over the clip). The centre of mass weighs each segment's midpoint by its share of the
body's mass (de Leva 1996, men, mapped onto CMU's segments; neck segments are in the head's share).

``flights``: the spans of ``FLIGHT_SECONDS`` where the lowest foot point stays more than
``FLIGHT_CLEARANCE_M`` above the ground and the centre of mass rises at least ``ARC_M`` to an apex inside
the span and falls as much again (a jump, a hop, a running stride; not sitting on a stool or hanging on a
rope, where the feet are up but the body does not arc), each with the gravity its parabola implies, as a
multiple of ``G``. Natural flights of the CMU subjects give 0.95-1.0 g at the median; the training
subjects' strongest is 1.31 g, the test subjects' 1.12 g (the mass shares are a textbook's, not the
subject's).

``flight_statistics`` (per window): the log of the strongest flight's gravity among the flights lying
inside the window, NaN without one.
"""
from __future__ import annotations

import numpy as np

from ..core.errors import NaturalnessError
from ..core.runs import true_runs

G = 9.81  # m/s^2
FLIGHT_CLEARANCE_M = 0.06
FLIGHT_SECONDS = (0.12, 0.8)
ARC_M = 0.02
#: The clip's ground: this percentile of the lowest foot point's height over the clip.
GROUND_PERCENTILE = 2.0
#: Share of the body's mass per CMU segment (de Leva 1996, men): pelvis halves on the hip joints, the
#: trunk in three, the head with the neck, arms and legs per segment.
SEGMENT_MASS = {"lhipjoint": 0.0559, "rhipjoint": 0.0559, "lowerback": 0.0816, "upperback": 0.0816,
                "thorax": 0.1596, "head": 0.0694, "lhumerus": 0.0271, "rhumerus": 0.0271, "lradius": 0.0162,
                "rradius": 0.0162, "lhand": 0.0061, "rhand": 0.0061, "lfemur": 0.1416, "rfemur": 0.1416,
                "ltibia": 0.0433, "rtibia": 0.0433, "lfoot": 0.0137, "rfoot": 0.0137}
#: Segments whose ends are the foot points that can touch the ground: ankle, ball, toe tip.
FOOT_POINTS = ("ltibia", "rtibia", "lfoot", "rfoot", "ltoes", "rtoes")


class BallisticsError(NaturalnessError, ValueError):
    """Input that flights cannot be found in."""


def ground_rows(fk, up_axis: int = 1) -> np.ndarray:
    """(T, 2) per frame of ``fk`` (``core.kinematics.FKResult``, metres): the centre of mass's height and the
    lowest foot point's height, both above the clip's ground."""
    names = [b for b in SEGMENT_MASS if b in fk.names]
    feet = [b for b in FOOT_POINTS if b in fk.names]
    if not names or not feet:
        raise BallisticsError(f"expected CMU segments for the centre of mass and the feet ({', '.join(FOOT_POINTS)}), "
                              f"found {len(names)} mass segments and {len(feet)} foot points")
    idx = [fk.index(b) for b in names]
    share = np.array([SEGMENT_MASS[b] for b in names])
    share /= share.sum()
    mid = 0.5 * (fk.starts[:, idx, up_axis] + fk.ends[:, idx, up_axis])
    lowest = fk.ends[:, [fk.index(b) for b in feet], up_axis].min(axis=1)
    ground = np.percentile(lowest, GROUND_PERCENTILE)
    return np.stack([mid @ share - ground, lowest - ground], axis=1)


def flights(rows: np.ndarray, rate: float) -> list[tuple[int, int, float]]:
    """(first row, last row + 1, gravity / G) of each flight in ``rows`` (T, 2) of ``ground_rows``."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] < 2:
        raise BallisticsError(f"expected ground rows of shape (T, 2), found {rows.shape}")
    com, clearance = rows[:, 0], rows[:, 1]
    up = clearance > FLIGHT_CLEARANCE_M
    shortest, longest = (int(np.ceil(s * rate)) for s in FLIGHT_SECONDS)
    out = []
    for a, b in true_runs(up):
        if a == 0 or b == len(up) or not max(shortest, 4) <= b - a <= longest:
            continue  # a flight cut by the clip's ends, or too short or long to be one
        y = com[a:b]
        apex = int(np.argmax(y))
        if not 0 < apex < len(y) - 1 or min(y[apex] - y[0], y[apex] - y[-1]) < ARC_M:
            continue  # the body does not arc: it is held up (a stool, a rope, a bar)
        t = (np.arange(a, b) - 0.5 * (a + b - 1)) / rate
        curvature = np.polyfit(t, y, 2)[0]
        out.append((int(a), int(b), float(-2.0 * curvature / G)))
    return out


def flight_statistics(rows: np.ndarray, starts, length: int, rate: float = 30.0) -> np.ndarray:
    """(W, 1): the log of the strongest flight's gravity (in G) among the flights inside each window
    ``rows[s:s+length]``; NaN for a window without one. A flight that does not fall (gravity at or below
    zero) counts as the weakest there is."""
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    out = np.full((len(starts), 1), np.nan)
    found = flights(rows, rate)
    for i, s in enumerate(starts):
        inside = [g for a, b, g in found if a >= s and b <= s + length]
        if inside:
            out[i, 0] = np.log(max(max(inside), 1e-3))
    return out
