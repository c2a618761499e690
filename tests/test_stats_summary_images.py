"""Summary images by the NumPy rasteriser: a still pose gives its own silhouette; translation and yaw drop out."""
import numpy as np
import pytest

from naturalness_addon.stats import corpus, summary_images as si


@pytest.fixture(scope="module")
def clip(cmu_dir):
    c = next(corpus.iter_clips(cmu_dir, ["02_01"]))
    return c.skeleton, c.motion


def still(motion, frame=100, n=5):
    return motion.take(np.full(n, frame))


def test_capsule_area_and_batch_equals_per_frame(clip):
    a, b, r = np.array([[40.0, 50.0]]), np.array([[140.0, 50.0]]), np.array([10.0])
    area = si.silhouette(a, b, r, 200).sum()
    assert area == pytest.approx(2 * 10 * 100 + np.pi * 100, rel=0.01)
    skeleton, motion = clip
    starts, ends, radii, names = si.posed_segments(skeleton, motion, step=25)
    frame = si.Frame(size=96)
    scale = frame.size / frame.span
    pa, pb = (si._pixel_coordinates(x, "side", frame) for x in (starts, ends))
    reference = sum(si.silhouette(pa[f], pb[f], radii * scale, frame.size).astype(np.int64) for f in range(len(pa)))
    np.testing.assert_array_equal(si.silhouette_counts(pa, pb, radii * scale, frame.size, chunk_spans=500), reference)
    assert len(names) == 30 and np.all(radii > 0)


def test_scanline_counts_equal_the_pixel_test_on_awkward_capsules():
    """Random capsules with the special cases of the closed form: points (zero length), exactly horizontal
    and vertical bones, ends outside the image, per-frame radii, and heavy overlaps within a frame."""
    rng = np.random.default_rng(6)
    n, bones, size = 8, 9, 64
    a = rng.uniform(-20, size + 20, (n, bones, 2))
    b = a + rng.normal(0, 15, (n, bones, 2))
    b[:, 0] = a[:, 0]  # points
    b[:, 1, 1] = a[:, 1, 1]  # horizontal
    b[:, 2, 0] = a[:, 2, 0]  # vertical
    a[:, 3:6] = a[:, 3:4] + rng.normal(0, 2, (n, 3, 2))  # a cluster: overlapping capsules
    radii = rng.uniform(0.3, 9.0, (n, bones))
    reference = sum(si.silhouette(a[f], b[f], radii[f], size).astype(np.int64) for f in range(n))
    for chunk in (1, 50, 10_000_000):  # one capsule's rows at a time (whole frames still), a few frames, all
        np.testing.assert_array_equal(si.silhouette_counts(a, b, radii, size, chunk_spans=chunk, threads=1), reference)
    # frames shared among threads (the per-frame radii go with their frames)
    repeat = np.arange(3 * si.MIN_FRAMES_PER_THREAD) % n  # enough frames for three threads
    serial = si.silhouette_counts(a[repeat], b[repeat], radii[repeat], size, threads=1)
    np.testing.assert_array_equal(serial, sum(np.bincount(repeat, minlength=n)[f] * si.silhouette(
        a[f], b[f], radii[f], size).astype(np.int64) for f in range(n)))
    np.testing.assert_array_equal(si.silhouette_counts(a[repeat], b[repeat], radii[repeat], size, threads=3), serial)
    assert reference.max() > 3 and (reference == 0).any()
    assert not si.silhouette_counts(a[:0], b[:0], radii[:0], size).any()


def test_still_pose_summary_is_its_silhouette(clip):
    skeleton, motion = clip
    acc = si.SummaryAccumulator(si.Frame(size=128))
    acc.add(skeleton, still(motion))
    starts, ends, radii, _ = si.posed_segments(skeleton, still(motion, n=1))
    scale = acc.frame.size / acc.frame.span
    for view in si.VIEWS:
        mask = si.silhouette(si._pixel_coordinates(starts[0], view, acc.frame),
                             si._pixel_coordinates(ends[0], view, acc.frame), radii * scale, acc.frame.size)
        assert 500 < mask.sum() < 0.5 * mask.size
        np.testing.assert_array_equal(acc.mean(view), mask.astype(float))
        image = acc.image(view)
        assert np.all(image[~mask] == 255) and np.all(image[mask] == [128, 0, 0])


def test_global_translation_and_yaw_do_not_change_the_image(clip):
    skeleton, motion = clip
    pose = still(motion, n=4)
    pose.channels["root"][:, 3] = 0.0  # root rx, rz zero: the root's rotation is then a pure yaw (ry)
    pose.channels["root"][:, 5] = 0.0
    moved = pose.copy()
    moved.channels["root"][:, 0] += np.array([0, 30, -50, 200])  # tx, tz in ASF units
    moved.channels["root"][:, 2] += np.array([10, 0, 70, -90])
    moved.channels["root"][:, 4] = np.array([0, 90, -135, 170])  # degrees of yaw
    frame = si.Frame(size=128)
    a, b = si.SummaryAccumulator(frame), si.SummaryAccumulator(frame)
    a.add(skeleton, pose)
    b.add(skeleton, moved)
    for view in si.VIEWS:
        assert np.abs(a.counts[view] - b.counts[view]).sum() <= 4  # a boundary pixel may flip in rounding
        assert a.counts[view].max() == 4


def test_blank_and_bad_views():
    image = si.log_intensity_image(np.zeros((4, 4)))
    assert np.all(image == 255)
    with pytest.raises(si.CorpusError, match="views"):
        si.SummaryAccumulator(views=("top",))
    with pytest.raises(si.CorpusError, match="at least one frame"):
        si.SummaryAccumulator().mean("front")
