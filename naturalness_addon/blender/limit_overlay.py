"""The soft-limit widgets of the selected joints drawn over the 3D viewport (gpu module).

The draw handler is added only where a window can exist: ``bpy.app.background`` (``blender -b``, the bpy
module in tests) never touches ``gpu``. Geometry comes from ``limit_widgets`` (cached per joint), placed
in each joint's dof frame at the current pose (``limit_ops.widget_frame``).
"""
from __future__ import annotations

import bpy
import numpy as np

_handle = None
_GEOMETRY: dict = {}


def _geometry(limits_key, name, joint, direction):
    from .. import limit_widgets as lw

    key = (limits_key, name, tuple(np.round(direction, 6)))
    if key not in _GEOMETRY:
        if len(_GEOMETRY) > 256:
            _GEOMETRY.clear()
        _GEOMETRY[key] = lw.joint_widgets(name, joint, shell=True, direction=direction)
    return _GEOMETRY[key]


def batches(context):
    """(triangles, lines): each (positions (N, 3) world space, colours (N, 4)) for the selected joints."""
    from .action_source import is_imported
    from .live_readout import cached_limits, rest_of, selected_joints
    from .limit_ops import local_direction, widget_frame
    from .scoring_ops import limits_path

    s = context.scene.naturalness_scoring
    obj = context.active_object
    empty = (np.zeros((0, 3)), np.zeros((0, 4)))
    if not s.show_limit_overlay or not is_imported(obj):
        return empty, empty
    path = limits_path(s)
    limits = cached_limits(path)
    if limits is None:
        return empty, empty
    joints = limits["range_of_motion"]["joints"]
    rest = rest_of(obj)
    world = np.array(obj.matrix_world, dtype=np.float64)
    tris, tri_colours, lines, line_colours = [], [], [], []
    for name in selected_joints(obj):
        if name not in joints or name not in rest.bones:
            continue
        rotation, head = widget_frame(obj, rest, name)
        radius = max(float(rest.bones[name].length), 0.08) * s.widget_scale
        for w in _geometry(str(path), name, joints[name], local_direction(rest, name)):
            v = head + radius * w.vertices @ rotation.T
            v = v @ world[:3, :3].T + world[:3, 3]
            if len(w.faces):
                tris.append(v[w.faces.ravel()])
                tri_colours.append(w.colours[w.faces.ravel()] * [1, 1, 1, 0.45])
            else:
                lines.append(v[w.edges.ravel()])
                line_colours.append(w.colours[w.edges.ravel()])
    pack = lambda a, c: (np.concatenate(a), np.concatenate(c)) if a else empty  # noqa: E731
    return pack(tris, tri_colours), pack(lines, line_colours)


def draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    try:
        (tp, tc), (lp, lc) = batches(bpy.context)
    except Exception:  # noqa: BLE001 - a draw callback must never raise (it would spam every redraw)
        return
    if not len(tp) and not len(lp):
        return
    shader = gpu.shader.from_builtin("SMOOTH_COLOR")
    gpu.state.blend_set("ALPHA")
    gpu.state.depth_test_set("LESS_EQUAL")
    if len(tp):
        batch_for_shader(shader, "TRIS", {"pos": tp.astype(np.float32), "color": tc.astype(np.float32)}).draw(shader)
    if len(lp):
        gpu.state.line_width_set(2.0)
        batch_for_shader(shader, "LINES", {"pos": lp.astype(np.float32), "color": lc.astype(np.float32)}).draw(shader)
    gpu.state.depth_test_set("NONE")
    gpu.state.blend_set("NONE")


def add_handler() -> bool:
    """Install the draw handler (once), never in background mode; True if it is installed."""
    global _handle
    if bpy.app.background:
        return False
    if _handle is None:
        _handle = bpy.types.SpaceView3D.draw_handler_add(draw, (), "WINDOW", "POST_VIEW")
    return True


def remove_handler() -> None:
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None


class NATURALNESS_OT_toggle_limit_overlay(bpy.types.Operator):
    """Show or hide the soft-limit widgets of the selected joints in the viewport"""

    bl_idname = "naturalness.toggle_limit_overlay"
    bl_label = "Toggle Limit Overlay"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        if bpy.app.background:
            cls.poll_message_set("No viewport in background mode")
            return False
        return context.scene is not None

    def execute(self, context):
        s = context.scene.naturalness_scoring
        s.show_limit_overlay = not s.show_limit_overlay
        for area in (context.screen.areas if context.screen else ()):
            if area.type == "VIEW_3D":
                area.tag_redraw()
        return {"FINISHED"}

    @classmethod
    def register(cls):  # Blender calls this on register_class: the handler lives as long as the add-on
        add_handler()

    @classmethod
    def unregister(cls):
        remove_handler()


CLASSES = (NATURALNESS_OT_toggle_limit_overlay,)
