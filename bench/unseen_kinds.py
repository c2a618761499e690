"""Unseen kinds: how the methods do on defect kinds the accuracy suite does not have (and no design choice
looked at), side by side per method. A probe of generalisation, since a user's defects are not our
generators' (issue 4).

    python -m bench unseen_kinds [--suite /tmp/acc_suite] [--methods ens-hmm hybrid hybrid120] [--every 3] [--kinds K ...]

Each kind is applied at three severities to every ``--every``-th natural clip of the suite (the held-out
test subjects' clips, generated into ``--suite`` first if missing); the AUC of each is against all of the
suite's natural clips, scored in the same run. The kinds: played faster (cubic splines, 1.25 / 1.5 / 2
times), low-pass filtered capture (2nd-order Butterworth on every rotation channel at 6 / 3 / 1.5 Hz), dropped
frames shown twice (every 6th / 3rd / 2nd 30 Hz frame repeats the one before), an occlusion gap filled
linearly on one limb (0.25 / 0.5 / 1 s), channels quantised to 0.5 / 1 / 2 degrees, a shoulder, hip or
ankle turned 30 / 60 / 90 degrees further about its sideways axis (CMU's rz) for a second, and the whole body
lowered through the floor (``sunk``) or raised off it (``floating``) by 5 / 10 / 20 cm for a second, ramped
over 0.2 s (a body offset edited by hand, a bad retarget), and a single pop of 15 / 30 / 60 degrees on one
joint for one 30 Hz frame (``single_pop``; the suite's pops come three at a time).

One kind is no longer unseen: a knee or elbow bent backwards (``bent_backwards``: for 1 s, ramped over
0.2 s, the hinge turned back so that its straightest frame there lies 5 / 15 / 30 degrees beyond straight,
as a careless IK solve or a flipped pole vector leaves it). This probe found the default blind to it (AUC
0.50 at 30 degrees), and the range-of-motion check (``models.range_of_motion``) was built for it: its
figures measure that check, not generalisation.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SUITE = Path("/tmp/acc_suite")
DEFAULT_METHODS = ("ens-hmm", "hybrid", "hybrid120")
CMU_UNITS_PER_METRE = 0.45 / 0.0254  # the CMU ASF's "length 0.45": a unit is 1/0.45 inch


def played_faster(motion, factor: float, rng):
    from naturalness_addon.core import resample

    out = resample.interpolate(motion, motion.frame_rate / factor)
    out.frame_rate = motion.frame_rate  # the same samples played at the capture rate: factor times faster
    out.frame_numbers = np.arange(1, out.n_frames + 1, dtype=np.int64)
    return out


def low_pass(motion, hz: float, rng):
    from scipy.signal import butter, filtfilt

    b, a = butter(2, hz / (motion.frame_rate / 2))
    out = motion.copy()
    for bone, values in out.channels.items():
        cols = motion.rotation_columns(bone)
        if bone != "root" and cols:
            values[:, cols] = filtfilt(b, a, np.unwrap(values[:, cols], period=360.0, axis=0), axis=0)
    return out


def frames_shown_twice(motion, every: int, rng):
    per_row = int(round(motion.frame_rate / 30.0))  # capture frames per 30 Hz frame
    index = np.arange(motion.n_frames)
    held = ((index // per_row) % every == 0) & (index >= per_row)
    source = np.where(held, index - per_row, index)
    return motion.take(source)


def gap_filled(motion, seconds: float, rng):
    from naturalness_addon.core.cmu import LIMBS

    limbs = [name for name in LIMBS if name != "torso_root"]
    bones = [b for b in LIMBS[limbs[int(rng.integers(len(limbs)))]] if b in motion.channels]
    n = int(round(seconds * motion.frame_rate))
    start = int(rng.integers(motion.frame_rate // 2, motion.n_frames - n - motion.frame_rate // 2))
    out = motion.copy()
    w = np.linspace(0.0, 1.0, n)[:, None]
    for bone in bones:
        cols = motion.rotation_columns(bone)
        v = np.unwrap(out.channels[bone][:, cols], period=360.0, axis=0)
        out.channels[bone][start:start + n, cols] = (1 - w) * v[start] + w * v[start + n]
    return out


def quantised(motion, degrees: float, rng):
    out = motion.copy()
    for bone, values in out.channels.items():
        cols = motion.rotation_columns(bone)
        if bone != "root" and cols:
            values[:, cols] = np.round(values[:, cols] / degrees) * degrees
    return out


def _one_second(motion, rng) -> np.ndarray:
    """(n,) a weight of 1 over a random second of the clip, ramped over 0.2 s at both ends, 0 elsewhere."""
    rate, n = motion.frame_rate, motion.n_frames
    length, ramp = int(round(rate)), max(1, int(round(0.2 * rate)))
    start = int(rng.integers(0, n - length + 1))
    k = np.arange(length)
    envelope = np.zeros(n)
    envelope[start:start + length] = np.clip(np.minimum(k + 1, length - k) / ramp, 0.0, 1.0)
    return envelope


def bent_backwards(motion, degrees: float, rng):
    bone = ("rtibia", "ltibia", "rradius", "lradius")[int(rng.integers(4))]
    envelope = _one_second(motion, rng)
    out = motion.copy()
    col = motion.dofs[bone].index("rx")  # CMU knees and elbows: flexion is a positive rx
    angle = out.channels[bone][:, col]
    straightest = angle[envelope >= 1].min()
    out.channels[bone][:, col] = angle - envelope * (straightest + degrees)
    return out


def limb_turned(motion, degrees: float, rng):
    bone = ("rhumerus", "lhumerus", "rfemur", "lfemur", "rfoot", "lfoot")[int(rng.integers(6))]
    sign = (-1.0, 1.0)[int(rng.integers(2))]
    out = motion.copy()
    col = motion.dofs[bone].index("rz")  # CMU: a shoulder's, hip's or ankle's sideways axis
    out.channels[bone][:, col] += sign * degrees * _one_second(motion, rng)
    return out


def _root_raised(motion, metres: float, rng):
    out = motion.copy()
    col = motion.dofs["root"].index("ty")  # CMU: y is up, in the ASF's length units (1/0.45 inch)
    out.channels["root"][:, col] += _one_second(motion, rng) * metres * CMU_UNITS_PER_METRE
    return out


def single_pop(motion, degrees: float, rng):
    """One joint pushed ``degrees`` off its path for one 30 Hz frame (4 capture frames), in a random direction
    of its rotation channels: the single glitch a cleanup pass misses (the suite's pops come three at a time)."""
    from naturalness_addon.core.cmu import JOINTS

    out = motion.copy()
    bones = [b for b in JOINTS if b in out.channels and motion.rotation_columns(b)]
    bone = bones[int(rng.integers(len(bones)))]
    cols = motion.rotation_columns(bone)
    direction = rng.normal(size=len(cols))
    per_row = int(round(motion.frame_rate / 30.0))
    at = per_row * int(rng.integers(2, motion.n_frames // per_row - 2))
    out.channels[bone][at:at + per_row, cols] += degrees * direction / np.linalg.norm(direction)
    return out


def sunk(motion, cm: float, rng):
    return _root_raised(motion, -cm / 100.0, rng)


def floating(motion, cm: float, rng):
    return _root_raised(motion, cm / 100.0, rng)


KINDS = {"played_faster": (played_faster, (1.25, 1.5, 2.0)), "low_pass": (low_pass, (6.0, 3.0, 1.5)),
         "frames_shown_twice": (frames_shown_twice, (6, 3, 2)), "gap_filled": (gap_filled, (0.25, 0.5, 1.0)),
         "quantised": (quantised, (0.5, 1.0, 2.0)), "bent_backwards": (bent_backwards, (5.0, 15.0, 30.0)),
         "limb_turned": (limb_turned, (30.0, 60.0, 90.0)), "sunk": (sunk, (5.0, 10.0, 20.0)),
         "floating": (floating, (5.0, 10.0, 20.0)), "single_pop": (single_pop, (15.0, 30.0, 60.0))}


def main(argv) -> int:
    from naturalness_addon import scoring
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf
    from naturalness_addon.ensemble import roc_auc
    from naturalness_addon.evaluation import suite as suite_mod

    p = argparse.ArgumentParser(prog="python -m bench unseen_kinds", description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, default=(REPO / ".." / "shared" / "data" / "cmu").resolve())
    p.add_argument("--suite", type=Path, default=DEFAULT_SUITE)
    p.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS))
    p.add_argument("--every", type=int, default=3, help="every n-th natural clip gets each defect (default 3)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--kinds", nargs="+", choices=sorted(KINDS), default=list(KINDS), help="kinds to apply (default: all)")
    args = p.parse_args(argv)
    started = time.time()
    if not (args.suite / "manifest.json").is_file():
        print(f"generating the accuracy suite in {args.suite} ...", file=sys.stderr, flush=True)
        suite_mod.generate_suite(args.data, args.suite, suite_mod.SuiteConfig())
    manifest = suite_mod.load_manifest(args.suite)
    skeletons, natural = {}, []
    for entry in manifest["clips"]:
        if entry["natural"]:
            if entry["asf"] not in skeletons:
                skeletons[entry["asf"]] = parse_asf(args.suite / entry["asf"])
            skeleton = skeletons[entry["asf"]]
            natural.append((entry["kind"], skeleton, parse_amc(args.suite / entry["file"], skeleton)))
    sources = [(s, m) for kind, s, m in natural if kind == "natural"][:: max(args.every, 1)]
    methods = {name: scoring.load_method(name) for name in args.methods}
    reference = {name: np.array([scoring.score_motion(m, s, mo).score for _, s, mo in natural])
                 for name, m in methods.items()}
    print(f"AUC against the suite's {len(natural)} natural clips; each defect on {len(sources)} of them")
    print(f"{'kind':20s} {'severity':>8s} " + " ".join(f"{n:>10s}" for n in methods))
    for kind in args.kinds:
        make, severities = KINDS[kind]
        for severity in severities:
            rng = np.random.default_rng(args.seed)
            altered = [(s, make(m, severity, rng)) for s, m in sources]
            aucs = []
            for name, method in methods.items():
                scores = np.array([scoring.score_motion(method, s, m).score for s, m in altered])
                aucs.append(roc_auc(reference[name], scores))
            print(f"{kind:20s} {severity:8g} " + " ".join(f"{a:10.2f}" for a in aucs), flush=True)
    print(f"({time.time() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
