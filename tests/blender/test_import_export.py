"""The Blender layer of ASF/AMC: import through the operator and load(), export back, bad input."""
from __future__ import annotations

import lzma
import math

import bpy
import numpy as np
import pytest

from naturalness_addon.blender import export_amc, import_asf_amc
from naturalness_addon.core import armature as arm
from naturalness_addon.core import kinematics
from naturalness_addon.core.amc import Motion, parse_amc
from naturalness_addon.core.asf import parse_asf
from tests.conftest import CMU
from tests.test_armature import G, scipy_fk

SUBJECT = CMU / "subjects" / "02"
ASF = SUBJECT / "02.asf"
CLIP = SUBJECT / "02_01.amc.xz"


def channelbag(obj, action):
    return action.layers[0].strips[0].channelbag(obj.animation_data.action_slot if
                                                 obj.animation_data.action == action else action.slots[0])


def assert_same_motion(got: Motion, want: Motion, tolerance=1e-4):
    assert list(got.channels) == list(want.channels)
    np.testing.assert_array_equal(got.frame_numbers, want.frame_numbers)
    for bone, values in want.channels.items():
        np.testing.assert_allclose(got.channels[bone], values, atol=tolerance, rtol=0, err_msg=bone)


# ------------------------------------------------------------------------------------------ import
def test_operator_imports_one_clip(blank):
    result = bpy.ops.naturalness.import_asf_amc(
        filepath=str(ASF), directory=str(SUBJECT), files=[{"name": ASF.name}, {"name": CLIP.name}],
        frame_rate_mode="SET_SCENE_FPS")
    assert result == {"FINISHED"}
    (obj,) = bpy.data.objects
    assert obj.type == "ARMATURE" and obj.name == "02" and len(obj.data.bones) == 31
    assert obj.data.bones[0].name == "root" and obj.data.bones["lfemur"].parent.name == "lhipjoint"
    assert [a.name for a in bpy.data.actions] == ["02_01"] and obj.animation_data.action.name == "02_01"
    n = parse_amc(CLIP, parse_asf(ASF)).n_frames
    curves = channelbag(obj, obj.animation_data.action).fcurves
    assert all(len(c.keyframe_points) == n for c in curves)
    assert curves[0].keyframe_points[0].co[0] == 1 and curves[0].keyframe_points[-1].co[0] == n
    assert bpy.context.scene.render.fps == 120 and bpy.context.scene.frame_end >= n
    np.testing.assert_allclose(np.array(obj.matrix_world), np.eye(4))  # Z-up is baked into the bones


def test_rest_pose_matches_core_forward_kinematics(blank):
    obj = import_asf_amc.load(asf_path=ASF).armature
    skeleton = parse_asf(ASF)
    zero = Motion(channels={b: np.zeros((1, len(d))) for b, d in skeleton.channel_layout()},
                  dofs=dict(skeleton.channel_layout()), frame_numbers=np.array([1]))
    fk = kinematics.forward_kinematics(skeleton, zero)
    rest = arm.rest_pose(skeleton)
    for i, name in enumerate(fk.names):
        bone = obj.data.bones[name]
        if name == "root":
            np.testing.assert_allclose(bone.head_local, G @ fk.ends[0, i], atol=1e-6)
            continue
        np.testing.assert_allclose(bone.head_local, G @ fk.starts[0, i], atol=1e-6)
        np.testing.assert_allclose(bone.tail_local, G @ fk.ends[0, i], atol=1e-6)
        # Blender's own rest frame (head, tail, roll) is the one core.armature derived
        np.testing.assert_allclose(np.array(bone.matrix_local)[:3, :3], rest.bones[name].matrix, atol=5e-6)  # float32 roll
    assert obj.data["naturalness_asf"].startswith("# ASF file written by Naturalness")
    assert obj.data.bones["lfemur"]["asf_dofs"] == "rx ry rz" and len(obj.data.bones["lfemur"]["asf_limits"]) == 6


@pytest.mark.parametrize("use_euler", [True, False])
def test_posed_bones_sit_where_independent_fk_puts_them(blank, use_euler):
    bpy.context.scene.render.fps = 30
    result = import_asf_amc.load(asf_path=ASF, amc_paths=[SUBJECT / "02_05.amc.xz"], use_euler=use_euler)
    obj = result.armature
    skeleton = parse_asf(ASF)
    motion = parse_amc(SUBJECT / "02_05.amc.xz", skeleton).take(slice(0, None, 4))
    starts, ends = scipy_fk(skeleton, motion)
    to_m = skeleton.units.to_metres
    for index in (0, 57, 230, motion.n_frames - 1):
        bpy.context.scene.frame_set(1 + index)
        for name in ("lfemur", "ltoes", "rhand", "head", "lclavicle", "upperback"):
            pose_bone = obj.pose.bones[name]
            np.testing.assert_allclose(pose_bone.head, G @ starts[name][index] * to_m, atol=2e-5, err_msg=name)
            np.testing.assert_allclose(pose_bone.tail, G @ ends[name][index] * to_m, atol=2e-5, err_msg=name)
        np.testing.assert_allclose(obj.pose.bones["root"].head, G @ ends["root"][index] * to_m, atol=2e-5)


def test_one_asf_several_clips_give_one_armature(blank):
    clips = [SUBJECT / f"02_0{i}.amc.xz" for i in (1, 2, 3)]
    result = import_asf_amc.load(asf_path=ASF, amc_paths=clips)
    assert len(bpy.data.objects) == 1 and len(bpy.data.armatures) == 1
    assert [a.name for a in result.actions] == ["02_01", "02_02", "02_03"]
    assert all(a.use_fake_user for a in result.actions)
    assert result.armature.animation_data.action == result.actions[0]
    skeleton = parse_asf(ASF)
    for action, clip in zip(result.actions, clips):
        n = math.ceil(parse_amc(clip, skeleton).n_frames / 5)  # default scene: 24 fps, every 5th frame
        assert {len(c.keyframe_points) for c in action.layers[0].strips[0].channelbag(action.slots[0]).fcurves} == {n}


def test_folder_import_takes_every_clip(blank):
    result = import_asf_amc.load(folder=SUBJECT)
    want = sorted(import_asf_amc.clip_name(p) for p in SUBJECT.glob("*.amc*"))
    assert sorted(a.name for a in result.actions) == want and len(want) == 10
    assert len(bpy.data.objects) == 1


def test_operator_folder_import_and_an_asf_found_beside_the_amc(blank):
    assert bpy.ops.naturalness.import_asf_amc(filepath=str(ASF), directory=str(SUBJECT), files=[{"name": ASF.name}],
                                              all_clips=True) == {"FINISHED"}
    assert len(bpy.data.actions) == 10 and len(bpy.data.objects) == 1
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # only an AMC picked: its skeleton is the one ASF beside it
    assert bpy.ops.naturalness.import_asf_amc(filepath=str(CLIP), directory=str(SUBJECT),
                                              files=[{"name": CLIP.name}]) == {"FINISHED"}
    assert [a.name for a in bpy.data.actions] == ["02_01"] and bpy.data.objects[0].name == "02"


def test_subsampling_takes_every_nth_frame(blank):
    bpy.context.scene.render.fps = 30
    obj = import_asf_amc.load(asf_path=ASF, amc_paths=[CLIP]).armature
    skeleton = parse_asf(ASF)
    motion = parse_amc(CLIP, skeleton)
    curves = channelbag(obj, obj.animation_data.action).fcurves
    ty = curves.find('pose.bones["root"].location', index=1)  # in the root bone's frame, which is CMU's own
    values = np.array([k.co[1] for k in ty.keyframe_points])
    np.testing.assert_allclose(values, motion.channel("root", "ty")[::4] * skeleton.units.to_metres, atol=1e-6)
    assert bpy.context.scene.render.fps == 30  # the scene keeps its rate


def test_a_scene_rate_that_does_not_divide_120_is_refused(blank, state):
    bpy.context.scene.render.fps = 25
    before = state()
    with pytest.raises(import_asf_amc.ImportFailed, match="divides the clip's 120 Hz.*found 25 fps"):
        import_asf_amc.load(asf_path=ASF, amc_paths=[CLIP])
    assert state() == before


# ------------------------------------------------------------------------------------------ export
# 60_08 jumps to another Euler solution mid-clip; 05_06's quaternion-keyed humerus nears gimbal lock
@pytest.mark.parametrize("trial", ["02_01", "60_08", "05_06"])
def test_export_reproduces_the_clip(blank, tmp_path, trial):
    subject = CMU / "subjects" / trial.split("_")[0]
    asf, clip = subject / f"{trial.split('_')[0]}.asf", subject / f"{trial}.amc.xz"
    import_asf_amc.load(asf_path=asf, amc_paths=[clip], frame_rate_mode="SET_SCENE_FPS")
    out = tmp_path / f"{trial}.amc"
    assert bpy.ops.naturalness.export_amc(filepath=str(out)) == {"FINISHED"}
    skeleton = parse_asf(asf)
    original = parse_amc(clip, skeleton)
    exported = parse_amc(out, skeleton)
    assert_same_motion(exported, original)
    assert exported.comments == original.comments


def test_export_of_a_chosen_action_and_quaternion_keys(blank, tmp_path):
    clips = [SUBJECT / "02_02.amc.xz", SUBJECT / "02_03.amc.xz"]
    result = import_asf_amc.load(asf_path=ASF, amc_paths=clips, frame_rate_mode="SET_SCENE_FPS", use_euler=False)
    path = export_amc.save(bpy.context, filepath=tmp_path / "x.amc", armature=result.armature, action=result.actions[1])
    skeleton = parse_asf(ASF)
    assert_same_motion(parse_amc(path, skeleton), parse_amc(clips[1], skeleton))


def test_export_of_a_subsampled_import_gives_the_kept_frames(blank, tmp_path):
    bpy.context.scene.render.fps = 30
    import_asf_amc.load(asf_path=ASF, amc_paths=[CLIP])
    path = export_amc.save(filepath=tmp_path / "30fps.amc")
    skeleton = parse_asf(ASF)
    kept = parse_amc(CLIP, skeleton).take(slice(0, None, 4))
    kept.frame_numbers = np.arange(1, kept.n_frames + 1)  # numbered afresh: an AMC has no frame rate
    assert_same_motion(parse_amc(path, skeleton), kept)


# --------------------------------------------------------------------------------------- bad input
BAD_INPUT = {  # case -> what the error must say
    "truncated": r"cut\.amc:\d+: expected",
    "other skeleton": r"02_01\.amc\.xz:\d+: expected .*found unknown bone 'lhand'",
    "not an ASF": r"junk\.asf:\d+: expected",
    "missing AMC": r"nowhere\.amc: expected an existing file",
}


@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_is_reported_and_leaves_nothing(blank, state, tmp_path, case):
    asf, amc = tmp_path / "02.asf", tmp_path / CLIP.name
    asf.write_bytes(ASF.read_bytes())
    amc.write_bytes(CLIP.read_bytes())
    if case == "truncated":
        text = lzma.decompress(CLIP.read_bytes()).decode()
        amc = tmp_path / "cut.amc"
        amc.write_text(text[: len(text) // 2 - 7])  # mid-line, mid-frame
    elif case == "other skeleton":
        asf.write_text(ASF.read_text().replace("lhand", "lpalm"))
    elif case == "not an ASF":
        asf = tmp_path / "junk.asf"
        asf.write_bytes(b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n}\n")
    else:
        amc = tmp_path / "nowhere.amc"
    import_asf_amc.load(asf_path=ASF, amc_paths=[SUBJECT / "02_03.amc.xz"])  # something already there survives
    before = state()
    with pytest.raises(RuntimeError, match=BAD_INPUT[case]):  # how bpy.ops surfaces a reported error
        bpy.ops.naturalness.import_asf_amc(filepath=str(asf), directory=str(tmp_path),
                                           files=[{"name": asf.name}, {"name": amc.name}])
    assert state() == before


def test_a_failure_while_building_removes_everything(blank, state, monkeypatch):
    import_asf_amc.load(asf_path=ASF, amc_paths=[CLIP])  # something already there must survive
    before = state()

    def explode(obj, clip, rest, frame_start):
        if clip.name == "02_02":
            raise MemoryError("out of memory while keying")
        return real(obj, clip, rest, frame_start)

    real = import_asf_amc._build_action
    monkeypatch.setattr(import_asf_amc, "_build_action", explode)
    with pytest.raises(MemoryError):
        import_asf_amc.load(asf_path=ASF, amc_paths=[SUBJECT / "02_01.amc.xz", SUBJECT / "02_02.amc.xz"])
    assert state() == before


def test_export_needs_an_imported_armature(blank, tmp_path):
    data = bpy.data.armatures.new("plain")
    obj = bpy.data.objects.new("plain", data)
    bpy.context.scene.collection.objects.link(obj)
    with pytest.raises(export_amc.ExportFailed, match="expected an armature imported from ASF/AMC"):
        export_amc.save(bpy.context, filepath=tmp_path / "x.amc", armature=obj)
    assert not (tmp_path / "x.amc").exists()
