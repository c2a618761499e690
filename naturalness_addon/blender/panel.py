"""The 3D View sidebar tab "Naturalness": a parent panel that other features hang sub-panels from.

To add a section, subclass :class:`NaturalnessSubPanel` (it sets the space, region, category and
``bl_parent_id``) together with ``bpy.types.Panel``, and list the class in your module's ``CLASSES``.
"""
from __future__ import annotations

import bpy

CATEGORY = "Naturalness"


class NaturalnessPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = CATEGORY


class NATURALNESS_PT_main(NaturalnessPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_main"
    bl_label = "Naturalness"

    def draw(self, context):
        obj = context.active_object
        col = self.layout.column(align=True)
        if obj is not None and obj.type == "ARMATURE" and "naturalness_asf" in obj.data:
            action = obj.animation_data.action if obj.animation_data else None
            col.label(text=f"{obj.name}: {action.name if action else 'no action'}", icon="ARMATURE_DATA")
        else:
            col.label(text="Import an ASF/AMC clip to begin", icon="INFO")


class NaturalnessSubPanel(NaturalnessPanel):
    bl_parent_id = "NATURALNESS_PT_main"


class NATURALNESS_PT_files(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_files"
    bl_label = "Motion Files"

    def draw(self, context):
        row = self.layout.row(align=True)
        row.operator("naturalness.import_asf_amc", text="Import", icon="IMPORT")
        row.operator("naturalness.export_amc", text="Export", icon="EXPORT")


CLASSES = (NATURALNESS_PT_main, NATURALNESS_PT_files)
