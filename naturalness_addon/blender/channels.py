"""The F-curves that animate an object in a (slotted, layered) action: Blender 4.4+ keeps them in a
channelbag per slot, and an action may hold slots for other objects too."""
from __future__ import annotations

from bpy_extras import anim_utils


def object_slot(obj, action):
    """The slot of ``action`` that animates ``obj``: its assigned one where ``action`` is its active action,
    else the action's first object slot (an action not assigned, as an importer leaves the second take);
    None where it has none."""
    adt = obj.animation_data
    if adt is not None and adt.action == action and adt.action_slot:
        return adt.action_slot
    return next((s for s in action.slots if s.target_id_type in ("OBJECT", "UNSPECIFIED")), None)


def channelbag(obj, action, *, create: bool = False):
    """The channelbag of ``obj``'s slot in ``action``; with ``create``, the slot and its channelbag are made
    where missing (for curves about to be keyed), else None where there are none."""
    slot = object_slot(obj, action)
    if slot is None:
        if not create:
            return None
        slot = action.slots.new(id_type="OBJECT", name=obj.name)
    if create:
        return anim_utils.action_ensure_channelbag_for_slot(action, slot)
    return anim_utils.action_get_channelbag_for_slot(action, slot)
