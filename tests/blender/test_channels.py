"""The channelbag lookup the export, the markers' curve and Smooth Jumps share (blender/channels.py)."""
import bpy

from naturalness_addon.blender import channels


def test_an_objects_channels_are_found_in_its_active_and_its_other_actions_and_made_only_when_asked():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = bpy.data.objects.new("Rig", None)
    bpy.context.scene.collection.objects.link(obj)
    obj.keyframe_insert("location", frame=1)  # a slotted action, assigned, with a slot for the object
    active = obj.animation_data.action
    assert channels.object_slot(obj, active) == obj.animation_data.action_slot
    assert channels.channelbag(obj, active).fcurves.find("location", index=0) is not None
    other = bpy.data.actions.new("Take 2")  # not assigned and still without a slot
    assert channels.object_slot(obj, other) is None and channels.channelbag(obj, other) is None
    assert len(other.slots) == 0  # looking made nothing
    made = channels.channelbag(obj, other, create=True)
    assert made is not None and len(other.slots) == 1 and other.slots[0].target_id_type == "OBJECT"
    assert channels.object_slot(obj, other) == other.slots[0]  # an unassigned take: its first object slot
    assert channels.channelbag(obj, other) == made
    bpy.ops.wm.read_factory_settings(use_empty=True)
