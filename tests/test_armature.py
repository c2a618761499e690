"""core.armature: the ASF rest pose in Blender armature space and AMC <-> pose-bone channels (no bpy)."""
from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from naturalness_addon.core import armature as A
from naturalness_addon.core.rotations import euler_to_matrix

from .conftest import load_trial

#: Clips of different subjects and behaviours (walks, turns, acrobatics: root angles beyond 1000 degrees).
#: 60_07 and 60_08 jump to the other Euler solution mid-clip; 61_08's thumb spins past 2000 degrees;
#: in 05_06 a quaternion-keyed humerus passes within 2 degrees of gimbal lock.
CLIPS = ["02_01", "05_17", "61_07", "105_28", "14_07", "01_12", "60_07", "60_08", "61_08", "05_06"]
G = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]


def scipy_fk(skeleton, motion):
    """Independent Acclaim FK with SciPy: bone start and end points per frame in CMU's world, ASF units."""
    to_rad = math.radians(1.0) if skeleton.units.angle == "deg" else 1.0
    amc_rad = math.radians(1.0) if motion.angle_unit == "deg" else 1.0
    n = motion.n_frames

    def dof_rotation(name, dofs):
        rot = [d for d in dofs if d.startswith("r")]
        if not rot:
            return Rotation.identity(n)
        angles = np.stack([motion.channel(name, d) for d in rot], axis=1) * amc_rad
        return Rotation.from_euler("".join(d[1] for d in rot), angles)  # lower case: extrinsic, first applied first

    root = skeleton.root
    c = {"root": Rotation.from_euler(root.axis_order.lower(), np.asarray(root.orientation) * to_rad)}
    for b in skeleton.bones.values():
        c[b.name] = Rotation.from_euler(b.axis_order.lower(), np.asarray(b.axis) * to_rad)
    translation = np.stack([motion.channel("root", d) for d in ("tx", "ty", "tz")], axis=1)
    world = {"root": c["root"] * dof_rotation("root", root.order)}
    ends = {"root": np.asarray(root.position) + translation}
    starts = {}
    for name in skeleton.topological_order():
        b, p = skeleton.bones[name], skeleton.parent[name]
        world[name] = world[p] * c[p].inv() * c[name] * dof_rotation(name, b.dofs)
        starts[name] = ends[p]
        ends[name] = ends[p] + world[name].apply(c[name].inv().apply(np.asarray(b.direction) * b.length))
    return starts, ends


def quantise(pose: A.BlenderPose) -> A.BlenderPose:
    """What Blender's float32 keyframes keep of a pose."""
    f32 = lambda table: {k: v.astype(np.float32).astype(np.float64) for k, v in table.items()}  # noqa: E731
    loc = None if pose.root_location is None else pose.root_location.astype(np.float32).astype(np.float64)
    return A.BlenderPose(f32(pose.rotations), loc, f32(pose.eulers), dict(pose.euler_orders), dict(pose.turns))


# ------------------------------------------------------------------------------------------ rest pose
def test_rest_pose_of_a_cmu_skeleton():
    skeleton, _ = load_trial("02_01")
    rest = A.rest_pose(skeleton)
    assert list(rest.bones)[0] == "root" and len(rest.bones) == 31
    to_m = 0.0254 / skeleton.units.length
    for name, bone in rest.bones.items():
        b = bone.matrix
        np.testing.assert_allclose(b.T @ b, np.eye(3), atol=1e-12)
        assert np.linalg.det(b) == pytest.approx(1.0)
        np.testing.assert_allclose(bone.conversion.T @ bone.conversion, np.eye(3), atol=1e-12)
        if name == "root":
            np.testing.assert_allclose(bone.head, 0.0)
            np.testing.assert_allclose(bone.conversion, np.eye(3), atol=1e-12)  # CMU: the root's frame is Blender's
            continue
        asf = skeleton.bones[name]
        np.testing.assert_allclose(bone.head, rest.bones[skeleton.parent[name]].end, atol=1e-12)
        assert np.linalg.norm(bone.end - bone.head) == pytest.approx(asf.length * to_m, rel=1e-12)
        np.testing.assert_allclose(b[:, 1], G @ np.asarray(asf.direction), atol=1e-12)  # bone Y: head to tail


def test_roll_follows_the_asf_axis():
    skeleton, _ = load_trial("02_01")
    rest = A.rest_pose(skeleton)
    femur = rest.bones["lfemur"]
    # the femur points along -Y of its ASF frame, so its Blender X can be ASF X exactly (knee bends = X)
    np.testing.assert_allclose(femur.matrix[:, 0], femur.axis[:, 0], atol=1e-6)
    clavicle = rest.bones["lclavicle"]  # points roughly along ASF X: Z carries the roll instead
    z = clavicle.axis[:, 2]
    z_proj = z - (z @ clavicle.matrix[:, 1]) * clavicle.matrix[:, 1]
    np.testing.assert_allclose(clavicle.matrix[:, 2], z_proj / np.linalg.norm(z_proj), atol=1e-12)
    assert A.euler_mapping(rest.bones["root"]) == A.EulerMapping("XYZ", (0, 1, 2), (1.0, 1.0, 1.0))
    assert A.euler_mapping(rest.bones["lowerback"]) is None  # tilted spine: quaternions


def test_scale_multiplies_every_length():
    skeleton, _ = load_trial("02_01")
    one, two = A.rest_pose(skeleton), A.rest_pose(skeleton, scale=2.0)
    for name in one.bones:
        np.testing.assert_allclose(two.bones[name].end, 2 * one.bones[name].end, atol=1e-12)
        np.testing.assert_allclose(two.bones[name].matrix, one.bones[name].matrix, atol=1e-12)
    with pytest.raises(A.ArmatureError, match="positive"):
        A.rest_pose(skeleton, scale=0.0)


def test_translation_dofs_on_a_bone_are_refused():
    skeleton, _ = load_trial("02_01")
    bones = dict(skeleton.bones)
    bones["lfemur"] = dataclasses.replace(bones["lfemur"], dofs=("rx", "ry", "rz", "tx"), limits=())
    with pytest.raises(A.ArmatureError, match="expected rotation dofs only.*lfemur.*found tx"):
        A.rest_pose(dataclasses.replace(skeleton, bones=bones, children={}))


# -------------------------------------------------------------------------------- pose vs SciPy FK
@pytest.mark.parametrize("trial", CLIPS[:4])
@pytest.mark.parametrize("use_euler", [True, False])
def test_blender_pose_puts_every_joint_where_acclaim_fk_does(trial, use_euler):
    skeleton, motion = load_trial(trial)
    motion = motion.take(slice(0, None, 7))
    rest = A.rest_pose(skeleton)
    heads, frames = A.pose_heads(rest, A.motion_to_pose(skeleton, motion, rest, use_euler=use_euler))
    starts, ends = scipy_fk(skeleton, motion)
    to_m = skeleton.units.to_metres
    for name in skeleton.bones:
        np.testing.assert_allclose(heads[name], starts[name] @ G.T * to_m, atol=5e-7)  # half a micrometre: CMU's rounded directions
        # the end: along the posed bone's Y by the ASF length
        along = frames[name][:, :, 1] * skeleton.bones[name].length * to_m
        np.testing.assert_allclose(heads[name] + along, ends[name] @ G.T * to_m, atol=5e-7)
    np.testing.assert_allclose(heads["root"], ends["root"] @ G.T * to_m, atol=1e-9)


# ------------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("trial", CLIPS)
def test_round_trip_through_float32_keys_reproduces_the_clip(trial):
    skeleton, motion = load_trial(trial)
    rest = A.rest_pose(skeleton)
    pose = quantise(A.motion_to_pose(skeleton, motion, rest))
    anchors = A.export_anchors(skeleton, motion, pose, rest)
    back = A.pose_to_motion(skeleton, pose, rest, angle_unit=motion.angle_unit,
                            frame_numbers=motion.frame_numbers, anchors=anchors, bone_order=list(motion.channels))
    assert list(back.channels) == list(motion.channels)
    for name, values in motion.channels.items():
        dofs = motion.dofs[name]
        rot = [i for i, d in enumerate(dofs) if d.startswith("r")]
        np.testing.assert_allclose(back.channels[name][:, rot], values[:, rot], atol=1e-4, rtol=0, err_msg=name)
        tra = [i for i, d in enumerate(dofs) if d.startswith("t")]
        np.testing.assert_allclose(back.channels[name][:, tra], values[:, tra], atol=1e-4, rtol=0, err_msg=name)
    np.testing.assert_array_equal(back.frame_numbers, motion.frame_numbers)


@pytest.mark.parametrize("trial", ["02_01", "61_07"])
def test_quaternion_round_trip_in_double_precision_is_exact(trial):
    skeleton, motion = load_trial(trial)
    rest = A.rest_pose(skeleton)
    pose = A.motion_to_pose(skeleton, motion, rest, use_euler=False)
    assert not pose.eulers
    back = A.pose_to_motion(skeleton, pose, rest, anchors=A.export_anchors(skeleton, motion, pose, rest),
                            bone_order=list(motion.channels))
    for name, values in motion.channels.items():
        np.testing.assert_allclose(back.channels[name], values, atol=1e-8, rtol=0, err_msg=name)


@pytest.mark.parametrize("order", ORDERS)
def test_continuous_euler_follows_the_motion_through_90_degrees_and_wraps(order):
    t = np.linspace(0, 1, 600)
    angles = np.stack([4 * np.pi * t - 2.0,  # several turns: needs 2 pi unwrapping
                       1.2 * np.sin(5 * t) + 0.9,  # the middle angle passes 90 degrees and back
                       np.cos(3 * t) * 2.5 + 1.0], axis=1)
    got = A.matrices_to_euler_continuous(euler_to_matrix(angles, order), order, reference=angles[0])
    np.testing.assert_allclose(got, angles, atol=1e-9)


@pytest.mark.parametrize("order", ["X", "Z", "XZ", "YZ", "ZX", "XY"])
def test_one_and_two_dof_angles_are_solved_directly(order):
    t = np.linspace(0, 1, 400)
    angles = np.stack([3 * np.sin(4 * t + k) * (1 + k) for k in range(len(order))], axis=1)  # beyond +-180
    m = euler_to_matrix(angles, order)
    np.testing.assert_allclose(A.dof_angles(m, order, anchors={0: angles[0]}), angles, atol=1e-9)


def test_first_frame_reference_picks_the_wrap():
    m = euler_to_matrix(np.array([[0.1, 0.2, 7.0]]), "XYZ")
    assert A.matrices_to_euler_continuous(m, "XYZ")[0, 2] == pytest.approx(7.0 - 2 * np.pi)
    assert A.matrices_to_euler_continuous(m, "XYZ", reference=[0, 0, 6.5])[0, 2] == pytest.approx(7.0)


def test_anchors_only_where_the_clip_itself_jumps():
    skeleton, motion = load_trial("60_07")  # the head jumps to another Euler solution mid-clip
    rest = A.rest_pose(skeleton)
    pose = quantise(A.motion_to_pose(skeleton, motion, rest))
    anchors = A.export_anchors(skeleton, motion, pose, rest)
    assert set(anchors) == {n for n, b in rest.bones.items() if b.rotation_dofs and n not in pose.eulers}
    assert 0 in anchors["head"] and len(anchors["head"]) >= 2
    assert sum(len(a) for a in anchors.values()) < 40  # a handful, not one per frame
    without = A.pose_to_motion(skeleton, pose, rest, anchors={n: {0: a[0]} for n, a in anchors.items()})
    assert np.abs(without.channels["head"] - motion.channels["head"]).max() > 10  # the jump is real


def test_euler_keys_stay_small_and_turns_restore_them():
    skeleton, motion = load_trial("61_08")
    rest = A.rest_pose(skeleton)
    pose = A.motion_to_pose(skeleton, motion, rest)
    assert np.abs(motion.channels["lthumb"]).max() > 2000
    assert np.abs(pose.eulers["lthumb"]).max() < math.radians(1500)
    assert any(pose.turns["lthumb"])


def test_near_gimbal_lock_float32_keys_need_precision_anchors():
    skeleton, motion = load_trial("05_06")  # rhumerus ry reaches -268.6 degrees, 1.4 from gimbal lock
    rest = A.rest_pose(skeleton)
    assert A.euler_mapping(rest.bones["rhumerus"]) is None  # subject 05's humerus: quaternion keys
    pose = quantise(A.motion_to_pose(skeleton, motion, rest))

    def error(anchors):
        back = A.pose_to_motion(skeleton, pose, rest, anchors=anchors, bone_order=list(motion.channels))
        return np.abs(back.channels["rhumerus"] - motion.channels["rhumerus"]).max()

    assert error(A.export_anchors(skeleton, motion, pose, rest, precision=1.0)) > 1e-4
    assert error(A.export_anchors(skeleton, motion, pose, rest)) < 2e-5
    # an edited pose no longer matches its anchors: they then only pick the solution, never the values
    edited = A.BlenderPose(dict(pose.rotations), pose.root_location, pose.eulers, pose.euler_orders, pose.turns)
    edited.rotations["rhumerus"] = np.tile([1.0, 0.0, 0.0, 0.0], (motion.n_frames, 1))
    back = A.pose_to_motion(skeleton, edited, rest, anchors=A.export_anchors(skeleton, motion, pose, rest))
    # the identity, whichever of its Euler solutions the anchors pick
    rotations = euler_to_matrix(np.radians(back.channels["rhumerus"]), "XYZ")
    np.testing.assert_allclose(rotations, np.broadcast_to(np.eye(3), rotations.shape), atol=1e-9)


def test_a_rotated_offset_root_and_radians_give_the_same_joints():
    skeleton, motion = load_trial("02_01")
    root = dataclasses.replace(skeleton.root, orientation=(10.0, -25.0, 40.0), position=(3.0, -1.0, 2.0))
    skeleton = dataclasses.replace(skeleton, root=root, children={})
    motion = motion.take(slice(0, 200))
    radians = motion.copy()
    radians.angle_unit = "rad"
    for bone, dofs in radians.dofs.items():
        for i, d in enumerate(dofs):
            if d.startswith("r"):
                radians.channels[bone][:, i] = np.radians(radians.channels[bone][:, i])
    rest = A.rest_pose(skeleton)
    starts, ends = scipy_fk(skeleton, motion)
    for m in (motion, radians):
        heads, _ = A.pose_heads(rest, A.motion_to_pose(skeleton, m, rest))
        for name in skeleton.bones:
            np.testing.assert_allclose(heads[name], starts[name] @ G.T * skeleton.units.to_metres, atol=5e-7)
    back = A.pose_to_motion(skeleton, A.motion_to_pose(skeleton, radians, rest), rest, angle_unit="rad",
                            anchors=A.export_anchors(skeleton, radians, A.motion_to_pose(skeleton, radians, rest), rest),
                            bone_order=list(radians.channels))
    for bone, values in radians.channels.items():
        np.testing.assert_allclose(back.channels[bone], values, atol=1e-9, err_msg=bone)


def test_rest_offset_is_the_smallest_rotation_between_the_two_directions():
    a, b = np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    o = A.rest_offset(a, b)
    np.testing.assert_allclose(o @ a, b, atol=1e-12)
    np.testing.assert_allclose(o.T @ o, np.eye(3), atol=1e-12)
    assert np.linalg.det(o) == pytest.approx(1.0)
    np.testing.assert_allclose(o @ np.cross(a, b), np.cross(a, b), atol=1e-12)  # no twist: the normal stays
    np.testing.assert_allclose(A.rest_offset(b, b), np.eye(3), atol=1e-12)
    with pytest.raises(A.ArmatureError, match="within 150 degrees of CMU's, found 180"):
        A.rest_offset(a, -a)


def _turned_rest(rest: A.RestPose, chain_root: str, turn: np.ndarray) -> A.RestPose:
    """``rest`` with ``chain_root`` and every bone below it turned by ``turn`` about its head (edit mode)."""
    below = {chain_root}
    for name, bone in rest.bones.items():
        if bone.parent in below:
            below.add(name)
    pivot = rest.bones[chain_root].head
    moved = lambda p: pivot + turn @ (p - pivot)  # noqa: E731
    bones = {name: (dataclasses.replace(bone, head=moved(bone.head), tail=moved(bone.tail), end=moved(bone.end),
                                        matrix=turn @ bone.matrix) if name in below else bone)
             for name, bone in rest.bones.items()}
    return dataclasses.replace(rest, bones=bones)


@pytest.mark.parametrize("trial", ["02_01", "61_07"])
def test_a_rig_at_another_rest_pose_maps_to_the_motion_it_shows(trial):
    """A rig whose left arm hangs 45 degrees lower and whose right knee is bent 12 degrees at rest, keyed
    with a CMU clip's pose channels, shows another motion than the clip; re-expressed from its rest offsets,
    the mapped motion puts every bone where the rig shows it."""
    skeleton, motion = load_trial(trial)
    motion = motion.take(np.arange(0, motion.n_frames, 40))
    cmu = A.rest_pose(skeleton)
    pose = A.motion_to_pose(skeleton, motion, cmu, use_euler=False)
    lower = Rotation.from_rotvec(np.radians(45.0) * np.array([0.0, -1.0, 0.0])).as_matrix()  # about the forward axis
    knee_axis = cmu.bones["rtibia"].axis[:, 0]
    bend = Rotation.from_rotvec(np.radians(12.0) * knee_axis).as_matrix()
    rig = _turned_rest(_turned_rest(cmu, "lhumerus", lower), "rtibia", bend)
    shown_heads, shown = A.pose_heads(rig, pose)  # what the rig shows: same keys, other rest
    offsets = {name: A.rest_offset(cmu.bones[name].tail - cmu.bones[name].head, bone.tail - bone.head)
               for name, bone in rig.bones.items() if name != A.ROOT}
    parents = {name: bone.parent if bone.parent != A.ROOT else None for name, bone in rig.bones.items()}
    rotations = A.retarget_rest_offsets(pose.rotations, {n: b.matrix for n, b in rig.bones.items() if n != A.ROOT},
                                        offsets, parents, pose.n_frames)
    rotations[A.ROOT] = pose.rotations[A.ROOT]
    mapped = A.pose_to_motion(skeleton, dataclasses.replace(pose, rotations=rotations), rig)
    heads, _ = A.pose_heads(cmu, A.motion_to_pose(skeleton, mapped, cmu, use_euler=False))
    _, naive = A.pose_heads(cmu, A.motion_to_pose(skeleton, A.pose_to_motion(skeleton, pose, rig), cmu,
                                                  use_euler=False))
    worst_naive = 0.0
    for name, bone in rig.bones.items():
        children = [c for c, b in rig.bones.items() if b.parent == name and np.linalg.norm(b.head - bone.head) > 1e-6]
        for child in children:  # the posed bone's direction: head to its child's head
            want = shown_heads[child] - shown_heads[name]
            got = heads[child] - heads[name]
            cos = np.sum(want * got, 1) / np.linalg.norm(want, axis=1) / np.linalg.norm(got, axis=1)
            assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 1e-4, (name, child)
        if name in ("lhumerus", "rtibia"):
            y_shown, y_naive = shown[name][:, :, 1], naive[name][:, :, 1]
            worst_naive = max(worst_naive, np.degrees(np.arccos(np.clip(np.sum(y_shown * y_naive, 1), -1, 1))).max())
    assert worst_naive > 10.0  # taking the rig's rest for CMU's zero pose would put these bones elsewhere
