"""Compare With Original in Blender: an edit that passes alone is shown worse than its original at the
edited bone and frames; an unchanged copy is no worse; the operator refuses without an original."""
import bpy

import naturalness_addon
from naturalness_addon.blender import bone_colours, import_asf_amc, markers, registration, results
from tests.tiny_method import NATURAL, subject_dir


def _fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not registration._done:
        naturalness_addon.register()
    return bpy.context


def _popped_copy(obj, bone="lfemur", frames=(901, 904), radians=0.52):
    """A copy of the active action with a pop of about 30 degrees on one bone, made the active action."""
    original = obj.animation_data.action
    edited = original.copy()
    edited.name = "edited"
    slot = obj.animation_data.action_slot
    obj.animation_data.action = edited
    obj.animation_data.action_slot = edited.slots[0]
    bag = edited.layers[0].strips[0].channelbag(obj.animation_data.action_slot)
    for curve in bag.fcurves:
        if curve.data_path == f'pose.bones["{bone}"].rotation_euler' and curve.array_index == 0:
            for key in curve.keyframe_points:
                if frames[0] <= key.co[0] <= frames[1]:
                    key.co[1] += radians
                    key.handle_left[1] += radians
                    key.handle_right[1] += radians
            curve.update()
    assert slot is not None
    return original, edited


def test_an_edit_is_shown_worse_than_its_original_at_the_edited_bone_and_frames():
    context = _fresh()
    subject = subject_dir()
    obj = import_asf_amc.load(context, asf_path=subject / f"{NATURAL.split('_')[0]}.asf",
                              amc_paths=[subject / f"{NATURAL}.amc.xz"], frame_rate_mode="SET_SCENE_FPS").armature
    s = context.scene.naturalness_scoring
    s.model_source, s.method = "SHIPPED", "hybrid"
    assert not bpy.ops.naturalness.compare.poll()  # no original chosen yet
    original, edited = _popped_copy(obj)
    s.original_action = original
    assert bpy.ops.naturalness.compare() == {"FINISHED"}
    stored = results.get(edited)
    assert stored.natural  # alone, the popped walk passes
    assert stored.against == original.name and stored.against_worse and "lfemur" in stored.against_text
    assert set(bone_colours.coloured_bones(obj)) == {"lfemur"}
    spans = markers.flagged_frames(context.scene)
    assert spans and all(901 <= a <= b <= 904 for a, b in spans)  # the frames the edit changed
    # the lists show what the colours and markers show: the comparison's bones and ranges
    assert [b.name for b in stored.bones] == ["lfemur"] and stored.bones[0].score < -1.27
    assert [(r.start, r.end) for r in stored.ranges] == spans
    assert all(r.why == f"worse than {original.name}" and "lfemur" in r.bones for r in stored.ranges)
    from naturalness_addon.blender import panel_scoring
    from tests.blender.test_scoring_workflow import _draw

    labels = [c[2].get("text", "") for cls in (panel_scoring.NATURALNESS_PT_scoring, panel_scoring.NATURALNESS_PT_frames)
              for c in _draw(cls, context) if c[0] == "label"]
    assert f"Where it is worse than {original.name}" in labels and "Worth a look: the clip as a whole passes" not in labels
    assert any("bones, frames and markers: the comparison" in t or t.startswith("worse than") for t in labels)
    s.original_action = edited
    assert not bpy.ops.naturalness.compare.poll()  # the same action is no original
    obj.animation_data.action = original  # the original against a copy of itself: no worse
    obj.animation_data.action_slot = original.slots[0]
    same = original.copy()
    s.original_action = same
    assert bpy.ops.naturalness.compare() == {"FINISHED"}
    stored = results.get(original)
    assert not stored.against_worse and stored.against_text.startswith(f"no worse than {same.name}")
    assert bone_colours.coloured_bones(obj) == {} and markers.flagged_frames(context.scene) == []
    assert bpy.ops.naturalness.score() == {"FINISHED"}  # scoring alone again forgets the comparison
    assert results.get(original).against == ""
    _fresh()


def test_a_comparison_of_clips_that_do_not_line_up_says_so_in_the_panel():
    context = _fresh()
    subject = subject_dir()
    obj = import_asf_amc.load(context, asf_path=subject / "02.asf",
                              amc_paths=[subject / f"{NATURAL}.amc.xz", subject / "02_01.amc.xz"],
                              frame_rate_mode="SET_SCENE_FPS").armature
    s = context.scene.naturalness_scoring
    s.model_source, s.method = "SHIPPED", "hybrid"
    walk = obj.animation_data.action
    other = next(a for a in bpy.data.actions if a != walk)
    assert len(walk.frame_range) == 2 and walk.frame_range[1] != other.frame_range[1]  # takes of other lengths
    s.original_action = other
    assert bpy.ops.naturalness.compare() == {"FINISHED"}
    assert "(note: the edit's windows are not the original's frames" in results.get(walk).against_text
    _fresh()


def test_the_original_may_be_the_action_of_another_armature_imported_from_the_same_skeleton():
    context = _fresh()
    subject = subject_dir()
    load = dict(asf_path=subject / "02.asf", amc_paths=[subject / f"{NATURAL}.amc.xz"], frame_rate_mode="SET_SCENE_FPS")
    take = import_asf_amc.load(context, **load).armature  # the original take, as its own armature
    edit = import_asf_amc.load(context, **load).armature
    assert take != edit and take.animation_data.action != edit.animation_data.action
    for o in context.view_layer.objects:
        o.select_set(o == edit)
    context.view_layer.objects.active = edit
    _, edited = _popped_copy(edit)
    s = context.scene.naturalness_scoring
    s.model_source, s.method, s.original_action = "SHIPPED", "hybrid", take.animation_data.action
    assert bpy.ops.naturalness.compare() == {"FINISHED"}
    stored = results.get(edited)
    assert stored.against_worse and [b.name for b in stored.bones] == ["lfemur"]
    assert all(901 <= r.start <= r.end <= 904 for r in stored.ranges)
    _fresh()
