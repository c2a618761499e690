"""Operators of the scoring workflow: score the active action, clear, jump to the next flagged range, train
models on the user's own clips, and the joint-limit tools (hard limits, widget meshes).

Each operator polls for what it needs, is undoable where it changes the scene, and reports errors
(``NaturalnessError`` verbatim, anything else with its type) instead of raising. The work itself lives in
plain functions (``score_action``, ``clear_action``, ``apply_hard_limits``, ``make_limit_widgets``) that
scripts and tests call directly.
"""
from __future__ import annotations

import threading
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
WIDGET_TAG = "naturalness_widget"
LIMIT_NAME = "Naturalness Limit"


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


def load_panel_method(method_name: str, models_folder):
    """The method the panel names: from ``models_folder`` ("": My Models with none chosen, refused; None: the
    shipped models)."""
    from .. import scoring

    if models_folder == "":
        from ..core.errors import NaturalnessError

        raise NaturalnessError("expected a model folder for 'My Models', found none set (choose one, or train)")
    return scoring.load_method(method_name, models_folder or None)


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


def show_result(context, obj, action, result, source, *, models_folder=None) -> None:
    from .. import colours
    from . import bone_colours, markers, results

    asf_colours = colours.result_bone_colours(result)
    blender_colours = {source.blender_bone(b): c for b, c in asf_colours.items() if source.blender_bone(b)}
    windows = [dict(w, bones=[source.blender_bone(b) or b for b in w["bones"]]) for w in result.windows]
    results.store(action, result, source, obj=obj, models_dir=models_folder or "", colours=asf_colours,
                  curve_property=markers.CURVE_PROPERTY)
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


class _Cancelled(Exception):
    pass


class TrainingJob:
    """``training.train`` with a progress state and a cancel flag; plain Python, so a worker thread may run
    it while the operator (main thread) only reads ``state``."""

    def __init__(self, data_dir, methods, out_dir, **options):
        self.data_dir, self.methods, self.out_dir, self.options = data_dir, methods, out_dir, options
        self.cancel = False
        self.error = None
        self.written: dict = {}
        self.state = (0, 1, "")
        self.log = ""

    def _progress(self, done, total, label=""):
        if self.cancel:
            raise _Cancelled()
        self.state = (done, max(total, 1), label)

    def run(self):
        from .. import training

        try:
            self.written = training.train(self.data_dir, self.methods, self.out_dir, progress=self._progress,
                                          log=lambda message: setattr(self, "log", message), **self.options)
        except _Cancelled:
            self.error = "cancelled"
        except Exception as exc:  # noqa: BLE001 - handed to the main thread and reported there
            self.error = exc


class NATURALNESS_OT_train_models(bpy.types.Operator):
    """Train models on a folder of your own natural clips (split by subject), with a progress bar"""

    bl_idname = "naturalness.train_models"
    bl_label = "Train Models"
    bl_options = {"REGISTER", "UNDO"}

    _running = False

    @classmethod
    def poll(cls, context):
        s = settings(context)
        if cls._running:
            cls.poll_message_set("Training is running")
            return False
        if not s.train_data_dir or not s.user_models_dir:
            cls.poll_message_set("Choose a folder of clips and a model folder first")
            return False
        return True

    def _job(self, context) -> TrainingJob:
        from .. import ensemble

        s = settings(context)
        methods = list(ensemble.METHODS) if s.train_all_methods else [s.method]
        NATURALNESS_OT_train_models._running = True
        return TrainingJob(bpy.path.abspath(s.train_data_dir), methods, bpy.path.abspath(s.user_models_dir),
                           jobs=s.train_jobs, profile=s.train_profile)

    def _finish(self, context, job: TrainingJob):
        s = settings(context)
        NATURALNESS_OT_train_models._running = False
        if job.error is not None:
            s.train_status = "Cancelled" if job.error == "cancelled" else f"Failed: {job.error}"
            if job.error == "cancelled":
                self.report({"WARNING"}, "Training cancelled (methods already finished are kept)")
                return {"CANCELLED"}
            return _fail(self, job.error)
        s.train_progress = 100.0
        s.model_source = "USER"
        s.train_status = f"Trained {', '.join(job.written)}"
        self.report({"INFO"}, f"Trained {', '.join(job.written)} into {s.user_models_dir}")
        return {"FINISHED"}

    def execute(self, context):  # blocking: scripts and background mode
        job = self._job(context)
        job.run()
        return self._finish(context, job)

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        self._training = self._job(context)
        settings(context).train_status = "Starting..."
        self._thread = threading.Thread(target=self._training.run, daemon=True)
        self._thread.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.progress_begin(0, 1000)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._training
        if event.type == "ESC":
            job.cancel = True
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        done, total, label = job.state
        s = settings(context)
        s.train_progress = 100.0 * done / total
        if label:
            s.train_status = f"{label} {done}/{total}"
        context.window_manager.progress_update(int(1000 * done / total))
        for area in (context.screen.areas if context.screen else ()):
            area.tag_redraw()
        if self._thread.is_alive():
            return {"RUNNING_MODAL"}
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        return self._finish(context, job)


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


CLASSES = (NaturalnessScoringSettings, NATURALNESS_OT_score, NATURALNESS_OT_clear, NATURALNESS_OT_next_flagged_range,
           NATURALNESS_OT_train_models, NATURALNESS_OT_apply_hard_limits, NATURALNESS_OT_make_limit_widgets)
PROPERTIES = (("Scene", "naturalness_scoring", PointerProperty(type=NaturalnessScoringSettings)),)
