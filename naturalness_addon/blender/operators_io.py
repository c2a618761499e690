"""File > Import / Export operators for Acclaim ASF/AMC motion capture."""
from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

# Here, not in import_asf_amc, so that registering imports neither the importer nor NumPy.
FRAME_RATE_ITEMS = (
    ("SUBSAMPLE", "Subsample to Scene Rate",
     "Keep the scene's frame rate and take every n-th mocap frame (120 Hz to 30 fps: every 4th)"),
    ("SET_SCENE_FPS", "Set Scene Frame Rate",
     "Key every mocap frame and set the scene's frame rate to the clip's (120 fps for CMU)"),
)


def _fail(operator, exc: Exception) -> set:
    from ..core.errors import NaturalnessError

    message = str(exc) if isinstance(exc, NaturalnessError) else f"{type(exc).__name__}: {exc}"
    operator.report({"ERROR"}, message)
    return {"CANCELLED"}


class NATURALNESS_OT_import_asf_amc(bpy.types.Operator, ImportHelper):
    """Import an Acclaim skeleton (.asf) and its motion clips (.amc) as one armature with one action per clip"""

    bl_idname = "naturalness.import_asf_amc"
    bl_label = "Import ASF/AMC"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".asf"
    filter_glob: StringProperty(default="*.asf;*.amc;*.amc.gz;*.amc.xz", options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})

    all_clips: BoolProperty(
        name="All Clips in Folder",
        description="Import every AMC file beside the ASF, not only the selected ones",
        default=False)
    frame_rate_mode: EnumProperty(name="Frame Rate", items=FRAME_RATE_ITEMS, default="SUBSAMPLE",
                                  description="How the clip's 120 Hz meets the scene's frame rate")
    scale: FloatProperty(name="Scale", description="Multiply the skeleton's size in metres by this",
                         default=1.0, min=1e-4, max=1e4, soft_min=0.01, soft_max=100.0)
    frame_start: IntProperty(name="Start Frame", description="Frame of the first mocap frame", default=1)
    update_scene_duration: BoolProperty(name="Update Scene Duration", default=True,
                                        description="Extend the scene's frame range to the longest clip")
    use_euler: BoolProperty(
        name="Euler Where Exact", default=True,
        description="Key bones whose dof axes line up with the bone as Euler angles, one curve per dof "
                    "(the others, and all bones when off, as quaternions)")

    def selected_paths(self) -> list[Path]:
        if self.files and self.directory:
            picked = [Path(self.directory) / f.name for f in self.files if f.name]
            if picked:
                return picked
        return [Path(self.filepath)] if self.filepath else []

    def execute(self, context):
        from . import import_asf_amc

        try:
            asf, amcs = import_asf_amc.split_selection(self.selected_paths())
            if asf is None:
                raise import_asf_amc.ImportFailed("expected an .asf or .amc file to be selected, found none")
            if self.all_clips:
                amcs = import_asf_amc.amc_files_beside(asf)
            import_asf_amc.load(context, asf_path=asf, amc_paths=amcs, frame_rate_mode=self.frame_rate_mode,
                                scale=self.scale, frame_start=self.frame_start,
                                update_scene_duration=self.update_scene_duration, use_euler=self.use_euler,
                                report=self.report)
        except Exception as exc:  # noqa: BLE001 -- reported to the user, never a traceback
            return _fail(self, exc)
        return {"FINISHED"}


class NATURALNESS_OT_export_amc(bpy.types.Operator, ExportHelper):
    """Write the active action of an imported ASF/AMC armature as an AMC clip"""

    bl_idname = "naturalness.export_amc"
    bl_label = "Export AMC"
    bl_options = {"REGISTER"}

    filename_ext = ".amc"
    filter_glob: StringProperty(default="*.amc", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return (obj is not None and obj.type == "ARMATURE" and "naturalness_asf" in obj.data
                and obj.animation_data is not None and obj.animation_data.action is not None)

    def invoke(self, context, event):
        action = context.active_object.animation_data.action
        self.filepath = bpy.path.ensure_ext(bpy.path.clean_name(action.name), self.filename_ext)
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        from . import export_amc

        try:
            export_amc.save(context, filepath=self.filepath, armature=context.active_object, report=self.report)
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(NATURALNESS_OT_import_asf_amc.bl_idname, text="Acclaim ASF/AMC (.asf/.amc)")


def menu_export(self, context):
    self.layout.operator(NATURALNESS_OT_export_amc.bl_idname, text="Acclaim AMC (.amc)")


CLASSES = (NATURALNESS_OT_import_asf_amc, NATURALNESS_OT_export_amc)
MENUS = (("TOPBAR_MT_file_import", menu_import), ("TOPBAR_MT_file_export", menu_export))
