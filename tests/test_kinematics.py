"""Forward kinematics, local rotations, virtual markers and root velocity, on real CMU clips.

The reference below is written independently of kinematics.py: SciPy rotations, one frame and one
bone at a time, following the textbook Acclaim formula (Acclaim ASF/AMC spec; CMU's amc viewer):
    L_b = C_b M_b C_b^-1,  G_b = G_parent L_b,  end_b = start_b + G_b (direction_b * length_b)
with G_root = T(position + translation) C_root M_root C_root^-1; the bone's frame is W_b = G_b C_b.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from naturalness_addon.core import kinematics as kin
from naturalness_addon.core.amc import Motion
from naturalness_addon.core.asf import parse_asf
from naturalness_addon.core.errors import NaturalnessError, SkeletonMismatchError
from naturalness_addon.core.rotations import quat_to_matrix

from .conftest import load_trial

INCH = 0.0254
WALKS = ("05_01", "29_01", "49_01")


# ------------------------------------------------------------------------------ independent reference
def _euler(dofs, values, angle_unit):
    """SciPy rotation for Acclaim dofs (listed order = application order; lowercase = extrinsic)."""
    axes = "".join(d[1] for d in dofs if d.startswith("r"))
    angles = [v for d, v in zip(dofs, values) if d.startswith("r")]
    if not axes:
        return Rotation.identity()
    return Rotation.from_euler(axes, angles, degrees=(angle_unit == "deg"))


def reference_fk(skeleton, motion):
    """{bone: (positions (F, 3) of its end, W (F, 3, 3))} plus the root, in metres; plain loops."""
    metres = INCH / skeleton.units.length
    file_deg = skeleton.units.angle == "deg"
    c = {name: Rotation.from_euler(b.axis_order.lower(), b.axis, degrees=file_deg) for name, b in skeleton.bones.items()}
    c["root"] = Rotation.from_euler(skeleton.root.axis_order.lower(), skeleton.root.orientation, degrees=file_deg)
    ends = {name: np.zeros((motion.n_frames, 3)) for name in c}
    frames = {name: np.zeros((motion.n_frames, 3, 3)) for name in c}
    for f in range(motion.n_frames):
        root_values = motion.channels["root"][f]
        order = skeleton.root.order
        translation = np.array([root_values[order.index(t)] if t in order else 0.0 for t in ("tx", "ty", "tz")])
        g = {"root": c["root"] * _euler(order, root_values, motion.angle_unit) * c["root"].inv()}
        end = {"root": (np.array(skeleton.root.position) + translation) * metres}
        pending = list(skeleton.children["root"])
        while pending:
            name = pending.pop(0)
            bone = skeleton.bones[name]
            parent = skeleton.parent[name]
            values = motion.channels[name][f] if bone.dofs else []
            m = _euler(bone.dofs, values, motion.angle_unit)
            g[name] = g[parent] * c[name] * m * c[name].inv()
            end[name] = end[parent] + g[name].apply(np.array(bone.direction) * bone.length * metres)
            pending.extend(skeleton.children.get(name, []))
        for name in c:
            ends[name][f] = end[name]
            frames[name][f] = (g[name] * c[name]).as_matrix()
    return ends, frames


def _compare_with_reference(skeleton, motion):
    fk = kin.forward_kinematics(skeleton, motion)
    ends, frames = reference_fk(skeleton, motion)
    assert fk.names[0] == "root" and set(fk.names) == set(ends)
    for i, name in enumerate(fk.names):
        np.testing.assert_allclose(fk.ends[:, i], ends[name], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(fk.rotations[:, i], frames[name], atol=1e-9, err_msg=name)
    return fk


def test_fk_matches_independent_reference_for_a_full_clip():
    skeleton, motion = load_trial("02_01")
    fk = _compare_with_reference(skeleton, motion)
    assert fk.rotations.shape == (motion.n_frames, 31, 3, 3)
    assert fk.ends.shape == fk.starts.shape == fk.joint_positions.shape == (motion.n_frames, 31, 3)


@pytest.mark.parametrize("trial", ["60_01", "131_01"])
def test_fk_matches_independent_reference_on_other_subjects(trial):
    """A dance and a walk-stop from other skeletons: the first 200 frames of each."""
    skeleton, motion = load_trial(trial)
    _compare_with_reference(skeleton, motion.take(slice(0, 200)))


def test_fk_is_the_same_whatever_the_chunk_size(monkeypatch):
    skeleton, motion = load_trial("02_01")
    whole = kin.forward_kinematics(skeleton, motion)
    assert motion.n_frames < kin.FK_CHUNK_FRAMES
    monkeypatch.setattr(kin, "FK_CHUNK_FRAMES", 37)  # 343 frames: nine full chunks and a short one
    chunked = kin.forward_kinematics(skeleton, motion)
    np.testing.assert_allclose(chunked.rotations, whole.rotations, rtol=0, atol=1e-14)  # BLAS rounding only
    np.testing.assert_allclose(chunked.ends, whole.ends, rtol=0, atol=1e-14)


SYNTHETIC_ASF = """\
:version 1.10
:name odd
:units
  mass 1.0
  length 1.0
  angle rad
:root
  order RZ TX RX TY RY TZ
  axis ZXY
  position 0.5 1.0 -0.25
  orientation 0.3 -0.2 0.1
:bonedata
  begin
    id 1
    name a
    direction 0.2 0.9 0.1
    length 0.7
    axis 0.4 -0.3 1.1 YZX
    dof rz ry rx
  end
  begin
    id 2
    name b
    direction 1 0 0
    length 0.3
    axis 0 0 0 XYZ
  end
  begin
    id 3
    name c
    direction 0 -1 1
    length 0.5
    axis -0.7 0.2 0.0 ZYX
    dof ry rx
  end
  begin
    id 4
    name d
    direction 0.3 0.3 -1
    length 0.4
    axis 1.0 0.5 -0.5 XZY
    dof rz
  end
:hierarchy
  begin
    root a d
    a b
    b c
  end
"""


def _random_motion(skeleton, n, rng, angle_unit="rad", spread=1.5):
    channels, dofs = {}, {}
    for bone, bone_dofs in skeleton.channel_layout():
        if bone_dofs:
            channels[bone] = rng.uniform(-spread, spread, (n, len(bone_dofs)))
            dofs[bone] = bone_dofs
    return Motion(channels=channels, dofs=dofs, frame_numbers=np.arange(1, n + 1), angle_unit=angle_unit)


def test_fk_matches_reference_for_unusual_orders_units_and_root(tmp_path):
    """Orders other than XYZ, radians, a rotated root with interleaved channels, length unit 1."""
    path = tmp_path / "odd.asf"
    path.write_text(SYNTHETIC_ASF)
    skeleton = parse_asf(path)
    motion = _random_motion(skeleton, 40, np.random.default_rng(3))
    _compare_with_reference(skeleton, motion)


def test_fk_in_degrees_and_radians_agree(tmp_path):
    path = tmp_path / "odd.asf"
    path.write_text(SYNTHETIC_ASF)
    skeleton = parse_asf(path)
    rad = _random_motion(skeleton, 10, np.random.default_rng(4))
    deg = rad.copy()
    deg.angle_unit = "deg"
    for bone, dofs in deg.dofs.items():
        for k, d in enumerate(dofs):
            if d.startswith("r"):
                deg.channels[bone][:, k] = np.degrees(deg.channels[bone][:, k])
    a, b = kin.forward_kinematics(skeleton, rad), kin.forward_kinematics(skeleton, deg)
    np.testing.assert_allclose(a.ends, b.ends, atol=1e-12)
    np.testing.assert_allclose(a.rotations, b.rotations, atol=1e-12)


# ------------------------------------------------------------------------------------- invariants
@pytest.mark.parametrize("trial", ["02_01", "09_12", "60_01", "131_01"])
def test_bone_lengths_stay_constant_under_fk(trial):
    skeleton, motion = load_trial(trial)
    fk = kin.forward_kinematics(skeleton, motion)
    lengths = np.linalg.norm(fk.ends - fk.starts, axis=-1)
    expected = np.array([0.0] + [skeleton.bones[n].length * INCH / skeleton.units.length for n in fk.names[1:]])
    assert np.abs(lengths - expected).max() < 1e-9
    # and every W is a rotation
    w = fk.rotations
    np.testing.assert_allclose(w @ np.swapaxes(w, -1, -2), np.broadcast_to(np.eye(3), w.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(w), 1.0, atol=1e-12)


def test_segments_follow_topological_order_and_start_at_their_parent():
    skeleton, motion = load_trial("02_01")
    fk = kin.forward_kinematics(skeleton, motion.take(slice(0, 20)))
    assert list(fk.names[1:]) == skeleton.topological_order()
    for i, p in enumerate(fk.parents):
        if i == 0:
            assert p == -1
            continue
        assert fk.names[p] == skeleton.parent[fk.names[i]]
        assert p < i
        np.testing.assert_array_equal(fk.starts[:, i], fk.ends[:, p])
    # the root is where tx ty tz put it
    root = np.stack([motion.channel("root", d)[:20] for d in ("tx", "ty", "tz")], axis=1) * INCH / 0.45
    np.testing.assert_allclose(fk.ends[:, 0], root, atol=1e-12)
    np.testing.assert_array_equal(fk.rotation("head"), fk.rotations[:, fk.index("head")])
    with pytest.raises(NaturalnessError, match="nosuchbone"):
        fk.index("nosuchbone")


def test_fk_units():
    skeleton, motion = load_trial("02_01")
    short = motion.take(slice(0, 5))
    m = kin.forward_kinematics(skeleton, short)
    cm = kin.forward_kinematics(skeleton, short, units="cm")
    asf = kin.forward_kinematics(skeleton, short, units="asf")
    np.testing.assert_allclose(cm.ends, m.ends * 100, atol=1e-10)
    np.testing.assert_allclose(asf.ends * INCH / skeleton.units.length, m.ends, atol=1e-12)
    with pytest.raises(NaturalnessError, match="units"):
        kin.forward_kinematics(skeleton, short, units="furlong")


@pytest.mark.parametrize("trial", WALKS)
def test_walking_feet_meet_a_constant_plausible_floor(trial):
    """Each second of walking, the lower toe touches the same floor to within a few centimetres."""
    skeleton, motion = load_trial(trial)
    fk = kin.forward_kinematics(skeleton, motion)
    toes = fk.ends[:, [fk.index("ltoes"), fk.index("rtoes")], 1].min(axis=1)
    per_second = toes[: len(toes) // 120 * 120].reshape(-1, 120).min(axis=1)
    assert len(per_second) >= 4
    floor = np.median(per_second)
    assert -0.05 < floor < 0.08, floor
    assert np.abs(per_second - floor).max() < 0.04, per_second


@pytest.mark.parametrize("trial", ("02_01", "16_15") + WALKS)
def test_head_is_a_person_height_above_the_feet(trial):
    """Sanity of units: in the most upright frame the head is about 1.5-1.9 m above the toes."""
    skeleton, motion = load_trial(trial)
    fk = kin.forward_kinematics(skeleton, motion)
    head = fk.ends[:, fk.index("head"), 1]
    toes = fk.ends[:, [fk.index("ltoes"), fk.index("rtoes")], 1].min(axis=1)
    assert 1.45 < np.max(head - toes) < 1.95


# -------------------------------------------------------------------------------- local rotations
def test_local_rotations_and_quaternions_match_scipy():
    skeleton, motion = load_trial("60_01")
    motion = motion.take(slice(0, 400))
    local = kin.local_rotation_matrices(skeleton, motion)
    assert set(local) == {"root"} | set(skeleton.bones)
    for name in ("root", "lfemur", "lfoot", "lclavicle", "rtibia", "lhipjoint"):
        dofs = skeleton.dofs(name)
        expected = np.stack([_euler(dofs, motion.channels[name][f] if dofs else [], "deg").as_matrix()
                             for f in range(motion.n_frames)])
        np.testing.assert_allclose(local[name], expected, atol=1e-12, err_msg=name)
    names = ["root", "lfemur", "lfoot", "lhipjoint", "head"]
    q = kin.joint_quaternions(skeleton, motion, names)
    assert q.shape == (motion.n_frames, len(names), 4)
    for i, name in enumerate(names):
        np.testing.assert_allclose(quat_to_matrix(q[:, i]), local[name], atol=1e-12)
    # continuous: no sign flip between consecutive frames
    assert np.all(np.sum(q[1:] * q[:-1], axis=-1) > 0)
    with pytest.raises(NaturalnessError, match="nosuchbone"):
        kin.joint_quaternions(skeleton, motion, ["nosuchbone"])


def test_joint_quaternions_are_made_continuous():
    """A root spinning past 180 degrees: Euler-derived quaternions would flip sign; ours must not."""
    skeleton, motion = load_trial("02_01")
    motion = motion.take(slice(0, 100))
    k = motion.dofs["root"].index("ry")
    motion.channels["root"][:, k] = np.linspace(0, 700, 100)
    motion.channels["root"][:, motion.dofs["root"].index("rx")] = 0
    motion.channels["root"][:, motion.dofs["root"].index("rz")] = 0
    q = kin.joint_quaternions(skeleton, motion, ["root"])[:, 0]
    assert np.all(np.sum(q[1:] * q[:-1], axis=-1) > 0.9)
    np.testing.assert_allclose(quat_to_matrix(q), kin.local_rotation_matrices(skeleton, motion)["root"], atol=1e-12)


def test_axis_matrices_from_the_asf():
    skeleton, _ = load_trial("02_01")
    axes = kin.axis_matrices(skeleton)
    np.testing.assert_allclose(axes["lfemur"], Rotation.from_euler("z", 20, degrees=True).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(axes["root"], np.eye(3), atol=1e-15)
    expected = Rotation.from_euler("xyz", [180, -30, -90], degrees=True).as_matrix()
    np.testing.assert_allclose(axes["lhumerus"], expected, atol=1e-12)


def test_motion_that_does_not_fit_the_skeleton_is_refused():
    skeleton, motion = load_trial("02_01")
    bad = motion.take(slice(0, 3))
    bad.channels["extra"] = np.zeros((3, 1))
    bad.dofs["extra"] = ("rx",)
    with pytest.raises(SkeletonMismatchError, match="extra"):
        kin.forward_kinematics(skeleton, bad)


# -------------------------------------------------------------------------------- virtual markers
def test_virtual_markers_are_rigid_and_give_back_the_rotations():
    skeleton, motion = load_trial("60_01")
    fk = kin.forward_kinematics(skeleton, motion)
    markers = kin.virtual_markers(skeleton, motion)
    assert markers.shape == (motion.n_frames, 31, 3, 3)
    np.testing.assert_allclose(markers, kin.virtual_markers(skeleton, motion, fk=fk), atol=0)
    # marker 0 is the segment's end; the triangle keeps its shape in every frame
    np.testing.assert_allclose(markers[:, :, 0], fk.ends, atol=1e-12)
    sides = np.linalg.norm(markers[:, :, [1, 2, 2]] - markers[:, :, [0, 0, 1]], axis=-1)
    np.testing.assert_allclose(sides, np.broadcast_to(sides[0], sides.shape), atol=1e-12)
    assert sides.min() > 0.01  # every triangle is a proper one, even on short bones
    # markers 1, 2 are beside the end, perpendicular to the bone
    bone = fk.ends - fk.starts
    for m in (1, 2):
        dots = np.sum((markers[:, 1:, m] - markers[:, 1:, 0]) * bone[:, 1:], axis=-1)
        np.testing.assert_allclose(dots, 0, atol=1e-12)
    recovered = kin.rotations_from_virtual_markers(skeleton, markers)
    np.testing.assert_allclose(recovered, fk.rotations, atol=1e-12)


def test_noisy_markers_still_give_rotations():
    skeleton, motion = load_trial("02_01")
    markers = kin.virtual_markers(skeleton, motion.take(slice(0, 50)))
    noisy = markers + np.random.default_rng(1).normal(0, 0.005, markers.shape)
    w = kin.rotations_from_virtual_markers(skeleton, noisy)
    np.testing.assert_allclose(w @ np.swapaxes(w, -1, -2), np.broadcast_to(np.eye(3), w.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(w), 1.0, atol=1e-12)
    with pytest.raises(NaturalnessError, match="markers shaped"):
        kin.rotations_from_virtual_markers(skeleton, markers[:, :5])


# ---------------------------------------------------------------------------------- root velocity
def test_root_velocity_of_a_known_motion():
    """Constant world velocity and constant yaw rate: both answers are known in closed form."""
    skeleton, real = load_trial("02_01")
    n, rate = 60, 120.0
    motion = real.take(slice(0, n))
    root = np.zeros((n, 6))
    order = motion.dofs["root"]
    t = np.arange(n) / rate
    velocity_world = np.array([1.2, 0.1, -0.5])  # m/s
    position = velocity_world[None] * t[:, None] / (INCH / skeleton.units.length)
    yaw_rate = 90.0  # deg/s about Y
    for k, axis in enumerate("xyz"):
        root[:, order.index("t" + axis)] = position[:, k]
    root[:, order.index("ry")] = 30.0 + yaw_rate * t
    root[:, order.index("rx")] = 10.0  # applied first: the yaw acts on top of a constant tilt
    motion.channels["root"] = root
    result = kin.root_velocity_in_root_frame(skeleton, motion, rate)
    w_root = Rotation.from_euler("xyz", np.stack([np.full(n, 10.0), 30.0 + yaw_rate * t, np.zeros(n)], 1), degrees=True)
    np.testing.assert_allclose(result.linear, w_root.inv().apply(velocity_world), atol=1e-9)
    # relative rotation over two frames, expressed in the root's local frame: q(t-1)^-1 q(t+1)
    step = Rotation.from_euler("y", 2 * yaw_rate / rate, degrees=True)
    local = w_root[:-2].inv() * step * w_root[:-2]
    expected = local.as_quat(scalar_first=True)
    expected[expected[:, 0] < 0] *= -1
    np.testing.assert_allclose(result.angular[1:-1], expected, atol=1e-9)
    assert np.all(result.angular[:, 0] >= 0)
    # the ends span two steps as well
    np.testing.assert_allclose(result.angular[0], (w_root[0].inv() * step * w_root[0]).as_quat(scalar_first=True), atol=1e-9)
    # the frame rate defaults to the motion's
    np.testing.assert_allclose(kin.root_velocity_in_root_frame(skeleton, motion).linear, result.linear)
    with pytest.raises(NaturalnessError, match="frame rate"):
        kin.root_velocity_in_root_frame(skeleton, motion, 0)


def test_root_velocity_of_real_walking():
    skeleton, motion = load_trial("02_01")
    result = kin.root_velocity_in_root_frame(skeleton, motion)
    speed = np.linalg.norm(result.linear, axis=1)
    assert 0.7 < np.median(speed) < 2.0  # a walk
    # in the root's own frame a straight walk goes mostly along its local +Z (CMU's forward)
    assert np.median(result.linear[:, 2]) > 0.8 * np.median(speed)
    # rotating into the root frame keeps the speed: compare with the world-frame finite difference
    fk = kin.forward_kinematics(skeleton, motion)
    world = np.gradient(fk.ends[:, 0], 1 / 120.0, axis=0)
    np.testing.assert_allclose(speed, np.linalg.norm(world, axis=1), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(result.angular, axis=1), 1.0, atol=1e-12)
    assert result.angular.shape == (motion.n_frames, 4)


def test_root_velocity_of_one_frame():
    skeleton, motion = load_trial("02_01")
    result = kin.root_velocity_in_root_frame(skeleton, motion.take(slice(0, 1)))
    np.testing.assert_array_equal(result.linear, np.zeros((1, 3)))
    np.testing.assert_array_equal(result.angular, [[1.0, 0, 0, 0]])
