"""Compare With Original: the active action judged by what it changed against the action it was edited from
(``naturalness_addon.compare``). The active action is scored as Score Active Action scores it (its verdict,
score and curve), then its original on the same armature; the bones (coloured and listed), the frame ranges
and the timeline markers then show what the edit made less natural, and the result says how much ("worse
than walk_take1: lfemur.dynamics 4.8 lower")."""
from __future__ import annotations

import bpy


def compare_action(context, obj, action, original, *, method_name: str = "hybrid", models_folder=None,
                   false_alarms: float | None = None):
    """Score ``action`` of armature ``obj`` and compare it with ``original`` (another action of ``obj``);
    store the comparison on ``action`` and show it. Returns the ``compare.Comparison``."""
    from .. import compare, scoring
    from ..core.errors import NaturalnessError
    from .action_source import action_source
    from .scoring_ops import load_panel_method, show_result

    if original is None or original == action:
        raise NaturalnessError(f"expected an original action other than {action.name!r} to compare with, found "
                               f"{'none' if original is None else 'the same action'}")
    before_source = action_source(obj, original)  # refused here, before anything is shown, if it cannot be read
    source = action_source(obj, action)
    method = load_panel_method(method_name, models_folder)
    edited = scoring.score_motion(method, source.skeleton, source.motion, clip=action.name, false_alarms=false_alarms)
    # the original is scored once: whole, or only the stretch a trimmed edit holds
    comparison = compare.judge(edited, source.skeleton, source.motion, None, before_source.motion,
                               lambda motion: scoring.score_motion(method, before_source.skeleton, motion,
                                                                   clip=original.name, false_alarms=false_alarms))
    show_result(context, obj, action, edited, source, models_folder=models_folder, comparison=comparison)
    return comparison


class NATURALNESS_OT_compare(bpy.types.Operator):
    """Judge the active action by what it changed against its original: the bones and frames the edit made less natural"""

    bl_idname = "naturalness.compare"
    bl_label = "Compare With Original"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        from .scoring_ops import armature_with_action_or_say, settings

        obj, action = armature_with_action_or_say(cls, context)
        if obj is None:
            return False
        original = settings(context).original_action
        if original is None or original == action:
            cls.poll_message_set("Choose the action this one was edited from (Original)")
            return False
        return True

    def execute(self, context):
        from .scoring_ops import _armature_with_action, _fail, false_alarm_share, models_dir, settings

        obj, action = _armature_with_action(context)
        s = settings(context)
        try:
            comparison = compare_action(context, obj, action, s.original_action, method_name=s.method,
                                        models_folder=models_dir(s), false_alarms=false_alarm_share(s))
        except Exception as exc:  # noqa: BLE001 - reported, never raised into Blender
            return _fail(self, exc)
        self.report({"WARNING"} if comparison.worse else {"INFO"}, f"{action.name}: {comparison.text()}")
        return {"FINISHED"}


CLASSES = (NATURALNESS_OT_compare,)
