"""The demo's picture: the natural and the broken walk side by side, offending bones red to yellow."""
from __future__ import annotations

from pathlib import Path

import bpy

from .. import colours
from . import render
from .import_asf_amc import load

SCENE_FPS = 30


def _scene_frame(result, clip_frame: int, step: int) -> int:
    first = int(result.frame_numbers[0]) if len(result.frame_numbers) else 1
    return 1 + (clip_frame - first) // step


def render_demo(asf: Path, clips: dict, results: dict, out: Path, *, engine: str = "workbench",
                resolution=(840, 560)) -> Path:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = SCENE_FPS, 1.0
    step = int(round(120 / SCENE_FPS))
    bodies = []
    for offset, key in ((-0.8, "natural"), (0.8, "broken")):  # side by side as seen from the side
        imported = load(bpy.context, asf_path=asf, amc_paths=[clips[key]], name=f"demo_{key}")
        rig = imported.armature
        rig.location.y = offset
        body = render.build_puppet(rig)
        result = results[key]
        bone_colours = colours.result_bone_colours(result)
        render.colour_puppet(body, bone_colours)
        for bone, rgba in bone_colours.items():
            pose_bone = rig.pose.bones.get(bone)
            if pose_bone is not None:
                pose_bone.color.palette = "CUSTOM"
                pose_bone.color.custom.normal = rgba[:3]
        bodies.append(body)
    broken = results["broken"]
    if broken.windows:
        worst = min(broken.windows, key=lambda w: w["score"])
        frame = _scene_frame(broken, (worst["start"] + worst["end"]) // 2, step)
    else:
        frame = scene.frame_end // 2
    scene.frame_set(frame)
    render.setup_stage(scene, bodies, view="side", margin=1.2)
    png = render.render_still(scene, out / "demo.png", engine=engine, resolution=resolution)
    bpy.ops.wm.save_as_mainfile(filepath=str((out / "demo.blend").resolve()))
    return png
