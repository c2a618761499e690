"""Offending bones in Fig. 3.5's colours (red unnatural, yellow most unnatural) through pose-bone colours,
and back to what they were on Clear. The render puppet (``render.build_puppet``) is coloured the same way.

The colours a bone had before the first colouring are kept on the armature object (custom property
``naturalness_bone_colours``, JSON) until Clear restores them, so scoring again never loses them.
"""
from __future__ import annotations

import json

ORIGINAL = "naturalness_bone_colours"
SHOW_ORIGINAL = "naturalness_show_bone_colors"


def _shade(rgb, factor):
    return tuple(min(1.0, max(0.0, c * factor)) for c in rgb[:3])


def _remember(obj, names) -> None:
    saved = json.loads(obj.get(ORIGINAL, "{}"))
    for name in names:
        if name in saved or name not in obj.pose.bones:
            continue
        colour = obj.pose.bones[name].color
        saved[name] = {"palette": colour.palette, "normal": list(colour.custom.normal),
                       "select": list(colour.custom.select), "active": list(colour.custom.active)}
    obj[ORIGINAL] = json.dumps(saved)
    if SHOW_ORIGINAL not in obj:
        obj[SHOW_ORIGINAL] = bool(obj.data.show_bone_colors)


def colour_bones(obj, colours: dict) -> list[str]:
    """Give the pose bones named in ``colours`` ({Blender bone: RGBA}) custom colours; return them.

    Bones coloured by an earlier score but not named now get their original colours back first."""
    restore_bones(obj, keep_saved=True)
    names = [n for n in colours if n in obj.pose.bones]
    _remember(obj, names)
    for name in names:
        rgb = colours[name][:3]
        colour = obj.pose.bones[name].color
        colour.palette = "CUSTOM"
        colour.custom.normal = _shade(rgb, 0.85)
        colour.custom.select = _shade(rgb, 1.0)
        colour.custom.active = _shade(rgb, 1.15)
    obj.data.show_bone_colors = True
    return names


def restore_bones(obj, *, keep_saved: bool = False) -> list[str]:
    """Every bone coloured by :func:`colour_bones` back to its original colours; return their names."""
    saved = json.loads(obj.get(ORIGINAL, "{}"))
    restored = []
    for name, c in saved.items():
        if name not in obj.pose.bones:
            continue
        colour = obj.pose.bones[name].color
        colour.custom.normal, colour.custom.select, colour.custom.active = c["normal"], c["select"], c["active"]
        colour.palette = c["palette"]
        restored.append(name)
    if keep_saved:
        obj[ORIGINAL] = json.dumps({})
        return restored
    if ORIGINAL in obj:
        del obj[ORIGINAL]
    if SHOW_ORIGINAL in obj:
        obj.data.show_bone_colors = bool(obj[SHOW_ORIGINAL])
        del obj[SHOW_ORIGINAL]
    return restored


def coloured_bones(obj) -> dict[str, tuple]:
    """{bone: normal RGB} of the bones this module coloured (what a test or a render wants to know)."""
    saved = json.loads(obj.get(ORIGINAL, "{}"))
    return {n: tuple(obj.pose.bones[n].color.custom.normal) for n in saved
            if n in obj.pose.bones and obj.pose.bones[n].color.palette == "CUSTOM"}


def puppets_of(obj) -> list:
    import bpy

    from .render import PUPPET_TAG

    return [o for o in bpy.data.objects if PUPPET_TAG in o and o[PUPPET_TAG] == obj.name]


def colour_puppets(obj, colours: dict) -> int:
    """Colour every render puppet of ``obj`` (others back to neutral); return how many there were."""
    from .render import colour_puppet

    puppets = puppets_of(obj)
    for puppet in puppets:
        colour_puppet(puppet, colours)
    return len(puppets)
