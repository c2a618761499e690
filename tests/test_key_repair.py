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


def test_euler_keys_are_bridged_in_rotation_space_and_stay_continuous():
    before, after = np.radians([10.0, 20.0, 30.0]), np.radians([30.0, -5.0, 50.0])
    frames = np.array([12.0, 11.0, 13.0])  # any order: each row continues from the one before it in time
    got = bridged(frames, 11, 13, before, after, "XYZ")
    ends = Rotation.from_euler("xyz", np.stack([before, after]))  # extrinsic xyz: X applied first, as "XYZ"
    want = Slerp([10.0, 14.0], ends)(frames)
    np.testing.assert_allclose((Rotation.from_euler("xyz", got) * want.inv()).magnitude(), 0.0, atol=1e-9)
    assert np.abs(np.diff(np.vstack([before, got[np.argsort(frames)], after]), axis=0)).max() < np.radians(10)


def test_an_euler_flip_is_bridged_without_whirling_through_other_poses():
    """Across an Euler flip the frame after holds (almost) the same rotation in the other triple: the bridge
    stays on that rotation and in the triple of the frame before, where a line between the triples whirls."""
    before = np.radians([20.0, 30.0, -40.0])
    twin = np.array([before[0] + np.pi, np.pi - before[1], before[2] + np.pi]) + np.radians([1.0, 0.0, 0.0])
    got = bridged([1, 2, 3], 1, 3, before, twin, "ZYX")
    turned = (Rotation.from_euler("zyx", got) * Rotation.from_euler("zyx", before).inv()).magnitude()
    assert np.degrees(turned).max() < 1.5  # the rotation barely moves
    np.testing.assert_allclose(got, np.tile(before, (3, 1)), atol=np.radians(1.5))  # nor do the channels


@pytest.mark.parametrize("args, message", [
    (([5], 1, 3, [1, 0, 0, 0], [1, 0, 0, 0], "QUATERNION"), "within the jump's frames 1-3"),
    (([2], 1, 3, [1, 0, 0], [1, 0, 0, 0], "QUATERNION"), "as 4 finite numbers"),
    (([2], 1, 3, [0, 0, 0], [0, 0, 0], "AXIS_ANGLE"), "expected a rotation mode QUATERNION"),
    (([2], 1, 3, [0, np.nan, 0], [0, 0, 0], "XYZ"), "as 3 finite numbers")])
def test_bad_input_says_what_was_expected(args, message):
    with pytest.raises(KeyRepairError, match=message):
        bridged(*args)
