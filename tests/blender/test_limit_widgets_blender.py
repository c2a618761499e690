"""Joint-limit tools in Blender: widget meshes at the joints, hard limits, the live readout, the overlay's
geometry (no gpu in background mode)."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Quaternion

import naturalness_addon
from naturalness_addon import limit_widgets as lw
from naturalness_addon.blender import import_asf_amc, limit_ops, limit_overlay, live_readout, registration, render
from naturalness_addon.core.rotations import quat_to_matrix
from naturalness_addon.stats.twist_swing import recompose
from tests.conftest import load_trial
from tests.tiny_method import subject_dir


@pytest.fixture(scope="module")
def limits_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("limits") / "joint_limits.json"
    lw.write_limits(path, lw.build_limits([load_trial(t) for t in ("02_01", "02_05", "08_01")]))
    return path


@pytest.fixture
def rig(limits_file):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not registration._done:
        naturalness_addon.register()
    context = bpy.context
    obj = import_asf_amc.load(context, asf_path=subject_dir("02_01") / "02.asf",
                              amc_paths=[subject_dir("02_01") / "02_01.amc.xz"]).armature
    obj.animation_data.action = None  # pose by hand
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = (1, 0, 0, 0)
        pb.location = (0, 0, 0)
    context.view_layer.update()
    context.scene.naturalness_scoring.limits_file = str(limits_file)
    yield context, obj, lw.load_limits(limits_file)
    bpy.ops.wm.read_factory_settings(use_empty=True)


def set_dof_rotation(obj, name, q_dof):
    """Pose ``name`` so that its AMC dof rotation is ``q_dof`` (P = K M K^-1)."""
    rest = live_readout.rest_of(obj)
    k = rest.bones[name].conversion
    p = k @ quat_to_matrix(np.asarray(q_dof)) @ k.T
    obj.pose.bones[name].rotation_quaternion = Quaternion(_quat(p))
    bpy.context.view_layer.update()


def _quat(m):
    from naturalness_addon.core.rotations import matrix_to_quat

    return matrix_to_quat(m).tolist()


def test_widget_meshes_sit_at_the_joints_point_along_the_bone_and_follow_the_parent(rig):
    context, obj, limits = rig
    assert bpy.ops.naturalness.make_limit_widgets() == {"FINISHED"}
    widgets = {o["naturalness_joint"]: o for o in bpy.data.objects if o.get(limit_ops.WIDGET_TAG) == obj.name}
    assert {"lhumerus", "ltibia", "lwrist", "head"} <= set(widgets)
    humerus = widgets["lhumerus"]
    assert humerus.parent is obj and humerus.parent_type == "BONE" and humerus.parent_bone == "lclavicle"
    # density colours are a point attribute the material reads (Eevee/Cycles), one per vertex
    colours = np.empty(len(humerus.data.vertices) * 4, dtype=np.float32)
    humerus.data.color_attributes["density"].data.foreach_get("color", colours)
    joint = limits["range_of_motion"]["joints"]["lhumerus"]
    direction = limit_ops.local_direction(live_readout.rest_of(obj), "lhumerus")
    want = np.concatenate([w.colours for w in lw.joint_widgets("lhumerus", joint, direction=direction)])
    np.testing.assert_allclose(colours.reshape(-1, 4), want, atol=1e-6)
    # pose the humerus at its mean swing: the bone points at the shell's centre vertex
    axis = np.asarray(joint["twist_axis"])
    set_dof_rotation(obj, "lhumerus", recompose(0.0, np.asarray(joint["swing"]["mean"]), axis))
    pb = obj.pose.bones["lhumerus"]
    bone_dir = (pb.tail - pb.head).normalized()
    centre = humerus.matrix_world @ humerus.data.vertices[0].co
    np.testing.assert_allclose(np.array(humerus.matrix_world.translation), np.array(obj.matrix_world @ pb.head),
                               atol=1e-5)
    assert math.degrees(bone_dir.angle(centre - obj.matrix_world @ pb.head)) < 1.0
    # moving the parent carries the widget with it
    obj.pose.bones["lclavicle"].rotation_quaternion = Quaternion((0, 0, 1), 0.4)
    context.view_layer.update()
    np.testing.assert_allclose(np.array(humerus.matrix_world.translation), np.array(obj.matrix_world @ pb.head),
                               atol=1e-5)
    # making them again replaces them
    assert bpy.ops.naturalness.make_limit_widgets() == {"FINISHED"}
    assert sum(o.get(limit_ops.WIDGET_TAG) == obj.name for o in bpy.data.objects) == len(widgets)


def test_widgets_render_in_their_density_colours(rig, tmp_path):
    context, obj, limits = rig
    made = limit_ops.make_limit_widgets(context, obj, limits, names=["lhumerus", "rhumerus", "lfemur", "rfemur"])
    render.setup_stage(context.scene, made)
    # Eevee: the material reads the density attribute (Workbench's material mode shows only diffuse_color)
    out = render.render_still(context.scene, tmp_path / "widgets.png", engine="eevee", resolution=(96, 96), samples=1)
    image = bpy.data.images.load(str(out))
    px = np.array(image.pixels[:]).reshape(96, 96, 4)
    green = (px[..., 1] > px[..., 0] + 0.05) & (px[..., 1] > px[..., 2] + 0.05)  # likely: near the mean
    red = (px[..., 0] > px[..., 1] + 0.1) & (px[..., 0] > px[..., 2] + 0.1)  # unlikely: the 3 sigma rims
    assert green.sum() > 20 and red.sum() > 5


def test_hard_limits_clamp_at_the_1st_and_99th_percentiles(rig):
    context, obj, limits = rig
    for pb in obj.pose.bones:  # the importer's Euler modes, as the constraint expects them
        pb.rotation_mode = "XYZ"
    from naturalness_addon.core import armature as arm

    rest = live_readout.rest_of(obj)
    for name, bone in rest.bones.items():
        mapping = arm.euler_mapping(bone)
        obj.pose.bones[name].rotation_mode = mapping.order if mapping else "QUATERNION"
    assert bpy.ops.naturalness.apply_hard_limits() == {"FINISHED"}
    knee = obj.pose.bones["ltibia"]
    constraint = knee.constraints[limit_ops.LIMIT_NAME]
    mapping = arm.euler_mapping(rest.bones["ltibia"])
    lo, hi = sorted(mapping.signs[0] * v for v in lw.hard_limits(limits)["ltibia"]["rx"])
    letter = "xyz"[mapping.axes[0]]
    assert getattr(constraint, f"use_limit_{letter}")
    assert getattr(constraint, f"min_{letter}") == pytest.approx(lo) and getattr(constraint, f"max_{letter}") == pytest.approx(hi)
    # bending the knee past the 99th percentile is held at it
    angle = hi + 0.5
    euler = [0.0, 0.0, 0.0]
    euler[mapping.axes[0]] = angle
    knee.rotation_euler = euler
    context.view_layer.update()
    posed = (knee.matrix.to_3x3() @ obj.data.bones["ltibia"].matrix_local.to_3x3().inverted())
    parent = obj.pose.bones["lfemur"].matrix.to_3x3() @ obj.data.bones["lfemur"].matrix_local.to_3x3().inverted()
    relative = (parent.inverted() @ posed).to_quaternion()
    assert math.degrees(relative.angle) == pytest.approx(math.degrees(hi), abs=0.5)
    # a second application does not stack constraints
    assert bpy.ops.naturalness.apply_hard_limits() == {"FINISHED"}
    assert sum(c.type == "LIMIT_ROTATION" for c in knee.constraints) == 1


def test_live_readout_flags_joints_outside_two_sigma(rig):
    context, obj, limits = rig
    joint = limits["range_of_motion"]["joints"]["lhumerus"]
    axis = np.asarray(joint["twist_axis"])
    mean_swing = np.asarray(joint["swing"]["mean"])
    set_dof_rotation(obj, "lhumerus", recompose(joint["twist"]["mean"], mean_swing, axis))
    (at_mean,) = live_readout.readout(obj, limits, ["lhumerus"])
    assert at_mean["twist_z"] == pytest.approx(0.0, abs=1e-3) and at_mean["swing_distance"] < 1e-3
    assert not at_mean["outside_2_sigma"]
    set_dof_rotation(obj, "lhumerus", recompose(joint["twist"]["mean"] + 2.5 * joint["twist"]["sigma"], mean_swing, axis))
    (twisted,) = live_readout.readout(obj, limits, ["lhumerus"])
    assert twisted["twist_z"] == pytest.approx(2.5, abs=1e-3) and twisted["outside_2_sigma"]
    assert twisted["twist_percentile"] == pytest.approx(100 * math.erf(2.5 / math.sqrt(2)), abs=0.01)


def test_overlay_geometry_without_a_window_and_no_gpu_in_background(rig):
    context, obj, limits = rig
    assert bpy.app.background and limit_overlay._handle is None and not limit_overlay.add_handler()
    assert not bpy.ops.naturalness.toggle_limit_overlay.poll()
    (tris, _), (lines, _) = limit_overlay.batches(context)
    assert len(tris) == 0 and len(lines) == 0  # overlay off
    context.scene.naturalness_scoring.show_limit_overlay = True
    bpy.ops.object.mode_set(mode="POSE")
    for pb in obj.pose.bones:
        pb.select = pb.name == "lhumerus"
    (tris, tri_colours), (lines, line_colours) = limit_overlay.batches(context)
    assert len(tris) % 3 == 0 and len(tris) == len(tri_colours) > 0 and len(lines) == len(line_colours) > 0
    head = np.array(obj.matrix_world @ obj.pose.bones["lhumerus"].head)
    length = obj.data.bones["lhumerus"].length * context.scene.naturalness_scoring.widget_scale
    assert np.linalg.norm(tris - head, axis=1).max() <= length * 1.0001
    bpy.ops.object.mode_set(mode="OBJECT")
