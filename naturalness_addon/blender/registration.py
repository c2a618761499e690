"""Register and unregister everything the add-on adds to Blender, and nothing heavy at enable time.

Each module in ``MODULES`` may define ``CLASSES`` (registered in order), ``MENUS`` ((menu type name,
draw function) pairs appended to Blender menus) and ``PROPERTIES`` ((type name, attribute, property)
triples, e.g. ``("Scene", "naturalness", PointerProperty(type=...))``). Unregistering removes exactly
what registering added, in reverse order; a failure half-way through registering undoes the rest.
"""
from __future__ import annotations

import importlib

import bpy

#: Blender-layer modules with something to register, in order (panels after the operators they call).
MODULES = ("operators_io", "panel",
           "results", "scoring_ops", "training_ops", "limit_ops", "smooth_jumps", "compare_ops", "panel_scoring",
           "limit_overlay",
           "cli_command")  # the scoring workflow
MODULES += ("summary_ops",)  # summary images (thesis 4.5)

_done: list[tuple[str, object]] = []  # ("class", cls) | ("menu", (type, fn)) | ("prop", (type, attr))


def _modules():
    return [importlib.import_module(f"{__package__}.{name}") for name in MODULES]


def register():
    if _done:
        unregister()  # registering twice (a reload) starts from a clean slate
    try:
        for module in _modules():
            for cls in getattr(module, "CLASSES", ()):
                bpy.utils.register_class(cls)
                _done.append(("class", cls))
            for type_name, attr, prop in getattr(module, "PROPERTIES", ()):
                setattr(getattr(bpy.types, type_name), attr, prop)
                _done.append(("prop", (type_name, attr)))
            for menu_name, draw in getattr(module, "MENUS", ()):
                getattr(bpy.types, menu_name).append(draw)
                _done.append(("menu", (menu_name, draw)))
    except BaseException:
        unregister()
        raise


def unregister():
    while _done:
        kind, item = _done.pop()
        try:
            if kind == "class":
                bpy.utils.unregister_class(item)
            elif kind == "menu":
                getattr(bpy.types, item[0]).remove(item[1])
            elif kind == "prop":
                delattr(getattr(bpy.types, item[0]), item[1])
        except (RuntimeError, AttributeError, ValueError):
            pass  # already gone (Blender quitting, a half-done register)
