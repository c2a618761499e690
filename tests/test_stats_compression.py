"""Fig. 4.11 compression: our pose-only FK equals core.kinematics, representations decode losslessly."""
import numpy as np
import pytest

from naturalness_addon.core import kinematics
from naturalness_addon.stats import compression as cp, corpus


@pytest.fixture(scope="module")
def clip(cmu_dir):
    c = next(corpus.iter_clips(cmu_dir, ["02_01"]))
    return c.skeleton, c.motion.take(slice(0, 600, 3))


def test_pose_markers_equal_core_virtual_markers_of_the_pose_only_motion(clip):
    skeleton, motion = clip
    poses = corpus.pose_vectors(skeleton, motion)
    pose_only = motion.copy()
    for bone, values in pose_only.channels.items():
        keep = [i for i, d in enumerate(pose_only.dofs[bone]) if (bone, d) in corpus.POSE_DOFS]
        zeroed = np.zeros_like(values)
        zeroed[:, keep] = values[:, keep]
        pose_only.channels[bone] = zeroed
    fk = kinematics.forward_kinematics(skeleton, pose_only)
    expected = kinematics.virtual_markers(skeleton, pose_only, fk=fk)[:, [fk.index(b) for b in corpus.POSE_BONES]]
    np.testing.assert_allclose(cp.pose_markers(skeleton, cp.joint_matrices(skeleton, poses)), expected, atol=1e-12)


@pytest.mark.parametrize("representation", cp.REPRESENTATIONS)
def test_every_representation_decodes_to_the_true_markers(clip, representation):
    skeleton, motion = clip
    poses = corpus.pose_vectors(skeleton, motion)
    truth = cp.pose_markers(skeleton, cp.joint_matrices(skeleton, poses))
    data, info = cp.encode(skeleton, poses, representation)
    assert data.shape[1] == {"markers": 180, "euler": 42, "normalized_euler": 42, "expmap": 60, "quaternion": 80}[representation]
    np.testing.assert_allclose(cp.decode_markers(skeleton, data, representation, info), truth, atol=1e-9)


def test_errors_fall_to_zero_with_every_component(clip):
    skeleton, motion = clip
    poses = corpus.pose_vectors(skeleton, motion)
    errors = cp.compression_errors(skeleton, poses, max_components=42, eval_frames=100,
                                   representations=("euler", "expmap", "markers"))
    for rep in ("euler", "expmap"):
        assert errors[rep][0] > 0.005 and errors[rep][41] < 1e-6  # 1 cm-scale with one eigenpose, exact with all
    assert np.all(np.diff(errors["markers"]) <= 1e-12)  # PCA in marker space: more components, never worse
    with pytest.raises(cp.CorpusError, match="representation"):
        cp.encode(skeleton, poses, "rodrigues")


def test_chunked_fit_equals_one_pass(clip, monkeypatch):
    skeleton, motion = clip
    poses = corpus.pose_vectors(skeleton, motion)
    ref = cp.encoding_info(skeleton, poses, "quaternion")["reference"]
    from naturalness_addon.core.rotations import quat_mean
    q = cp._joint_quaternions(skeleton, poses)
    np.testing.assert_allclose(np.abs(np.sum(ref * np.stack([quat_mean(q[:, j]) for j in range(20)]), 1)), 1, atol=1e-9)
    whole = cp.compression_errors(skeleton, poses, 10, 50, representations=("quaternion", "markers"))
    monkeypatch.setattr(cp, "CHUNK", 37)
    chunked = cp.compression_errors(skeleton, poses, 10, 50, representations=("quaternion", "markers"))
    for rep in whole:
        np.testing.assert_allclose(chunked[rep], whole[rep], rtol=1e-6, atol=1e-9)
