"""Sub-panels of the "Naturalness" sidebar tab: scoring (method, models, verdict), flagged bones (a list;
clicking selects the bone), flagged frames, validating every action of the file, training on your own clips,
and the joint-limit tools."""
from __future__ import annotations

import textwrap

import bpy

from .panel import NaturalnessSubPanel

NOTE_CHARS = 48  # a note's line length where the panel's width is unknown (background mode)


def _armature_action(context):
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        return None, None
    adt = obj.animation_data
    return obj, (adt.action if adt is not None else None)


def _stored(context):
    from . import results

    _, action = _armature_action(context)
    return results.get(action)


class NATURALNESS_UL_bones(bpy.types.UIList):
    """Flagged bones, worst first, with their colour and score."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        swatch = row.row()
        swatch.ui_units_x = 1.2
        swatch.prop(item, "colour", text="")
        row.label(text=item.name, icon="BONE_DATA")
        row.label(text=f"{item.score:.2f}")


class NATURALNESS_UL_ranges(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=f"{item.start}-{item.end}", icon="MARKER_HLT")
        row.label(text=f"{item.score:.2f}")
        row.label(text=item.why or item.bones or "-")


class NATURALNESS_PT_scoring(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_scoring"
    bl_label = "Score"

    def draw(self, context):
        s = context.scene.naturalness_scoring
        layout = self.layout
        col = layout.column(align=True)
        col.prop(s, "method")
        col.prop(s, "false_alarms", text="")
        col.prop(s, "model_source", expand=True)
        if s.model_source == "USER":
            col.prop(s, "user_models_dir", text="")
        row = layout.row(align=True)
        row.scale_y = 1.3
        row.operator("naturalness.score", icon="PLAY")
        row.operator("naturalness.clear", text="", icon="X")
        row = layout.row(align=True)
        row.prop(s, "original_action", text="")
        row.operator("naturalness.compare", text="Compare", icon="ARROW_LEFTRIGHT")
        stored = _stored(context)
        if stored is None:
            layout.label(text="Not scored yet", icon="INFO")
            return
        box = layout.box()
        verdict = box.row()
        verdict.alert = not stored.natural
        verdict.label(text="Natural" if stored.natural else "Unnatural",
                      icon="CHECKMARK" if stored.natural else "ERROR")
        at = f" at {stored.false_alarms:.0%} false alarms" if stored.false_alarms > 0 else ""
        box.label(text=f"Score {stored.score:.2f}  (threshold {stored.threshold:.2f}{at})")
        box.label(text=f"{stored.method}, frames {stored.first_frame}-{stored.last_frame}")
        from . import results

        region = getattr(context, "region", None)
        chars = max(24, int(region.width / (7 * context.preferences.view.ui_scale))) if region else NOTE_CHARS
        if stored.against:  # Compare With Original: the bones, ranges and markers show the comparison
            compared = box.column()
            compared.alert = stored.against_worse
            for i, line in enumerate(textwrap.wrap(stored.against_text + " (bones, frames and markers: the comparison)", chars)):
                compared.label(text=line, icon=("ERROR" if stored.against_worse else "CHECKMARK") if i == 0 else "BLANK1")
        for note in results.notes(stored):  # wrapped: a label is cut at the panel's edge
            for i, line in enumerate(textwrap.wrap(note, chars)):
                box.label(text=line, icon="INFO" if i == 0 else "BLANK1")


class NATURALNESS_PT_bones(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_bones"
    bl_label = "Flagged Bones"

    @classmethod
    def poll(cls, context):
        return _stored(context) is not None

    def draw(self, context):
        stored = _stored(context)
        if not len(stored.bones):
            self.layout.label(text="No bone below the threshold")
            return
        self.layout.template_list("NATURALNESS_UL_bones", "", stored, "bones", stored, "bone_index", rows=4)


class NATURALNESS_PT_frames(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_frames"
    bl_label = "Flagged Frames"

    @classmethod
    def poll(cls, context):
        return _stored(context) is not None

    def draw(self, context):
        stored = _stored(context)
        layout = self.layout
        if not len(stored.ranges):
            layout.label(text="No frame range below the threshold")
            return
        if stored.against:  # the comparison's ranges (Compare With Original)
            layout.label(text=f"Where it is worse than {stored.against}", icon="ARROW_LEFTRIGHT")
        elif stored.natural:  # below the window threshold, but not enough to fail the clip
            layout.label(text="Worth a look: the clip as a whole passes", icon="INFO")
        layout.template_list("NATURALNESS_UL_ranges", "", stored, "ranges", stored, "range_index", rows=3)
        if 0 <= stored.range_index < len(stored.ranges):  # chosen by a click or Next Flagged Range
            chosen = stored.ranges[stored.range_index]
            layout.label(text=f"Bones: {chosen.bones or '-'}", icon="BONE_DATA")
        layout.operator("naturalness.next_flagged_range", icon="FRAME_NEXT")
        from .smooth_jumps import jump_ranges

        if jump_ranges(stored):  # a pop, a flipped key or a glitch: bridged in the keys, then scored again
            layout.operator("naturalness.smooth_jumps", icon="SMOOTHCURVE")
        layout.label(text="Curve: Graph Editor, object property 'naturalness'", icon="GRAPH")


class NATURALNESS_PT_validate(NaturalnessSubPanel, bpy.types.Panel):
    """Every action of the file scored into one JSON report, as `blender -b FILE -c naturalness validate`."""

    bl_idname = "NATURALNESS_PT_validate"
    bl_label = "Validate All Actions"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.naturalness_scoring
        layout = self.layout
        layout.prop(s, "validate_originals")
        layout.operator("naturalness.validate_file", text="Validate All Actions...", icon="CHECKMARK")


class NATURALNESS_PT_training(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_training"
    bl_label = "Train on My Clips"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.naturalness_scoring
        col = self.layout.column(align=True)
        col.prop(s, "train_data_dir")
        col.prop(s, "user_models_dir")
        row = col.row(align=True)
        row.prop(s, "train_profile", text="")
        row.prop(s, "train_all_methods")
        col.prop(s, "train_jobs")
        col.operator("naturalness.train_models", icon="EXPERIMENTAL")
        if s.train_status:
            col.prop(s, "train_progress", slider=True)
            col.label(text=s.train_status)


class NATURALNESS_PT_limits(NaturalnessSubPanel, bpy.types.Panel):
    bl_idname = "NATURALNESS_PT_limits"
    bl_label = "Joint Limits"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        from . import live_readout
        from .action_source import is_imported
        from .scoring_ops import limits_path

        s = context.scene.naturalness_scoring
        layout = self.layout
        layout.prop(s, "limits_file")
        row = layout.row(align=True)
        row.prop(s, "show_limit_overlay", toggle=True, icon="OVERLAY")
        row.prop(s, "widget_scale")
        row = layout.row(align=True)
        row.operator("naturalness.make_limit_widgets", icon="MESH_UVSPHERE")
        row.operator("naturalness.apply_hard_limits", icon="CONSTRAINT_BONE")
        obj = context.active_object
        if not is_imported(obj):
            return
        try:
            limits = live_readout.cached_limits(limits_path(s))
        except Exception as exc:  # noqa: BLE001 - a bad file is shown, not raised in a draw call
            layout.label(text=str(exc)[:80], icon="ERROR")
            return
        if limits is None:
            layout.label(text="No joint-limits file", icon="INFO")
            return
        rows = live_readout.readout(obj, limits, live_readout.selected_joints(obj))
        if not rows:
            layout.label(text="Select a joint to see where it sits")
        col = layout.column(align=True)
        for r in rows:
            line = col.row()
            line.alert = bool(r["outside_2_sigma"])
            parts = []
            if r["kind"]["swing"]:
                parts.append(f"swing {r['swing_distance']:.1f}σ ({r['swing_percentile']:.0f}%)")
            if r["kind"]["twist"]:
                parts.append(f"twist {r['twist_z']:+.1f}σ ({r['twist_percentile']:.0f}%)")
            line.label(text=f"{r['bone']}: " + ", ".join(parts), icon="ERROR" if line.alert else "BONE_DATA")


CLASSES = (NATURALNESS_UL_bones, NATURALNESS_UL_ranges, NATURALNESS_PT_scoring, NATURALNESS_PT_bones,
           NATURALNESS_PT_frames, NATURALNESS_PT_validate, NATURALNESS_PT_training, NATURALNESS_PT_limits)
