"""Twist-swing decomposition: recomposes to the rotation, separates known twists and swings."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from naturalness_addon.core.rotations import axis_quaternion, quat_mul
from naturalness_addon.stats import corpus, twist_swing as ts


def same_rotation(a, b):
    return np.allclose(np.abs(np.sum(a * b, axis=-1)), 1.0, atol=1e-9)


@pytest.mark.parametrize("axis", [(0, 1, 0), (1, 0, 0), (0.3, -0.5, 0.8)])
def test_decomposition_recomposes_random_rotations(axis):
    q = Rotation.random(500, random_state=4).as_quat()[:, [3, 0, 1, 2]]
    swing, twist = ts.swing_twist(q, axis)
    assert same_rotation(quat_mul(swing, twist), q)
    a = np.asarray(axis) / np.linalg.norm(axis)
    np.testing.assert_allclose(swing[:, 1:] @ a, 0, atol=1e-12)  # swing axis is perpendicular
    np.testing.assert_allclose(np.cross(twist[:, 1:], a), 0, atol=1e-12)  # twist axis is along a
    angle, s2 = ts.decompose(q, axis)
    assert np.all((angle > -np.pi) & (angle <= np.pi))
    assert same_rotation(ts.recompose(angle, s2, axis), q)


def test_known_twist_and_swing_are_recovered():
    twist = np.linspace(-1.2, 1.2, 7)
    swing_x = np.linspace(-0.9, 0.4, 7)
    swing_z = np.linspace(0.5, -0.3, 7)
    # build q = swing * twist with swing the exp-map (x, 0, z) and twist about Y
    q = ts.recompose(twist, np.stack([swing_x, swing_z], 1), (0, 1, 0))
    angle, s2 = ts.decompose(q, (0, 1, 0))
    np.testing.assert_allclose(angle, twist, atol=1e-12)
    np.testing.assert_allclose(s2, np.stack([swing_x, swing_z], 1), atol=1e-12)
    e1, e2 = ts.swing_basis((0, 1, 0))
    np.testing.assert_allclose([e1, e2], [[1, 0, 0], [0, 0, 1]])


def test_hinge_is_pure_swing_and_forearm_pure_twist():
    x = np.linspace(0, 2.5, 20)
    angle, s2 = ts.decompose(axis_quaternion("X", x), (0, 1, 0))
    np.testing.assert_allclose(angle, 0, atol=1e-12)
    np.testing.assert_allclose(s2, np.stack([x, 0 * x], 1), atol=1e-12)
    angle, s2 = ts.decompose(axis_quaternion("Y", x - 1), (0, 1, 0))
    np.testing.assert_allclose(angle, x - 1, atol=1e-12)
    np.testing.assert_allclose(s2, 0, atol=1e-12)


def test_real_clip_summary_is_json_and_consistent(cmu_dir):
    acc = ts.RangeOfMotionAccumulator()
    for clip in corpus.iter_clips(cmu_dir, ["02_01", "02_03"]):
        acc.add(clip.skeleton, clip.motion)
    summary = json.loads(json.dumps(acc.summary()))
    assert list(summary["joints"]) == list(corpus.POSE_BONES)
    for bone, j in summary["joints"].items():
        assert j["twist_axis"] == [0.0, 1.0, 0.0], bone  # CMU limbs lie along local Y
        assert j["twist"]["min"] <= j["twist"]["p1"] <= j["twist"]["p99"] <= j["twist"]["max"]
        cov = np.array(j["swing"]["covariance"])
        assert cov.shape == (2, 2) and np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) >= -1e-12)
    knee = summary["joints"]["rtibia"]
    assert knee["twist"]["sigma"] < 1e-6 and knee["swing"]["max"][0] > 0.5  # a hinge: all swing about X
    assert ts.range_of_motion(corpus.iter_clips(cmu_dir, ["02_01", "02_03"])) == acc.summary()
    counts, edges = acc.swing_histogram("rfemur")
    assert counts.sum() == summary["joints"]["rfemur"]["frames"] and counts.shape == (edges.size - 1,) * 2
