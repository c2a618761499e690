"""Soft joint-limit widgets: geometry from the Gaussian statistics, checked without a window."""
import json
import math

import numpy as np
import pytest

from naturalness_addon import limit_widgets as lw
from naturalness_addon.core.rotations import quat_to_matrix
from naturalness_addon.stats.twist_swing import recompose

from .conftest import load_trial

Y = [0.0, 1.0, 0.0]
BASIS = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]


def joint(swing_mean=(0.2, -0.1), cov=((0.04, 0.01), (0.01, 0.09)), twist=(0.1, 0.2)):
    return {"dofs": ["rx", "ry", "rz"], "twist_axis": Y, "swing_basis": BASIS,
            "swing": {"mean": list(swing_mean), "covariance": [list(r) for r in cov]},
            "twist": {"mean": twist[0], "sigma": twist[1]}}


def test_kinds_follow_the_moving_dofs():
    assert lw.joint_kind(joint()) == {"swing": "ball", "twist": True}
    knee = joint(swing_mean=(0.6, 0.0), cov=((0.2, 0.0), (0.0, 0.0)), twist=(0.0, 0.0))
    assert lw.joint_kind(knee) == {"swing": "hinge", "twist": False}
    forearm = joint(swing_mean=(0.0, 0.0), cov=((0.0, 0.0), (0.0, 0.0)), twist=(-0.3, 0.4))
    assert lw.joint_kind(forearm) == {"swing": None, "twist": True}
    assert [w.kind for w in lw.joint_widgets("k", knee)] == ["hinge_arc"]
    assert [w.kind for w in lw.joint_widgets("f", forearm)] == ["twist_arc"]
    assert [w.kind for w in lw.joint_widgets("b", joint())] == ["swing_shell", "swing_cone", "twist_arc"]


def test_shell_lies_on_the_unit_sphere_centred_on_the_mean_direction():
    j = joint()
    shell = lw.swing_shell("b", j, rings=6, segments=16)
    assert shell.vertices.shape == (1 + 6 * 16, 3)
    np.testing.assert_allclose(np.linalg.norm(shell.vertices, axis=1), 1.0, atol=1e-12)
    # the centre vertex is the twist axis (Y) turned by the mean swing
    rot = quat_to_matrix(recompose(0.0, np.array([0.2, -0.1]), Y))
    np.testing.assert_allclose(shell.vertices[0], rot @ np.array(Y), atol=1e-12)
    assert shell.faces.max() < len(shell.vertices) and shell.faces.shape[1] == 3
    # a limb pointing down its axis (CMU's arms and legs: -Y) gets the shell around its own direction
    limb = lw.swing_shell("b", j, rings=6, segments=16, direction=[0.0, -1.0, 0.0])
    np.testing.assert_allclose(limb.vertices, -shell.vertices, atol=1e-12)
    # density falls away from the centre, and the colours go from green to red
    assert shell.density[0] == 1.0 and shell.density[-1] == pytest.approx(math.exp(-4.5))
    assert shell.colours[0, 1] > shell.colours[0, 0] and shell.colours[-1, 0] > 3 * shell.colours[-1, 1]


def test_cone_rims_sit_at_their_mahalanobis_distance():
    j = joint()
    cone = lw.swing_cone("b", j, segments=24)
    assert cone.vertices.shape == (1 + 3 * 24, 3)
    for k, sigma in enumerate(lw.SIGMAS):
        rim = cone.vertices[1 + 24 * k: 1 + 24 * (k + 1)]
        # the swing taking Y onto each rim direction, with zero twist: its distance from the mean is sigma
        for d in rim[::6]:
            axis = np.cross(Y, d)
            angle = math.atan2(np.linalg.norm(axis), float(np.dot(Y, d)))
            rotvec = axis / np.linalg.norm(axis) * angle
            swing = np.array([rotvec @ BASIS[0], rotvec @ BASIS[1]])
            q = recompose(0.1, swing, Y)
            assert lw.locate(j, q)["swing_distance"] == pytest.approx(sigma, abs=1e-6)
    spokes = [e for e in cone.edges.tolist() if 0 in e]
    assert len(spokes) == 8


def test_hinge_arc_spans_plus_minus_three_sigma_about_the_moving_axis():
    knee = joint(swing_mean=(0.6, 0.0), cov=((0.25, 0.0), (0.0, 0.0)), twist=(0.0, 0.0))
    arc = lw.hinge_arc("knee", knee, steps=12)
    rim = arc.vertices[1:]
    # bending about X (e1) keeps the directions in the Y-Z plane
    np.testing.assert_allclose(rim[:, 0], 0.0, atol=1e-12)
    angles = np.arctan2(rim[:, 2], rim[:, 1])  # rotation about X by a turns Y to (0, cos a, sin a)
    np.testing.assert_allclose(sorted([angles[0], angles[-1]]), [0.6 - 1.5, 0.6 + 1.5], atol=1e-9)
    assert arc.faces.shape == (12, 3)


def test_twist_arc_covers_the_twist_range():
    j = joint(twist=(0.3, 0.1))
    arc = lw.twist_arc("b", j, steps=10, height=0.5, ring=0.2)
    outer = arc.vertices[11:]
    np.testing.assert_allclose(outer[:, 1], 0.5)
    # e1 = X turned about Y by the angle a goes to (cos a, 0, -sin a)
    angles = np.arctan2(-outer[:, 2], outer[:, 0])
    np.testing.assert_allclose([angles[0], angles[-1]], [0.3 - 0.3, 0.3 + 0.3], atol=1e-9)


def test_transformed_moves_scales_and_keeps_topology():
    w = lw.swing_cone("b", joint(), segments=12)
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    t = lw.transformed(w, rz, [1.0, 2.0, 3.0], 0.5)
    np.testing.assert_allclose(t.vertices[0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(t.vertices, [1.0, 2.0, 3.0] + 0.5 * w.vertices @ rz.T)
    assert t.edges is w.edges


def test_locate_z_scores_and_percentiles():
    j = joint()
    at_mean = lw.locate(j, recompose(0.1, np.array([0.2, -0.1]), Y))
    assert at_mean["twist_z"] == pytest.approx(0.0, abs=1e-9)
    assert at_mean["swing_distance"] == pytest.approx(0.0, abs=1e-6)
    assert not at_mean["outside_2_sigma"]
    twisted = lw.locate(j, recompose(0.1 + 2.5 * 0.2, np.array([0.2, -0.1]), Y))
    assert twisted["twist_z"] == pytest.approx(2.5, abs=1e-9)
    assert twisted["twist_percentile"] == pytest.approx(100 * math.erf(2.5 / math.sqrt(2)), abs=1e-6)
    assert twisted["outside_2_sigma"]
    many = lw.locate(j, np.stack([recompose(0.1, np.array([0.2, -0.1]), Y)] * 3))
    assert many["swing_distance"].shape == (3,)


def test_bad_summaries_are_refused_with_what_was_expected():
    with pytest.raises(lw.LimitsError, match="expected a joint summary"):
        lw.joint_kind({"twist": {}})
    bad = joint()
    bad["swing"]["covariance"] = [[float("nan"), 0.0], [0.0, 1.0]]
    with pytest.raises(lw.LimitsError, match="finite"):
        lw.swing_shell("b", bad)


def test_limits_from_real_clips_round_trip_and_make_sense(tmp_path):
    clips = [load_trial(t) for t in ("02_01", "08_01", "09_01")]
    limits = lw.build_limits(clips)
    joints = limits["range_of_motion"]["joints"]
    assert lw.joint_kind(joints["lhumerus"])["swing"] == "ball"
    assert lw.joint_kind(joints["ltibia"]) == {"swing": "hinge", "twist": False}
    assert lw.joint_kind(joints["lwrist"]) == {"swing": None, "twist": True}
    hard = lw.hard_limits(limits)
    lo, hi = hard["ltibia"]["rx"]
    assert -0.05 <= lo < hi < math.pi  # the knee bends one way only
    # about 1 - exp(-2) = 13.5% of Gaussian swings lie beyond 2 sigma; real swings are close to that
    from naturalness_addon.core.kinematics import joint_quaternions
    pooled = np.concatenate([joint_quaternions(s, m, ["lhumerus"])[:, 0] for s, m in clips])
    share = float(np.mean(lw.locate(joints["lhumerus"], pooled)["swing_distance"] > 2.0))
    assert 0.02 < share < 0.4
    path = lw.write_limits(tmp_path / "joint_limits.json", limits)
    assert lw.load_limits(path)["dofs"] == json.loads(json.dumps(limits["dofs"]))
    (tmp_path / "bad.json").write_text('{"schema": "something.else"}')
    with pytest.raises(lw.LimitsError, match="expected a naturalness.joint_limits document"):
        lw.load_limits(tmp_path / "bad.json")
    (tmp_path / "broken.json").write_text('{"schema": ')
    with pytest.raises(lw.LimitsError, match="syntax error"):
        lw.load_limits(tmp_path / "broken.json")
    with pytest.raises(lw.LimitsError, match="found none"):
        lw.load_limits(tmp_path / "missing.json")
