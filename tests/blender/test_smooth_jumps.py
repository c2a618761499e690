"""Smooth Jumps in Blender: a pop keyed into an imported walk is flagged as a jump, bridged in its keys by
the operator (nothing else in the action moves), and the action scored again without it."""
from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Euler

from naturalness_addon.blender import results, smooth_jumps
from tests.blender.test_scoring_workflow import channelbag, fresh, import_clip

POP = (201, 204)  # Blender frames = clip frames (imported at 120 fps from frame 1): one 30 Hz feature row


def _keys(curve) -> np.ndarray:
    co = np.empty(2 * len(curve.keyframe_points))
    curve.keyframe_points.foreach_get("co", co)
    return co.reshape(-1, 2)


def test_a_pop_is_bridged_in_its_keys_and_the_action_scored_again():
    context = fresh()
    obj = import_clip(context, models=None)
    s = context.scene.naturalness_scoring
    s.model_source, s.method = "SHIPPED", "hybrid"
    assert not smooth_jumps.NATURALNESS_OT_smooth_jumps.poll(context)  # not scored: nothing to smooth
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    assert not smooth_jumps.jump_ranges(results.get(obj.animation_data.action))  # the natural walk has none
    assert not smooth_jumps.NATURALNESS_OT_smooth_jumps.poll(context)
    assert obj.pose.bones["lfemur"].rotation_mode != "QUATERNION"  # imported as Euler angles, ASF order
    curves = [c for c in channelbag(obj).fcurves if c.data_path == 'pose.bones["lfemur"].rotation_euler']
    others = [c for c in channelbag(obj).fcurves if c not in curves and c.data_path.startswith("pose.bones")]
    assert len(others) > 50  # every other bone's channels (the naturalness curve is the scorer's own)
    original = {c.array_index: _keys(c) for c in curves}
    untouched = {(c.data_path, c.array_index): _keys(c) for c in others}
    popped = curves[0]
    co = _keys(popped)
    inside = (co[:, 0] >= POP[0]) & (co[:, 0] <= POP[1])
    assert inside.sum() == 4
    co[inside, 1] += math.radians(30.0)
    popped.keyframe_points.foreach_set("co", co.ravel())
    popped.update()

    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    jumps = smooth_jumps.jump_ranges(stored)
    assert [(r.start, r.end, r.bones, r.why) for r in jumps] == [(POP[0], POP[1], "lfemur", "a jump")]
    assert smooth_jumps.NATURALNESS_OT_smooth_jumps.poll(context)

    assert bpy.ops.naturalness.smooth_jumps() == {"FINISHED"}
    # the jump's frames and half a 30 Hz row either side (2 frames at 120 fps) lie on the way from frame 198
    # to frame 207 again, in rotation space (Blender's own slerp), within the capture's noise of its keys
    bridge = (co[:, 0] >= POP[0] - 2) & (co[:, 0] <= POP[1] + 2)
    assert bridge.sum() == 8
    order = obj.pose.bones["lfemur"].rotation_mode
    value = lambda f: Euler([c.evaluate(f) for c in sorted(curves, key=lambda c: c.array_index)], order)  # noqa: E731
    q0, q1 = value(POP[0] - 3).to_quaternion(), value(POP[1] + 3).to_quaternion()
    for f in range(POP[0] - 2, POP[1] + 3):
        want = q0.slerp(q1, (f - (POP[0] - 3)) / (POP[1] - POP[0] + 6))
        assert math.degrees(value(f).to_quaternion().rotation_difference(want).angle) < 1e-3
    for curve in curves:
        now, was = _keys(curve), original[curve.array_index]
        np.testing.assert_array_equal(now[~bridge], was[~bridge])
        assert np.degrees(np.abs(now[bridge, 1] - was[bridge, 1])).max() < 1.5
    for curve in others:  # nothing else in the action moved
        np.testing.assert_array_equal(_keys(curve), untouched[(curve.data_path, curve.array_index)])
    stored = results.get(obj.animation_data.action)  # scored again: the jump is gone
    assert stored.natural and not smooth_jumps.jump_ranges(stored)
    assert not smooth_jumps.NATURALNESS_OT_smooth_jumps.poll(context)
    fresh()
