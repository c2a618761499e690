"""Rotation conversions in plain NumPy, vectorised over any leading shape.

Conventions:
- Quaternions are ``(w, x, y, z)``, unit length, Hamilton product.
- Rotation matrices act on column vectors: ``v' = R @ v``.
- An Euler ``order`` such as ``"XYZ"`` lists axes in the order they are applied, so
  ``R = R_Z @ R_Y @ R_X`` for ``"XYZ"`` -- the ASF/AMC convention (scipy's extrinsic ``"xyz"``).

Blender ships NumPy but not SciPy, so scoring needs these; the tests check them against
``scipy.spatial.transform.Rotation``.
"""
from __future__ import annotations

import numpy as np

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def axis_rotation(axis: str, angle) -> np.ndarray:
    """Matrices (..., 3, 3) for rotations by ``angle`` (radians) about one principal axis."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    i = _AXIS_INDEX[axis.upper()]
    if i == 0:
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif i == 1:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def euler_to_matrix(angles, order: str = "XYZ") -> np.ndarray:
    """``angles`` (..., len(order)) in radians, applied in ``order`` -> matrices (..., 3, 3)."""
    angles = np.asarray(angles, dtype=np.float64)
    if angles.shape[-1] != len(order):
        raise ValueError(f"expected {len(order)} angles for order {order!r}, found {angles.shape[-1]}")
    m = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for k, axis in enumerate(order):
        m = axis_rotation(axis, angles[..., k]) @ m
    return m


def axis_quaternion(axis: str, angle) -> np.ndarray:
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + _AXIS_INDEX[axis.upper()]] = np.sin(angle / 2)
    return q


def euler_to_quat(angles, order: str = "XYZ") -> np.ndarray:
    """Same convention as :func:`euler_to_matrix`, straight to quaternions (no matrix round trip)."""
    angles = np.asarray(angles, dtype=np.float64)
    if angles.shape[-1] != len(order):
        raise ValueError(f"expected {len(order)} angles for order {order!r}, found {angles.shape[-1]}")
    q = np.zeros(angles.shape[:-1] + (4,))
    q[..., 0] = 1.0
    for k, axis in enumerate(order):
        q = quat_mul(axis_quaternion(axis, angles[..., k]), q)
    return q


def quat_mul(a, b) -> np.ndarray:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_conj(q) -> np.ndarray:
    q = np.array(q, dtype=np.float64)
    q[..., 1:] *= -1
    return q


def quat_normalize(q) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def matrix_to_quat(m) -> np.ndarray:
    """Shepperd's method: numerically safe for every rotation. Returns ``w >= 0``."""
    m = np.asarray(m, dtype=np.float64)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    case = np.argmax(diag, axis=1)
    q = np.empty((m.shape[0], 4))
    for c in range(4):
        sel = case == c
        if not sel.any():
            continue
        r = m[sel]
        if c == 0:
            s = np.sqrt(1.0 + tr[sel]) * 2
            q[sel] = np.stack([0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 1, 0] - r[:, 0, 1]) / s], 1)
        elif c == 1:
            s = np.sqrt(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2]) * 2
            q[sel] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, 0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s], 1)
        elif c == 2:
            s = np.sqrt(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2]) * 2
            q[sel] = np.stack([(r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s, (r[:, 1, 2] + r[:, 2, 1]) / s], 1)
        else:
            s = np.sqrt(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1]) * 2
            q[sel] = np.stack([(r[:, 1, 0] - r[:, 0, 1]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s, (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s], 1)
    q = quat_normalize(q)
    q[q[:, 0] < 0] *= -1
    return q.reshape(shape + (4,))


def matrix_to_euler(m, order: str = "XYZ") -> np.ndarray:
    """Inverse of :func:`euler_to_matrix` for proper (Tait-Bryan) orders; middle angle in [-pi/2, pi/2]."""
    m = np.asarray(m, dtype=np.float64)
    i, j, k = (_AXIS_INDEX[a] for a in order.upper())
    if len({i, j, k}) != 3:
        raise ValueError(f"expected a Tait-Bryan order such as XYZ, found {order!r}")
    # R = R_k R_j R_i; parity decides the signs of the off-diagonal terms.
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    sj = np.clip(-sign * m[..., k, i], -1.0, 1.0)
    a_j = np.arcsin(sj)
    a_i = np.arctan2(sign * m[..., k, j], m[..., k, k])
    a_k = np.arctan2(sign * m[..., j, i], m[..., i, i])
    # gimbal lock: put all of the first/last rotation into the first angle
    lock = np.abs(sj) > 1 - 1e-12
    if np.any(lock):
        a_k = np.where(lock, 0.0, a_k)
        a_i = np.where(lock, np.arctan2(-sign * m[..., j, k], m[..., j, j]), a_i)
    return np.stack([a_i, a_j, a_k], axis=-1)


def rotation_between(a, b) -> np.ndarray:
    """(..., 3, 3) the smallest rotations taking directions ``a`` to ``b`` (..., 3; any lengths); about any
    axis is as small for opposite directions, and those are left to the caller to refuse."""
    a, b = (np.asarray(v, dtype=np.float64) for v in (a, b))
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    k = np.zeros(v.shape + (3,))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    scale = (1.0 / np.maximum(1.0 + c, 1e-9))[..., None, None]
    return np.eye(3) + k + k @ k * scale


def quat_to_expmap(q) -> np.ndarray:
    """Log map into R^3 (axis times angle), ``|v| <= pi`` (Yahia and Gagalowicz's one-to-one range)."""
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)
    return v * scale


def expmap_to_quat(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = angle / 2
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(half), v * scale], axis=-1)


def quat_align_hemisphere(q, reference=None) -> np.ndarray:
    """Flip each quaternion onto the half of S^3 centred on ``reference`` (default: the first one)."""
    q = np.array(q, dtype=np.float64)
    ref = q[0] if reference is None else np.asarray(reference, dtype=np.float64)
    flip = np.sum(q * ref, axis=-1) < 0
    q[flip] *= -1
    return q


def quat_make_continuous(q) -> np.ndarray:
    """Flip signs along axis 0 so consecutive quaternions are in the same hemisphere."""
    q = np.array(q, dtype=np.float64)
    if q.shape[0] < 2:
        return q
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumsum(dots < 0, axis=0) % 2
    q[1:][flips.astype(bool)] *= -1
    return q


def quat_mean(q, iterations: int = 8) -> np.ndarray:
    """Approximate mean orientation (the eigenvector method of Markley et al.), sign with ``w >= 0``."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    m = q.T @ q
    w, v = np.linalg.eigh(m)
    mean = v[:, -1]
    return mean if mean[0] >= 0 else -mean
