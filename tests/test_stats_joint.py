"""Joint statistics (§4.2) against direct NumPy computations, behaviour subsets, and a real-data smoke test."""
import json

import numpy as np
import pytest

from naturalness_addon.core.cmu import TABLE_4_1
from naturalness_addon.stats import behaviours, corpus, joint_stats as js
from naturalness_addon.stats.corpus import CorpusError


def synthetic_clips(rng, lengths=(50, 200, 7, 333)):
    return [rng.normal(0.1 * np.arange(42), 0.2 + 0.01 * np.arange(42), (n, 42)) for n in lengths]


def test_statistics_match_numpy_on_concatenated_clips():
    rng = np.random.default_rng(1)
    clips = synthetic_clips(rng)
    stats = js.joint_statistics(clips)
    x = np.concatenate(clips)
    t = stats.table["angle"]
    np.testing.assert_allclose(t["min"], x.min(0))
    np.testing.assert_allclose(t["max"], x.max(0))
    np.testing.assert_allclose(t["mean"], x.mean(0), rtol=1e-12)
    np.testing.assert_allclose(t["sigma"], x.std(0), rtol=1e-10)
    np.testing.assert_allclose(t["p1"], np.percentile(x, 1, axis=0), atol=1e-6)
    np.testing.assert_allclose(t["p99"], np.percentile(x, 99, axis=0), atol=1e-6)
    assert stats.counts["angle"] == x.shape[0]
    # derivatives: per clip, 5-frame moving average then central differences, clips never joined
    vel = []
    for c in clips:
        s = np.stack([np.convolve(c[:, j], np.ones(5) / 5, mode="valid") for j in range(42)], 1)
        vel.append((s[2:] - s[:-2]) * 120 / 2)
    v = np.concatenate(vel)
    assert stats.counts["velocity"] == sum(n - 6 for n in (50, 200, 7, 333))
    np.testing.assert_allclose(stats.table["velocity"]["max"], v.max(0), rtol=1e-9)
    np.testing.assert_allclose(stats.table["velocity"]["sigma"], v.std(0), rtol=1e-9)


def test_known_limits_and_rates_of_a_ramp_and_a_parabola():
    t = np.arange(240) / 120.0
    angles = np.zeros((240, 42))
    angles[:, 0] = 0.5 * t  # 0.5 rad/s, no acceleration
    angles[:, 1] = 2.0 * t ** 2  # acceleration 4 rad/s^2 (the moving average shifts it by a constant)
    angles[:, 2] = np.linspace(-1.0, 2.0, 240)
    s = js.joint_statistics([angles]).table
    assert s["angle"]["min"][2] == pytest.approx(-1.0) and s["angle"]["max"][2] == pytest.approx(2.0)
    np.testing.assert_allclose([s["velocity"]["min"][0], s["velocity"]["max"][0]], 0.5, rtol=1e-9)
    np.testing.assert_allclose(s["acceleration"]["mean"][1], 4.0, rtol=1e-6)
    assert s["acceleration"]["sigma"][1] < 1e-6


def test_unwrapping_keeps_a_pi_crossing_slow():
    angles = np.zeros((100, 42))
    angles[:, 5] = np.angle(np.exp(1j * (np.pi - 0.5 + 0.01 * np.arange(100))))  # crosses +pi -> -pi
    s = js.joint_statistics([angles]).table
    np.testing.assert_allclose(s["velocity"]["max"][5], 1.2, rtol=1e-6)


def test_histogram_counts_every_sample_on_the_thesis_grid():
    rng = np.random.default_rng(2)
    stats = js.joint_statistics(synthetic_clips(rng))
    counts, edges = stats.histogram("angle")
    assert counts.shape == (edges.size - 1, 42)
    assert np.all(counts.sum(0) == stats.counts["angle"])
    np.testing.assert_allclose(np.diff(edges), js.BIN_WIDTHS["angle"])


def test_json_lines_contract():
    rng = np.random.default_rng(3)
    text = js.json_lines(js.joint_statistics(synthetic_clips(rng)))
    lines = text.splitlines()
    assert len(lines) == 42
    for line, (ident, _g, _n, bone, dof) in zip(lines, TABLE_4_1):
        r = json.loads(line)
        assert list(r) == ["id", "bone", "dof", "angle", "velocity", "acceleration"]
        assert (r["id"], r["bone"], r["dof"]) == (ident, bone, dof)
        for q in js.QUANTITIES:
            assert list(r[q]) == list(js.STATISTICS)
            assert r[q]["min"] <= r[q]["p1"] <= r[q]["p99"] <= r[q]["max"]


def test_bad_input_is_refused():
    with pytest.raises(CorpusError, match="shape"):
        js.JointStatsAccumulator().add(np.zeros((10, 41)))
    with pytest.raises(CorpusError, match="finite"):
        js.JointStatsAccumulator().add(np.full((10, 42), np.nan))
    with pytest.raises(CorpusError, match="at least one clip"):
        js.joint_statistics([])


def test_behaviour_rules_on_descriptions():
    walk, run = behaviours.BEHAVIOURS["walk"], behaviours.BEHAVIOURS["run"]
    assert behaviours.matches(walk, "NormalWalk") and behaviours.matches(walk, "walk, veer left")
    assert not behaviours.matches(walk, "Walk to Run")
    assert behaviours.matches(run, "run/jog, sudden stop") and not behaviours.matches(run, "Run Jump Over")
    assert behaviours.matches(behaviours.BEHAVIOURS["forward_jump"], "JumpForward")
    assert behaviours.normalise("JumpSmallForward") == "jump small forward"
    with pytest.raises(CorpusError, match="behaviour"):
        behaviours.select("swimming", {})


def test_real_clips_smoke(cmu_dir):
    descriptions = behaviours.read_descriptions(cmu_dir)
    walks = behaviours.select("forward_walk", descriptions, corpus.trial_files(cmu_dir))
    assert walks and all("walk" in descriptions[t].lower() for t in walks)
    acc = js.JointStatsAccumulator()
    for clip in corpus.iter_clips(cmu_dir, walks[:2] + ["02_03"]):
        acc.add(corpus.pose_vectors(clip.skeleton, clip.motion), clip.motion.frame_rate)
    stats = acc.finish()
    knee = [i for i, (_id, _g, _n, bone, _d) in enumerate(TABLE_4_1) if bone == "rtibia"][0]
    a = stats.table["angle"]
    assert -1e-9 <= a["min"][knee] <= a["p1"][knee] < a["p99"][knee] <= a["max"][knee] <= 3.0
    assert 0.3 < a["mean"][knee] < 1.2  # the knee bends while walking and running
    assert np.all(stats.table["velocity"]["sigma"] > 0)


def test_step_differences_at_the_decimated_rate():
    t = np.arange(480) / 120.0
    angles = np.zeros((480, 42))
    angles[:, 0] = np.sin(2 * np.pi * 0.5 * t)
    full = js.joint_statistics([angles]).table["velocity"]
    coarse = js.joint_statistics([angles], step=4)
    v = np.diff(js.low_pass(angles[::4, :1]), axis=0)
    assert coarse.counts["velocity"] == 120 - 6
    # both estimate the same smooth derivative, peak pi rad/s (slightly less after the low-pass)
    assert 2.9 < full["max"][0] < np.pi + 1e-9 and 2.5 < coarse.table["velocity"]["max"][0] < full["max"][0]
    assert np.abs(v).max() * 30 > coarse.table["velocity"]["max"][0] * 0.9


def test_pose_vectors_wrap_into_minus_pi_pi(cmu_dir):
    clip = next(corpus.iter_clips(cmu_dir, ["02_01"]))
    raw = corpus.pose_vectors(clip.skeleton, clip.motion, wrap=False)
    wrapped = corpus.pose_vectors(clip.skeleton, clip.motion)
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi))
    np.testing.assert_allclose(np.cos(raw), np.cos(wrapped), atol=1e-12)
    np.testing.assert_allclose(np.sin(raw), np.sin(wrapped), atol=1e-12)
    np.testing.assert_allclose(corpus.wrap_angles([np.pi, -np.pi, 3 * np.pi + 0.5, 29.59]),
                               [np.pi, np.pi, -np.pi + 0.5, 29.59 - 10 * np.pi])
