"""A CMU-compatible skeleton and a walking clip made by this project's own code (no CMU data).

The README demo must run on a machine without the CMU corpus, and the repository may hold no CMU file,
so the demo's subject is built here: CMU's bone names, hierarchy, dof sets and axis conventions (the
conventions of the format, not anybody's measurements), with body proportions from textbook anthropometry
(segment lengths as fractions of a 1.75 m stature), and a procedural walk. ``break_motion`` makes the
deliberately broken version the demo flags.
"""
from __future__ import annotations

import numpy as np

from .core.amc import Motion
from .core.asf import INCH, Bone, Root, Skeleton, Units

#: name: (parent, direction, length in metres, axis (deg), dofs, limits (deg))
_R3 = ("rx", "ry", "rz")
_SPINE_LIMITS = ((-20.0, 45.0), (-30.0, 30.0), (-30.0, 30.0))
_BONES = {
    "lhipjoint": ("root", (0.64, -0.72, 0.26), 0.085, (0, 0, 0), (), ()),
    "lfemur": ("lhipjoint", (0.34, -0.94, 0.0), 0.415, (0, 0, 20), _R3, ((-160, 20), (-70, 70), (-60, 70))),
    "ltibia": ("lfemur", (0.34, -0.94, 0.0), 0.405, (0, 0, 20), ("rx",), ((-10, 170),)),
    "lfoot": ("ltibia", (0.09, -0.24, 0.97), 0.125, (-90, 0, 20), ("rx", "rz"), ((-45, 90), (-70, 20))),
    "ltoes": ("lfoot", (0.0, 0.0, 1.0), 0.062, (-90, 0, 20), ("rx",), ((-90, 20),)),
    "rhipjoint": ("root", (-0.64, -0.72, 0.26), 0.085, (0, 0, 0), (), ()),
    "rfemur": ("rhipjoint", (-0.34, -0.94, 0.0), 0.415, (0, 0, -20), _R3, ((-160, 20), (-70, 70), (-70, 60))),
    "rtibia": ("rfemur", (-0.34, -0.94, 0.0), 0.405, (0, 0, -20), ("rx",), ((-10, 170),)),
    "rfoot": ("rtibia", (-0.09, -0.24, 0.97), 0.125, (-90, 0, -20), ("rx", "rz"), ((-45, 90), (-20, 70))),
    "rtoes": ("rfoot", (0.0, 0.0, 1.0), 0.062, (-90, 0, -20), ("rx",), ((-90, 20),)),
    "lowerback": ("root", (0.0, 1.0, -0.05), 0.115, (0, 0, 0), _R3, _SPINE_LIMITS),
    "upperback": ("lowerback", (0.0, 1.0, -0.02), 0.115, (0, 0, 0), _R3, _SPINE_LIMITS),
    "thorax": ("upperback", (0.0, 1.0, 0.0), 0.115, (0, 0, 0), _R3, _SPINE_LIMITS),
    "lowerneck": ("thorax", (0.0, 1.0, 0.08), 0.088, (0, 0, 0), _R3, _SPINE_LIMITS),
    "upperneck": ("lowerneck", (0.0, 1.0, -0.05), 0.088, (0, 0, 0), _R3, _SPINE_LIMITS),
    "head": ("upperneck", (0.0, 1.0, -0.03), 0.092, (0, 0, 0), _R3, _SPINE_LIMITS),
    "lclavicle": ("thorax", (0.96, 0.26, -0.05), 0.2, (0, 0, 0), ("ry", "rz"), ((-20, 10), (-20, 0))),
    "lhumerus": ("lclavicle", (1.0, 0.0, 0.0), 0.28, (180, -30, -90), _R3, ((-60, 90), (-90, 90), (-90, 90))),
    "lradius": ("lhumerus", (1.0, 0.0, 0.0), 0.19, (180, -30, -90), ("rx",), ((-10, 170),)),
    "lwrist": ("lradius", (1.0, 0.0, 0.0), 0.095, (0, 90, 90), ("ry",), ((-180, 0),)),
    "lhand": ("lwrist", (1.0, 0.0, 0.0), 0.04, (0, 90, 90), ("rx", "rz"), ((-90, 90), (-20, 20))),
    "lfingers": ("lhand", (1.0, 0.0, 0.0), 0.032, (0, 90, 90), ("rx",), ((0, 90),)),
    "lthumb": ("lhand", (0.707, 0.0, 0.707), 0.045, (-90, 45, 0), ("rx", "rz"), ((-45, 45), (-45, 45))),
    "rclavicle": ("thorax", (-0.96, 0.26, -0.05), 0.2, (0, 0, 0), ("ry", "rz"), ((-10, 20), (0, 20))),
    "rhumerus": ("rclavicle", (-1.0, 0.0, 0.0), 0.28, (180, 30, 90), _R3, ((-90, 60), (-90, 90), (-90, 90))),
    "rradius": ("rhumerus", (-1.0, 0.0, 0.0), 0.19, (180, 30, 90), ("rx",), ((-10, 170),)),
    "rwrist": ("rradius", (-1.0, 0.0, 0.0), 0.095, (0, -90, -90), ("ry",), ((-180, 0),)),
    "rhand": ("rwrist", (-1.0, 0.0, 0.0), 0.04, (0, -90, -90), ("rx", "rz"), ((-90, 90), (-20, 20))),
    "rfingers": ("rhand", (-1.0, 0.0, 0.0), 0.032, (0, -90, -90), ("rx",), ((0, 90),)),
    "rthumb": ("rhand", (-0.707, 0.0, 0.707), 0.045, (-90, -45, 0), ("rx", "rz"), ((-45, 45), (-45, 45))),
}


def demo_skeleton(stature: float = 1.75) -> Skeleton:
    """A CMU-compatible skeleton (CMU bone names, dofs, axes; units: length 0.45, degrees)."""
    units = Units(mass=1.0, length=0.45, angle="deg")
    scale = stature / 1.75 / units.to_metres  # metres -> file units
    bones, parent = {}, {}
    for i, (name, (par, direction, length, axis, dofs, limits)) in enumerate(_BONES.items(), start=1):
        d = np.asarray(direction, dtype=float)
        d /= np.linalg.norm(d)
        bones[name] = Bone(id=i, name=name, direction=tuple(float(x) for x in d), length=round(length * scale, 5),
                           axis=tuple(float(a) for a in axis), axis_order="XYZ", dofs=tuple(dofs),
                           limits=tuple((float(lo), float(hi)) for lo, hi in limits))
        parent[name] = par
    return Skeleton(name="naturalness-demo", units=units, root=Root(), bones=bones, parent=parent,
                    documentation="CMU-compatible skeleton made by naturalness_addon.synth (no CMU data)")


def walk(skeleton: Skeleton, *, seconds: float = 6.0, frame_rate: float = 120.0, cycle: float = 1.1,
         speed: float = 1.3, seed: int = 0) -> Motion:
    """A procedural straight walk along +Z at ``speed`` m/s, in ``skeleton``'s AMC channels (degrees)."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * frame_rate))
    t = np.arange(n) / frame_rate
    phase = 2 * np.pi * t / cycle
    sway = rng.normal(scale=0.3, size=(n, 1)).cumsum(axis=0) * 0.02  # slow natural drift
    s, c = np.sin, np.cos
    ch: dict[str, np.ndarray] = {}
    to_units = 1.0 / INCH * skeleton.units.length

    def put(bone, *cols):
        ch[bone] = np.stack([np.broadcast_to(np.asarray(col, dtype=float), (n,)) for col in cols], axis=1)

    hip_height = 0.93 - 0.02 * c(2 * phase)
    put("root", 0.03 * s(phase) * to_units, hip_height * to_units, speed * t * to_units,
        2.0 * s(2 * phase), 4.0 * s(phase), 2.5 * s(phase))
    put("lowerback", 4 + 2 * s(2 * phase), -2.0 * s(phase), 1.0 * s(phase))
    put("upperback", 1.5 + 0.5 * s(2 * phase), -1.5 * s(phase), 0.5 * s(phase))
    put("thorax", 0.5, -1.5 * s(phase), 0.3 * s(phase))
    put("lowerneck", -8 + 1.0 * s(2 * phase), 2.0 * s(phase) + sway[:, 0], 0.5)
    put("upperneck", 4 + 0.5 * s(2 * phase), 1.0 * s(phase), 0.0)
    put("head", 2.0, 0.5 * s(phase), 0.0)
    for side, sign, off in (("l", 1.0, 0.0), ("r", -1.0, np.pi)):
        p = phase + off
        put(f"{side}femur", -12 - 22 * s(p), 2 * sign * s(p), sign * (-19 + 2 * c(p)))
        put(f"{side}tibia", 22 + 20 * s(p + 0.9) + 12 * s(2 * p + 0.6))
        put(f"{side}foot", -6 + 12 * s(p - 0.4), sign * -4.0)
        put(f"{side}toes", 8 * np.maximum(0, s(p - 1.2)))
        put(f"{side}clavicle", np.zeros(n), sign * 0.0 - 2 * s(p) * sign)
        put(f"{side}humerus", -38 - 14 * s(p + np.pi), sign * 10.0, sign * 84.0)
        put(f"{side}radius", 25 + 8 * s(p + np.pi + 0.4))
        put(f"{side}wrist", -12.0 * np.ones(n))
        put(f"{side}hand", -15.0 + 2 * s(p), sign * 2.0)
        put(f"{side}fingers", 7.0 * np.ones(n))
        put(f"{side}thumb", 5.0 * np.ones(n), sign * 10.0)
    layout = dict(skeleton.channel_layout())
    ordered = {b: ch[b] for b in layout if b in ch}
    return Motion(channels=ordered, dofs={b: layout[b] for b in ordered}, frame_numbers=np.arange(1, n + 1),
                  angle_unit="deg", frame_rate=frame_rate, comments=["# procedural walk made by naturalness_addon.synth"])


def break_motion(motion: Motion, *, start: int, end: int, seed: int = 1) -> tuple[Motion, dict]:
    """A broken copy: between clip frames ``start`` and ``end`` the left knee locks straight and the right
    arm jitters. Returns the motion and the ground truth (bones and frames altered)."""
    rng = np.random.default_rng(seed)
    out = motion.copy()
    sel = (out.frame_numbers >= start) & (out.frame_numbers <= end)
    out.channels["ltibia"][sel, 0] = -2.0
    for bone in ("rhumerus", "rradius"):
        out.channels[bone][sel] += rng.normal(scale=12.0, size=out.channels[bone][sel].shape)
    return out, {"bones": ["ltibia", "rhumerus", "rradius"], "frames": [int(start), int(end)]}
