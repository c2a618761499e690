"""Puppet skinning and headless renders: a coloured bone shows in its colour, in every engine."""
import numpy as np
import pytest

import bpy  # noqa: E402  (the bpy module: Blender headless)

from naturalness_addon.blender import render  # noqa: E402


@pytest.fixture
def two_bone_armature():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    arm = bpy.data.armatures.new("Rig")
    obj = bpy.data.objects.new("Rig", arm)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    body = arm.edit_bones.new("thorax")
    body.head, body.tail = (0, 0, 0), (0, 0, 1)
    limb = arm.edit_bones.new("rhumerus")
    limb.head, limb.tail, limb.parent = (0, 0, 1), (0.6, 0, 1), body
    bpy.ops.object.mode_set(mode="OBJECT")
    yield scene, obj
    bpy.ops.wm.read_factory_settings(use_empty=True)


def _pixels(path):
    image = bpy.data.images.load(str(path))
    try:
        w, h = image.size
        return np.array(image.pixels[:]).reshape(h, w, 4)[::-1]  # top row first
    finally:
        bpy.data.images.remove(image)


def _red(px):
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (r > 0.3) & (r > 2.0 * g) & (r > 2.0 * b)


def test_puppet_has_a_group_and_material_per_bone(two_bone_armature):
    _, rig = two_bone_armature
    body = render.build_puppet(rig)
    assert {g.name for g in body.vertex_groups} == {"thorax", "rhumerus"}
    assert len(body.data.materials) == 2
    assert body.modifiers["Armature"].object is rig
    render.remove_puppets(rig)
    assert not [o for o in bpy.data.objects if render.PUPPET_TAG in o]
    assert not [m for m in bpy.data.materials if render.PUPPET_TAG in m]


@pytest.mark.parametrize("engine", ["workbench", "cycles"])
def test_coloured_bone_renders_red_where_the_bone_is(two_bone_armature, tmp_path, engine):
    scene, rig = two_bone_armature
    body = render.build_puppet(rig)
    render.colour_puppet(body, {"rhumerus": (1.0, 0.0, 0.0, 1.0)})
    render.setup_stage(scene, [body])
    out = render.render_still(scene, tmp_path / f"{engine}.png", engine=engine, resolution=(120, 120), samples=2)
    px = _pixels(out)
    red = _red(px)
    assert red.sum() > 50
    rows, cols = np.nonzero(red)
    # the arm sticks out to the right (+X, camera looks along +Y) at the top of the figure
    assert cols.mean() > 60 and rows.mean() < 40
    # posing the arm down moves the red pixels down: the puppet follows the armature
    rig.pose.bones["rhumerus"].rotation_mode = "XYZ"
    for angle in (1.4, -1.4):  # whichever way about the bone's X axis points the arm down
        rig.pose.bones["rhumerus"].rotation_euler = (angle, 0, 0)
        bpy.context.view_layer.update()
        if rig.pose.bones["rhumerus"].tail.z < 0.6:
            break
    out2 = render.render_still(scene, tmp_path / f"{engine}_posed.png", engine=engine, resolution=(120, 120), samples=2)
    rows2, _ = np.nonzero(_red(_pixels(out2)))
    assert rows2.mean() > rows.mean() + 10
