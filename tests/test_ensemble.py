"""Ensemble scoring (eq. 3.1-3.2 and the windows), bone flagging, thresholds and method files."""
import io
import json
import zipfile

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from naturalness_addon import ensemble
from naturalness_addon.core.cmu import JOINTS
from naturalness_addon.features import groups
from naturalness_addon.features.pca import PCA
from naturalness_addon.features.quaternion_features import ClipFeatures
from naturalness_addon.models.base import FrameIndependentModel
from naturalness_addon.models.naive_bayes import NaiveBayes


class FirstFeature(FrameIndependentModel):
    """Toy model: the log-likelihood of a frame is its first feature plus an offset."""

    KIND = "toy"

    def __init__(self, width, offset=0.0):
        self.n_features_ = width
        self.offset = offset

    def _log_density(self, X):
        return X[:, 0] + self.offset

    n_parameters = 1


def toy_method(offsets, group_names, **kw):
    members = [ensemble.Member(group=g, model=FirstFeature(len(groups.COLUMNS[g]), o))
               for g, o in zip(group_names, offsets)]
    return ensemble.Method(name="toy", members=members, reference=np.tile([1.0, 0, 0, 0], (18, 1)), **kw)


def features_from_values(values_per_segment, first_frame=1, factor=1):
    """ClipFeatures whose every column in row t equals the given value; spans of ``factor`` frames."""
    segments, spans, start = [], [], first_frame
    for values in values_per_segment:
        v = np.asarray(values, float)
        segments.append(np.repeat(v[:, None], 151, axis=1))
        first = start + factor * np.arange(len(v))
        spans.append(np.stack([first, first + factor - 1], axis=1))
        start = first[-1] + factor
    frames = np.arange(first_frame, start)
    return ClipFeatures(segments=segments, spans=spans, clip_frames=frames,
                        split_frames=[int(s[0, 0]) for s in spans[1:]], factor=factor)


def test_trimmed_statistics_ignore_outliers():
    values = np.r_[np.full(95, 2.0) + np.linspace(-1, 1, 95), [1e6, -1e6, 1e5, -1e5, 1e4]]
    mean, std = ensemble.trimmed_mean_std(values, 0.05)
    assert abs(mean - 2.0) < 0.05 and std < 1.0
    plain_mean, plain_std = ensemble.trimmed_mean_std(values, 0.0)
    assert plain_std > 1e4


def test_clip_score_is_the_minimum_normalised_member_score():
    method = toy_method([0.0, -3.0, 1.0], ["rfemur", "right_leg", "full_body"], window_length=4, window_step=2)
    for m, (mu, sd) in zip(method.members, [(1.0, 2.0), (-2.0, 0.5), (0.0, 1.0)]):
        m.clip_mean, m.clip_std = mu, sd
    values = [0.5, 1.5, 1.0, 1.0, 2.0, 0.0, 1.0, 1.0]
    raw = method.raw_scores(features_from_values([values]))
    s = np.mean(values)  # eq. 3.1: log P / T with log p(x_t) = x_t + offset
    np.testing.assert_allclose(raw.clip, [s, s - 3.0, s + 1.0])
    z, _ = method.normalise(raw)
    np.testing.assert_allclose(z, [(s - 1.0) / 2.0, (s - 3.0 + 2.0) / 0.5, (s + 1.0) / 1.0])
    assert z.min() == pytest.approx((s - 1.0) / 0.5)


def test_clip_score_sums_over_hemisphere_segments():
    method = toy_method([0.0], ["lfemur"], window_length=3, window_step=1)
    raw = method.raw_scores(features_from_values([[1.0, 2.0, 3.0], [10.0, 20.0]]))
    assert raw.clip[0] == pytest.approx(36.0 / 5.0)


def test_windows_cover_every_segment_end_and_map_to_clip_frames():
    method = toy_method([0.0], ["head"], window_length=4, window_step=3)
    # 30 Hz rows standing for 4 clip frames each (a 120 Hz clip), clip frames from 101
    values = [np.arange(10.0), np.arange(6.0) * 10, [5.0, 5.0]]
    f = features_from_values(values, first_frame=101, factor=4)
    raw = method.raw_scores(f)
    layout = ensemble.window_layout([10, 6, 2], 4, 3)
    assert layout == [(0, 0), (0, 3), (0, 6), (1, 0), (1, 2)]  # flush-with-end windows included
    expected = [np.mean(values[s][a:a + 4]) for s, a in layout]
    np.testing.assert_allclose(raw.windows[0], expected)
    # window (0, 3) covers rows 3..6: clip frames 101 + 12 .. 101 + 27
    assert raw.window_spans[1].tolist() == [113, 128]
    # segment 1 starts at row 10 of the clip: clip frame 141
    assert raw.window_spans[3].tolist() == [141, 156]


def test_per_frame_curve_and_merged_flagged_windows():
    frames = np.arange(1, 21)
    spans = np.array([[1, 8], [5, 12], [9, 16], [13, 20]])
    scores = np.array([0.5, -2.0, -1.0, 3.0])
    curve = ensemble.frame_curve(frames, spans, scores)
    np.testing.assert_allclose(curve[:4], 0.5)
    np.testing.assert_allclose(curve[4:12], -2.0)
    np.testing.assert_allclose(curve[12:16], -1.0)
    np.testing.assert_allclose(curve[16:], 3.0)
    bones = [[], [("rfemur", -2.0)], [("rtibia", -1.0), ("rfemur", -0.5)], []]
    # share 0: the union of the flagged windows
    union = ensemble.flagged_ranges(frames, spans, scores, 0.0, bones, share=0.0)
    assert union == [{"start": 5, "end": 16, "score": -2.0, "bones": ["rfemur", "rtibia"]}]
    # evidence: frames 5-8 only the window at -2 (2), 9-12 both (2 + 1 = 3), 13-16 only the one at -1 (1)
    tight = ensemble.flagged_ranges(frames, spans, scores, 0.0, bones)
    assert tight == [{"start": 5, "end": 12, "score": -2.0, "bones": ["rfemur", "rtibia"]}]
    assert ensemble.flagged_ranges(frames, spans, scores, -5.0, bones) == []
    assert np.isnan(ensemble.frame_curve(np.arange(1, 30), spans, scores)[25])


def test_flagged_ranges_centre_on_a_short_defect_the_windows_share():
    # 2 s windows every 0.5 s (at 120 Hz: 240 frames, 60 apart) over 12 s; a defect at frames 700-760 lowers
    # every window that holds it, most those that hold all of it
    frames = np.arange(1, 1441)
    starts = np.arange(1, 1441 - 239, 60)
    spans = np.stack([starts, starts + 239], axis=1)
    overlap = np.clip(np.minimum(spans[:, 1], 760) - np.maximum(spans[:, 0], 700) + 1, 0, None)
    scores = 1.0 - 4.0 * overlap / 61.0
    bones = [[("lradius", float(s))] if s < 0 else [] for s in scores]
    union = ensemble.flagged_ranges(frames, spans, scores, 0.0, bones, share=0.0)
    tight = ensemble.flagged_ranges(frames, spans, scores, 0.0, bones)
    assert len(union) == len(tight) == 1
    assert (union[0]["start"], union[0]["end"]) == (481, 960)  # every window holding a frame of it
    # kept: the frames at least two of the three windows holding all of it cover
    assert (tight[0]["start"], tight[0]["end"]) == (601, 840)
    assert tight[0]["bones"] == ["lradius"] and tight[0]["score"] == pytest.approx(scores.min())


def test_flagged_ranges_keep_separate_stretches_apart():
    frames = np.arange(1, 41)
    spans = np.array([[1, 10], [11, 20], [21, 30], [31, 40]])
    scores = np.array([-1.0, 2.0, 2.0, -3.0])
    ranges = ensemble.flagged_ranges(frames, spans, scores, 0.0, [[("a", -1.0)], [], [], [("b", -3.0)]])
    assert [(r["start"], r["end"], r["bones"]) for r in ranges] == [(1, 10, ["a"]), (31, 40, ["b"])]
    # adjacent flagged windows form one stretch, and its stronger window's frames are kept
    ranges = ensemble.flagged_ranges(frames, spans, np.array([-1.0, -3.0, 2.0, 2.0]), 0.0, [[], [], [], []])
    assert [(r["start"], r["end"]) for r in ranges] == [(11, 20)]


def test_flagging_rule_joint_limb_full_body():
    threshold = -1.0
    ok = {g: 0.0 for g in groups.COLUMNS if g != groups.ALL}
    # a joint below: that joint only, even though its limb and the full body are below too
    z = dict(ok, rtibia=-3.0, right_leg=-2.0, full_body=-1.5)
    assert ensemble.flag_bones(z, threshold) == [("rtibia", -3.0)]
    # a limb below with none of its joints: the limb's joints
    z = dict(ok, left_arm=-2.0)
    assert sorted(b for b, _ in ensemble.flag_bones(z, threshold)) == ["lhumerus", "lradius", "lwrist"]
    # the torso limb is explained by the root model when that is below
    z = dict(ok, torso_root=-2.0, root=-1.2)
    assert ensemble.flag_bones(z, threshold) == [("root", -1.2)]
    # the full body alone: every joint, worst first is a tie so in JOINTS order
    z = dict(ok, full_body=-4.0)
    assert [b for b, _ in ensemble.flag_bones(z, threshold)] == list(JOINTS)
    # ordering: worst first
    z = dict(ok, head=-1.5, lfoot=-5.0)
    assert ensemble.flag_bones(z, threshold) == [("lfoot", -5.0), ("head", -1.5)]
    assert ensemble.flag_bones(ok, threshold) == []


def test_a_rough_limb_names_its_worst_joint():
    threshold = -1.0
    ok = {g: 0.0 for g in groups.COLUMNS if g != groups.ALL}
    ok.update({g: 0.0 for g in groups.DYNAMICS_GROUPS})
    # the limb's joint whose own members (pose or dynamics) score lowest, even above the threshold
    z = dict(ok, **{"left_arm.roughness": -3.0, "lradius.dynamics": -0.8, "lhumerus": -0.3})
    assert ensemble.flag_bones(z, threshold) == [("lradius", -3.0)]
    z = dict(ok, **{"right_leg.roughness": -2.0, "rfemur": -0.9, "rfoot.dynamics": -0.2})
    assert ensemble.flag_bones(z, threshold) == [("rfemur", -2.0)]
    # a joint of that limb below the threshold explains it, as for any limb member
    z = dict(ok, **{"left_arm.roughness": -3.0, "lwrist.dynamics": -1.5, "lradius": -0.9})
    assert ensemble.flag_bones(z, threshold) == [("lwrist", -1.5)]
    # ... and so does a joint's dynamics member below, for the limb's pose member too
    z = dict(ok, **{"left_arm": -2.5, "lradius.dynamics": -1.5})
    assert ensemble.flag_bones(z, threshold) == [("lradius", -1.5)]
    # the limb's pose member still names all its joints beside it
    z = dict(ok, **{"left_arm.roughness": -3.0, "left_arm": -2.0, "lhumerus.dynamics": -0.5})
    assert ensemble.flag_bones(z, threshold) == [("lhumerus", -3.0), ("lradius", -2.0), ("lwrist", -2.0)]
    # with no joint member at all (a method of roughness alone): the limb's first joint
    assert ensemble.flag_bones({"left_leg.roughness": -2.0}, threshold) == [("lfemur", -2.0)]


def test_auc_and_equal_error_threshold():
    rng = np.random.default_rng(3)
    pos, neg = rng.normal(1.0, 1.0, 300), rng.normal(-1.0, 1.0, 200)
    y = np.r_[np.ones(300), np.zeros(200)]
    assert ensemble.roc_auc(pos, neg) == pytest.approx(roc_auc_score(y, np.r_[pos, neg]))
    ties = np.array([0.0, 0.0, 1.0])
    assert ensemble.roc_auc(ties, np.array([0.0])) == pytest.approx(roc_auc_score([1, 1, 1, 0], [0, 0, 1, 0]))
    t, acc = ensemble.equal_error_threshold(pos, neg)
    false_reject, false_accept = np.mean(pos < t), np.mean(neg >= t)
    assert abs(false_reject - false_accept) < 0.02
    assert acc == pytest.approx(1 - (false_reject + false_accept) / 2, abs=0.01)
    t, acc = ensemble.equal_error_threshold([5.0, 6.0], [1.0, 2.0])
    assert 2.0 < t <= 5.0 and acc == 1.0


# ------------------------------------------------------------------------------------- method files
@pytest.fixture(scope="module")
def small_method():
    rng = np.random.default_rng(0)
    train = [rng.normal(size=(80, 151)) for _ in range(4)]
    members = []
    for g in ("rfemur", "root", groups.ALL):
        x = [groups.select(s, g) for s in train]
        pca = PCA.fit(np.concatenate(x), 0.99) if g == "root" else None
        if pca is not None:
            x = [pca.transform(s) for s in x]
        members.append(ensemble.Member(group=g, model=NaiveBayes(n_buckets=20).fit(x), pca=pca))
    method = ensemble.Method(name="naive_bayes", members=members, reference=np.tile([1.0, 0, 0, 0], (18, 1)),
                             window_length=20, window_step=5, info={"split": {"test": ["99"]}})
    method.set_statistics([method.raw_scores(features_from_values([s[:, 0]])) for s in train])
    method.threshold, method.window_threshold = -1.25, -2.5
    return method, train


def test_method_file_round_trip(small_method, tmp_path):
    method, train = small_method
    path = method.save(tmp_path / "naive_bayes.npz")
    loaded = ensemble.load(path)
    assert loaded.groups == method.groups and loaded.threshold == -1.25 and loaded.window_threshold == -2.5
    assert loaded.info["split"] == {"test": ["99"]}
    f = ClipFeatures(segments=[train[0]], spans=[np.stack([np.arange(1, 81)] * 2, 1)], clip_frames=np.arange(1, 81))
    a, b = method.raw_scores(f), loaded.raw_scores(f)
    np.testing.assert_array_equal(a.clip, b.clip)
    np.testing.assert_array_equal(a.windows, b.windows)
    with np.load(path, allow_pickle=False) as npz:
        header = json.loads(npz["header"].tobytes())
    assert header["schema"] == ensemble.SCHEMA and header["schema_version"] == ensemble.SCHEMA_VERSION
    assert header["window_length"] == 20 and len(header["members"]) == 3


def _rewrite(path, out, change):
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    change(arrays)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    out.write_bytes(buffer.getvalue())
    return out


def _set_header(arrays, **fields):
    header = json.loads(arrays["header"].tobytes())
    header.update(fields)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)


def test_bad_method_files_give_clear_errors(small_method, tmp_path):
    method, _ = small_method
    good = method.save(tmp_path / "good.npz")
    cases = {}
    cases["random bytes"] = tmp_path / "random.npz"
    cases["random bytes"].write_bytes(np.random.default_rng(0).bytes(5000))
    cases["truncated"] = tmp_path / "truncated.npz"
    cases["truncated"].write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    cases["wrong members"] = tmp_path / "members.npz"
    with zipfile.ZipFile(cases["wrong members"], "w") as z:
        z.writestr("hello.txt", "not a model")
    cases["single array"] = tmp_path / "array.npy"
    np.save(cases["single array"], np.zeros(3))
    cases["schema version"] = _rewrite(good, tmp_path / "v99.npz", lambda a: _set_header(a, schema_version=99))
    cases["foreign schema"] = _rewrite(good, tmp_path / "foreign.npz", lambda a: _set_header(a, schema="other"))
    cases["object array"] = tmp_path / "object.npz"
    buffer = io.BytesIO()
    with np.load(good, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["m0.model.log_density"] = np.array([{"__reduce__": "os.system"}], dtype=object)
    np.savez(buffer, **arrays)
    cases["object array"].write_bytes(buffer.getvalue())
    cases["missing model"] = _rewrite(good, tmp_path / "nomodel.npz",
                                      lambda a: [a.pop(k) for k in list(a) if k.startswith("m1.model.")])
    cases["bad statistics"] = _rewrite(good, tmp_path / "stats.npz", lambda a: _set_header(
        a, members=[dict(m, clip_std=-1.0) for m in json.loads(a["header"].tobytes())["members"]]))
    cases["wrong reference"] = _rewrite(good, tmp_path / "ref.npz", lambda a: a.update(reference=np.zeros((3, 4))))
    for name, path in cases.items():
        with pytest.raises(ensemble.MethodFileError) as info:
            ensemble.load(path)
        assert str(path) in str(info.value) or "expected" in str(info.value), name
    with pytest.raises(ensemble.MethodFileError, match="none"):
        ensemble.load(tmp_path / "absent.npz")


def test_saving_is_atomic(small_method, tmp_path, monkeypatch):
    method, _ = small_method
    path = method.save(tmp_path / "m.npz")
    before = path.read_bytes()
    broken = ensemble.Member(group="head", model=FirstFeature(8))  # cannot serialise: no to_arrays support
    bad = ensemble.Method(name="naive_bayes", members=method.members + [broken], reference=method.reference)
    with pytest.raises(Exception):
        bad.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]
