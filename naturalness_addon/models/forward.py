"""The forward recursion, forward-backward and Gaussian emissions in NumPy alone.

Scoring (what runs inside Blender) is the scaled forward recursion (Rabiner): alpha_t is kept normalised,
and the normaliser c_t = p(x_t | x_<t) is the frame's likelihood. Emissions enter as
exp(log b_t - max_k log b_t) so that no frame underflows whatever its distance from the model; the
subtracted maximum is added back in log space. One call runs M models with the same state count K over W
windows at once: each time step is one batched matrix product (M, W, K) @ (M, K, K), so Python loops over
steps, never over models or windows (``frame_log_likelihood_many``, ``score_windows_many``).

Training (``forward_backward``) is the same recursion and its backward twin over all training sequences
at once, in a time-major row order (``TimeMajorLayout``) so that each step works on contiguous slices.
"""
from __future__ import annotations

import numpy as np

_LOG_2PI = float(np.log(2.0 * np.pi))
_TINY = np.finfo(np.float64).tiny
#: Scaled log emissions are clipped from below at this (exp = 1e-100): that changes no likelihood by more
#: than K * 1e-100 relative, and without it products of tiny emissions fall into the subnormal range, where
#: x86 arithmetic is ~100x slower (a 180-state model on 25-D features spent 20 s per EM iteration there).
LOG_NEGLIGIBLE = -230.0


def _exp_scaled(a: np.ndarray) -> np.ndarray:
    """exp(max(a, LOG_NEGLIGIBLE)) in place (a <= 0: emissions minus their row maximum)."""
    np.maximum(a, LOG_NEGLIGIBLE, out=a)
    return np.exp(a, out=a)


def log_diag_gaussian(X: np.ndarray, means: np.ndarray, variances: np.ndarray, *, out: np.ndarray | None = None,
                      design: np.ndarray | None = None) -> np.ndarray:
    """(T, K) log N(x_t | means[k], diag(variances[k])), as one matrix product [x^2, x] @ [-P/2; M P]
    (written into ``out`` if given; ``design`` = [X * X, X] may be passed to save recomputing it)."""
    precision = 1.0 / variances                                     # (K, D)
    constant = -0.5 * (X.shape[1] * _LOG_2PI + np.log(variances).sum(axis=1)
                       + (means * means * precision).sum(axis=1))   # (K,)
    if design is None:
        design = np.concatenate([X * X, X], axis=1)
    weights = np.concatenate([-0.5 * precision, means * precision], axis=1).T
    out = np.matmul(design, weights, out=out)
    out += constant
    return out


def log_spherical_gaussian(X: np.ndarray, means: np.ndarray, variances: np.ndarray) -> np.ndarray:
    """(T, K) log N(x_t | means[k], variances[k] * I), as one matrix product."""
    d = X.shape[1]
    precision = 1.0 / variances                                     # (K,)
    sq = (X * X).sum(axis=1)[:, None] - 2.0 * (X @ means.T) + (means * means).sum(axis=1)
    return -0.5 * (d * (_LOG_2PI + np.log(variances)) + sq * precision)


def logsumexp(a: np.ndarray, axis: int = -1) -> np.ndarray:
    top = np.max(a, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.sum(np.exp(a - top), axis=axis)) + np.squeeze(top, axis=axis)


#: Steps between renormalisations of alpha in the scoring recursion. Each step shrinks sum(alpha) by at
#: most the transition floor (1e-10, see hmm.PROBABILITY_FLOOR) times the best emission ratio (1), so 16
#: unnormalised steps stay above 1e-160, far from underflow; models with zero transitions fall back.
BLOCK = 16


def forward_log_normalizers(startprob: np.ndarray, transmat: np.ndarray, first: np.ndarray, rest: np.ndarray,
                            starts: np.ndarray, n_steps: int) -> np.ndarray:
    """log p(step j | earlier steps of its window), shape (n_steps, M, W).

    startprob (M, K); transmat (M, K, K); ``first`` (M, W, K): the log emissions of each window's first
    step; ``rest`` (R, M, K): log emissions of the later steps, window w's step j >= 1 using row
    ``starts[w] + j - 1``. For a plain HMM over frames E, ``first = E[starts]`` and ``rest = E[1:]``.
    ``rest`` is overwritten (with the scaled emissions).
    """
    m, w, k = first.shape
    out = np.empty((n_steps, m, w))
    top = first.max(axis=2)                                          # (M, W)
    alpha = startprob[:, None, :] * _exp_scaled(first - top[..., None])
    scale = alpha.sum(axis=2)
    alpha /= np.maximum(scale, _TINY)[..., None]
    out[0] = np.log(np.maximum(scale, _TINY)) + top
    if n_steps == 1:
        return out
    rest_top = rest.max(axis=2)                                      # (R, M)
    rest -= rest_top[..., None]
    rest_b = _exp_scaled(rest)
    if w == 1:
        s = int(starts[0])
        steps_b = rest_b[s:s + n_steps - 1, :, None, :]             # (n_steps-1, M, 1, K)
        tops = rest_top[s:s + n_steps - 1, :, None]
    else:
        steps_b = None
        tops = rest_top[starts[None, :] + np.arange(n_steps - 1)[:, None]].transpose(0, 2, 1)
    logs = _blocked_recursion(alpha, transmat, steps_b, rest_b, starts, n_steps - 1)
    if logs is None:   # a zero sum within a block (forbidden transitions): renormalise every step instead
        logs = _stepwise_recursion(alpha, transmat, steps_b, rest_b, starts, n_steps - 1)
    out[1:] = logs + tops
    return out


def _step_emission(steps_b, rest_b, starts, j):
    return steps_b[j] if steps_b is not None else rest_b[starts + j].transpose(1, 0, 2)


def _blocked_recursion(alpha, transmat, steps_b, rest_b, starts, n):
    """log normalisers of n steps, renormalising alpha every BLOCK steps (two array operations a step)."""
    logs = np.empty((n,) + alpha.shape[:2])
    buffer = np.empty((BLOCK,) + alpha.shape)
    previous = alpha
    for lo in range(0, n, BLOCK):
        size = min(BLOCK, n - lo)
        for j in range(size):
            current = np.matmul(previous, transmat, out=buffer[j])
            current *= _step_emission(steps_b, rest_b, starts, lo + j)
            previous = current
        sums = buffer[:size].sum(axis=3)                              # (size, M, W): prod of the c's so far
        if not np.all(sums[-1] > 0):
            return None
        np.log(sums, out=sums)
        logs[lo] = sums[0]
        logs[lo + 1:lo + size] = np.diff(sums, axis=0)
        previous = buffer[size - 1] / np.exp(sums[-1])[..., None]
    return logs


def _stepwise_recursion(alpha, transmat, steps_b, rest_b, starts, n):
    scales = np.empty((n,) + alpha.shape[:2])
    for j in range(n):
        alpha = np.matmul(alpha, transmat)
        alpha *= _step_emission(steps_b, rest_b, starts, j)
        c = alpha.sum(axis=2)
        np.maximum(c, _TINY, out=c)  # only a model with forbidden transitions reaches 0
        scales[j] = c
        alpha /= c[..., None]
    return np.log(scales)


class Posteriors:
    """What the E-step of EM needs from one forward-backward pass over all training sequences."""

    def __init__(self, log_likelihood: float, gamma: np.ndarray, start: np.ndarray, trans: np.ndarray):
        self.log_likelihood = log_likelihood   # sum over sequences of log P(sequence)
        self.gamma = gamma                     # (N, K) p(state at row n | its sequence), in layout order
        self.start = start                     # (K,) sum over sequences of gamma at their first row
        self.trans = trans                     # (K, K) expected transition counts


class TimeMajorLayout:
    """Rows of concatenated sequences reordered so that EM can advance every sequence at once.

    Sequences are sorted by length (longest first); block t holds row t of every sequence longer than t,
    in that order, so the sequences still running at step t are a prefix of the previous block and every
    step of the recursions reads and writes contiguous slices. EM works in this order throughout (its
    sums do not care); ``order`` maps layout rows to the rows of the concatenated input.
    """

    def __init__(self, lengths):
        lengths = np.asarray(lengths, dtype=np.intp)
        begins = np.cumsum(lengths) - lengths
        by_length = np.argsort(-lengths, kind="stable")
        sorted_lengths, sorted_begins = lengths[by_length], begins[by_length]
        self.n_steps = int(sorted_lengths[0])
        #: running[t]: how many sequences have more than t rows (the size of block t).
        self.running = np.searchsorted(-sorted_lengths, -np.arange(self.n_steps), side="left").astype(np.intp)
        self.offsets = np.concatenate([[0], np.cumsum(self.running)]).astype(np.intp)
        self.n_sequences = int(lengths.shape[0])
        self.order = np.concatenate([sorted_begins[:m] + t for t, m in enumerate(self.running)])

    def block(self, t: int) -> slice:
        return slice(int(self.offsets[t]), int(self.offsets[t + 1]))

    def to_input_order(self, rows: np.ndarray) -> np.ndarray:
        out = np.empty_like(rows)
        out[self.order] = rows
        return out


class Workspace:
    """Reusable (N, K) buffers for EM: fresh large arrays cost page faults on every iteration otherwise."""

    def __init__(self, n: int, k: int):
        self.emission = np.empty((n, k))
        self.alpha = np.empty((n, k))
        self.beta = np.empty((n, k))
        self.gamma = np.empty((n, k))
        self.scale = np.empty(n)


def forward_backward(startprob: np.ndarray, transmat: np.ndarray, log_emission: np.ndarray,
                     layout: TimeMajorLayout, workspace: Workspace | None = None) -> Posteriors:
    """Scaled forward-backward (Rabiner) over all sequences at once, rows in ``layout`` order.

    Each time step is one (running sequences, K) @ (K, K) product on contiguous slices, so the Python
    loop runs max(lengths) times rather than once per row. Per-row maxima are taken out of the emissions
    before exponentiating (no underflow however far a frame is from every state). ``log_emission`` is
    overwritten; the returned ``gamma`` is the workspace's buffer, valid until the next call.
    """
    n, k = log_emission.shape
    ws = workspace if workspace is not None else Workspace.__new__(Workspace)
    if workspace is None:
        ws.alpha, ws.beta, ws.gamma, ws.scale = (np.empty((n, k)), np.empty((n, k)), np.empty((n, k)),
                                                 np.empty(n))
    alpha, beta, gamma, scale = ws.alpha, ws.beta, ws.gamma, ws.scale
    offsets, running = layout.offsets, layout.running
    top = log_emission.max(axis=1)
    b = log_emission
    b -= top[:, None]
    _exp_scaled(b)
    first = layout.block(0)
    np.multiply(b[first], startprob, out=alpha[first])
    for t in range(layout.n_steps):
        rows = layout.block(t)
        current = alpha[rows]
        if t:
            previous = alpha[offsets[t - 1]:offsets[t - 1] + running[t]]
            np.matmul(previous, transmat, out=current)
            current *= b[rows]
        c = current.sum(axis=1)
        np.maximum(c, _TINY, out=c)   # only a model with forbidden transitions reaches 0
        scale[rows] = c
        current /= c[:, None]
    # Backward; once block t+1's beta is known, b there becomes beta * b / scale (what step t needs), and
    # the expected transitions gain sum over rows r of block t (with a successor s) of
    # alpha_r[i] A[i, j] (beta * b / scale)_s[j]: one (K, m) @ (m, K) product per step.
    transmat_t = np.ascontiguousarray(transmat.T)
    pairs = np.zeros((k, k))
    for t in range(layout.n_steps - 1, -1, -1):
        rows = layout.block(t)
        current = beta[rows]
        done = int(running[t + 1]) if t + 1 < layout.n_steps else 0
        if done:
            nxt = layout.block(t + 1)
            np.matmul(b[nxt], transmat_t, out=current[:done])
            pairs += alpha[rows][:done].T @ b[nxt]
        current[done:] = 1.0            # sequences whose last row is t
        b[rows] *= current
        b[rows] /= scale[rows][:, None]
    trans = transmat * pairs
    np.multiply(alpha, beta, out=gamma)
    gamma /= gamma.sum(axis=1, keepdims=True)
    log_likelihood = float(np.log(scale).sum() + top.sum())
    return Posteriors(log_likelihood, gamma, gamma[first].sum(axis=0), trans)


def _markov_groups(models, inputs, window: tuple[int, int] | None):
    """Group the Markov-chain models whose recursions can run as one batch (same K, same step layout)."""
    from .base import MarkovSwitchingModel

    groups: dict[tuple, list] = {}
    singles = []
    for i, (model, X) in enumerate(zip(models, inputs)):
        X = model.check_input(X)
        if not isinstance(model, MarkovSwitchingModel):
            singles.append((i, model, X))
            continue
        if window is None:
            starts, n_steps = np.zeros(1, dtype=np.intp), model._n_steps(X.shape[0])
        else:
            starts = model.window_starts(X.shape[0], *window)
            n_steps = model._n_steps(window[0])
        first, rest = model._step_log_emissions(X)
        key = (model.startprob_.shape[0], first.shape[0], rest.shape[0], n_steps, starts.tobytes())
        groups.setdefault(key, []).append((i, model, X, first, rest, starts, n_steps))
    return groups, singles


def _run_group(members):
    starts, n_steps = members[0][5], members[0][6]
    startprob = np.stack([m.startprob_ for _, m, *_ in members])
    transmat = np.stack([m.transmat_ for _, m, *_ in members])
    first = np.stack([f[starts] for _, _, _, f, *_ in members])
    rest = np.stack([r for *_, r, _, _ in members], axis=1)
    return forward_log_normalizers(startprob, transmat, first, rest, starts, n_steps)   # (steps, M, W)


def frame_log_likelihood_many(models, inputs) -> list[np.ndarray]:
    """``[m.frame_log_likelihood(X) for m, X in zip(models, inputs)]``, with the forward recursions of
    models that share a state count (and input length) run as one batch: an ensemble's 25 group HMMs
    take one step loop instead of 25."""
    groups, singles = _markov_groups(models, inputs, None)
    out: list = [None] * len(models)
    for i, model, X in singles:
        out[i] = model._frame_log_likelihood(X)
    for members in groups.values():
        step_ll = _run_group(members)[:, :, 0]
        for j, (i, model, X, *_) in enumerate(members):
            out[i] = model._steps_to_frames(X, step_ll[:, j])
    return out


def score_windows_many(models, inputs, length: int, step: int) -> list[np.ndarray]:
    """``[m.score_windows(X, length, step) for ...]``, batched over models as ``frame_log_likelihood_many``
    (and, as in ``score_windows``, over windows)."""
    groups, singles = _markov_groups(models, inputs, (length, step))
    out: list = [None] * len(models)
    for i, model, X in singles:
        out[i] = model._window_log_likelihood(X, model.window_starts(X.shape[0], length, step), length) / length
    for members in groups.values():
        totals = _run_group(members).sum(axis=0)       # (M, W)
        for j, (i, *_) in enumerate(members):
            out[i] = totals[j] / length
    return out
