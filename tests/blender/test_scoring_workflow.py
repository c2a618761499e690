"""The scoring workflow in Blender: import a real clip, corrupt one limb in Blender, score, and check the
colours, markers, curve, renders, operators, foreign CMU-named armatures, saving and reopening."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

import naturalness_addon
from naturalness_addon.blender import (action_source, bone_colours, import_asf_amc, markers, registration, render,
                                       results, scoring_ops)
from tests.tiny_method import LEFT_ARM, NATURAL, save_tiny_method, subject_dir

CORRUPT = (900, 1140)  # Blender frames = clip frames (imported at 120 fps from frame 1)


def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not registration._done:
        naturalness_addon.register()
    return bpy.context


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    save_tiny_method(folder)
    return folder


def import_clip(context, models):
    subject = subject_dir()
    obj = import_asf_amc.load(context, asf_path=subject / f"{NATURAL.split('_')[0]}.asf",
                              amc_paths=[subject / f"{NATURAL}.amc.xz"], frame_rate_mode="SET_SCENE_FPS").armature
    s = context.scene.naturalness_scoring
    s.model_source, s.user_models_dir, s.method = "USER", str(models or ""), "ens-hmm"
    return obj


def channelbag(obj):
    return obj.animation_data.action.layers[0].strips[0].channelbag(obj.animation_data.action_slot)


def corrupt_in_blender(obj, bones=LEFT_ARM, frames=CORRUPT, degrees=35.0, seed=3):
    """Noise on the keyed rotation values of ``bones`` over ``frames``: what a bad edit looks like."""
    rng = np.random.default_rng(seed)
    for curve in channelbag(obj).fcurves:
        if "rotation" not in curve.data_path or not any(f'"{b}"' in curve.data_path for b in bones):
            continue
        keys = curve.keyframe_points
        co = np.empty(2 * len(keys), dtype=np.float32)
        keys.foreach_get("co", co)
        co = co.reshape(-1, 2)
        inside = (co[:, 0] >= frames[0]) & (co[:, 0] <= frames[1])
        scale = math.radians(degrees) if "euler" in curve.data_path else 0.3
        co[inside, 1] += rng.normal(0.0, scale, int(inside.sum()))
        keys.foreach_set("co", co.ravel())
        curve.update()


@pytest.fixture
def scored(models):
    """An imported clip, scored natural, then corrupted on the left arm in Blender and scored again."""
    context = fresh()
    obj = import_clip(context, models)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    first = results.get(obj.animation_data.action)
    assert first.natural and len(first.bones) == 0 and len(first.ranges) == 0
    assert bone_colours.coloured_bones(obj) == {} and not markers.flagged_frames(context.scene)
    corrupt_in_blender(obj)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    yield context, obj
    fresh()


def test_the_corrupted_limb_is_coloured_and_the_rest_is_not(scored):
    context, obj = scored
    stored = results.get(obj.animation_data.action)
    assert not stored.natural and stored.score < stored.threshold and stored.method == "ens-hmm"
    assert stored.range_index == -1  # no range chosen: scoring leaves the playhead where it was
    flagged = [b.name for b in stored.bones]
    assert flagged and set(flagged) <= set(LEFT_ARM)
    coloured = bone_colours.coloured_bones(obj)
    assert set(coloured) == set(flagged)
    for name, rgb in coloured.items():
        assert rgb[0] > 0.5 and rgb[2] < 0.1  # red to yellow: red high, no blue
    untouched = [pb for pb in obj.pose.bones if pb.name not in LEFT_ARM]
    assert all(pb.color.palette == "DEFAULT" for pb in untouched)
    # worst (lowest score) is the yellowest: more green than the others
    worst = min(stored.bones, key=lambda b: b.score)
    assert all(worst.colour[1] >= b.colour[1] for b in stored.bones)


def test_markers_and_curve_land_on_the_corrupted_frames(scored):
    context, obj = scored
    ranges = markers.flagged_frames(context.scene)
    assert ranges and all(a <= CORRUPT[1] and b >= CORRUPT[0] for a, b in ranges)  # every range meets the damage
    assert any(a <= CORRUPT[0] + 60 and b >= CORRUPT[1] - 60 for a, b in ranges)  # and one covers it
    assert all(b - a < 900 for a, b in ranges)  # localised: not the whole 1854-frame clip
    stored = results.get(obj.animation_data.action)
    assert [(r.start, r.end) for r in stored.ranges] == ranges
    # each range says what gives it away: ens-hmm's members judge poses (evidence.what_fails)
    assert all(r.why.endswith(" pose") for r in stored.ranges), [r.why for r in stored.ranges]
    starts = sorted((m.frame, m.name) for m in context.scene.timeline_markers if m.name.startswith(markers.START))
    assert [name for _, name in starts] == [f"{markers.START}{r.start}-{r.end} {r.why}: {r.bones.replace(', ', ',')}"[:63]
                                            for r in sorted(stored.ranges, key=lambda r: r.start)]
    inside, outside = markers.curve_values(obj, obj.animation_data.action, [1020, 200])
    assert inside < stored.window_threshold < outside
    # the curve is an F-curve of the action the Graph Editor shows
    assert channelbag(obj).fcurves.find(markers.CURVE_PATH) is not None
    # next flagged range jumps the playhead, wrapping around
    context.scene.frame_set(1)
    assert bpy.ops.naturalness.next_flagged_range() == {"FINISHED"}
    assert context.scene.frame_current == ranges[0][0]
    context.scene.frame_set(1800)
    assert bpy.ops.naturalness.next_flagged_range() == {"FINISHED"}
    assert context.scene.frame_current == ranges[0][0]


def test_clicking_a_listed_bone_selects_it(scored):
    _, obj = scored
    stored = results.get(obj.animation_data.action)
    stored.bone_index = 0
    name = stored.bones[0].name
    assert obj.data.bones.active.name == name
    assert [pb.name for pb in obj.pose.bones if pb.select] == [name]


def test_clear_restores_colours_and_removes_markers_and_curve(scored):
    context, obj = scored
    obj.pose.bones["head"].color.palette = "THEME04"  # the animator's own colour stays untouched
    assert bpy.ops.naturalness.clear() == {"FINISHED"}
    assert all(pb.color.palette == "DEFAULT" for pb in obj.pose.bones if pb.name != "head")
    assert obj.pose.bones["head"].color.palette == "THEME04"
    assert not markers.flagged_frames(context.scene) and not len(context.scene.timeline_markers)
    assert channelbag(obj).fcurves.find(markers.CURVE_PATH) is None
    assert results.get(obj.animation_data.action) is None
    assert not bpy.ops.naturalness.clear.poll() and not bpy.ops.naturalness.next_flagged_range.poll()


def test_editing_back_and_scoring_again_updates_everything(scored):
    context, obj = scored
    obj.pose.bones["lradius"].color.palette = "DEFAULT"
    # undo the damage by reimporting the clean values into the same action's curves
    clean = import_asf_amc.load(context, asf_path=subject_dir() / "02.asf",
                                amc_paths=[subject_dir() / f"{NATURAL}.amc.xz"], frame_rate_mode="SET_SCENE_FPS").armature
    source = {c.data_path + str(c.array_index): c for c in channelbag(clean).fcurves}
    for curve in channelbag(obj).fcurves:
        twin = source.get(curve.data_path + str(curve.array_index))
        if twin is not None:
            co = np.empty(2 * len(twin.keyframe_points), dtype=np.float32)
            twin.keyframe_points.foreach_get("co", co)
            curve.keyframe_points.foreach_set("co", co)
            curve.update()
    bpy.data.objects.remove(clean)
    context.view_layer.objects.active = obj
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    assert stored.natural and len(stored.bones) == 0
    assert bone_colours.coloured_bones(obj) == {} and not markers.flagged_frames(context.scene)


def test_results_survive_saving_and_reopening(scored, tmp_path):
    context, obj = scored
    before = results.get(obj.animation_data.action)
    want = ([(b.name, round(b.score, 4)) for b in before.bones], [(r.start, r.end) for r in before.ranges],
            round(before.score, 4), before.natural)
    path, name = tmp_path / "scored.blend", obj.name
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    naturalness_addon.register()  # factory settings drop the add-on; the file's data does not need it
    bpy.ops.wm.open_mainfile(filepath=str(path))
    obj = bpy.data.objects[name]
    after = results.get(obj.animation_data.action)
    assert after is not None
    assert ([(b.name, round(b.score, 4)) for b in after.bones], [(r.start, r.end) for r in after.ranges],
            round(after.score, 4), after.natural) == want
    assert set(bone_colours.coloured_bones(obj)) == {b for b, _ in want[0]}
    assert markers.flagged_frames(bpy.context.scene) == want[1]


def _flag_pixels(px):
    """Red-to-yellow pixels: red the largest channel, blue the smallest, clearly saturated (the default AgX
    view transform desaturates, so no absolute thresholds); the neutral puppet and the sky are grey."""
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return (r >= g) & (g >= b - 0.02) & (r - b > 0.2)


def _pixels(path):
    image = bpy.data.images.load(str(path))
    try:
        w, h = image.size
        return np.array(image.pixels[:]).reshape(h, w, 4)[::-1]
    finally:
        bpy.data.images.remove(image)


@pytest.mark.parametrize("engine", ["workbench", "eevee"])
def test_renders_show_the_flagged_limb_in_its_colours(scored, tmp_path, engine):
    context, obj = scored
    scene = context.scene
    puppet = render.build_puppet(obj, segments=8, rings=2)
    stored = results.get(obj.animation_data.action)
    bone_colours.colour_puppets(obj, {b.name: tuple(b.colour) for b in stored.bones})
    scene.frame_set(1000)
    camera = render.setup_stage(scene, [puppet])
    size = 96 if engine == "eevee" else 160
    out = render.render_still(scene, tmp_path / f"{engine}.png", engine=engine, resolution=(size, size), samples=1)
    px = _pixels(out)
    flag = _flag_pixels(px)
    assert flag.sum() > 4
    rows, cols = np.nonzero(flag)
    elbow = obj.matrix_world @ obj.pose.bones["lradius"].head
    u, v, _ = world_to_camera_view(scene, camera, elbow)
    assert abs(cols.mean() - u * size) < 0.25 * size and abs(rows.mean() - (1 - v) * size) < 0.25 * size
    # back to neutral: the flag colours are gone from the picture
    bone_colours.colour_puppets(obj, {})
    out = render.render_still(scene, tmp_path / f"{engine}_clear.png", engine=engine, resolution=(size, size),
                              samples=1)
    assert _flag_pixels(_pixels(out)).sum() == 0


# ---------------------------------------------------------------------------------------- operators
def reported_error(operator) -> str:
    """Run ``operator``; the message of the ERROR it reported (bpy.ops turns an ERROR report into a
    RuntimeError for Python callers: the operator itself returned CANCELLED, it did not raise)."""
    with pytest.raises(RuntimeError) as info:
        operator()
    message = str(info.value)
    assert message.startswith("Error: ") and "Traceback" not in message
    return message


def test_operators_poll_and_report_errors_instead_of_raising(models, tmp_path):
    context = fresh()
    assert not bpy.ops.naturalness.score.poll()  # nothing selected
    obj = import_clip(context, models)
    assert bpy.ops.naturalness.score.poll() and not bpy.ops.naturalness.clear.poll()
    s = context.scene.naturalness_scoring
    s.user_models_dir = str(tmp_path / "no_models_here")
    assert "expected a trained model file" in reported_error(bpy.ops.naturalness.score)
    assert results.get(obj.animation_data.action) is None and not len(context.scene.timeline_markers)
    s.user_models_dir = ""
    assert "expected a model folder" in reported_error(bpy.ops.naturalness.score)
    s.model_source = "SHIPPED"
    s.method, s.user_models_dir = "ens-hmm", str(models)
    with pytest.raises(Exception, match="expected a trained model file|model"):
        scoring_ops.score_action(context, obj, models_folder=str(tmp_path / "none"))
    obj.animation_data.action = None
    assert not bpy.ops.naturalness.score.poll()
    fresh()


def _foreign_copy(context, obj, roll_degrees=30.0, rename=True):
    """A CMU-BVH-named copy of ``obj`` with other bone rolls and the same motion, keyed as quaternions."""
    from naturalness_addon.core.rotations import matrix_to_quat

    bvh = {asf: name for name, asf in _BVH_SPELLING.items()}
    data = bpy.data.armatures.new("BVH")
    copy = bpy.data.objects.new("BVH", data)
    context.scene.collection.objects.link(copy)
    context.view_layer.objects.active = copy
    bpy.ops.object.mode_set(mode="EDIT")
    for bone in obj.data.bones:
        edit = data.edit_bones.new(bvh[bone.name] if rename else bone.name)
        edit.head, edit.tail = bone.head_local, bone.tail_local
        edit.roll = math.radians(roll_degrees)
    for bone in obj.data.bones:
        if bone.parent is not None:
            key = (lambda n: bvh[n] if rename else n)
            data.edit_bones[key(bone.name)].parent = data.edit_bones[key(bone.parent.name)]
    bpy.ops.object.mode_set(mode="OBJECT")
    # same motion: keep each bone's rotation relative to rest in armature space, B P B^-1
    frames = np.arange(1, 1855)
    action = bpy.data.actions.new("bvh_take")
    slot = action.slots.new(id_type="OBJECT", name=copy.name)
    from bpy_extras import anim_utils

    bag = anim_utils.action_ensure_channelbag_for_slot(action, slot)
    copy.animation_data_create().action = action
    copy.animation_data.action_slot = slot
    originals = {}
    for pb in obj.pose.bones:
        originals[pb.name] = []
    for f in frames:
        context.scene.frame_set(int(f))
        for pb in obj.pose.bones:
            originals[pb.name].append(np.array(pb.matrix_basis, dtype=np.float64))
    for pb in obj.pose.bones:
        b_old = np.array(obj.data.bones[pb.name].matrix_local)[:3, :3]
        target = copy.pose.bones[bvh[pb.name] if rename else pb.name]
        b_new = np.array(copy.data.bones[target.name].matrix_local)[:3, :3]
        basis = np.stack(originals[pb.name])
        rot = np.einsum("ij,fjk,kl->fil", b_new.T @ b_old, basis[:, :3, :3], b_old.T @ b_new)
        q = matrix_to_quat(rot)
        target.rotation_mode = "QUATERNION"
        path = f'pose.bones["{target.name}"]'
        channels = [("rotation_quaternion", i, q[:, i]) for i in range(4)]
        if pb.parent is None:
            loc = basis[:, :3, 3] @ (b_new.T @ b_old).T
            channels += [("location", i, loc[:, i]) for i in range(3)]
        for prop, i, values in channels:
            curve = bag.fcurves.new(f"{path}.{prop}", index=i)
            curve.keyframe_points.add(len(frames))
            curve.keyframe_points.foreach_set("co", np.column_stack([frames, values]).astype(np.float32).ravel())
            curve.update()
    return copy


def test_cmu_named_armatures_from_other_importers_are_mapped(scored):
    context, obj = scored
    want = results.get(obj.animation_data.action)
    copy = _foreign_copy(context, obj)
    context.scene.frame_set(1)
    source = action_source.action_source(copy)
    assert source.kind == "mapped" and source.bones["lhumerus"] == "LeftArm"
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    got = results.get(copy.animation_data.action)
    assert got.natural == want.natural and got.score == pytest.approx(want.score, rel=0.05, abs=0.05)
    assert {b.name for b in got.bones} == {{"lhumerus": "LeftArm", "lradius": "LeftForeArm",
                                             "lwrist": "LeftHand"}[b.name] for b in want.bones}
    assert set(bone_colours.coloured_bones(copy)) == {b.name for b in got.bones}


def test_other_armatures_are_refused_with_a_clear_message(scored):
    context, obj = scored
    copy = _foreign_copy(context, obj)
    copy.data.bones["LeftForeArm"].name = "Forearm.L"
    with pytest.raises(action_source.SourceError, match="names no bone for the CMU joints lradius"):
        action_source.action_source(copy)
    copy.data.bones["Forearm.L"].name = "LeftForeArm"
    context.view_layer.objects.active = copy
    bpy.ops.object.mode_set(mode="EDIT")
    arm = copy.data.edit_bones["LeftArm"]
    arm.tail = arm.head + Vector((0, 0, -(arm.tail - arm.head).length))  # the arm hangs down: not CMU's rest pose
    bpy.ops.object.mode_set(mode="OBJECT")
    with pytest.raises(action_source.SourceError, match="expected every bone at rest within 60 degrees of CMU's "
                                                        "rest pose.*LeftArm.* 90 degrees away"):
        action_source.action_source(copy)
    assert "within 60 degrees of CMU's rest pose" in reported_error(bpy.ops.naturalness.score)


def test_train_models_from_the_panel_on_own_clips(tmp_path):
    import shutil

    from tests.conftest import CMU

    context = fresh()
    clips = tmp_path / "mine"
    for subject, trial in (("02", "02_04"), ("05", "05_01"), ("08", "08_04")):  # 3 subjects, each >= 2.5 s
        (clips / subject).mkdir(parents=True)
        shutil.copy(CMU / "subjects" / subject / f"{subject}.asf", clips / subject)
        shutil.copy(CMU / "subjects" / subject / f"{trial}.amc.xz", clips / subject)
    s = context.scene.naturalness_scoring
    assert not bpy.ops.naturalness.train_models.poll()
    s.train_data_dir, s.user_models_dir = str(clips), str(tmp_path / "models")
    s.method, s.train_profile, s.train_jobs = "naive_bayes", "quick", 1
    assert bpy.ops.naturalness.train_models() == {"FINISHED"}
    assert (tmp_path / "models" / "naive_bayes.npz").is_file()
    assert s.model_source == "USER" and s.train_progress == 100.0 and "naive_bayes" in s.train_status
    s.train_data_dir = str(tmp_path / "empty")
    (tmp_path / "empty").mkdir()
    assert "expected" in reported_error(bpy.ops.naturalness.train_models)
    assert s.train_status.startswith("Failed: expected")
    fresh()


@pytest.mark.parametrize("method", ["ens-hmm", "hybrid", "hybrid120"])
def test_shipped_models_flag_the_corrupted_limb_of_a_held_out_subject(method):
    """The shipped ens-hmm, hybrid (the default) and hybrid120 (the clip is imported at 120 fps; subject 02 is
    one of their test subjects, never trained on) through the operator."""
    context = fresh()
    obj = import_clip(context, models=None)
    context.scene.naturalness_scoring.model_source = "SHIPPED"
    context.scene.naturalness_scoring.method = method
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    clean = results.get(obj.animation_data.action)
    assert clean.natural and clean.method == method and clean.models_dir == ""
    # a natural clip may still have a flagged window (its bones are listed); never the untouched left arm
    assert not {b.name for b in clean.bones} & set(LEFT_ARM)
    corrupt_in_blender(obj)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    assert not stored.natural
    flagged = {b.name for b in stored.bones}
    assert flagged and flagged <= set(LEFT_ARM)
    assert set(bone_colours.coloured_bones(obj)) == flagged
    assert all(pb.color.palette == "DEFAULT" for pb in obj.pose.bones if pb.name not in LEFT_ARM)
    arm_ranges = [(r.start, r.end) for r in stored.ranges if set(r.bones.split(", ")) & set(LEFT_ARM)]
    assert arm_ranges and all(a <= CORRUPT[1] and b >= CORRUPT[0] for a, b in arm_ranges)
    assert set(arm_ranges) <= set(markers.flagged_frames(context.scene))
    fresh()


def test_a_clip_in_a_24_fps_scene_is_scored_at_its_rate():
    """Blender's default scene rate, 24 fps (the clip imported every 5th frame): the action is interpolated
    to 30 Hz for the models, the natural clip passes and the corrupted left arm is flagged on its frames."""
    context = fresh()
    assert context.scene.render.fps == 24 and context.scene.render.fps_base == 1.0
    subject = subject_dir()
    obj = import_asf_amc.load(context, asf_path=subject / f"{NATURAL.split('_')[0]}.asf",
                              amc_paths=[subject / f"{NATURAL}.amc.xz"], frame_rate_mode="SUBSAMPLE").armature
    context.scene.naturalness_scoring.model_source = "SHIPPED"
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    assert results.get(obj.animation_data.action).natural
    corrupt = (CORRUPT[0] // 5, CORRUPT[1] // 5)  # the same clip frames in the 24 fps scene
    corrupt_in_blender(obj, frames=corrupt)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    assert not stored.natural and {b.name for b in stored.bones} <= set(LEFT_ARM)
    arm_ranges = [(r.start, r.end) for r in stored.ranges if set(r.bones.split(", ")) & set(LEFT_ARM)]
    assert arm_ranges and all(a <= corrupt[1] and b >= corrupt[0] for a, b in arm_ranges)
    fresh()


class _Layout:
    """Stands in for ``UILayout`` in headless draw calls: every ``prop`` must name a real property and every
    ``operator`` a registered operator; everything else returns another stub."""

    def __init__(self, calls):
        self._calls = calls

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self._calls.append((name, args, kwargs))
            if name == "prop":
                data, prop = args[0], args[1]
                assert prop in data.bl_rna.properties, f"no property {prop!r} on {data!r}"
            elif name == "operator":
                module, op = args[0].split(".")
                assert hasattr(getattr(bpy.ops, module), op) and getattr(getattr(bpy.ops, module), op).idname()
            elif name == "template_list":
                _, _, data, prop, active, index = args[:6]
                assert prop in data.bl_rna.properties and index in active.bl_rna.properties
            return _Layout(self._calls)
        return call


def _draw(panel_cls, context):
    calls = []
    fake = type("Fake", (), {"layout": _Layout(calls)})()
    if getattr(panel_cls, "poll", None) is None or panel_cls.poll(context):
        panel_cls.draw(fake, context)
    return calls


def test_panels_draw_with_real_properties_and_operators(scored):
    from naturalness_addon.blender import panel_scoring

    context, obj = scored
    context.scene.naturalness_scoring.limits_file = ""
    labels = []
    for cls in panel_scoring.CLASSES:
        if issubclass(cls, bpy.types.Panel):
            labels += [c[2].get("text", "") for c in _draw(cls, context) if c[0] == "label"]
    assert "Unnatural" in labels and any(t.startswith("Score ") for t in labels)
    assert any(t.startswith(("lradius", "lwrist", "lhumerus", "Select a joint")) for t in labels)
    stored = results.get(obj.animation_data.action)
    rows = []
    panel_scoring.NATURALNESS_UL_bones.draw_item(None, context, _Layout(rows), stored, stored.bones[0], 0, stored,
                                                 "bone_index")
    assert any(c[0] == "label" and c[2].get("text") == stored.bones[0].name for c in rows)
    rows = []  # a flagged range's row says what gives it away; the chosen range's bones are listed below
    panel_scoring.NATURALNESS_UL_ranges.draw_item(None, context, _Layout(rows), stored, stored.ranges[0], 0, stored,
                                                  "range_index")
    assert any(c[0] == "label" and c[2].get("text") == stored.ranges[0].why for c in rows)
    frames_panel = lambda: [c[2].get("text", "") for c in _draw(panel_scoring.NATURALNESS_PT_frames, context)  # noqa: E731
                            if c[0] == "label"]
    stored.range_index = -1  # none chosen: no bones listed, the playhead stays
    context.scene.frame_set(1)
    assert context.scene.frame_current == 1 and not any(t.startswith("Bones: ") for t in frames_panel())
    stored.range_index = len(stored.ranges) - 1  # a click on the last row: the playhead goes there
    assert context.scene.frame_current == stored.ranges[-1].start
    assert f"Bones: {stored.ranges[-1].bones}" in frames_panel()
    assert "Worth a look: the clip as a whole passes" not in labels  # the clip fails
    stored.natural = True  # a clip that passes with a range below the window threshold says so
    try:
        frames = [c[2].get("text", "") for c in _draw(panel_scoring.NATURALNESS_PT_frames, context) if c[0] == "label"]
    finally:
        stored.natural = False
    assert "Worth a look: the clip as a whole passes" in frames


def test_a_cmu_bvh_through_blenders_own_bvh_importer_scores_like_the_asf(models, tmp_path):
    """Blender's BVH exporter writes the imported clip (joints renamed as in the CMU BVH conversions, in
    tmp only); Blender's BVH importer reads it back as a foreign armature, which is mapped and scored."""
    import re

    import addon_utils

    context = fresh()
    addon_utils.enable("io_anim_bvh", default_set=False)
    obj = import_clip(context, models)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    want = results.get(obj.animation_data.action).score
    context.scene.frame_end = 1854
    plain = tmp_path / "plain.bvh"
    bpy.ops.export_anim.bvh(filepath=str(plain), frame_start=1, frame_end=1854, root_transform_only=True)
    bvh_name = {asf: bvh for bvh, asf in _BVH_SPELLING.items()}
    assert all(action_source.BVH_NAMES[bvh.lower()] == asf for bvh, asf in _BVH_SPELLING.items())
    text = re.sub(r"^(\s*(?:ROOT|JOINT) )(\w+)", lambda m: m.group(1) + bvh_name[m.group(2)], plain.read_text(),
                  flags=re.M)
    renamed = tmp_path / "cmu_style.bvh"
    renamed.write_text(text)
    bpy.ops.import_anim.bvh(filepath=str(renamed), update_scene_fps=False, update_scene_duration=False)
    foreign = context.active_object
    assert foreign is not obj and "naturalness_asf" not in foreign.data and "LeftUpLeg" in foreign.data.bones
    source = action_source.action_source(foreign)
    assert source.kind == "mapped" and source.bones["lfemur"] == "LeftUpLeg"
    ours = action_source.action_source(obj)
    from naturalness_addon.core.cmu import JOINTS
    from naturalness_addon.core.kinematics import joint_quaternions

    q_ours = joint_quaternions(ours.skeleton, ours.motion, JOINTS)
    q_bvh = joint_quaternions(source.skeleton, source.motion, JOINTS)
    angle = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q_ours * q_bvh, axis=-1)), 0.0, 1.0)))
    assert angle.max() < 1.0  # every joint's dof rotation within a degree, every frame
    # and it stands on the same floor: the foot-contact checks (and their off-the-floor rule) read heights
    from naturalness_addon.features.quaternion_features import ground_contact_rows

    (rows_ours, floor_ours), (rows_bvh, floor_bvh) = (ground_contact_rows(s.skeleton, s.motion) for s in (ours, source))
    assert floor_ours and floor_bvh
    assert np.abs(rows_ours[:, [0, 2]] - rows_bvh[:, [0, 2]]).max() < 0.02  # toe heights within 2 cm
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    assert results.get(foreign.animation_data.action).score == pytest.approx(want, abs=0.05)
    fresh()


_BVH_SPELLING = {"Hips": "root", "LHipJoint": "lhipjoint", "LeftUpLeg": "lfemur", "LeftLeg": "ltibia",
                 "LeftFoot": "lfoot", "LeftToeBase": "ltoes", "RHipJoint": "rhipjoint", "RightUpLeg": "rfemur",
                 "RightLeg": "rtibia", "RightFoot": "rfoot", "RightToeBase": "rtoes", "LowerBack": "lowerback",
                 "Spine": "upperback", "Spine1": "thorax", "Neck": "lowerneck", "Neck1": "upperneck", "Head": "head",
                 "LeftShoulder": "lclavicle", "LeftArm": "lhumerus", "LeftForeArm": "lradius", "LeftHand": "lwrist",
                 "LeftFingerBase": "lhand", "LeftHandIndex1": "lfingers", "LThumb": "lthumb",
                 "RightShoulder": "rclavicle", "RightArm": "rhumerus", "RightForeArm": "rradius",
                 "RightHand": "rwrist", "RightFingerBase": "rhand", "RightHandIndex1": "rfingers", "RThumb": "rthumb"}


def test_a_clip_off_the_floor_says_its_feet_were_not_judged(tmp_path):
    """6 s of hanging on ropes (49_21, a test subject; cut into tmp only), scored with the shipped dynamics."""
    from naturalness_addon.core.amc import write_amc
    from tests.conftest import CMU, load_trial

    _, motion = load_trial("49_21")
    hanging = tmp_path / "49_21_hanging.amc"
    write_amc(hanging, motion.take(np.arange(780, 1500)))
    context = fresh()
    obj = import_asf_amc.load(context, asf_path=CMU / "subjects" / "49" / "49.asf", amc_paths=[hanging],
                              frame_rate_mode="SET_SCENE_FPS").armature
    s = context.scene.naturalness_scoring
    s.model_source, s.method = "SHIPPED", "dynamics"
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    assert any(n.startswith("foot contacts not judged") for n in results.notes(stored))
    assert stored.natural
    fresh()


def test_a_held_joint_is_noted_in_the_result_the_panel_and_the_report(models):
    """An animator's hold (constant keys on the left humerus for 2.5 s) is named with its frames."""
    from naturalness_addon.blender import panel_scoring

    context = fresh()
    obj = import_clip(context, models)
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    assert results.notes(results.get(obj.animation_data.action)) == []
    for curve in channelbag(obj).fcurves:
        if '"lhumerus"' in curve.data_path and "rotation" in curve.data_path:
            keys = curve.keyframe_points
            co = np.empty(2 * len(keys), dtype=np.float32)
            keys.foreach_get("co", co)
            co = co.reshape(-1, 2)
            inside = (co[:, 0] >= 600) & (co[:, 0] <= 900)
            co[inside, 1] = co[inside, 1][0]
            keys.foreach_set("co", co.ravel())
            curve.update()
    assert bpy.ops.naturalness.score() == {"FINISHED"}
    stored = results.get(obj.animation_data.action)
    held = [n for n in results.notes(stored) if "held exactly still" in n]
    assert held and "lhumerus frames 600-900" in held[0]
    labels = [c[2].get("text", "") for c in _draw(panel_scoring.NATURALNESS_PT_scoring, context) if c[0] == "label"]
    start = next(i for i, t in enumerate(labels) if t.startswith("held exactly still"))
    lines = labels[start:start + len(labels)]
    assert " ".join(lines).startswith(held[0]) and all(len(t) <= panel_scoring.NOTE_CHARS for t in lines)
    scoring_ops.clear_action(context, obj, obj.animation_data.action)
    assert results.notes(stored) == []
    fresh()


def _knee_angle(copy) -> float:
    """Degrees between the posed left thigh and shin (a CMU knee is a pure hinge: its flexion)."""
    thigh, shin = copy.pose.bones["LeftUpLeg"], copy.pose.bones["LeftLeg"]
    t, s = np.array(thigh.tail - thigh.head), np.array(shin.tail - shin.head)
    return math.degrees(math.acos(float(np.clip(t @ s / np.linalg.norm(t) / np.linalg.norm(s), -1.0, 1.0))))


def test_a_rig_whose_knee_is_bent_at_rest_reads_its_knee_as_posed(scored):
    """A rig bent at the knee at rest (as IK-ready rigs are) poses relative to that bend: the mapped knee
    angle is the thigh-to-shin angle Blender poses, not 12 degrees short of it (a straight knee would
    otherwise read as bent backwards, and the range check would flag it)."""
    from mathutils import Matrix

    context, obj = scored
    copy = _foreign_copy(context, obj)
    frames = (1, 400, 800, 1200)
    original = action_source.action_source(copy).motion.channel("ltibia", "rx").copy()
    # the knee's hinge axis at rest: the thigh-shin plane's normal where the knee is bent, taken back
    # through the thigh's posed rotation (the hinge turns with the thigh)
    context.scene.frame_set(1200)
    thigh, shin = copy.pose.bones["LeftUpLeg"], copy.pose.bones["LeftLeg"]
    normal = np.cross(np.array(thigh.tail - thigh.head), np.array(shin.tail - shin.head))
    turned = np.array(thigh.matrix)[:3, :3] @ np.linalg.inv(np.array(thigh.bone.matrix_local)[:3, :3])
    axis = turned.T @ (normal / np.linalg.norm(normal))  # flexion is positive about it
    context.view_layer.objects.active = copy
    bpy.ops.object.mode_set(mode="EDIT")
    knee = copy.data.edit_bones["LeftLeg"]
    pivot = Matrix.Translation(knee.head)
    bend = pivot @ Matrix.Rotation(math.radians(12.0), 4, Vector(axis)) @ pivot.inverted()
    for bone in [knee] + list(knee.children_recursive):
        bone.transform(bend)
    bpy.ops.object.mode_set(mode="OBJECT")
    source = action_source.action_source(copy)
    assert "rest pose turned from CMU's at LeftLeg 12 degrees: its keys are read from that rest, so every bone " \
        "is scored where it is shown" in source.notes, source.notes
    mapped = source.motion.channel("ltibia", "rx")
    for f in frames:
        context.scene.frame_set(f)
        k = int(np.flatnonzero(source.motion.frame_numbers == f)[0])
        assert mapped[k] == pytest.approx(_knee_angle(copy), abs=0.5)  # what Blender shows
        assert mapped[k] == pytest.approx(original[k] + 12.0, abs=0.5)  # the same keys, 12 degrees more bent


def test_a_rig_whose_arms_hang_at_rest_is_scored_where_blender_shows_it(scored):
    """An A-pose rig (the left arm hanging 45 degrees below CMU's at rest, the same keys): every joint of
    the mapped motion makes the angle with its parent that Blender shows, so the arm is scored 45 degrees
    lower than the rig's keys would put it on CMU's rest pose."""
    from mathutils import Matrix

    from naturalness_addon.core.cmu import JOINTS
    from naturalness_addon.core.kinematics import forward_kinematics

    context, obj = scored
    copy = _foreign_copy(context, obj)
    names = action_source.bone_map(copy)
    before = action_source.action_source(copy)
    context.view_layer.objects.active = copy
    bpy.ops.object.mode_set(mode="EDIT")
    arm = copy.data.edit_bones["LeftArm"]
    out, up = np.array(arm.tail - arm.head), np.array([0.0, 0.0, 1.0])
    axis = np.cross(up, out / np.linalg.norm(out))  # turning about it lowers the arm
    pivot = Matrix.Translation(arm.head)
    lower = pivot @ Matrix.Rotation(math.radians(45.0), 4, Vector(axis / np.linalg.norm(axis))) @ pivot.inverted()
    for bone in [arm] + list(arm.children_recursive):
        bone.transform(lower)
    bpy.ops.object.mode_set(mode="OBJECT")
    source = action_source.action_source(copy)
    assert any(n.startswith("rest pose turned from CMU's at LeftArm 45 degrees") for n in source.notes), source.notes
    fk = forward_kinematics(source.skeleton, source.motion)
    fk_before = forward_kinematics(before.skeleton, before.motion)

    def bone_angle(result, k, a, b):
        da = result.ends[k, result.index(a)] - result.starts[k, result.index(a)]
        db = result.ends[k, result.index(b)] - result.starts[k, result.index(b)]
        return math.degrees(math.acos(float(np.clip(da @ db / np.linalg.norm(da) / np.linalg.norm(db), -1, 1))))

    pairs = [(source.skeleton.parent[j], j) for j in JOINTS if source.skeleton.parent[j] in names
             and source.skeleton.parent[j] != "root"]
    moved = 0.0
    for f in (1, 600, 1200):
        context.scene.frame_set(f)
        k = int(np.flatnonzero(source.motion.frame_numbers == f)[0])
        for parent, child in pairs:
            pa, ch = copy.pose.bones[names[parent]], copy.pose.bones[names[child]]
            shown = math.degrees(pa.vector.angle(ch.vector))
            assert bone_angle(fk, k, parent, child) == pytest.approx(shown, abs=0.5), (f, parent, child)
        change = bone_angle(fk, k, "lclavicle", "lhumerus") - bone_angle(fk_before, k, "lclavicle", "lhumerus")
        moved = max(moved, abs(change))
    assert moved > 20.0  # the hanging rest is in the scored motion, not taken for CMU's arms-out rest


def test_the_false_alarm_setting_moves_the_thresholds_and_the_result_says_which():
    from naturalness_addon import operating_point, scoring

    context = fresh()
    obj = import_clip(context, models=None)
    s = context.scene.naturalness_scoring
    s.model_source, s.method = "SHIPPED", "hybrid"
    hybrid = scoring.load_method("hybrid")
    assert [item[0] for item in scoring_ops.FALSE_ALARM_ITEMS] == list(operating_point.PRESETS)
    for key, share in operating_point.PRESETS.items():
        s.false_alarms = key
        assert bpy.ops.naturalness.score() == {"FINISHED"}
        stored = results.get(obj.animation_data.action)
        expected = operating_point.at_false_alarms(hybrid, share)
        assert stored.threshold == pytest.approx(expected.threshold, abs=1e-5)
        assert stored.window_threshold == pytest.approx(expected.window_threshold, abs=1e-5)
        assert stored.false_alarms == pytest.approx(share or 0.0)
    assert stored.threshold > hybrid.threshold  # "Catch More" last: a higher bar than the file's
    fresh()
