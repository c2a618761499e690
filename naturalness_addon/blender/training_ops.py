"""Train Models: ``training.train`` on a folder of the user's own natural clips, in a worker thread with a
progress bar and Esc to cancel (blocking in background mode and from scripts)."""
from __future__ import annotations

import threading

import bpy

from .scoring_ops import _fail, settings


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


CLASSES = (NATURALNESS_OT_train_models,)
