"""42-D pose vectors back to AMC channels: the inverse of stats.corpus.pose_vectors."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from naturalness_addon.core.amc import format_amc, parse_amc
from naturalness_addon.core.asf import Units
from naturalness_addon.pose_vector import PoseVectorError, pose_vector_to_motion
from naturalness_addon.stats.corpus import POSE_DOFS, pose_vectors
from naturalness_addon.synth import demo_skeleton

SKELETON = demo_skeleton()
ANGLES = st.floats(-np.pi, np.pi, allow_nan=False).filter(lambda a: a > -np.pi)  # (-pi, pi]


def test_round_trip_of_random_poses():
    v = np.random.default_rng(7).uniform(-np.pi, np.pi, size=(500, 42))
    v[0] = np.pi  # the closed end of (-pi, pi]
    motion = pose_vector_to_motion(SKELETON, v)
    assert motion.n_frames == 500 and motion.angle_unit == "deg"
    np.testing.assert_allclose(pose_vectors(SKELETON, motion), v, rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, 42, elements=ANGLES))
def test_round_trip_of_any_pose(v):
    np.testing.assert_allclose(pose_vectors(SKELETON, pose_vector_to_motion(SKELETON, v))[0], v, rtol=0, atol=1e-12)


def test_round_trip_in_radians_and_through_an_amc_file():
    from dataclasses import replace

    radians = replace(SKELETON, units=Units(length=0.45, angle="rad"), children={})
    v = np.random.default_rng(3).uniform(-3, 3, size=(4, 42))
    motion = pose_vector_to_motion(radians, v)
    assert motion.angle_unit == "rad"
    np.testing.assert_allclose(pose_vectors(radians, motion), v, rtol=0, atol=1e-12)  # wrap_angles rounds
    again = parse_amc(format_amc(pose_vector_to_motion(SKELETON, v), precision=17), SKELETON)
    np.testing.assert_allclose(pose_vectors(SKELETON, again), v, rtol=0, atol=1e-12)


def test_every_other_channel_is_zero():
    motion = pose_vector_to_motion(SKELETON, np.ones(42))
    table = set(POSE_DOFS)
    assert list(motion.channels) == [b for b, dofs in SKELETON.channel_layout() if dofs]
    for bone, dofs in motion.dofs.items():
        assert tuple(dofs) == SKELETON.dofs(bone)
        for i, dof in enumerate(dofs):
            expected = np.degrees(1.0) if (bone, dof) in table else 0.0
            assert motion.channels[bone][0, i] == pytest.approx(expected)
    assert motion.channel("root", "tx")[0] == 0 and motion.channel("rclavicle", "rz")[0] == 0


def test_bad_vectors_say_what_was_expected():
    with pytest.raises(PoseVectorError, match=r"expected pose vectors of shape \(42,\).*found \(3, 41\)"):
        pose_vector_to_motion(SKELETON, np.zeros((3, 41)))
    with pytest.raises(PoseVectorError, match="found \\(0, 42\\)"):
        pose_vector_to_motion(SKELETON, np.zeros((0, 42)))
    bad = np.zeros(42)
    bad[33] = np.nan
    with pytest.raises(PoseVectorError, match="expected finite angles, found nan in pose 0 \\(rtibia.rx\\)"):
        pose_vector_to_motion(SKELETON, bad)


def test_a_skeleton_without_the_table_dofs_is_refused():
    from dataclasses import replace

    bones = dict(SKELETON.bones)
    bones["rtibia"] = replace(bones["rtibia"], dofs=(), limits=())
    short = replace(SKELETON, bones=bones, children={})
    with pytest.raises(PoseVectorError, match="expected the 42 Table 4.1 dofs, found no rtibia.rx"):
        pose_vector_to_motion(short, np.zeros(42))


def test_real_clip_through_pose_vectors_and_back(cmu_dir):
    from naturalness_addon.core.asf import parse_asf
    from naturalness_addon.stats.corpus import wrap_angles

    skeleton = parse_asf(cmu_dir / "subjects" / "02" / "02.asf")
    clip = parse_amc(cmu_dir / "subjects" / "02" / "02_01.amc.xz", skeleton)
    v = pose_vectors(skeleton, clip)
    motion = pose_vector_to_motion(skeleton, v, frame_rate=clip.frame_rate)
    assert motion.n_frames == clip.n_frames and motion.frame_rate == clip.frame_rate
    for bone, dof in POSE_DOFS:  # the clip's own channels, up to whole turns
        diff = np.radians(motion.channel(bone, dof) - clip.channel(bone, dof))
        np.testing.assert_allclose(wrap_angles(diff), 0, atol=1e-9)
    np.testing.assert_allclose(pose_vectors(skeleton, motion), v, rtol=0, atol=1e-12)
