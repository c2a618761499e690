"""The joint-limit tools: Limit Rotation constraints at the natural corpus's percentiles (Apply Hard Limits)
and the soft-limit widgets as mesh objects (Make Limit Widgets), both on an armature imported from ASF/AMC.
The work lives in plain functions (``apply_hard_limits``, ``make_limit_widgets``) that scripts and tests
call directly; ``widget_frame`` and ``local_direction`` are shared with the viewport overlay
(``limit_overlay``)."""
from __future__ import annotations

import bpy

from .scoring_ops import _fail, limits_path, settings

WIDGET_TAG = "naturalness_widget"
LIMIT_NAME = "Naturalness Limit"


def _imported_skeleton(obj):
    from .export_amc import armature_skeleton

    return armature_skeleton(obj)


def _target_bones(obj, names) -> list[str]:
    """Selected pose bones among ``names`` in pose mode when any is selected, else all of ``names``."""
    present = [n for n in names if n in obj.pose.bones]
    if obj.mode == "POSE":
        chosen = [n for n in present if obj.pose.bones[n].select]
        if chosen:
            return chosen
    return present


def apply_hard_limits(obj, limits: dict) -> tuple[list[str], list[str]]:
    """Limit Rotation constraints at the 1st/99th percentiles (Table 4.2) on the bones whose dofs are
    Euler axes of the pose bone; returns (constrained, skipped) bone names."""
    from ..core import armature as arm
    from ..limit_widgets import hard_limits

    _, rest = _imported_skeleton(obj)
    hard = hard_limits(limits)
    done, skipped = [], []
    for name in _target_bones(obj, list(hard)):
        mapping = arm.euler_mapping(rest.bones[name])
        pose_bone = obj.pose.bones[name]
        if mapping is None or pose_bone.rotation_mode != mapping.order:
            skipped.append(name)
            continue
        constraint = pose_bone.constraints.get(LIMIT_NAME) or pose_bone.constraints.new("LIMIT_ROTATION")
        constraint.name = LIMIT_NAME
        constraint.owner_space = "LOCAL"
        constraint.euler_order = mapping.order
        for dof, axis, sign in zip(rest.bones[name].rotation_dofs, mapping.axes, mapping.signs):
            if dof not in hard[name]:
                continue
            lo, hi = sorted(sign * v for v in hard[name][dof])
            letter = "xyz"[axis]
            setattr(constraint, f"use_limit_{letter}", True)
            setattr(constraint, f"min_{letter}", lo)
            setattr(constraint, f"max_{letter}", hi)
        done.append(name)
    return done, skipped


def widget_frame(obj, rest, name: str):
    """(3x3 rotation, head) of joint ``name``'s dof frame in armature space at the current pose."""
    import numpy as np

    bone = rest.bones[name]
    parent = bone.parent
    if parent is None or parent not in obj.pose.bones:
        return bone.axis, bone.head
    pose_parent = np.array(obj.pose.bones[parent].matrix, dtype=np.float64)
    rest_parent = np.array(obj.data.bones[parent].matrix_local, dtype=np.float64)
    follow = pose_parent @ np.linalg.inv(rest_parent)  # parent's motion since rest (armature space)
    head = follow[:3, :3] @ bone.head + follow[:3, 3]
    return follow[:3, :3] @ bone.axis, head


def local_direction(rest, name: str):
    """The bone's direction in its own dof frame (CMU's limbs point down -Y there, the spine up +Y)."""
    import numpy as np

    bone = rest.bones[name]
    vector = bone.end - bone.head
    if not np.linalg.norm(vector) > 0:
        vector = bone.tail - bone.head
    return bone.axis.T @ (vector / np.linalg.norm(vector))


def make_limit_widgets(context, obj, limits: dict, *, scale: float = 0.6, names=None) -> list:
    """Mesh objects of the soft-limit widgets (coloured by density) at the joints of ``obj``, each
    following its joint's parent bone; earlier widgets of ``obj`` are replaced. Returns the objects."""
    import numpy as np

    from .. import limit_widgets as lw

    _, rest = _imported_skeleton(obj)
    joints = limits["range_of_motion"]["joints"]
    remove_limit_widgets(obj)
    context.view_layer.update()
    made = []
    material = _widget_material()
    for name in (names or _target_bones(obj, list(joints))):
        if name not in rest.bones:
            continue
        widgets = lw.joint_widgets(name, joints[name], direction=local_direction(rest, name))
        if not widgets:
            continue
        verts, faces, edges, colours, offset = [], [], [], [], 0
        for w in widgets:
            verts.append(w.vertices)
            colours.append(w.colours)
            if len(w.faces):
                faces.extend((w.faces + offset).tolist())
            else:
                edges.extend((w.edges + offset).tolist())
            offset += len(w.vertices)
        length = max(float(rest.bones[name].length), 0.08)
        mesh = bpy.data.meshes.new(f"{obj.name}.{name}.limits")
        mesh.from_pydata((np.concatenate(verts) * length * scale).tolist(), edges, faces)
        attribute = mesh.color_attributes.new("density", "FLOAT_COLOR", "POINT")
        attribute.data.foreach_set("color", np.concatenate(colours).astype(np.float32).ravel())
        mesh.color_attributes.active_color = attribute
        mesh.materials.append(material)
        mesh.update()
        widget = bpy.data.objects.new(mesh.name, mesh)
        widget[WIDGET_TAG] = obj.name
        widget["naturalness_joint"] = name
        for collection in obj.users_collection:
            collection.objects.link(widget)
        rotation, head = widget_frame(obj, rest, name)
        parent = rest.bones[name].parent
        world = np.array(obj.matrix_world, dtype=np.float64)
        local = np.eye(4)
        local[:3, :3], local[:3, 3] = rotation, head
        widget.parent = obj
        if parent is not None and parent in obj.pose.bones:
            widget.parent_type, widget.parent_bone = "BONE", parent
        context.view_layer.update()
        from mathutils import Matrix

        widget.matrix_world = Matrix((world @ local).tolist())
        made.append(widget)
    return made


def _widget_material():
    """One material showing the widgets' density colours (attribute ``density``) in every engine."""
    name = "Naturalness Limits"
    material = bpy.data.materials.get(name)
    if material is not None:
        return material
    material = bpy.data.materials.new(name)  # Blender 5 materials come with a node tree
    tree = material.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_name = "density"
    tree.links.new(attribute.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.7
    bsdf.inputs["Alpha"].default_value = 0.75  # see the bone through its widget
    material.surface_render_method = "DITHERED"
    material.diffuse_color = (0.9, 0.8, 0.3, 0.75)  # Workbench and the solid viewport
    return material


def remove_limit_widgets(obj) -> int:
    ours = [o for o in bpy.data.objects if o.get(WIDGET_TAG) == obj.name]
    for widget in ours:
        mesh = widget.data
        bpy.data.objects.remove(widget)
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    return len(ours)


# ---------------------------------------------------------------------------------------- operators


class _LimitsOperator:
    @classmethod
    def poll(cls, context):
        from .action_source import is_imported

        obj = context.active_object
        if not is_imported(obj) or obj.mode == "EDIT":
            cls.poll_message_set("Select an armature imported from ASF/AMC (in object or pose mode)")
            return False
        if not limits_path(settings(context)).is_file():
            cls.poll_message_set("No joint-limits file (models/joint_limits.json, or choose one)")
            return False
        return True

    def _limits(self, context):
        from ..limit_widgets import load_limits

        return load_limits(limits_path(settings(context)))


class NATURALNESS_OT_apply_hard_limits(_LimitsOperator, bpy.types.Operator):
    """Add Limit Rotation constraints at the natural corpus's 1st and 99th percentiles (selected bones in
    pose mode, else all)"""

    bl_idname = "naturalness.apply_hard_limits"
    bl_label = "Apply Hard Limits"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            done, skipped = apply_hard_limits(context.active_object, self._limits(context))
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        message = f"Limit Rotation on {len(done)} bone(s)"
        if skipped:
            message += f"; skipped {', '.join(skipped)} (their dofs are not Euler axes of the bone)"
        self.report({"INFO"}, message)
        return {"FINISHED"}


class NATURALNESS_OT_make_limit_widgets(_LimitsOperator, bpy.types.Operator):
    """Create the soft joint-limit widgets as mesh objects (they render in Eevee and Cycles)"""

    bl_idname = "naturalness.make_limit_widgets"
    bl_label = "Make Limit Widgets"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            made = make_limit_widgets(context, context.active_object, self._limits(context),
                                      scale=settings(context).widget_scale)
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        self.report({"INFO"}, f"Made {len(made)} widget object(s)")
        return {"FINISHED"}


CLASSES = (NATURALNESS_OT_apply_hard_limits, NATURALNESS_OT_make_limit_widgets)
