"""The forward recursion and Gaussian emissions in NumPy alone (what scoring inside Blender runs).

The recursion is the scaled one (Rabiner): alpha_t is kept normalised, and the normaliser
c_t = p(x_t | x_<t) is the frame's likelihood. Emissions enter as exp(log b_t - max_k log b_t) so that no
frame underflows whatever its distance from the model; the subtracted maximum is added back in log space.
One call runs M models with the same state count K over W windows at once: each time step is one batched
matrix product (M, W, K) @ (M, K, K), so Python loops over steps, never over models or windows.
"""
from __future__ import annotations

import numpy as np

_LOG_2PI = float(np.log(2.0 * np.pi))
_TINY = np.finfo(np.float64).tiny


def log_diag_gaussian(X: np.ndarray, means: np.ndarray, variances: np.ndarray) -> np.ndarray:
    """(T, K) log N(x_t | means[k], diag(variances[k])), as two matrix products."""
    precision = 1.0 / variances                                     # (K, D)
    constant = -0.5 * (X.shape[1] * _LOG_2PI + np.log(variances).sum(axis=1)
                       + (means * means * precision).sum(axis=1))   # (K,)
    return constant - 0.5 * ((X * X) @ precision.T) + X @ (means * precision).T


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


def forward_log_normalizers(startprob: np.ndarray, transmat: np.ndarray, first: np.ndarray, rest: np.ndarray,
                            starts: np.ndarray, n_steps: int) -> np.ndarray:
    """log p(step j | earlier steps of its window), shape (n_steps, M, W).

    startprob (M, K); transmat (M, K, K); ``first`` (M, W, K): the log emissions of each window's first
    step; ``rest`` (M, R, K): log emissions of the later steps, window w's step j >= 1 using row
    ``starts[w] + j - 1``. For a plain HMM over frames E, ``first = E[starts]`` and ``rest = E[1:]``.
    """
    m, w, k = first.shape
    out = np.empty((n_steps, m, w))
    top = first.max(axis=2)                                          # (M, W)
    alpha = startprob[:, None, :] * np.exp(first - top[..., None])
    scale = alpha.sum(axis=2)
    alpha /= np.maximum(scale, _TINY)[..., None]
    out[0] = np.log(np.maximum(scale, _TINY)) + top
    if n_steps == 1:
        return out
    rest_top = rest.max(axis=2)                                      # (M, R)
    rest_b = np.exp(rest - rest_top[..., None])
    scales = np.empty((n_steps - 1, m, w))
    if w == 1:
        s = int(starts[0])
        steps_b = rest_b[:, s:s + n_steps - 1].transpose(1, 0, 2)    # (n_steps-1, M, K), contiguous per step
        steps_b = np.ascontiguousarray(steps_b)[:, :, None, :]
        for j in range(n_steps - 1):
            alpha = np.matmul(alpha, transmat)
            alpha *= steps_b[j]
            c = alpha.sum(axis=2)
            np.maximum(c, _TINY, out=c)  # only a model with forbidden transitions reaches 0
            scales[j] = c
            alpha /= c[..., None]
        tops = rest_top[:, s:s + n_steps - 1].T[:, :, None]
    else:
        for j in range(n_steps - 1):
            alpha = np.matmul(alpha, transmat)
            alpha *= rest_b[:, starts + j]
            c = alpha.sum(axis=2)
            np.maximum(c, _TINY, out=c)  # only a model with forbidden transitions reaches 0
            scales[j] = c
            alpha /= c[..., None]
        tops = rest_top[:, starts[None, :] + np.arange(n_steps - 1)[:, None]].transpose(1, 0, 2)
    out[1:] = np.log(scales) + tops
    return out
