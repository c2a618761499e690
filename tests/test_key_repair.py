"""A jump bridged in the keys (naturalness_addon/key_repair.py): the way from the rotation before the jump to
the one after, by slerp for quaternions (checked against scipy's) and channel by channel for Euler angles."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from naturalness_addon.key_repair import KeyRepairError, bridged


def test_quaternion_keys_follow_scipys_slerp_the_short_way():
    before = Rotation.from_euler("xyz", [10, 20, 30], degrees=True)
    after = Rotation.from_euler("xyz", [40, -10, 60], degrees=True)
    q0 = np.roll(before.as_quat(), 1)  # w first, as Blender keys a quaternion
    q1 = -np.roll(after.as_quat(), 1)  # the same rotation in the other hemisphere: the short way still
    frames = np.array([201.0, 202.0, 203.0, 204.0])
    got = bridged(frames, 201, 204, q0, q1, "QUATERNION")
    want = Slerp([200.0, 205.0], Rotation.concatenate([before, after]))(frames).as_quat()
    want = np.roll(want, 1, axis=1)
    want *= np.sign(np.sum(want * got, axis=1))[:, None]
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert np.all(got @ q0 > 0)  # in the sign of the key before: no flip on the curves
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0)


def test_euler_keys_are_bridged_channel_by_channel():
    got = bridged([11, 12], 11, 12, [0.0, 0.3, -0.3], [0.3, 0.0, 0.3], "XYZ")
    np.testing.assert_allclose(got, [[0.1, 0.2, -0.1], [0.2, 0.1, 0.1]])


@pytest.mark.parametrize("args, message", [
    (([5], 1, 3, [1, 0, 0, 0], [1, 0, 0, 0], "QUATERNION"), "within the jump's frames 1-3"),
    (([2], 1, 3, [1, 0, 0], [1, 0, 0, 0], "QUATERNION"), "as 4 finite numbers"),
    (([2], 1, 3, [0, 0, 0], [0, 0, 0], "AXIS_ANGLE"), "expected a rotation mode QUATERNION"),
    (([2], 1, 3, [0, np.nan, 0], [0, 0, 0], "XYZ"), "as 3 finite numbers")])
def test_bad_input_says_what_was_expected(args, message):
    with pytest.raises(KeyRepairError, match=message):
        bridged(*args)
