"""Kinks: frames where the whole body's velocities change at once, at the capture rate.

Captured motion is smooth at 120 Hz: muscles and tissue cannot change a body's velocity from one frame to
the next. A segment played backwards, two clips spliced without a blend, or linear keys leave velocities that
step at one frame, across every segment the edit touched. A frame ``t``'s kink statistic is how much better a
step in velocity at ``t`` explains the ``KINK_HALF_WIDTH`` frames either side than a constant acceleration
does: with ``v`` the velocities (m/s) of the root and of the 18 joints' segment ends in the world frame, over
the ``2 k`` velocities about ``t`` the least-squares fit of a line plus a step at ``t``, and

    F(t) = (sum of squares the step explains) / (residual sum of squares / (2 k - 3)),

pooled over every coordinate (``kink_curve``). The ratio does not depend on the speed or the body's size:
a slow motion with a kink scores as high as a fast one, and a hard but smooth change of direction (a jump's
take-off) is a line's work, not a step's. World coordinates carry the pelvis's turns to every end through
its lever arm, which the joints' own angles do not (docs/accuracy-notes.md, session 20: on the time reversals
of the test suite 0.86 alone from world ends, 0.57 from the joints' quaternions).

Rows (``kink_rows``): for each 30 Hz feature row, ``log F`` at its four capture frames (the frames
``ClipFeatures.fine`` stands for). Window statistic (``kink_statistics``): the largest over the window, judged
one-sided (``models.window_gaussian``): only a kink sharper than natural motion's counts. Clips not at
120 Hz (or a multiple) have no rows, and the member is left out for them (``ensemble.Member.optional``).
"""
from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..core.cmu import JOINTS
from .dynamics import DynamicsError

#: Velocities (capture frames) either side of the frame judged: 67 ms at 120 Hz. 6 and 10 did as well on
#: the suites, 12 and 16 worse (session 20).
KINK_HALF_WIDTH = 8
CAPTURE_RATE = 120.0  # Hz
PER_ROW = 4  # capture frames behind one 30 Hz feature row
#: The segments whose ends (and the root's position) the statistic pools: those every CMU-like rig has.
KINK_SEGMENTS = ("root",) + JOINTS
KINK_STATISTICS = ("log_kink_max",)
FLOOR = 1e-12  # keeps the ratio finite where a still body has no residual


def _step_basis(k: int) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal basis of the line over ``2 k`` velocities, and the unit step at ``k`` orthogonal to it."""
    n = 2 * k
    t = (np.arange(n) - (n - 1) / 2) / n
    line, _ = np.linalg.qr(np.stack([np.ones(n), t], axis=1))
    step = (np.arange(n) >= k).astype(np.float64)
    step -= line @ (line.T @ step)
    return line, step / np.linalg.norm(step)


def kink_curve(positions: np.ndarray, k: int = KINK_HALF_WIDTH, rate: float = CAPTURE_RATE) -> np.ndarray:
    """(frames,) ``log F`` at each frame of ``positions`` (frames, points, 3) or (frames, coordinates), in
    metres at ``rate``: NaN where fewer than ``k`` velocities lie on either side (the first ``k`` and last ``k``
    frames)."""
    x = np.asarray(positions, dtype=np.float64)
    x = x.reshape(len(x), -1) if x.ndim > 1 else x
    if x.ndim != 2 or not np.all(np.isfinite(x)):
        raise DynamicsError(f"expected finite positions (frames, coordinates), found shape {np.shape(positions)}"
                            f"{'' if np.all(np.isfinite(x)) else ' with non-finite values'}")
    if k < 2:
        raise DynamicsError(f"expected at least 2 velocities either side of a kink, found {k}")
    out = np.full(len(x), np.nan)
    n = 2 * k
    if len(x) < n + 1:
        return out
    v = np.diff(x, axis=0) * rate  # v[j]: from frame j to j + 1
    line, step = _step_basis(k)
    w = sliding_window_view(v, n, axis=0)  # (windows, coordinates, 2k); window i: v[i .. i+2k-1]
    total = np.einsum("tcn,tcn->t", w, w)
    on_line = np.einsum("tcn,nb->tcb", w, line)
    on_step = np.einsum("tcn,n->tc", w, step)
    explained = np.einsum("tc,tc->t", on_step, on_step)
    residual = np.maximum(total - np.einsum("tcb,tcb->t", on_line, on_line) - explained, FLOOR)
    # window i's step lies between v[i+k-1] and v[i+k]: at frame i + k
    out[k: k + len(w)] = np.log(np.maximum(explained, FLOOR) / (residual / (n - 3)))
    return out


def kink_rows(fk, n_rows: int) -> np.ndarray:
    """(n_rows, 4): ``log F`` at the four capture frames behind each 30 Hz row (row ``r`` stands for capture
    frames ``4 (r + 1)`` to ``4 (r + 1) + 3``, as ``quaternion_features.capture_rate_rows``), from the 120 Hz
    forward kinematics ``fk`` (in metres) of the clip."""
    ends = fk.ends[:, [fk.index(name) for name in KINK_SEGMENTS]]
    curve = kink_curve(ends)
    # the clip's first and last frames, which have no velocities on one side, get its smoothest value: they
    # never hold a window's largest, and every row stays finite for the models
    curve[~np.isfinite(curve)] = np.nanmin(curve) if np.any(np.isfinite(curve)) else 0.0
    rows = curve[PER_ROW: PER_ROW + PER_ROW * n_rows]
    if len(rows) != PER_ROW * n_rows:
        raise DynamicsError(f"expected {PER_ROW * n_rows} capture frames behind {n_rows} feature rows, found {len(rows)}")
    return rows.reshape(n_rows, PER_ROW)


def kink_statistics(X: np.ndarray, starts, length: int) -> np.ndarray:
    """(W, 1) ``KINK_STATISTICS`` of the windows of ``length`` rows at ``starts`` of the rows ``X`` (rows, 4):
    the largest ``log F`` the window holds."""
    x = np.asarray(X, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] < PER_ROW:
        raise DynamicsError(f"expected kink rows (rows, {PER_ROW}): log F at four capture frames; found shape {x.shape}")
    starts = np.asarray(starts, dtype=np.intp).reshape(-1)
    if length < 1 or (len(starts) and (starts.min() < 0 or starts.max() + length > len(x))):
        raise DynamicsError(f"expected windows inside the {len(x)} rows, found windows of {length} starting at "
                            f"{starts.min(initial=0)} to {starts.max(initial=0)}")
    per_row = x[:, :PER_ROW].max(axis=1)
    return per_row[starts[:, None] + np.arange(length)].max(axis=1)[:, None]


def kink_frames(rows, spans, level: float) -> np.ndarray:
    """Clip frame numbers whose ``log F`` exceeds ``level``, from a clip's kink rows and the clip frames each
    row stands for (``ClipFeatures.kinks`` and ``spans``, segment by segment): capture frame ``j`` of a row is
    the ``j``-th of the four equal parts of its span (at 120 Hz, the row's first frame plus ``j``)."""
    found = []
    for k, s in zip(rows, spans):
        k, s = np.asarray(k, dtype=np.float64), np.asarray(s, dtype=np.int64)
        if len(k) != len(s):
            raise DynamicsError(f"expected a span for each of the {len(k)} kink rows, found {len(s)}")
        r, j = np.nonzero(k[:, :PER_ROW] > level)
        width = s[r, 1] - s[r, 0] + 1
        found.append(s[r, 0] + (j * width) // PER_ROW)
    return np.unique(np.concatenate(found)) if found else np.zeros(0, dtype=np.int64)
