"""The demo's own skeleton and walk: valid ASF/AMC that round-trip, CMU-compatible channel layout."""
import numpy as np

from naturalness_addon import synth
from naturalness_addon.core.amc import format_amc, parse_amc
from naturalness_addon.core.asf import format_asf, parse_asf
from naturalness_addon.core.cmu import CMU_BONES

from .conftest import load_trial


def test_demo_skeleton_round_trips_and_has_cmu_layout():
    sk = synth.demo_skeleton()
    again = parse_asf(format_asf(sk))
    assert list(again.bones) == list(sk.bones)
    assert set(sk.bones) == set(CMU_BONES)
    cmu, _ = load_trial("02_01")
    assert dict(sk.channel_layout()) == dict(cmu.channel_layout())
    for name, bone in sk.bones.items():
        np.testing.assert_allclose(bone.axis, cmu.bones[name].axis, atol=1e-6)


def test_walk_parses_back_and_break_changes_only_named_bones_and_frames():
    sk = synth.demo_skeleton()
    m = synth.walk(sk, seconds=2.0)
    back = parse_amc(format_amc(m), sk)
    for bone in m.channels:
        np.testing.assert_allclose(back.channels[bone], m.channels[bone], rtol=1e-9, atol=1e-9)
    broken, truth = synth.break_motion(m, start=60, end=120)
    changed = {b for b in m.channels if not np.array_equal(m.channels[b], broken.channels[b])}
    assert changed == set(truth["bones"])
    rows = np.flatnonzero(np.any(broken.channels["rhumerus"] != m.channels["rhumerus"], axis=1))
    assert m.frame_numbers[rows].min() >= 60 and m.frame_numbers[rows].max() <= 120
