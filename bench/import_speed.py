"""Import a one-minute clip (7200 frames at 120 Hz, 31 bones) into Blender: our load() against Blender's
own BVH importer (io_anim_bvh) reading the same motion written as BVH. Both timed in this run, in one
process, from a factory-fresh empty file, including parsing. Target: ours <= 1 s.

`python -m bench import_speed [--repeat N] [--frames N]`
"""
from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CMU = REPO.parent / "shared" / "data" / "cmu"
SUBJECT = "02"  # its clips, end to end, make more than a minute


def one_minute_clip(frames: int):
    """(skeleton, motion, asf path): subject 02's clips concatenated and cut to ``frames`` frames."""
    from naturalness_addon.core.amc import Motion, parse_amc
    from naturalness_addon.core.asf import parse_asf

    folder = CMU / "subjects" / SUBJECT
    asf = folder / f"{SUBJECT}.asf"
    skeleton = parse_asf(asf)
    parts = []
    for path in sorted(folder.glob(f"{SUBJECT}_*.amc*")):
        parts.append(parse_amc(path, skeleton))
        if sum(p.n_frames for p in parts) >= frames:
            break
    if sum(p.n_frames for p in parts) < frames:
        raise SystemExit(f"expected at least {frames} frames in subject {SUBJECT}'s clips, found fewer")
    channels = {b: np.concatenate([p.channels[b] for p in parts])[:frames] for b in parts[0].channels}
    motion = Motion(channels=channels, dofs=dict(parts[0].dofs), frame_numbers=np.arange(1, frames + 1),
                    angle_unit=parts[0].angle_unit, comments=list(parts[0].comments))
    return skeleton, motion, asf


# ------------------------------------------------------------------------------------ a BVH writer
def write_bvh(path: Path, skeleton, motion) -> None:
    """The same motion as BVH (metres, Y up, ZXY Euler): one joint per ASF bone at the bone's start.

    A BVH joint's rotation is relative to its parent's with the rest pose axis-aligned, so each joint
    carries D_b = W_b C_b^-1 (the bone's rotation away from rest, in the world) relative to its parent's.
    """
    from naturalness_addon.core.kinematics import forward_kinematics
    from naturalness_addon.core.rotations import euler_to_matrix, matrix_to_euler

    to_m = skeleton.units.to_metres
    to_rad = skeleton.units.to_radians
    fk = forward_kinematics(skeleton, motion)  # W_b of every segment, "root" first, topological order
    names = list(fk.names)
    axes = {"root": euler_to_matrix(np.asarray(skeleton.root.orientation) * to_rad, skeleton.root.axis_order)}
    axes.update({n: euler_to_matrix(np.asarray(b.axis) * to_rad, b.axis_order) for n, b in skeleton.bones.items()})
    delta = {n: fk.rotations[:, i] @ axes[n].T for i, n in enumerate(names)}
    local = {"root": delta["root"]}
    for name in names[1:]:
        local[name] = np.swapaxes(delta[skeleton.parent[name]], -1, -2) @ delta[name]

    def vector(name):  # the ASF bone, head to tail, metres
        bone = skeleton.bones[name]
        return np.asarray(bone.direction) * bone.length * to_m

    lines = ["HIERARCHY"]

    def joint(name, depth, offset):
        pad = "  " * depth
        kind = "ROOT" if name == "root" else "JOINT"
        lines.append(f"{pad}{kind} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        if name == "root":
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        kids = skeleton.children.get(name, [])
        for kid in kids:
            joint(kid, depth + 1, np.zeros(3) if name == "root" else vector(name))
        if not kids:
            end = vector(name) if name != "root" else np.zeros(3)
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}",
                          f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint("root", 0, np.zeros(3))
    order = ["root"] + [n for n in _depth_first(skeleton)]
    columns = [fk.ends[:, 0]]  # root position, metres
    for name in order:
        zxy = np.degrees(matrix_to_euler(local[name], "YXZ"))  # R = Rz Rx Ry: Y applied first
        columns.append(zxy[:, [2, 1, 0]])
    table = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {1.0 / motion.frame_rate:.8f}"]
    body = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in table)
    path.write_text("\n".join(lines) + "\n" + body + "\n")


def _depth_first(skeleton):
    out = []

    def visit(name):
        for kid in skeleton.children.get(name, []):
            out.append(kid)
            visit(kid)

    visit("root")
    return out


# -------------------------------------------------------------------------------------- the timing
def _fresh():
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)


def time_ours(asf: Path, amc: Path) -> float:
    from naturalness_addon.blender import import_asf_amc

    _fresh()
    start = time.perf_counter()
    import_asf_amc.load(asf_path=asf, amc_paths=[amc], frame_rate_mode="SET_SCENE_FPS")
    return time.perf_counter() - start


def time_bvh(bvh: Path) -> float:
    import bpy

    _fresh()
    with contextlib.redirect_stdout(io.StringIO()):  # io_anim_bvh narrates its progress
        start = time.perf_counter()
        bpy.ops.import_anim.bvh(filepath=str(bvh), update_scene_fps=True, update_scene_duration=True)
        return time.perf_counter() - start


def pose_agreement(asf: Path, amc: Path, bvh: Path, frames=(1, 1800, 5000)) -> float:
    """Largest distance (metres) between the same joint in the two imports at a few frames."""
    import bpy

    from naturalness_addon.blender import import_asf_amc

    _fresh()
    ours = import_asf_amc.load(asf_path=asf, amc_paths=[amc], frame_rate_mode="SET_SCENE_FPS").armature
    with contextlib.redirect_stdout(io.StringIO()):
        bpy.ops.import_anim.bvh(filepath=str(bvh), update_scene_fps=True)
    theirs = bpy.context.active_object
    worst = 0.0
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        a = {b.name: np.array(ours.matrix_world @ b.head) for b in ours.pose.bones}
        b = {p.name: np.array(theirs.matrix_world @ p.head) for p in theirs.pose.bones}
        worst = max(worst, max(float(np.linalg.norm(a[n] - b[n])) for n in a if n in b))
    return worst


def main(argv=()) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench import_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each importer (the median is shown)")
    parser.add_argument("--frames", type=int, default=7200)
    args = parser.parse_args(list(argv))
    import bpy

    from naturalness_addon.core.amc import write_amc

    skeleton, motion, asf = one_minute_clip(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        amc, bvh = Path(tmp) / "minute.amc", Path(tmp) / "minute.bvh"
        write_amc(amc, motion)
        write_bvh(bvh, skeleton, motion)
        ours = [time_ours(asf, amc) for _ in range(args.repeat)]
        theirs = [time_bvh(bvh) for _ in range(args.repeat)]
        agreement = pose_agreement(asf, amc, bvh)
        _fresh()
    a, b = statistics.median(ours), statistics.median(theirs)
    print(f"import of {motion.n_frames} frames x {len(skeleton.bones) + 1} bones "
          f"({motion.n_frames / motion.frame_rate:.0f} s at {motion.frame_rate:g} Hz) into Blender {bpy.app.version_string}, "
          f"median of {args.repeat}, parsing included")
    print(f"  {'naturalness load() (ASF/AMC)':34s} {a:7.3f} s   target <= 1 s: {'met' if a <= 1.0 else 'NOT met'}")
    print(f"  {'io_anim_bvh import_anim.bvh (BVH)':34s} {b:7.3f} s")
    print(f"  ratio {b / a:.1f}x; the two imports put every joint within {agreement * 1000:.3f} mm of each other")
    return 0 if a <= 1.0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
