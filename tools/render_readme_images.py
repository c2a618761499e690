"""Render the README's images headless (Eevee): a flagged clip and the soft joint-limit widgets.

    .venv/bin/python tools/render_readme_images.py [--out docs/images] [--data ../shared/data/cmu]

The flagged clip: CMU trial 02_05 (subject 02 is a test subject of the shipped models), imported, its left
arm corrupted in Blender with 60 degree noise over frames 900-1140, scored with the shipped ens-hmm; the puppet shows
the flagged bones in Fig. 3.5's colours. The widgets: the shipped joint limits (models/joint_limits.json)
around the same figure at a natural frame. Only these renders are written (small PNGs); no CMU data.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import naturalness_addon  # noqa: E402
from naturalness_addon.blender import bone_colours, import_asf_amc, render, results, scoring_ops  # noqa: E402
from naturalness_addon.limit_widgets import load_limits  # noqa: E402


def corrupt_left_arm(obj, frames=(900, 1140), degrees=60.0, seed=3):
    rng = np.random.default_rng(seed)
    bag = obj.animation_data.action.layers[0].strips[0].channelbag(obj.animation_data.action_slot)
    for curve in bag.fcurves:
        if "rotation" in curve.data_path and any(f'"{b}"' in curve.data_path for b in ("lhumerus", "lradius", "lwrist")):
            co = np.empty(2 * len(curve.keyframe_points), dtype=np.float32)
            curve.keyframe_points.foreach_get("co", co)
            co = co.reshape(-1, 2)
            inside = (co[:, 0] >= frames[0]) & (co[:, 0] <= frames[1])
            co[inside, 1] += rng.normal(0.0, np.radians(degrees), int(inside.sum()))
            curve.keyframe_points.foreach_set("co", co.ravel())
            curve.update()


def still(scene, path, size):
    scene.view_settings.view_transform = "Standard"  # the flag colours as they are, not desaturated
    return render.render_still(scene, path, engine="eevee", resolution=size, samples=16)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "docs" / "images"))
    parser.add_argument("--data", default=str(REPO.parent / "shared" / "data" / "cmu"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    subject = Path(args.data) / "subjects" / "02"

    bpy.ops.wm.read_factory_settings(use_empty=True)
    naturalness_addon.register()
    context = bpy.context
    obj = import_asf_amc.load(context, asf_path=subject / "02.asf", amc_paths=[subject / "02_05.amc.xz"],
                              frame_rate_mode="SET_SCENE_FPS").armature
    puppet = render.build_puppet(obj)
    corrupt_left_arm(obj)
    result = scoring_ops.score_action(context, obj, method_name="ens-hmm")
    stored = results.get(obj.animation_data.action)
    print(f"02_05 with a noisy left arm: natural={result.natural} score={result.score:.2f}; bones "
          f"{[b.name for b in stored.bones]}; ranges {[(r.start, r.end) for r in stored.ranges]}")
    bone_colours.colour_puppets(obj, {b.name: tuple(b.colour) for b in stored.bones})
    scene = context.scene
    scene.frame_set(1010)
    render.setup_stage(scene, [puppet], margin=1.1)
    flagged = still(scene, out / "flagged_clip.png", (420, 480))

    bone_colours.colour_puppets(obj, {})
    scene.frame_set(300)
    context.view_layer.update()
    limits = load_limits(scoring_ops.limits_path(scene.naturalness_scoring))
    joints = ["lhumerus", "rhumerus", "lradius", "rradius", "lfemur", "rfemur", "ltibia", "rtibia", "head"]
    widgets = scoring_ops.make_limit_widgets(context, obj, limits, scale=0.55, names=joints)
    render.setup_stage(scene, [puppet, *widgets], margin=1.05)
    shown = still(scene, out / "joint_limit_widgets.png", (420, 480))
    for path in (flagged, shown):
        print(f"{path}: {path.stat().st_size / 1024:.0f} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
