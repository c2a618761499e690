"""Rotation conversions against SciPy's Rotation (the library we do not ship to Blender)."""
import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from naturalness_addon.core import rotations as r

ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_matches_scipy_extrinsic(order, rng):
    angles = rng.uniform(-np.pi, np.pi, (200, 3))
    ours = r.euler_to_matrix(angles, order)
    theirs = Rotation.from_euler(order.lower(), angles).as_matrix()
    np.testing.assert_allclose(ours, theirs, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_quat_matches_matrix_path(order, rng):
    angles = rng.uniform(-np.pi, np.pi, (200, 3))
    q = r.euler_to_quat(angles, order)
    np.testing.assert_allclose(r.quat_to_matrix(q), r.euler_to_matrix(angles, order), atol=1e-12)
    theirs = Rotation.from_euler(order.lower(), angles).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.abs(np.sum(q * theirs, axis=-1)), 1.0, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_round_trips(order, rng):
    angles = rng.uniform(-np.pi, np.pi, (500, 3))
    angles[:, 1] = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 500)
    m = r.euler_to_matrix(angles, order)
    back = r.matrix_to_euler(m, order)
    np.testing.assert_allclose(back, angles, atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_gimbal_lock_still_reproduces_matrix(order):
    angles = np.array([[0.3, np.pi / 2, -0.2], [1.0, -np.pi / 2, 0.4]])
    m = r.euler_to_matrix(angles, order)
    np.testing.assert_allclose(r.euler_to_matrix(r.matrix_to_euler(m, order), order), m, atol=1e-9)


def test_matrix_quat_round_trip_all_branches(rng):
    q = r.quat_normalize(rng.normal(size=(1000, 4)))
    q[0] = [0, 1, 0, 0]  # each Shepperd branch
    q[1] = [0, 0, 1, 0]
    q[2] = [0, 0, 0, 1]
    m = r.quat_to_matrix(q)
    np.testing.assert_allclose(m, Rotation.from_quat(q, scalar_first=True).as_matrix(), atol=1e-12)
    back = r.matrix_to_quat(m)
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=-1)), 1.0, atol=1e-12)
    assert np.all(back[:, 0] >= 0)


def test_quat_mul_matches_scipy(rng):
    a = r.quat_normalize(rng.normal(size=(100, 4)))
    b = r.quat_normalize(rng.normal(size=(100, 4)))
    ours = r.quat_mul(a, b)
    theirs = (Rotation.from_quat(a, scalar_first=True) * Rotation.from_quat(b, scalar_first=True)).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.abs(np.sum(ours * theirs, axis=-1)), 1.0, atol=1e-12)


def test_expmap_round_trip_and_scipy(rng):
    v = rng.normal(size=(500, 3))
    v *= (rng.uniform(0, np.pi - 1e-6, 500) / np.linalg.norm(v, axis=1))[:, None]
    v[0] = 0.0
    q = r.expmap_to_quat(v)
    np.testing.assert_allclose(r.quat_to_expmap(q), v, atol=1e-10)
    np.testing.assert_allclose(v[1:], Rotation.from_quat(q[1:], scalar_first=True).as_rotvec(), atol=1e-10)
    assert np.all(np.linalg.norm(r.quat_to_expmap(-q), axis=1) <= np.pi + 1e-12)


def test_hemisphere_and_continuity(rng):
    q = r.quat_normalize(rng.normal(size=(50, 4)) * 0.05 + [1, 0, 0, 0])
    flipped = q * np.where(rng.random(50) < 0.5, -1, 1)[:, None]
    np.testing.assert_allclose(r.quat_align_hemisphere(flipped, [1, 0, 0, 0]), q)
    cont = r.quat_make_continuous(flipped)
    assert np.all(np.sum(cont[1:] * cont[:-1], axis=1) > 0)


def test_quat_mean_of_a_tight_cluster(rng):
    centre = r.quat_normalize(np.array([0.9, 0.1, -0.3, 0.2]))
    noise = r.expmap_to_quat(rng.normal(scale=0.01, size=(400, 3)))
    q = r.quat_mul(noise, centre) * np.where(rng.random(400) < 0.5, -1, 1)[:, None]
    assert abs(np.dot(r.quat_mean(q), centre)) > 0.9999


def test_rotation_between_is_the_smallest_rotation_scipy_aligns(rng):
    a, b = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    ours = r.rotation_between(a, b)
    for k in range(20):
        want, _ = Rotation.align_vectors(b[k][None], a[k][None])  # the shortest arc for one pair
        np.testing.assert_allclose(ours[k], want.as_matrix(), atol=1e-10)
        np.testing.assert_allclose(ours[k] @ (a[k] / np.linalg.norm(a[k])), b[k] / np.linalg.norm(b[k]), atol=1e-12)
    np.testing.assert_allclose(r.rotation_between(a[0], b[0]), ours[0], atol=1e-15)  # one pair alone
