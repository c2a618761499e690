"""Decimation, resampling to divisors of the capture rate, and the centred moving average."""
from __future__ import annotations

import numpy as np
import pytest

from naturalness_addon.core.errors import NaturalnessError
from naturalness_addon.core.resample import ResampleError, decimate, interpolate, resample, smooth

from .conftest import load_trial


def test_decimate_keeps_every_step_th_frame_and_its_number():
    _, motion = load_trial("02_01")
    out = decimate(motion, 4)
    assert out.frame_rate == 30.0
    assert out.n_frames == len(range(0, motion.n_frames, 4))
    np.testing.assert_array_equal(out.frame_numbers, motion.frame_numbers[::4])
    assert out.frame_numbers[:3].tolist() == [motion.frame_numbers[0], motion.frame_numbers[4], motion.frame_numbers[8]]
    for bone, values in motion.channels.items():
        np.testing.assert_array_equal(out.channels[bone], values[::4])
    assert out.dofs == motion.dofs and out.angle_unit == motion.angle_unit
    # a copy, not a view: editing the result leaves the source alone
    out.channels["root"][0, 0] += 1.0
    assert motion.channels["root"][0, 0] != out.channels["root"][0, 0]


@pytest.mark.parametrize("target, step", [(120, 1), (60, 2), (40, 3), (30, 4), (24, 5), (20, 6), (15, 8), (30.0, 4)])
def test_resample_to_divisors(target, step):
    _, motion = load_trial("02_01")
    out = resample(motion, target)
    assert out.frame_rate == pytest.approx(target)
    np.testing.assert_array_equal(out.frame_numbers, motion.frame_numbers[::step])
    np.testing.assert_array_equal(out.channels["lfemur"], motion.channels["lfemur"][::step])


def test_resample_from_a_resampled_clip_uses_its_rate():
    _, motion = load_trial("02_01")
    half = resample(motion, 60)
    out = resample(half, 30)
    np.testing.assert_array_equal(out.frame_numbers, motion.frame_numbers[::4])


@pytest.mark.parametrize("target", [50, 25, 240, 0, -30, float("nan"), "fast"])
def test_resample_refuses_rates_that_do_not_divide(target):
    _, motion = load_trial("02_01")
    with pytest.raises(ResampleError) as info:
        resample(motion, target)
    assert isinstance(info.value, NaturalnessError)
    assert "expected" in str(info.value) and "found" in str(info.value)


def test_resample_error_lists_the_rates_that_work():
    _, motion = load_trial("02_01")
    with pytest.raises(ResampleError, match=r"120 Hz exactly \(120, 60, 40, 30, 24"):
        resample(motion, 50)


@pytest.mark.parametrize("step", [0, -1, 2.5, True, "4"])
def test_decimate_refuses_bad_steps(step):
    _, motion = load_trial("02_01")
    with pytest.raises(ResampleError, match="step"):
        decimate(motion, step)


# ------------------------------------------------------------------------------------------ smooth
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 50])
@pytest.mark.parametrize("window", [1, 3, 5, 7])
def test_smooth_leaves_constants_and_ramps_unchanged(n, window):
    t = np.arange(n, dtype=float)
    np.testing.assert_allclose(smooth(np.full(n, 2.5), window), 2.5, rtol=0, atol=1e-12)
    ramp = np.stack([3.0 * t - 7.0, -0.5 * t], axis=1)
    np.testing.assert_allclose(smooth(ramp, window), ramp, rtol=0, atol=1e-12)


def test_smooth_is_a_centred_five_frame_mean_inside():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, 3, 2))
    y = smooth(x)  # default window: 5
    assert y.shape == x.shape
    for i in range(3):
        for j in range(2):
            inner = np.convolve(x[:, i, j], np.ones(5) / 5, mode="valid")
            np.testing.assert_allclose(y[2:-2, i, j], inner, atol=1e-12)
    # the ends shrink the window symmetrically
    np.testing.assert_allclose(y[0], x[0])
    np.testing.assert_allclose(y[1], x[:3].mean(axis=0))
    np.testing.assert_allclose(y[-2], x[-3:].mean(axis=0))
    np.testing.assert_allclose(y[-1], x[-1])
    # it does smooth: white noise loses most of its variance
    assert y[2:-2].var() < 0.3 * x.var()
    # and leaves the input alone
    assert not np.shares_memory(x, y)


def test_smooth_window_one_is_identity_and_bad_windows_are_refused():
    x = np.arange(10.0)
    np.testing.assert_array_equal(smooth(x, 1), x)
    for window in (0, 2, 4, -3, 2.0, True):
        with pytest.raises(ResampleError, match="window"):
            smooth(x, window)
    with pytest.raises(ResampleError, match="frame axis"):
        smooth(3.0)


def test_smooth_real_joint_angles():
    """Thesis 4.2: five-frame low-pass at 120 Hz before differentiating; velocity noise drops."""
    _, motion = load_trial("02_01")
    angles = np.radians(motion.channels["lfemur"])
    smoothed = smooth(angles, 5)
    change = np.abs(smoothed - angles)
    assert change.mean() < np.radians(0.5) and change.max() < np.radians(5.0)  # a mild filter at 120 Hz
    acc = np.diff(angles, 2, axis=0)
    acc_s = np.diff(smoothed, 2, axis=0)
    assert np.abs(acc_s).mean() < np.abs(acc).mean()


def test_interpolate_reproduces_cubic_motion_and_keeps_the_duration():
    """24 fps to 30 Hz: a cubic in time is reproduced exactly by the splines (not-a-knot ends), rotation
    channels turning through +-180 degrees are unwrapped, and frame numbers are the nearest source frame's."""
    _, motion = load_trial("02_01")
    clip = decimate(motion, 5).take(slice(0, 48))  # 2 s at 24 fps
    clip.frame_rate = 24.0
    t = np.arange(48) / 24.0
    clip.channels["lfemur"][:, 0] = 3.0 + 10.0 * t - 4.0 * t ** 2 + 1.5 * t ** 3
    clip.channels["rfemur"][:, 1] = (170.0 + 40.0 * t + 180.0) % 360.0 - 180.0  # wraps from +180 to -180
    out = interpolate(clip, 30.0)
    s = np.arange(out.n_frames) / 30.0
    assert out.frame_rate == 30.0 and out.n_frames == 59 and s[-1] <= t[-1] < s[-1] + 1 / 30
    np.testing.assert_allclose(out.channels["lfemur"][:, 0], 3.0 + 10.0 * s - 4.0 * s ** 2 + 1.5 * s ** 3, atol=1e-9)
    np.testing.assert_allclose(out.channels["rfemur"][:, 1], 170.0 + 40.0 * s, atol=1e-9)
    np.testing.assert_array_equal(out.frame_numbers, clip.frame_numbers[np.rint(s * 24.0).astype(int)])
    assert out.dofs == clip.dofs and set(out.channels) == set(clip.channels)
    assert clip.channels["rfemur"][:, 1].max() <= 180.0  # the source is left as it was


def test_interpolate_refuses_what_it_cannot_do():
    _, motion = load_trial("02_01")
    with pytest.raises(ResampleError, match="at least 2 frames"):
        interpolate(motion.take(slice(0, 1)), 30.0)
    with pytest.raises(ResampleError, match="positive frame rates"):
        interpolate(motion, 0.0)
