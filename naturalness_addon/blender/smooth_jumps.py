"""Smooth Jumps: the flagged jumps of the active action bridged in its keys, then the action scored again.

A range that rests on a jump (``evidence.JUMP``: a pop, a flipped key, a capture glitch) names one bone and a
few frames. The bone's rotation keys inside those frames (and half a 30 Hz row either side:
``key_repair.repair_margin``) are replaced by the way from its rotation just
before to the one just after (``key_repair.bridged``), their handles moved with them; nothing else in the
action changes, and the operator is undoable like any edit. The verdict is then scored again, so the panel
shows whether the jumps were all that was wrong (the CLI's ``score_without_jumps``).
"""
from __future__ import annotations

import bpy
import numpy as np

from ..evidence import JUMP
from ..key_repair import bridged, repair_margin
from .channels import channelbag


def jump_ranges(stored) -> list:
    """The stored result's ranges that rest on a jump."""
    return [r for r in stored.ranges if r.member == JUMP]


def _rotation_curves(bag, bone: str, mode: str):
    path, k = ("rotation_quaternion", 4) if mode == "QUATERNION" else ("rotation_euler", 3)
    curves = [bag.fcurves.find(f'pose.bones["{bone}"].{path}', index=i) for i in range(k)]
    return curves if all(c is not None for c in curves) else None


def smooth(obj, action, ranges, margin: int = 0) -> list[str]:
    """Bridge each range's bone's rotation keys over the range's frames and ``margin`` frames either side
    (``key_repair.repair_margin``); [what was done, one line per range]."""
    bag = channelbag(obj, action)
    done = []
    for r in ranges:
        bone, start, end = r.bones.split(", ")[0], r.start - margin, r.end + margin
        pose_bone = obj.pose.bones.get(bone)
        if bag is None or pose_bone is None:
            done.append(f"{bone} {start}-{end}: no such bone keyed in {action.name}")
            continue
        mode = pose_bone.rotation_mode
        curves = _rotation_curves(bag, bone, mode) if mode != "AXIS_ANGLE" else None
        if curves is None:
            done.append(f"{bone} {start}-{end}: no {mode.lower()} rotation keys to smooth")
            continue
        before = [c.evaluate(start - 1) for c in curves]
        after = [c.evaluate(end + 1) for c in curves]
        moved = 0
        for i, curve in enumerate(curves):
            keys = curve.keyframe_points
            co, left, right = (np.empty(2 * len(keys), dtype=np.float64) for _ in range(3))
            keys.foreach_get("co", co)
            keys.foreach_get("handle_left", left)
            keys.foreach_get("handle_right", right)
            co, left, right = co.reshape(-1, 2), left.reshape(-1, 2), right.reshape(-1, 2)
            inside = (co[:, 0] >= start) & (co[:, 0] <= end)
            if not inside.any():
                continue
            delta = bridged(co[inside, 0], start, end, before, after, mode)[:, i] - co[inside, 1]
            for values in (co, left, right):  # the handles keep their shape about the key
                values[inside, 1] += delta
            keys.foreach_set("co", co.ravel())
            keys.foreach_set("handle_left", left.ravel())
            keys.foreach_set("handle_right", right.ravel())
            curve.update()
            moved = max(moved, int(inside.sum()))
        done.append(f"{bone} {start}-{end}: {moved} key(s) bridged" if moved else
                    f"{bone} {start}-{end}: no keys inside the jump's frames")
    return done


class NATURALNESS_OT_smooth_jumps(bpy.types.Operator):
    """Bridge the flagged jumps (pops, flipped keys, glitches) in the active action's keys, then score again"""

    bl_idname = "naturalness.smooth_jumps"
    bl_label = "Smooth Jumps"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        from .scoring_ops import stored_result

        stored = stored_result(context)[2]
        if stored is None or not jump_ranges(stored):
            cls.poll_message_set("No flagged jumps on the active action (score it first)")
            return False
        return True

    def execute(self, context):
        from ..scoring import load_method
        from .scoring_ops import _fail, score_action, settings, stored_result

        obj, action, stored = stored_result(context)
        try:
            method = stored.method or settings(context).method
            folder = stored.models_dir or None  # "" when scored with the shipped models
            load_method(method, folder)  # a missing model fails here, before any key is changed
            render = context.scene.render
            margin = repair_margin(render.fps / render.fps_base)  # Blender frames are the clip's frames
            done = smooth(obj, action, jump_ranges(stored), margin)
            result = score_action(context, obj, action, method_name=method, models_folder=folder,
                                  false_alarms=stored.false_alarms or None)  # the thresholds it was scored at
        except Exception as exc:  # noqa: BLE001 - reported, never raised into Blender
            return _fail(self, exc)
        verdict = "natural" if result.natural else "UNNATURAL"
        self.report({"INFO"} if result.natural else {"WARNING"},
                    f"{'; '.join(done)}; scored again: {verdict} (score {result.score:.2f}, threshold "
                    f"{result.threshold:.2f})")
        return {"FINISHED"}


CLASSES = (NATURALNESS_OT_smooth_jumps,)
