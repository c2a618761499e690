"""The 151-D features, the 26 groups and the PCA, on real CMU clips and on clips altered on purpose."""
import numpy as np
import pytest
from sklearn.decomposition import PCA as SkPCA

from .conftest import cmu_trials, load_trial
from naturalness_addon.core import resample
from naturalness_addon.core import rotations as rot
from naturalness_addon.core.cmu import GROUPS, JOINTS, LIMBS
from naturalness_addon.features import groups
from naturalness_addon.features import quaternion_features as qf
from naturalness_addon.features.pca import PCA


def reference_of(skeleton, motion):
    low, _ = qf.to_feature_rate(motion)
    return qf.reference_orientations([qf.joint_quaternions(skeleton, low)])


@pytest.fixture(scope="module")
def walk(cmu_dir):
    skeleton, motion = load_trial("02_01")
    return skeleton, motion, reference_of(skeleton, motion)


def test_feature_vector_has_151_dimensions_and_unit_quaternions(walk):
    skeleton, motion, reference = walk
    f = qf.clip_features(skeleton, motion, reference)
    rows = np.concatenate(f.segments)
    assert rows.shape == ((motion.n_frames + 3) // 4 - 2, 151)
    quats = rows[:, :144].reshape(-1, 18, 2, 4)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=-1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(rows[:, 147:151], axis=-1), 1.0, atol=1e-9)
    assert np.all(quats[:, :, 1, 0] >= 0)  # velocities on the identity's half
    # walking forward at about 1.3 m/s: the root's speed in its own frame
    assert 0.8 < np.median(np.linalg.norm(rows[:, 144:147], axis=1)) < 2.0


def test_group_dimensions_follow_figure_3_1():
    dims = {g: len(groups.COLUMNS[g]) for g in GROUPS}
    assert len(GROUPS) == 26
    assert all(dims[j] == 8 for j in JOINTS)
    assert dims["root"] == 7
    assert all(dims[limb] == 24 for limb in LIMBS if limb != "torso_root")
    assert dims["torso_root"] == 31
    assert dims["full_body"] == 72
    assert len(groups.COLUMNS[groups.ALL]) == 151
    # every joint's pose quaternion is in the full-body group, no velocity is
    assert set(groups.COLUMNS["full_body"]) == {8 * j + k for j in range(18) for k in range(4)}
    assert set(groups.BONES["torso_root"]) == {"lowerback", "upperback", "thorax", "root"}


def test_velocity_of_a_constant_pose_is_the_identity(walk):
    skeleton, motion, reference = walk
    still = motion.take(np.zeros(40, dtype=int))
    still.frame_numbers = np.arange(1, 41)
    rows = np.concatenate(qf.clip_features(skeleton, still, reference).segments)
    velocity = rows[:, :144].reshape(-1, 18, 2, 4)[:, :, 1]
    np.testing.assert_allclose(velocity, np.broadcast_to([1.0, 0, 0, 0], velocity.shape), atol=1e-12)
    np.testing.assert_allclose(rows[:, 144:147], 0.0, atol=1e-12)
    np.testing.assert_allclose(rows[:, 147:151], np.broadcast_to([1.0, 0, 0, 0], (len(rows), 4)), atol=1e-12)


def test_turning_the_whole_clip_about_the_vertical_leaves_features_unchanged(walk):
    skeleton, motion, reference = walk
    turned = motion.copy()
    root = turned.channels["root"]
    turn = rot.axis_rotation("Y", np.radians(73.0))
    rdofs = [i for i, d in enumerate(motion.dofs["root"]) if d.startswith("r")]
    tdofs = [i for i, d in enumerate(motion.dofs["root"]) if d.startswith("t")]
    order = "".join(motion.dofs["root"][i][1].upper() for i in rdofs)
    world = rot.euler_to_matrix(np.radians(root[:, rdofs]), order)
    root[:, rdofs] = np.degrees(rot.matrix_to_euler(turn @ world, order))
    root[:, tdofs] = root[:, tdofs] @ turn.T
    a = np.concatenate(qf.clip_features(skeleton, motion, reference).segments)
    b = np.concatenate(qf.clip_features(skeleton, turned, reference).segments)
    np.testing.assert_allclose(b, a, atol=1e-9)
    assert not np.allclose(np.radians(root[:, rdofs]), np.radians(motion.channels["root"][:, rdofs]))


def test_a_joint_turning_past_the_far_hemisphere_splits_the_clip(walk):
    skeleton, motion, reference = walk
    spun = motion.copy()
    knee = JOINTS.index("rtibia")
    spin = np.linspace(0.0, 400.0, motion.n_frames)  # the knee turns more than a full circle
    spun.channels["rtibia"][:, 0] = spin
    f = qf.clip_features(skeleton, spun, reference)
    assert len(f.segments) >= 2 and f.split_frames
    for seg in f.segments:  # every segment on the reference's half, and continuous within itself
        q = seg[:, 8 * knee: 8 * knee + 4]
        assert np.all(q @ reference[knee] >= 0)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0.9)
    # the split happens where the knee is 180 degrees away from its reference (a rotation about x)
    reference_angle = np.degrees(2 * np.arctan2(reference[knee, 1], reference[knee, 0]))
    angle = spin[np.searchsorted(motion.frame_numbers, f.split_frames[0])]
    assert abs(angle - (reference_angle + 180.0)) < 5.0, (angle, reference_angle)
    # rows of the segments, put back together, still cover the frames in order with no gap
    spans = np.concatenate(f.spans)
    assert np.all(spans[1:, 0] == spans[:-1, 1] + 1)


def test_real_natural_clips_rarely_split(cmu_dir):
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf

    trials = cmu_trials()[::6]
    loaded = []
    for asf, amc in trials:
        skeleton = parse_asf(asf)
        loaded.append((skeleton, parse_amc(amc, skeleton)))
    quats = [qf.joint_quaternions(s, qf.to_feature_rate(m)[0]) for s, m in loaded]
    reference = qf.reference_orientations(quats)
    split = [bool(qf.clip_features(s, m, reference).split_frames) for s, m in loaded]
    assert len(split) >= 50
    assert np.mean(split) < 0.15


def test_rows_map_to_the_clips_own_frame_numbers_after_decimation(walk):
    skeleton, motion, reference = walk
    shifted = motion.copy()
    shifted.frame_numbers = motion.frame_numbers + 1000  # a clip cut from frame 1001 of a longer one
    f = qf.clip_features(skeleton, shifted, reference)
    assert f.factor == 4
    spans = f.spans[0]
    # row k is the 30 Hz frame k+1, i.e. clip frames 4(k+1)+1 .. 4(k+1)+4 (1-based) plus the offset
    k = np.arange(len(spans))
    np.testing.assert_array_equal(spans[:, 0], 1000 + 4 * (k + 1) + 1)
    np.testing.assert_array_equal(spans[:, 1], np.minimum(1000 + 4 * (k + 1) + 4, shifted.frame_numbers[-1]))
    # and the row really is that frame: a spike in one 120 Hz frame shows up in the row standing for it
    spiked = shifted.copy()
    target = 1000 + 4 * 10 + 1  # row 9
    spiked.channels["lfemur"][np.searchsorted(spiked.frame_numbers, target)] += 30.0
    g = qf.clip_features(skeleton, spiked, reference)
    changed = np.flatnonzero(np.any(np.abs(np.concatenate(g.segments) - np.concatenate(f.segments)) > 1e-9, axis=1))
    assert 9 in changed and set(changed) <= {8, 9, 10}


def test_a_24_fps_clip_is_interpolated_to_30_hz_and_its_rows_map_to_its_frames(walk):
    """Blender's default scene rate: 24 fps is not a divisor of 30 Hz; the features come from the clip
    interpolated to 30 Hz (factor 0.8) and are close to those of the same motion captured at 30 Hz."""
    skeleton, motion, reference = walk
    at_30 = qf.clip_features(skeleton, resample.decimate(motion, 4), reference)
    at_24 = resample.decimate(motion, 5)
    at_24.frame_rate = 24.0
    f = qf.clip_features(skeleton, at_24, reference)
    assert f.factor == pytest.approx(0.8)
    spans = np.concatenate(f.spans)
    assert np.all(np.diff(spans[:, 0]) >= 0) and np.all(spans[:, 1] >= spans[:, 0])
    assert set(spans.ravel()) <= set(at_24.frame_numbers.tolist())
    rows_24, rows_30 = np.concatenate(f.segments), np.concatenate(at_30.segments)
    n = min(len(rows_24), len(rows_30))
    assert abs(len(rows_24) - len(rows_30)) <= 2
    pose = slice(0, 72)  # the joint orientations (velocities differ more: 24 fps keeps less of the texture)
    assert np.median(np.abs(rows_24[:n, pose] - rows_30[:n, pose])) < 0.01


def test_not_a_cmu_skeleton_or_missing_bones_or_nan_give_clear_errors(walk):
    skeleton, motion, reference = walk
    partial = motion.copy()
    del partial.channels["rfemur"]
    with pytest.raises(qf.FeatureError, match="rfemur"):
        qf.clip_features(skeleton, partial, reference)
    bad = motion.copy()
    bad.channels["head"][5, 0] = np.nan
    with pytest.raises(qf.FeatureError, match="finite"):
        qf.clip_features(skeleton, bad, reference)
    import dataclasses

    renamed = dataclasses.replace(skeleton, bones={("femur_r" if k == "rfemur" else k): v
                                                   for k, v in skeleton.bones.items()}, children={})
    with pytest.raises(qf.FeatureError, match="CMU skeleton"):
        qf.clip_features(renamed, motion, reference)


@pytest.mark.parametrize("variance", [0.9, 0.99, 0.999])
def test_pca_matches_scikit_learn(variance):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(500, 12)) @ rng.normal(size=(12, 12)) * np.linspace(3, 0.1, 12)
    ours = PCA.fit(X, variance)
    theirs = SkPCA(n_components=variance, svd_solver="full").fit(X)
    assert ours.n_components == theirs.n_components_
    np.testing.assert_allclose(ours.explained_variance, theirs.explained_variance_, rtol=1e-8)
    # components agree up to sign, so projections agree up to sign per column
    a, b = ours.transform(X), theirs.transform(X)
    np.testing.assert_allclose(np.abs(a), np.abs(b), atol=1e-8)
    restored = PCA.from_arrays(ours.to_arrays())
    np.testing.assert_array_equal(restored.transform(X), a)


def test_pca_keeps_more_components_for_more_variance_on_real_features(walk):
    skeleton, motion, reference = walk
    rows = np.concatenate(qf.clip_features(skeleton, motion, reference).segments)
    full = groups.select(rows, "full_body")
    assert PCA.fit(full, 0.99).n_components <= PCA.fit(full, 0.999).n_components <= 72
