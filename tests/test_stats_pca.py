"""PCA (§4.3) on a known spectrum, against scikit-learn, and the Table 4.4 mirror signs."""
import numpy as np
import pytest
from sklearn.decomposition import PCA as SkPCA

from naturalness_addon.stats import corpus, pca


def known_spectrum(rng, n=20000):
    variances = np.array([9.0, 4.0, 1.0, 0.25, 0.01])
    basis, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    z = rng.normal(size=(n, 5)) * np.sqrt(variances)
    return z @ basis.T + np.arange(5), variances, basis


def test_known_spectrum_and_chunked_accumulation_agree():
    rng = np.random.default_rng(5)
    x, variances, basis = known_spectrum(rng)
    model = pca.fit_pca([x[:7000], x[7000:7001], x[7001:]])
    np.testing.assert_allclose(model.variances, variances, rtol=0.05)
    np.testing.assert_allclose(model.mean, x.mean(0), atol=1e-12)
    np.testing.assert_allclose(np.abs(model.components @ basis), np.eye(5), atol=0.02)
    sk = SkPCA().fit(x)
    np.testing.assert_allclose(model.variances, sk.explained_variance_ * (len(x) - 1) / len(x), rtol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(model.components * sk.components_, 1)), 1, atol=1e-9)
    # 9+4 = 13 of 14.26 is 91%; with the third, 98%; 99% needs the fourth
    explained = variances / variances.sum()
    assert model.dims_for(0.90) == 2 and model.dims_for(0.95) == 3 and model.dims_for(0.99) == 4
    np.testing.assert_allclose(model.cumulative[-1], 1.0)
    np.testing.assert_allclose(model.explained, explained, atol=0.01)


def test_full_reconstruction_is_exact_and_eigenposes_move_by_sigma():
    rng = np.random.default_rng(6)
    x, _, _ = known_spectrum(rng, 3000)
    model = pca.fit_pca(x)
    np.testing.assert_allclose(model.reconstruct(x, 5), x, atol=1e-9)
    poses = model.eigenposes(3, sigmas=(-1, 0, 2))
    assert poses.shape == (3, 3, 5)
    np.testing.assert_allclose(poses[:, 1], np.broadcast_to(model.mean, (3, 5)))
    np.testing.assert_allclose(model.project(poses[:, 2], 3), 2 * np.diag(np.sqrt(model.variances[:3])), atol=1e-9)


def test_cmu_mirror_signs_and_symmetry_of_a_mirrored_pose(cmu_dir):
    skeleton = next(corpus.iter_clips(cmu_dir, ["02_01"])).skeleton
    np.testing.assert_array_equal(pca.mirror_signs(skeleton, "rhumerus", "lhumerus"), [1, -1, -1])
    np.testing.assert_array_equal(pca.mirror_signs(skeleton, "rfoot", "lfoot"), [1, -1, -1])
    rng = np.random.default_rng(7)
    pose = rng.normal(size=42)
    rows = pca.mean_pose_symmetry(pose, skeleton)
    assert len(rows) == 12 and {r["joint"] for r in rows} >= {"Shoulder", "Knee", "Ankle"}
    mirrored = pose.copy()
    for r in rows:  # make the left side the mirror image of the right
        mirrored[r["left_id"] - 1] = r["sign"] * pose[r["right_id"] - 1]
    assert all(r["difference"] < 1e-12 for r in pca.mean_pose_symmetry(mirrored, skeleton))
    with pytest.raises(pca.CorpusError, match="at least one"):
        pca.fit_pca([])
