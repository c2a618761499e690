"""The shipped ensemble HMM on real clips of a TEST subject (never trained on): natural clips pass, the same
clip with a limb shaken or stuck fails, and the result names that limb and the frames."""
import numpy as np
import pytest

from naturalness_addon import scoring
from naturalness_addon.core.cmu import LIMBS
from naturalness_addon.features import quaternion_features as qf

from .conftest import REPO, load_trial

MODELS = REPO / "models"


@pytest.fixture(scope="module")
def method():
    return scoring.load_method("ens-hmm", MODELS)


def test_shipped_models_keep_the_test_subjects_out(method):
    split = method.info["split"]
    assert "02" in split["test"]
    assert not set(split["test"]) & (set(split["train"]) | set(split["validation"]))


def test_a_held_out_natural_clip_scores_natural(method, cmu_dir):
    skeleton, motion = load_trial("02_01")
    result = scoring.score_motion(method, skeleton, motion)
    assert result.natural and result.score >= method.threshold
    assert result.curve.shape == (motion.n_frames,)
    np.testing.assert_array_equal(result.frame_numbers, motion.frame_numbers)
    assert set(result.window_scores) == set(method.groups)
    assert np.nanmin(result.curve) == pytest.approx(result.window_score)


@pytest.mark.parametrize("limb", ["right_arm", "left_leg"])
def test_a_shaken_limb_scores_lower_and_is_named_with_its_frames(method, cmu_dir, limb):
    skeleton, motion = load_trial("02_01")
    natural = scoring.score_motion(method, skeleton, motion)
    bad = motion.copy()
    inside = (bad.frame_numbers >= 121) & (bad.frame_numbers <= 300)
    rng = np.random.default_rng(4)
    for bone in LIMBS[limb]:
        bad.channels[bone][inside] += rng.normal(0.0, 20.0, bad.channels[bone][inside].shape)
    result = scoring.score_motion(method, skeleton, bad)
    assert result.score < natural.score and not result.natural
    flagged = [b["bone"] for b in result.flagged_bones]
    assert flagged[0] in LIMBS[limb], flagged
    assert result.windows and any(w["start"] <= 200 <= w["end"] for w in result.windows)
    assert any(set(w["bones"]) & set(LIMBS[limb]) for w in result.windows)
    # the per-frame curve is lowest inside the shaken frames
    assert np.nanargmin(result.curve) in np.flatnonzero(inside | np.roll(inside, 60) | np.roll(inside, -60))


def test_window_frames_are_the_clips_own_after_a_hemisphere_split(method, cmu_dir):
    skeleton, motion = load_trial("02_05")  # 15 s: long enough for whole windows on both sides of a split
    spun = motion.copy()
    spun.frame_numbers = motion.frame_numbers + 500  # a clip that starts at frame 501
    spun.channels["lradius"][:, 0] += np.linspace(0.0, 400.0, motion.n_frames)
    features = qf.clip_features(skeleton, spun, method.reference)
    assert features.split_frames
    result = scoring.score_motion(method, skeleton, spun)
    assert result.split_frames == features.split_frames
    spans = result.window_spans
    assert spans.min() >= 501 and spans.max() <= spun.frame_numbers[-1]
    # no window straddles a split: each lies inside one segment
    assert len(spans) > 10
    for a, b in spans:
        assert any(s[0, 0] <= a and b <= s[-1, 1] for s in features.spans)
    for w in result.windows:
        assert 501 <= w["start"] <= w["end"] <= spun.frame_numbers[-1]


@pytest.mark.parametrize("name", ["naive_bayes", "mog", "ens-mog", "hmm", "ens-hmm", "slds", "ens-slds"])
def test_every_shipped_method_loads_and_scores(name, cmu_dir):
    method = scoring.load_method(name, MODELS)
    assert method.name == name and len(method.members) == (26 if name.startswith("ens-") else 1)
    assert (MODELS / f"{name}.npz").stat().st_size < 5e6
    assert np.isfinite(method.threshold) and np.isfinite(method.window_threshold)
    skeleton, motion = load_trial("02_05")
    result = scoring.score_motion(method, skeleton, motion)
    assert np.isfinite(result.score) and result.models and result.curve.shape == (motion.n_frames,)
    validation = method.info["validation"]
    assert 0.0 <= validation["auc"] <= 1.0 and validation["excerpts"]["natural"] > 20
