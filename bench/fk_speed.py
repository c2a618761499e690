"""Forward kinematics of a 1-minute clip (7200 frames at 120 Hz, 31 segments), beside two peers.

- ours: ``core.kinematics.forward_kinematics`` (frames-last, column rotations, one transpose).
- batched matmul: the obvious vectorisation (``euler_to_matrix`` per bone, then ``W_p @ K @ M`` as
  batched 3x3 products, frames first), measured on the same 7200 frames.
- per-frame loop: SciPy rotations frame by frame and bone by bone (the test suite's reference),
  timed on 240 frames and scaled to 7200 (marked "est.").

The clip is CMU 14_02 (boxing, the longest shared trial) repeated to 7200 frames: FK cost does not
depend on the values. Needs ../shared/data/cmu. ``python -m bench fk_speed [--repeat N]``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CMU = REPO.parent / "shared" / "data" / "cmu"
FRAMES = 7200


def _load():
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf

    skeleton = parse_asf(CMU / "subjects" / "14" / "14.asf")
    motion = parse_amc(CMU / "subjects" / "14" / "14_02.amc.xz", skeleton)
    motion = motion.take(np.arange(FRAMES) % motion.n_frames)
    motion.frame_numbers = np.arange(1, FRAMES + 1)
    return skeleton, motion


def batched_matmul_fk(skeleton, motion):
    """The straightforward vectorised FK the optimised one is compared with (positions, rotations)."""
    from naturalness_addon.core import kinematics as kin

    local = kin.local_rotation_matrices(skeleton, motion)
    axes = kin.axis_matrices(skeleton)
    scale = skeleton.units.to_metres
    root = np.stack([motion.channel("root", d) for d in ("tx", "ty", "tz")], axis=1) * scale
    w = {"root": axes["root"] @ local["root"]}
    end = {"root": root}
    for name in skeleton.topological_order():
        parent, bone = skeleton.parent[name], skeleton.bones[name]
        w[name] = w[parent] @ (axes[parent].T @ axes[name]) @ local[name]
        end[name] = end[parent] + w[name] @ (axes[name].T @ (np.asarray(bone.direction) * bone.length * scale))
    return end, w


def per_frame_loop_fk(skeleton, motion):
    sys.path.insert(0, str(REPO))
    from tests.test_kinematics import reference_fk

    return reference_fk(skeleton, motion)


def _time(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return np.array(times) * 1e3


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench fk_speed")
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args(argv)
    if not (CMU / "subjects" / "14").is_dir():
        print(f"expected the CMU corpus at {CMU}; not found", file=sys.stderr)
        return 2
    from naturalness_addon.core import kinematics as kin

    skeleton, motion = _load()
    segments = len(skeleton.bones) + 1
    first = _time(lambda: kin.forward_kinematics(skeleton, motion), 1)[0]
    ours = _time(lambda: kin.forward_kinematics(skeleton, motion), args.repeat)
    batched = _time(lambda: batched_matmul_fk(skeleton, motion), max(3, args.repeat // 3))
    sample = motion.take(slice(0, 240))
    loop = _time(lambda: per_frame_loop_fk(skeleton, sample), 1)[0] * FRAMES / sample.n_frames

    # the two vectorised versions must agree, or the comparison means nothing
    fk = kin.forward_kinematics(skeleton, motion)
    end, _ = batched_matmul_fk(skeleton, motion)
    worst = max(float(np.abs(fk.ends[:, i] - end[name]).max()) for i, name in enumerate(fk.names))
    assert worst < 1e-9, worst

    print(f"forward kinematics, {FRAMES} frames x {segments} segments (numpy {np.__version__})")
    print(f"  {'method':<34}{'median ms':>10}{'min ms':>9}")
    print(f"  {'ours (kinematics.forward_kin.)':<34}{np.median(ours):>10.1f}{ours.min():>9.1f}"
          f"   first call {first:.1f} ms")
    print(f"  {'batched 3x3 matmul':<34}{np.median(batched):>10.1f}{batched.min():>9.1f}")
    print(f"  {'per-frame SciPy loop (est.)':<34}{loop:>10.0f}{'':>9}   timed on {sample.n_frames} frames")
    print(f"  speed-up over batched matmul: {np.median(batched) / np.median(ours):.1f}x; "
          f"max position difference {worst:.1e} m")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main(sys.argv[1:]))
