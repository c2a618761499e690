"""Operators of the scoring workflow: score the active action, clear, jump to the next flagged range; and
the panel's settings (``NaturalnessScoringSettings``) with the helpers every operator shares. Training on
the user's own clips is ``training_ops``, the joint-limit tools ``limit_ops``.

Each operator polls for what it needs, is undoable where it changes the scene, and reports errors
(``NaturalnessError`` verbatim, anything else with its type) instead of raising. The work itself lives in
plain functions (``score_action``, ``clear_action``) that scripts and tests call directly.
"""
from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

METHOD_ITEMS = (
    ("hybrid", "Ensemble SLDS + Dynamics", "The thesis's 26 SLDS with our 18 joint-dynamics, 2 foot-contact and 6 "
     "mirror-copy models, a gravity check of jumps and, for 120 fps actions, a retiming check: the most "
     "accurate (it also flags procedural or keyframed motion as too smooth)"),
    ("hybrid120", "Hybrid at 120 Hz", "Hybrid plus 18 joint-dynamics models and a retiming check at the capture "
     "rate: for actions keyed at 120 fps (raw mocap); sharper on jitter, flips and clips retimed by interpolation"),
    ("dynamics", "Dynamics", "18 joint-dynamics, 2 foot-contact and 6 mirror-copy models and a gravity check: "
     "motion texture, sliding feet, a limb copying its mirror image, jumps falling faster than g"),
    ("ens-hmm", "Ensemble HMM", "26 hidden Markov models, one per feature group (the thesis's best)"),
    ("ens-mog", "Ensemble MoG", "26 mixtures of Gaussians"),
    ("ens-slds", "Ensemble SLDS", "26 switching linear dynamic systems"),
    ("hmm", "HMM", "One full-body hidden Markov model"),
    ("mog", "MoG", "One full-body mixture of Gaussians"),
    ("slds", "SLDS", "One full-body switching linear dynamic system"),
    ("naive_bayes", "Naive Bayes", "The baseline: marginal histograms"),
)
MODEL_SOURCE_ITEMS = (
    ("SHIPPED", "Shipped Models", "The models trained on the CMU database that come with the add-on"),
    ("USER", "My Models", "Models in a folder of your own (trained from the panel on your clips)"),
)
PROFILE_ITEMS = (
    ("quick", "Quick", "Small models in seconds: to try the workflow"),
    ("default", "Default", "The shipped models' sizes (minutes to hours)"),
    ("thesis", "Thesis", "Thesis §3.2 sizes (slow)"),
)
FALSE_ALARM_ITEMS = (  # operating_point.PRESETS
    ("DEFAULT", "Default", "The method file's thresholds, at its validation subjects' equal error rate (about 5% of "
     "their natural clips fail)"),
    ("FEW", "Few False Alarms (1%)", "Thresholds that fail 1% of the validation subjects' natural clips: a gate "
     "for a pipeline; subtler defects pass"),
    ("MORE", "Catch More (20%)", "Thresholds that fail 20% of the validation subjects' natural clips: more "
     "defects caught, more natural motion flagged"),
)


def false_alarm_share(s) -> float | None:
    """The share of natural validation clips the chosen thresholds fail (None: the method file's own)."""
    from ..operating_point import PRESETS

    return PRESETS[s.false_alarms]


def _fail(operator, exc: Exception) -> set:
    from ..core.errors import NaturalnessError

    message = str(exc) if isinstance(exc, NaturalnessError) else f"{type(exc).__name__}: {exc}"
    operator.report({"ERROR"}, message)
    return {"CANCELLED"}


class NaturalnessScoringSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=METHOD_ITEMS, default="hybrid")
    model_source: EnumProperty(name="Models", items=MODEL_SOURCE_ITEMS, default="SHIPPED")
    false_alarms: EnumProperty(name="False Alarms", items=FALSE_ALARM_ITEMS, default="DEFAULT",
                               description="How many natural clips may fail: where the thresholds sit")
    original_action: PointerProperty(name="Original", type=bpy.types.Action,
                                     description="The action the active one was edited from: Compare With "
                                                 "Original judges the edit by what it changed")
    user_models_dir: StringProperty(name="Model Folder", subtype="DIR_PATH",
                                    description="Folder of trained model files (<method>.npz)")
    validate_originals: StringProperty(name="Originals", subtype="DIR_PATH",
                                       description="Folder of the clips this file's actions were edited from, "
                                                   "under the actions' names: Validate All Actions then judges "
                                                   "each action against its original (empty: each alone)")
    train_data_dir: StringProperty(name="Clips", subtype="DIR_PATH",
                                   description="Folder of natural ASF/AMC clips (at least 3 subjects)")
    train_profile: EnumProperty(name="Size", items=PROFILE_ITEMS, default="quick")
    train_all_methods: BoolProperty(name="All Methods", default=False,
                                    description="Train all seven methods (else only the chosen one)")
    train_jobs: IntProperty(name="Jobs", default=1, min=-1, description="Processes (-1: all cores)")
    train_progress: FloatProperty(name="Training", subtype="PERCENTAGE", min=0.0, max=100.0, default=0.0)
    train_status: StringProperty(name="Status", default="")
    limits_file: StringProperty(name="Limits", subtype="FILE_PATH",
                                description="Joint-limits JSON (default: models/joint_limits.json)")
    show_limit_overlay: BoolProperty(name="Show Limits", default=False,
                                     description="Draw the soft-limit widgets of the selected bones in the viewport")
    widget_scale: FloatProperty(name="Widget Size", default=0.6, min=0.05, max=5.0,
                                description="Widget radius as a fraction of the bone's length")


def settings(context):
    return context.scene.naturalness_scoring


def models_dir(s) -> str | None:
    """The model folder the settings point at (None: the shipped ``models/``)."""
    if s.model_source == "USER":
        return bpy.path.abspath(s.user_models_dir) if s.user_models_dir else ""
    return None


def limits_path(s) -> Path:
    from ..limit_widgets import default_limits_path

    return Path(bpy.path.abspath(s.limits_file)) if s.limits_file else default_limits_path()


def _armature_with_action(context):
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE" or obj.mode == "EDIT":
        return None, None
    adt = obj.animation_data
    return obj, (adt.action if adt is not None else None)


def armature_with_action_or_say(operator_class, context):
    """(armature, action) for an operator's poll, or (None, None) after telling the user what to select."""
    obj, action = _armature_with_action(context)
    if obj is None or action is None:
        operator_class.poll_message_set("Select an armature with an action (import an ASF/AMC clip)")
        return None, None
    return obj, action


def stored_result(context):
    """(armature, action, its stored result) of the active armature; the result None where it is not scored."""
    from . import results

    obj, action = _armature_with_action(context)
    return obj, action, (results.get(action) if obj is not None else None)


# --------------------------------------------------------------------------------------------- work
class _Progress:
    """The window manager's progress bar (silent without a window)."""

    def __init__(self, context, total: int):
        self.wm = None if bpy.app.background else getattr(context, "window_manager", None)
        if self.wm is not None:
            self.wm.progress_begin(0, total)

    def __call__(self, value: int):
        if self.wm is not None:
            self.wm.progress_update(value)

    def end(self):
        if self.wm is not None:
            self.wm.progress_end()


def load_panel_method(method_name: str, models_folder, *, false_alarms: float | None = None):
    """The method the panel names: from ``models_folder`` ("": My Models with none chosen, refused; None: the
    shipped models), its thresholds at ``false_alarms`` (None: the file's)."""
    from .. import scoring

    if models_folder == "":
        from ..core.errors import NaturalnessError

        raise NaturalnessError("expected a model folder for 'My Models', found none set (choose one, or train)")
    return scoring.load_method(method_name, models_folder or None, false_alarms=false_alarms)


def score_action(context, obj, action=None, *, method_name: str = "hybrid", models_folder=None, progress=None,
                 false_alarms: float | None = None):
    """Score ``action`` (default: the active one) of armature ``obj`` and show the result: stored on the
    action, bones coloured, markers and the per-frame curve. ``false_alarms``: thresholds that fail that
    share of the method's natural validation clips (None: the file's). Returns the ``scoring.ScoreResult``."""
    from .. import scoring
    from .action_source import action_source

    progress = progress or (lambda value: None)
    source = action_source(obj, action)
    action = action or obj.animation_data.action
    progress(1)
    method = load_panel_method(method_name, models_folder)
    progress(2)
    result = scoring.score_motion(method, source.skeleton, source.motion, clip=action.name, false_alarms=false_alarms)
    progress(3)
    show_result(context, obj, action, result, source, models_folder=models_folder)
    progress(4)
    return result


def show_result(context, obj, action, result, source, *, models_folder=None, comparison=None) -> None:
    """Store ``result`` on ``action`` and show it: bones coloured, ranges as markers, the per-frame curve. With
    a ``compare.Comparison``, the bones and ranges shown and listed are the comparison's (the verdict, score
    and curve stay the action's own)."""
    from .. import colours
    from . import bone_colours, markers, results

    asf_colours = colours.result_bone_colours(result)
    shown = result.windows
    results.store(action, result, source, obj=obj, models_dir=models_folder or "", colours=asf_colours,
                  curve_property=markers.CURVE_PROPERTY)
    if comparison is not None:
        asf_colours = colours.flagged_bone_colours([{"bone": b["bone"], "score": b["drop"]} for b in comparison.bones],
                                                   comparison.threshold)
        results.store_comparison(action, comparison, source, colours=asf_colours)
        shown = [dict(w, why=f"worse than {comparison.against}") for w in comparison.windows]
    blender_colours = {source.blender_bone(b): c for b, c in asf_colours.items() if source.blender_bone(b)}
    windows = [dict(w, bones=[source.blender_bone(b) or b for b in w["bones"]]) for w in shown]
    bone_colours.colour_bones(obj, blender_colours)
    bone_colours.colour_puppets(obj, blender_colours)
    markers.add_markers(context.scene, windows)
    markers.key_curve(obj, action, result.frame_numbers, result.curve, threshold=result.window_threshold)


def clear_action(context, obj, action) -> None:
    """Undo everything :func:`show_result` did for ``action``: result, colours, markers, curve."""
    from . import bone_colours, markers, results

    if action is not None:
        results.clear(action)
        markers.remove_curve(obj, action)
    bone_colours.restore_bones(obj)
    bone_colours.colour_puppets(obj, {})
    markers.remove_markers(context.scene)


class NATURALNESS_OT_score(bpy.types.Operator):
    """Score the active armature's action: verdict, offending bones coloured, flagged frames marked"""

    bl_idname = "naturalness.score"
    bl_label = "Score Active Action"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return armature_with_action_or_say(cls, context)[0] is not None

    def execute(self, context):
        obj, action = _armature_with_action(context)
        s = settings(context)
        progress = _Progress(context, 4)
        try:
            result = score_action(context, obj, action, method_name=s.method, models_folder=models_dir(s),
                                  progress=progress, false_alarms=false_alarm_share(s))
        except Exception as exc:  # noqa: BLE001 - reported, never raised into Blender
            return _fail(self, exc)
        finally:
            progress.end()
        verdict = "natural" if result.natural else "UNNATURAL"
        bones = ", ".join(b["bone"] for b in result.flagged_bones[:4]) or "none"
        self.report({"INFO"} if result.natural else {"WARNING"},
                    f"{action.name}: {verdict} (score {result.score:.2f}, threshold {result.threshold:.2f}); "
                    f"bones: {bones}; {len(result.windows)} flagged range(s)"
                    + "".join(f"; note: {n}" for n in result.notes))
        return {"FINISHED"}


class NATURALNESS_OT_clear(bpy.types.Operator):
    """Remove the score of the active action: bone colours back, markers and the curve gone"""

    bl_idname = "naturalness.clear"
    bl_label = "Clear"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if stored_result(context)[2] is None:
            cls.poll_message_set("The active armature's action has no score")
            return False
        return True

    def execute(self, context):
        obj, action = _armature_with_action(context)
        try:
            clear_action(context, obj, action)
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        return {"FINISHED"}


class NATURALNESS_OT_next_flagged_range(bpy.types.Operator):
    """Move the playhead to the start of the next flagged frame range (wrapping around)"""

    bl_idname = "naturalness.next_flagged_range"
    bl_label = "Next Flagged Range"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        stored = stored_result(context)[2]
        if stored is None or not len(stored.ranges):
            cls.poll_message_set("No flagged frame ranges on the active action")
            return False
        return True

    def execute(self, context):
        from . import markers, results

        _, action = _armature_with_action(context)
        stored = results.get(action)
        try:
            frame = markers.next_range_start(stored.ranges, context.scene.frame_current)
            context.scene.frame_set(frame)
            stored.range_index = next(i for i, r in enumerate(stored.ranges) if r.start == frame)
        except Exception as exc:  # noqa: BLE001
            return _fail(self, exc)
        return {"FINISHED"}


CLASSES = (NaturalnessScoringSettings, NATURALNESS_OT_score, NATURALNESS_OT_clear, NATURALNESS_OT_next_flagged_range)
PROPERTIES = (("Scene", "naturalness_scoring", PointerProperty(type=NaturalnessScoringSettings)),)
