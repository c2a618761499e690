"""Generators of unnatural motion, one per kind of defect, each with graded severity and exact ground truth.

Every generator has the signature ``generator(skeleton, motion, severity, rng, donors=()) -> Defect``:
it works on the AMC channel values of a ``core.amc.Motion`` (degrees, 120 Hz), never changes its input,
and returns the altered copy with a :class:`GroundTruth` naming which bones and which frames it changed.
``severity`` is 1, 2 or 3 (subtle to gross). ``donors`` are other natural clips of the same subject (for
transitions and limb transplants). All random choices are drawn before severity is applied, so the same
``rng`` state gives the same bones and frames at every severity: ranges grow and amplitudes scale, and
the change grows monotonically with severity.

Ground truth: ``bones`` and ``frames`` (inclusive ranges of the OUTPUT clip's frame numbers) are where the
defect is, and are exactly the channel values it changed, except the documented ``knock_on`` changes
(e.g. the root offset that a foot-skating drift leaves for the rest of the clip, or the donor motion after
a transition). The models see motion decimated to 30 Hz (every fourth frame), so short defects last at
least four 120 Hz frames, i.e. one frame at 30 Hz.

A defect must be visible: ``make_defect`` refuses (``DefectError``) one that moves no joint by more than
``INVISIBLE_DISPLACEMENT_M`` on any frame, the bound the invisible-noise positives stay under. A 10-degree
pop on a wrist moves the hand by millimetres; a stretch played backwards while the body stands still
changes nothing; a knee that barely bends barely swings out. The suite then takes the next source clip.

Categories follow Table 3.1 (Bad Motion Capture, Edited, Keyframed, Noise, Transition) plus two the
thesis names but did not measure: "Slowed" (§3.4) and "Other edits" (defects animators meet in edited
clips: frozen joints, foot skating, limb transplants, jitter, mirrored limb phase, time reversal).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..core.amc import Motion
from ..core.asf import ROTATION_DOFS, Skeleton
from ..core.cmu import JOINTS, LIMBS
from ..core.errors import NaturalnessError
from ..core.kinematics import axis_matrices, forward_kinematics
from ..core.rotations import axis_rotation, euler_to_matrix, matrix_to_euler, rotation_between

SEVERITIES = (1, 2, 3)
#: Below this change a channel value counts as unchanged (AMC files carry about 6 decimals).
CHANGE_TOLERANCE_DEG = 1e-6

CATEGORY_POSITIVE = "Positive"
CATEGORY_BAD_CAPTURE = "Bad Motion Capture"
CATEGORY_EDITED = "Edited"
CATEGORY_KEYFRAMED = "Keyframed"
CATEGORY_NOISE = "Noise"
CATEGORY_TRANSITION = "Transition"
CATEGORY_SLOWED = "Slowed"
CATEGORY_OTHER = "Other edits"
CATEGORIES = (CATEGORY_POSITIVE, CATEGORY_BAD_CAPTURE, CATEGORY_EDITED, CATEGORY_KEYFRAMED, CATEGORY_NOISE,
              CATEGORY_TRANSITION, CATEGORY_SLOWED, CATEGORY_OTHER)

#: Limbs a local defect may pick (the six of Fig. 3.1(b)), and the two-bone chains IK can re-solve.
ARM_LEG_LIMBS = ("right_arm", "left_arm", "right_leg", "left_leg")
TWO_BONE_CHAINS = {"right_arm": ("rhumerus", "rradius"), "left_arm": ("lhumerus", "lradius"),
                   "right_leg": ("rfemur", "rtibia"), "left_leg": ("lfemur", "ltibia")}
OPPOSITE_LIMB = {"right_arm": "left_arm", "left_arm": "right_arm", "right_leg": "left_leg", "left_leg": "right_leg"}
#: Invisible-noise positives: every joint's rotation dofs move by at most this much (degrees), smoothly.
SMALL_NOISE_DEG = 0.25
#: ... and the documented visibility threshold the tests check it against (metres, any joint, any frame):
#: well under the 14 mm diameter of a CMU marker, the capture's own resolution.
INVISIBLE_DISPLACEMENT_M = 0.01
#: A good transition's poses differ by at most this root-sum-square over the 18 joints' rotation channels
#: (degrees): about 9 degrees per channel, blended over a second with matching velocities.
GOOD_TRANSITION_MAX_DISTANCE_DEG = 60.0


class DefectError(NaturalnessError, ValueError):
    """A defect that cannot be made on this clip (too short, a bone missing, no donor clip...)."""


@dataclass
class GroundTruth:
    kind: str
    category: str
    severity: int
    natural: bool
    bones: tuple[str, ...]  # ASF bones (or "root") the defect altered
    frames: list[tuple[int, int]]  # inclusive ranges of output frame numbers the defect altered
    localised_bones: bool  # a few bones, not the whole body (bone localisation is scored)
    localised_frames: bool  # part of the clip, not all of it (time localisation is scored)
    knock_on: list[dict] = field(default_factory=list)  # {bones, frames, why}: documented extra changes
    params: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"kind": self.kind, "category": self.category, "severity": self.severity,
                "natural": self.natural, "bones": list(self.bones),
                "frames": [[int(a), int(b)] for a, b in self.frames],
                "localised_bones": self.localised_bones, "localised_frames": self.localised_frames,
                "knock_on": [{"bones": list(k["bones"]), "frames": [[int(a), int(b)] for a, b in k["frames"]],
                              "why": k["why"]} for k in self.knock_on],
                "params": _plain(self.params)}


@dataclass
class Defect:
    motion: Motion
    truth: GroundTruth


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float):
        return round(value, 6)
    return value


# ------------------------------------------------------------------------------------------ helpers
def wrap_deg(d):
    """Angles (degrees) wrapped into [-180, 180)."""
    return (np.asarray(d, dtype=np.float64) + 180.0) % 360.0 - 180.0


def _rotation_order(motion: Motion, bone: str) -> str:
    return "".join(d[1].upper() for d in motion.dofs[bone] if d in ROTATION_DOFS)


def _present(motion: Motion, bones) -> tuple[str, ...]:
    return tuple(b for b in bones if motion.rotation_columns(b))


def _ranges(indices, motion: Motion) -> list[tuple[int, int]]:
    """Inclusive frame-number ranges of sorted frame indices."""
    idx = np.unique(np.asarray(indices, dtype=np.int64))
    if idx.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[cuts + 1]]
    ends = np.r_[idx[cuts], idx[-1]]
    numbers = motion.frame_numbers
    return [(int(numbers[a]), int(numbers[b])) for a, b in zip(starts, ends)]


def _span(rng: np.random.Generator, n: int, length: int, margin: int = 0) -> int:
    """A random first index for a range of ``length`` frames inside ``n`` (``margin`` kept at both ends)."""
    hi = n - length - margin
    if hi < margin:
        raise DefectError(f"expected a clip of at least {length + 2 * margin} frames for this defect, found {n}")
    return int(rng.integers(margin, hi + 1))


def _envelope(length: int, ramp: int) -> np.ndarray:
    """Weights (length,) rising smoothly to 1 over ``ramp`` frames and falling back: positive everywhere."""
    ramp = max(0, min(ramp, length // 2))
    w = np.ones(length)
    if ramp:
        up = np.sin(0.5 * np.pi * np.arange(1, ramp + 1) / (ramp + 1)) ** 2
        w[:ramp] = up
        w[length - ramp:] = up[::-1]
    return w


def _frames(seconds: float, rate: float) -> int:
    return max(1, int(round(seconds * rate)))


def _truth(kind, severity, bones, frames, *, localised_bones=True, localised_frames=True, knock_on=(), **params):
    spec = DEFECTS[kind]
    return GroundTruth(kind=kind, category=spec.category, severity=int(severity), natural=spec.natural,
                       bones=tuple(bones), frames=list(frames), localised_bones=localised_bones,
                       localised_frames=localised_frames, knock_on=list(knock_on), params=dict(params))


def _check_severity(severity) -> int:
    if severity not in SEVERITIES:
        raise DefectError(f"expected a severity among {SEVERITIES}, found {severity!r}")
    return int(severity)


def _pick_limb(rng, motion, limbs=tuple(LIMBS)) -> tuple[str, tuple[str, ...]]:
    limb = limbs[int(rng.integers(len(limbs)))]
    bones = _present(motion, LIMBS[limb])
    if not bones:
        raise DefectError(f"expected the bones of {limb} ({', '.join(LIMBS[limb])}) in the clip, found none")
    return limb, bones


def _add_to_rotations(out: Motion, bones, start: int, delta: np.ndarray) -> None:
    """Add ``delta`` (L, total rotation dofs of ``bones``) to their rotation channels from ``start``."""
    col = 0
    for bone in bones:
        cols = out.rotation_columns(bone)
        out.channels[bone][start:start + delta.shape[0], cols] += delta[:, col:col + len(cols)]
        col += len(cols)


def _n_rotation_dofs(motion, bones) -> int:
    return sum(len(motion.rotation_columns(b)) for b in bones)


def _unwrapped(values: np.ndarray) -> np.ndarray:
    return np.unwrap(values, period=360.0, axis=0)


def _bone_local_rotation(motion: Motion, bone: str, index) -> np.ndarray:
    """(k, 3, 3) the dof rotation M of ``bone`` at frames ``index``."""
    cols = motion.rotation_columns(bone)
    return euler_to_matrix(np.radians(motion.channels[bone][index][:, cols]), _rotation_order(motion, bone))


def _set_bone_rotation(out: Motion, bone: str, index: np.ndarray, m: np.ndarray) -> None:
    """Write dof rotations ``m`` (k, 3, 3) of a 3-dof bone, the Euler angles nearest the old values."""
    cols = out.rotation_columns(bone)
    if len(cols) != 3:
        raise DefectError(f"expected a bone with three rotation dofs, found {bone} with {len(cols)}")
    old = out.channels[bone][index][:, cols]
    new = np.degrees(matrix_to_euler(m, _rotation_order(out, bone)))
    out.channels[bone][np.ix_(index, cols)] = old + wrap_deg(new - old)


# -------------------------------------------------------------------------------------- positives
def natural(skeleton, motion, severity=1, rng=None, donors=()) -> Defect:
    """The held-out natural clip itself."""
    return Defect(motion.copy(), _truth("natural", severity, (), [], localised_bones=False, localised_frames=False))


def small_noise(skeleton, motion, severity=1, rng=None, donors=()) -> Defect:
    """Smooth (0.5-1 Hz) noise of at most 0.25 degrees (``SMALL_NOISE_DEG``) on every joint's rotation
    dofs, the whole clip: natural by the thesis's standard, below the visibility threshold (no joint
    moves by 1 cm, ``INVISIBLE_DISPLACEMENT_M``)."""
    severity = _check_severity(severity)
    rng = np.random.default_rng() if rng is None else rng
    out = motion.copy()
    bones = _present(motion, JOINTS)
    n = motion.n_frames
    t = np.arange(n) / motion.frame_rate
    noise = _perlin(rng, t, _n_rotation_dofs(motion, bones), base_hz=0.5, octaves=2)
    _add_to_rotations(out, bones, 0, SMALL_NOISE_DEG * noise)
    return Defect(out, _truth("small_noise", severity, bones, _ranges(np.arange(n), motion),
                              localised_bones=False, localised_frames=False, amplitude_deg=SMALL_NOISE_DEG))


# ------------------------------------------------------------------------------------------- noise
def _perlin(rng, t: np.ndarray, channels: int, *, base_hz: float, octaves: int = 3) -> np.ndarray:
    """1-D gradient (Perlin) noise, ``octaves`` octaves of persistence 1/2, scaled so max |value| = 1."""
    total = np.zeros((t.size, channels))
    for o in range(octaves):
        x = t * base_hz * 2 ** o + rng.uniform(0.1, 0.9)  # off the lattice, where the noise is zero
        cells = int(np.floor(x.max())) + 2
        grads = rng.uniform(-1.0, 1.0, (cells + 1, channels))
        i = np.floor(x).astype(int)
        f = (x - i)[:, None]
        fade = f * f * f * (f * (f * 6 - 15) + 10)
        a = grads[i] * f
        b = grads[i + 1] * (f - 1.0)
        total += (a + fade * (b - a)) * 0.5 ** o
    peak = np.abs(total).max(axis=0, keepdims=True)
    return total / np.where(peak > 0, peak, 1.0)


def sinusoidal_noise(skeleton, motion, severity, rng, donors=()) -> Defect:
    """Sinusoids (1-3 Hz, random phases) on one limb's rotation dofs for 3 s: Perlin's modulated sines."""
    severity = _check_severity(severity)
    limb, bones = _pick_limb(rng, motion)
    rate = motion.frame_rate
    length = _frames(3.0, rate)
    start = _span(rng, motion.n_frames, length)
    k = _n_rotation_dofs(motion, bones)
    freq = rng.uniform(1.0, 3.0, k)
    phase = rng.uniform(0, 2 * np.pi, k)
    amplitude = (4.0, 8.0, 16.0)[severity - 1]
    t = np.arange(length)[:, None] / rate
    delta = amplitude * np.sin(2 * np.pi * freq * t + phase) * _envelope(length, _frames(0.25, rate))[:, None]
    delta[np.abs(delta) < 1e-3] = 1e-3  # a zero crossing on a frame still counts as altered
    out = motion.copy()
    _add_to_rotations(out, bones, start, delta)
    return Defect(out, _truth("sinusoidal_noise", severity, bones, _ranges(np.arange(start, start + length), motion),
                              limb=limb, amplitude_deg=amplitude))


def perlin_noise(skeleton, motion, severity, rng, donors=()) -> Defect:
    """Perlin gradient noise (2 Hz base, 3 octaves) on one limb's rotation dofs for 3 s."""
    severity = _check_severity(severity)
    limb, bones = _pick_limb(rng, motion)
    rate = motion.frame_rate
    length = _frames(3.0, rate)
    start = _span(rng, motion.n_frames, length)
    noise = _perlin(rng, np.arange(length) / rate, _n_rotation_dofs(motion, bones), base_hz=2.0)
    amplitude = (5.0, 10.0, 20.0)[severity - 1]
    delta = amplitude * noise * _envelope(length, _frames(0.25, rate))[:, None]
    delta[np.abs(delta) < 1e-3] = 1e-3
    out = motion.copy()
    _add_to_rotations(out, bones, start, delta)
    return Defect(out, _truth("perlin_noise", severity, bones, _ranges(np.arange(start, start + length), motion),
                              limb=limb, amplitude_deg=amplitude))


def jitter(skeleton, motion, severity, rng, donors=()) -> Defect:
    """White (per-frame) noise on one limb's rotation dofs for 2 s: a shaking limb."""
    severity = _check_severity(severity)
    limb, bones = _pick_limb(rng, motion)
    rate = motion.frame_rate
    length = _frames(2.0, rate)
    start = _span(rng, motion.n_frames, length)
    white = rng.standard_normal((length, _n_rotation_dofs(motion, bones)))
    white[np.abs(white) < 1e-3] = 1e-3
    sigma = (1.0, 2.0, 4.0)[severity - 1]
    out = motion.copy()
    _add_to_rotations(out, bones, start, sigma * white)
    return Defect(out, _truth("jitter", severity, bones, _ranges(np.arange(start, start + length), motion),
                              limb=limb, sigma_deg=sigma))


# ------------------------------------------------------------------------------------ edited (IK)
def ik_limb_edit(skeleton, motion, severity, rng, donors=()) -> Defect:
    """Move a hand or foot target away from its path for 2 s and re-solve the two-bone limb analytically.

    The knee or elbow hinge is re-bent to reach the new distance (law of cosines on the hinge axis, within
    the ASF limits), then the upper bone is turned by the smallest rotation that aims the chain at the
    target. The rest of the body keeps its channel values, so a planted foot slides and the posture loses
    its balance, as in a careless IK edit. Offset: 6, 12, 24 cm.
    """
    severity = _check_severity(severity)
    limb = ARM_LEG_LIMBS[int(rng.integers(len(ARM_LEG_LIMBS)))]
    upper, lower = TWO_BONE_CHAINS[limb]
    rate = motion.frame_rate
    length = _frames(2.0, rate)
    start = _span(rng, motion.n_frames, length)
    direction = rng.normal(size=3)
    if limb.endswith("leg"):
        direction[1] *= 0.3  # mostly along the floor: the foot slides
    direction /= np.linalg.norm(direction)
    offset_m = (0.06, 0.12, 0.24)[severity - 1]
    index = np.arange(start, start + length)
    env = _envelope(length, _frames(0.4, rate))
    out = motion.copy()
    solve_two_bone(skeleton, out, upper, lower, index, env[:, None] * offset_m * direction[None])
    bones = _changed_bones(motion, out, (upper, lower))
    return Defect(out, _truth("ik_limb_edit", severity, bones, _ranges(index, motion), limb=limb,
                              offset_m=offset_m, direction=direction.tolist()))


def solve_two_bone(skeleton: Skeleton, motion: Motion, upper: str, lower: str, index: np.ndarray,
                   offset_m: np.ndarray) -> None:
    """In place: re-solve ``upper`` (3 dofs) and the hinge ``lower`` (1 dof) so that the end of ``lower``
    moves by ``offset_m`` (k, 3) metres at frames ``index`` (the target is clamped to the reachable range)."""
    sub = motion.take(index)
    fk = forward_kinematics(skeleton, sub)
    iu, il = fk.index(upper), fk.index(lower)
    hip, knee, ankle = fk.starts[:, iu], fk.ends[:, iu], fk.ends[:, il]
    target = ankle + offset_m
    axis = fk.rotations[:, il, :, 0]  # the hinge dof is the lower bone's local x axis
    cols = motion.rotation_columns(lower)
    if len(cols) != 1 or motion.dofs[lower][cols[0]] != "rx":
        raise DefectError(f"expected {lower} to be a hinge with the single dof rx, found {motion.dofs[lower]}")
    h, s = hip - knee, ankle - knee
    s_par = np.sum(s * axis, 1, keepdims=True) * axis
    s_perp = s - s_par
    a_coef = np.sum(h * s_perp, 1)
    b_coef = np.sum(h * np.cross(axis, s_perp), 1)
    d2 = np.sum((target - hip) ** 2, 1)
    c = 0.5 * (np.sum(s * s, 1) + np.sum(h * h, 1) - d2) - np.sum(h * s_par, 1)
    r = np.hypot(a_coef, b_coef)
    psi = np.arctan2(b_coef, a_coef)
    spread = np.arccos(np.clip(c / np.maximum(r, 1e-12), -1.0, 1.0))
    phi_a, phi_b = psi + spread, psi - spread
    phi = np.where(np.abs(wrap_deg(np.degrees(phi_a))) <= np.abs(wrap_deg(np.degrees(phi_b))), phi_a, phi_b)
    old = motion.channels[lower][index, cols[0]]
    new = old + wrap_deg(np.degrees(phi))
    limits = skeleton.bones[lower].limits
    if limits:
        new = np.clip(new, limits[0][0], limits[0][1])
    phi = np.radians(new - old)
    motion.channels[lower][index, cols[0]] = new
    # the ankle after the hinge moved (Rodrigues about the hinge axis), then aim the chain at the target
    cos, sin = np.cos(phi)[:, None], np.sin(phi)[:, None]
    s_new = s_par + cos * s_perp + sin * np.cross(axis, s_perp)
    rot = rotation_between(knee + s_new - hip, target - hip)  # world rotation about the hip
    w_upper = fk.rotations[:, iu]
    m_upper = _bone_local_rotation(motion, upper, index)
    # W' = R W = P M'  with  P = W M^-1  =>  M' = M W^T R W
    m_new = m_upper @ np.swapaxes(w_upper, 1, 2) @ rot @ w_upper
    _set_bone_rotation(motion, upper, index, m_new)


def _changed_bones(before: Motion, after: Motion, bones) -> tuple[str, ...]:
    return tuple(b for b in bones if np.any(np.abs(wrap_deg(after.channels[b] - before.channels[b])) > CHANGE_TOLERANCE_DEG))


# ---------------------------------------------------------------------------------------- keyframed
def keyframed(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A beginner's keyframing: keys copied from the clip every 0.33, 0.67 or 1 s on every channel, with
    cubic-spline in-betweens (the keys' timing ignores the motion's extremes, so arcs are cut short)."""
    from scipy.interpolate import CubicSpline

    severity = _check_severity(severity)
    n = motion.n_frames
    spacing = _frames((1 / 3, 2 / 3, 1.0)[severity - 1], motion.frame_rate)
    phase = rng.uniform(0.0, 1.0)
    first = int(phase * spacing)
    keys = np.unique(np.r_[0, np.arange(first, n, spacing), n - 1])
    if keys.size < 4:
        raise DefectError(f"expected a clip of at least {3 * spacing} frames to keyframe, found {n}")
    out = motion.copy()
    frames = np.arange(n)
    for bone, values in motion.channels.items():
        rot = np.array([d in ROTATION_DOFS for d in motion.dofs[bone]])
        unwrapped = np.where(rot, _unwrapped(values), values)
        spline = CubicSpline(keys, unwrapped[keys], axis=0)(frames)
        # back to the clip's own representation (the unwrap added whole turns)
        out.channels[bone] = spline - (unwrapped - values)
        out.channels[bone][keys] = values[keys]
    in_between = np.setdiff1d(frames, keys)  # the keys themselves are the clip's own values
    return Defect(out, _truth("keyframed", severity, _changed_bones(motion, out, motion.channels),
                              _ranges(in_between, motion),
                              localised_bones=False, localised_frames=False, key_spacing_frames=spacing,
                              keys=int(keys.size)))


# --------------------------------------------------------------------------------------- transition
def _pose_vectors(motion: Motion) -> np.ndarray:
    bones = _present(motion, JOINTS)
    return np.concatenate([motion.channels[b][:, motion.rotation_columns(b)] for b in bones], axis=1)


def _heading(motion: Motion, skeleton: Skeleton, i: int) -> float:
    c_root = axis_matrices(skeleton)["root"]
    w = c_root @ _bone_local_rotation(motion, "root", np.array([i]))[0]
    return float(np.arctan2(w[0, 2], w[2, 2]))


def bad_transition(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A blend from this clip into a donor clip between distant poses whose velocities disagree.

    At a random frame ``t`` of the middle third, the donor frame is taken at the 50th, 80th or 97th
    percentile of (pose distance + velocity disagreement) over the donor's frames; the root is aligned
    (position on the floor and heading), and the channels are blended over 0.5, 0.3 or 0.15 s. The
    defect is the blend window; the donor motion after it is a documented knock-on change.
    """
    severity = _check_severity(severity)
    return _transition("bad_transition", severity, skeleton, motion, rng, donors,
                       quantile=(0.5, 0.8, 0.97)[severity - 1], blend_seconds=(0.5, 0.3, 0.15)[severity - 1])


def good_transition(skeleton, motion, severity=1, rng=None, donors=()) -> Defect:
    """A positive: the same blend into a donor clip, but at the pair of frames (clip frame in the middle
    third, donor frame) whose poses and velocities match best among those within ``GOOD_TRANSITION_MAX_DISTANCE_DEG`` of the pose, and over 1 s: what the
    commonly accepted metric of thesis §3.1 passes (joint-angle change below a threshold); the thesis
    counts the transitions judged good among its positives. No donor frame close enough: a DefectError."""
    severity = _check_severity(severity)
    rng = np.random.default_rng() if rng is None else rng
    return _transition("good_transition", severity, skeleton, motion, rng, donors, quantile=0.0, blend_seconds=1.0,
                       max_distance=GOOD_TRANSITION_MAX_DISTANCE_DEG, search=True)


def _transition(kind, severity, skeleton, motion, rng, donors, *, quantile: float, blend_seconds: float,
                max_distance: float = np.inf, search: bool = False) -> Defect:
    """Blend at frame ``t`` of the middle third (random, or with ``search`` the best-matching one on an
    8-frame grid) into the donor frame, over all donors long enough, at ``quantile`` of (pose distance +
    velocity disagreement, each normalised by its median) among the frames within ``max_distance``."""
    n, rate = motion.n_frames, motion.frame_rate
    lo, hi = n // 3, max(n // 3 + 1, 2 * n // 3)
    t_random = int(rng.integers(lo, hi))
    times = np.arange(lo, hi, 8) if search else np.array([t_random])
    longest_rest = n - int(times.min())
    usable = [m for m in donors if m.n_frames >= longest_rest + 2 + 60]
    if not usable:
        _pick_donor(rng, donors, longest_rest + 2 + 60)  # raises the clear error
    pa = _pose_vectors(motion)
    dist, disagree, where = [], [], []
    for j, donor in enumerate(usable):
        candidates = np.arange(1, donor.n_frames - longest_rest, 2 if search else 1)  # 60 Hz is fine enough
        pose = _pose_vectors(donor)
        pb = pose[candidates]
        vb = wrap_deg(pose[candidates + 1] - pose[candidates - 1])
        for t in times:
            va = wrap_deg(pa[min(t + 1, n - 1)] - pa[t - 1])  # central differences over two frames, both clips
            dist.append(np.sqrt(np.sum(wrap_deg(pb - pa[t]) ** 2, 1)))
            disagree.append(np.sqrt(np.sum(wrap_deg(vb - va) ** 2, 1)))
            where.append(np.stack([np.full(candidates.size, t), np.full(candidates.size, j), candidates], 1))
    dist, disagree, where = np.concatenate(dist), np.concatenate(disagree), np.concatenate(where)
    badness = dist / (np.median(dist) + 1e-9) + disagree / (np.median(disagree) + 1e-9)
    close = np.flatnonzero(dist <= max_distance)
    if close.size == 0:
        raise DefectError(f"expected a donor pose within {max_distance:g} degrees (root-sum-square over the joints' "
                          f"channels) of the clip's middle third, found none nearer than {dist.min():.0f}")
    pick = int(close[np.argsort(badness[close], kind="stable")[int(quantile * (close.size - 1))]])
    t, donor, u = int(where[pick, 0]), usable[int(where[pick, 1])], int(where[pick, 2])
    rest = n - t
    blend = min(_frames(blend_seconds, rate), rest - 1)
    aligned = _align_root(skeleton, donor.take(np.arange(u, u + rest)), motion, t)
    out = motion.copy()
    weight = np.ones(rest)
    k = np.arange(blend)
    weight[:blend] = 0.5 - 0.5 * np.cos(np.pi * (k + 1) / (blend + 1))
    for bone, values in motion.channels.items():
        a = values[t:]
        b = aligned.channels[bone]
        rot = np.array([d in ROTATION_DOFS for d in motion.dofs[bone]])
        diff = np.where(rot, wrap_deg(b - a), b - a)
        out.channels[bone][t:] = a + weight[:, None] * diff
    window = np.arange(t, t + blend)
    bones = _changed_bones(motion, out, motion.channels)
    return Defect(out, _truth(kind, severity, bones, _ranges(window, motion), localised_bones=False,
                              knock_on=[{"bones": bones, "frames": _ranges(np.arange(t + blend, n), motion),
                                         "why": "the donor's motion after the blend"}],
                              donor=donor.path, donor_frame=int(donor.frame_numbers[u]), blend_frames=blend,
                              pose_distance_deg=float(dist[pick]), velocity_disagreement_deg=float(disagree[pick])))


def _pick_donor(rng, donors, frames: int) -> Motion:
    """A random donor clip among those of at least ``frames`` frames."""
    long_enough = [m for m in donors if m.n_frames >= frames]
    if not long_enough:
        raise DefectError(f"expected a donor clip of at least {frames} frames, found "
                          f"{'none' if not donors else 'only ' + ', '.join(str(m.n_frames) for m in donors[:5])}")
    return long_enough[int(rng.integers(len(long_enough)))]


def _align_root(skeleton: Skeleton, part: Motion, motion: Motion, t: int) -> Motion:
    """``part`` turned about the vertical and moved on the floor so that its first frame's root sits on
    ``motion``'s frame ``t`` (height and tilt are the donor's own)."""
    out = part.copy()
    yaw = _heading(motion, skeleton, t) - _heading(part, skeleton, 0)
    turn = axis_rotation("Y", yaw)
    c_root = axis_matrices(skeleton)["root"]
    m = _bone_local_rotation(part, "root", np.arange(part.n_frames))
    w_new = turn[None] @ c_root[None] @ m
    cols = part.rotation_columns("root")
    old = part.channels["root"][:, cols]
    new = np.degrees(matrix_to_euler(c_root.T[None] @ w_new, _rotation_order(part, "root")))
    out.channels["root"][:, cols] = old + wrap_deg(new - old)
    dofs = part.dofs["root"]
    if all(d in dofs for d in ("tx", "ty", "tz")):
        ix, iy, iz = dofs.index("tx"), dofs.index("ty"), dofs.index("tz")
        p = part.channels["root"][:, [ix, iy, iz]].copy()
        p0 = p[0].copy()
        rel = (p - p0) @ turn.T
        anchor = motion.channels["root"][t, [ix, iy, iz]]
        out.channels["root"][:, ix] = rel[:, 0] + anchor[0]
        out.channels["root"][:, iz] = rel[:, 2] + anchor[2]
        out.channels["root"][:, iy] = p[:, 1]
    return out


# ------------------------------------------------------------------------------ bad motion capture
def knee_not_extending(skeleton, motion, severity, rng, donors=()) -> Defect:
    """One knee never straightens beyond 15, 30 or 45 degrees of flexion (a bad IK solve of the markers)."""
    severity = _check_severity(severity)
    bone = ("rtibia", "ltibia")[int(rng.integers(2))]
    floor = (15.0, 30.0, 45.0)[severity - 1]
    col = motion.rotation_columns(bone)[0]
    out = motion.copy()
    values = motion.channels[bone][:, col]
    changed = np.flatnonzero(values < floor - CHANGE_TOLERANCE_DEG)
    if changed.size == 0:
        raise DefectError(f"expected {bone} to extend beyond {floor} degrees somewhere, found it never does")
    out.channels[bone][:, col] = np.maximum(values, floor)
    return Defect(out, _truth("knee_not_extending", severity, (bone,), _ranges(changed, motion),
                              min_flexion_deg=floor))


def knee_swing_out(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A hip twist that grows with knee flexion (15, 30, 45 degrees at 80 degrees of flexion and beyond),
    so a bent knee swings out to the side: markers near a singular, bent chain."""
    severity = _check_severity(severity)
    side = ("r", "l")[int(rng.integers(2))]
    femur, tibia = side + "femur", side + "tibia"
    flex = motion.channel(tibia, "rx")
    gain = np.clip((flex - 20.0) / 60.0, 0.0, 1.0)
    changed = np.flatnonzero(gain > 0)
    if changed.size == 0:
        raise DefectError(f"expected the knee ({tibia}) to bend beyond 20 degrees somewhere, found it never does")
    twist = (15.0, 30.0, 45.0)[severity - 1] * (1.0 if side == "r" else -1.0)
    out = motion.copy()
    out.channels[femur][:, motion.dofs[femur].index("ry")] += twist * gain
    return Defect(out, _truth("knee_swing_out", severity, (femur,), _ranges(changed, motion), max_twist_deg=twist))


def pops(skeleton, motion, severity, rng, donors=()) -> Defect:
    """Three one-frame pops (4 frames at 120 Hz = one 30 Hz frame) of 10, 20 or 40 degrees on one joint."""
    severity = _check_severity(severity)
    bones = _present(motion, JOINTS)
    bone = bones[int(rng.integers(len(bones)))]
    cols = motion.rotation_columns(bone)
    n = motion.n_frames
    width = 4
    slots = np.sort(rng.choice(np.arange(width, n - 2 * width, 3 * width), size=3, replace=False))
    direction = rng.normal(size=len(cols))
    direction /= np.linalg.norm(direction)
    size = (10.0, 20.0, 40.0)[severity - 1]
    out = motion.copy()
    altered = []
    for s in slots:
        out.channels[bone][s:s + width, cols] += size * direction
        altered.extend(range(s, s + width))
    return Defect(out, _truth("pops", severity, (bone,), _ranges(altered, motion), magnitude_deg=size))


def flipped_joint(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A 180-degree twist error about a humerus or femur's own axis for 0.1, 0.3 or 1 s (a marker swap or
    an Euler flip in the solve): the limb below turns over, its elbow or knee bending the wrong way."""
    severity = _check_severity(severity)
    bone = ("rhumerus", "lhumerus", "rfemur", "lfemur")[int(rng.integers(4))]
    rate = motion.frame_rate
    longest = _frames(1.0, rate)
    start = _span(rng, motion.n_frames, longest)
    length = _frames((0.1, 0.3, 1.0)[severity - 1], rate)
    index = np.arange(start, start + length)
    c = axis_matrices(skeleton)[bone]
    along = c.T @ np.asarray(skeleton.bones[bone].direction)  # the bone's direction in its own frame
    twist = _axis_angle_matrix(along, np.pi)
    out = motion.copy()
    m = _bone_local_rotation(motion, bone, index)
    _set_bone_rotation(out, bone, index, m @ twist[None])
    return Defect(out, _truth("flipped_joint", severity, (bone,), _ranges(index, motion), twist_deg=180.0))


def euler_flip(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A second of a 3-dof joint written as its other Euler triple (rx+180, 180-ry, rz+180: the same
    rotation), then a moving-average filter of 5, 9 or 17 frames run over the raw channels (a cleaning
    step that ignores Euler flips): at both ends of the stretch the joint whirls through unrelated poses.

    Ground truth: the frames around both ends where the rotation really changed; the stretch between them
    holds the same rotation in other channel values (a documented knock-on change, invisible)."""
    severity = _check_severity(severity)
    candidates = [b for b in ("rhumerus", "lhumerus", "rfemur", "lfemur", "head") if len(motion.rotation_columns(b)) == 3]
    if not candidates:
        raise DefectError("expected a joint with three rotation dofs (humerus, femur or head), found none")
    bone = candidates[int(rng.integers(len(candidates)))]
    rate, n = motion.frame_rate, motion.n_frames
    widest = 8
    length = _frames(1.0, rate)
    a = _span(rng, n, length, margin=widest + 1)
    b = a + length - 1  # the flipped stretch is a .. b
    half = (2, 4, 8)[severity - 1]
    cols = motion.rotation_columns(bone)
    values = motion.channels[bone][:, cols].copy()
    flipped = values.copy()
    flipped[a:b + 1, 0] += 180.0
    flipped[a:b + 1, 1] = 180.0 - flipped[a:b + 1, 1]
    flipped[a:b + 1, 2] += 180.0
    zones = np.r_[np.arange(a - half, a + half), np.arange(b - half + 1, b + half + 1)]
    filtered = flipped.copy()
    for t in zones:  # only where the filter's window straddles an end of the stretch
        filtered[t] = flipped[t - half:t + half + 1].mean(axis=0)
    out = motion.copy()
    out.channels[bone][:, cols] = filtered
    interior = np.setdiff1d(np.arange(a, b + 1), zones)
    return Defect(out, _truth("euler_flip", severity, (bone,), _ranges(zones, motion),
                              knock_on=[{"bones": (bone,), "frames": _ranges(interior, motion),
                                         "why": "the same rotation written as the other Euler triple"}],
                              filter_frames=2 * half + 1))


def _axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


# -------------------------------------------------------------------------------------------- slowed
def slowed(skeleton, motion, severity, rng, donors=()) -> Defect:
    """The clip played 1.5, 2 or 3 times slower (the first 1/factor of it, resampled with cubic splines
    on unwrapped angles to the same number of frames): the thesis's known weakness (§3.4)."""
    from scipy.interpolate import CubicSpline

    severity = _check_severity(severity)
    factor = (1.5, 2.0, 3.0)[severity - 1]
    n = motion.n_frames
    source = np.arange(n)
    times = np.arange(n) / factor
    out = motion.copy()
    for bone, values in motion.channels.items():
        rot = np.array([d in ROTATION_DOFS for d in motion.dofs[bone]])
        unwrapped = np.where(rot, _unwrapped(values), values)
        out.channels[bone] = CubicSpline(source, unwrapped, axis=0)(times)
    return Defect(out, _truth("slowed", severity, _changed_bones(motion, out, motion.channels), _ranges(np.arange(1, n), motion),
                              localised_bones=False, localised_frames=False, factor=factor))


# ------------------------------------------------------------------------------------- other edits
def frozen_joint(skeleton, motion, severity, rng, donors=()) -> Defect:
    """One limb held at one pose for 0.5, 1 or 2 s (a dropped key or a locked IK handle), then snapping
    back to the clip over 0.1 s. The start is drawn among the limb's busiest moments."""
    severity = _check_severity(severity)
    limb, bones = _pick_limb(rng, motion)
    rate = motion.frame_rate
    n = motion.n_frames
    longest = _frames(2.0, rate)
    if n < longest + 2:
        raise DefectError(f"expected a clip of at least {longest + 2} frames to freeze a joint, found {n}")
    pose = np.concatenate([motion.channels[b][:, motion.rotation_columns(b)] for b in bones], axis=1)
    speed = np.r_[0.0, np.sqrt(np.sum(wrap_deg(np.diff(pose, axis=0)) ** 2, 1))]
    busy = np.convolve(speed, np.ones(longest), "valid")[: n - longest]
    top = np.argsort(-busy, kind="stable")[: max(1, busy.size // 4)]
    start = int(top[int(rng.integers(top.size))])
    length = _frames((0.5, 1.0, 2.0)[severity - 1], rate)
    back = min(_frames(0.1, rate), length - 2)
    weight = np.ones(length - 1)  # frames start+1 .. start+length-1: 1 = frozen
    weight[length - 1 - back:] = np.cos(0.5 * np.pi * np.arange(1, back + 1) / (back + 1)) ** 2
    out = motion.copy()
    index = np.arange(start + 1, start + length)
    for b in bones:
        cols = motion.rotation_columns(b)
        held = motion.channels[b][start, cols]
        now = motion.channels[b][np.ix_(index, cols)]
        out.channels[b][np.ix_(index, cols)] = now + weight[:, None] * wrap_deg(held - now)
    bones = _changed_bones(motion, out, bones)
    return Defect(out, _truth("frozen_joint", severity, bones, _ranges(index, motion), limb=limb,
                              seconds=length / rate))


def _planted(skeleton: Skeleton, motion: Motion) -> np.ndarray:
    """(F,) whether either foot is planted: a toe within 4 cm of its lowest (5th percentile) height and
    moving slower than 0.3 m/s on the floor."""
    fk = forward_kinematics(skeleton, motion)
    planted = np.zeros(motion.n_frames, dtype=bool)
    for toe in ("ltoes", "rtoes", "lfoot", "rfoot"):
        if toe not in fk.names:
            continue
        p = fk.ends[:, fk.index(toe)]
        low = p[:, 1] < np.percentile(p[:, 1], 5) + 0.04
        v = np.gradient(p[:, [0, 2]], 1 / motion.frame_rate, axis=0)
        planted |= low & (np.hypot(v[:, 0], v[:, 1]) < 0.3)
    return planted


def foot_skating(skeleton, motion, severity, rng, donors=()) -> Defect:
    """The root drifts on the floor at 0.15, 0.3 or 0.6 m/s during 2 s while a foot is planted (a root
    edit without foot constraints), so the planted foot skates. The root offset reached stays for the
    rest of the clip (a documented knock-on change: constant, it alters no velocity)."""
    severity = _check_severity(severity)
    dofs = motion.dofs.get("root", ())
    if not all(d in dofs for d in ("tx", "tz")):
        raise DefectError(f"expected root translation channels tx and tz, found {dofs}")
    rate, n = motion.frame_rate, motion.n_frames
    length = _frames(2.0, rate)
    start = _span(rng, n, length)
    angle = rng.uniform(0, 2 * np.pi)
    speed = (0.15, 0.3, 0.6)[severity - 1]
    planted = _planted(skeleton, motion)[start:start + length]
    if planted.mean() < 0.2:
        planted = np.ones(length, dtype=bool)  # no clear stance (a jump, a climb): drift throughout
    step = speed / rate / skeleton.units.to_metres  # ASF length units per frame
    drift = np.cumsum(planted) * step
    out = motion.copy()
    ix, iz = dofs.index("tx"), dofs.index("tz")
    moved = np.flatnonzero(drift > 0)
    first = start + int(moved[0])
    full = np.r_[drift, np.full(n - start - length, drift[-1])]
    out.channels["root"][start:, ix] += np.cos(angle) * full
    out.channels["root"][start:, iz] += np.sin(angle) * full
    drifting = start + np.flatnonzero(planted)
    return Defect(out, _truth("foot_skating", severity, ("root",), _ranges(drifting, motion),
                              knock_on=[{"bones": ("root",), "frames": _ranges(np.arange(first, n), motion),
                                         "why": "the root offset reached, kept for the rest of the clip"}],
                              speed_m_s=speed))


def limb_transplant(skeleton, motion, severity, rng, donors=()) -> Defect:
    """One limb's channels replaced by the same limb of a donor clip for 1, 2 or 4 s, cross-faded over
    0.1 s at both ends (a copy-paste across clips)."""
    severity = _check_severity(severity)
    rate, n = motion.frame_rate, motion.n_frames
    longest = _frames(4.0, rate)
    donor = _pick_donor(rng, donors, longest)
    limb, bones = _pick_limb(rng, motion, ARM_LEG_LIMBS + ("head_neck",))
    start = _span(rng, n, longest)
    offset = int(rng.integers(0, donor.n_frames - longest + 1))
    length = _frames((1.0, 2.0, 4.0)[severity - 1], rate)
    env = _envelope(length, _frames(0.1, rate))
    out = motion.copy()
    for b in bones:
        cols = motion.rotation_columns(b)
        here = motion.channels[b][start:start + length][:, cols]
        there = donor.channels[b][offset:offset + length][:, cols]
        out.channels[b][start:start + length, cols] = here + env[:, None] * wrap_deg(there - here)
    bones = _changed_bones(motion, out, bones)
    return Defect(out, _truth("limb_transplant", severity, bones,
                              _ranges(np.arange(start, start + length), motion), limb=limb, donor=donor.path,
                              donor_frame=int(donor.frame_numbers[offset])))


def mirror_rotation(skeleton: Skeleton, motion: Motion, source: str, target: str, index) -> np.ndarray:
    """Channel values for ``target`` that mirror ``source``'s rotation across the body's left-right
    (x = 0) plane: ``C_t^-1 S (C_s M_s C_s^-1) S C_t`` with ``S = diag(-1, 1, 1)``, as Euler angles in the
    target's dof order (a hinge keeps its one angle)."""
    axes = axis_matrices(skeleton)
    c_s, c_t = axes[source], axes[target]
    mirror = np.diag([-1.0, 1.0, 1.0])
    m_s = _bone_local_rotation(motion, source, index)
    m_t = c_t.T @ mirror @ c_s @ m_s @ c_s.T @ mirror @ c_t
    order = _rotation_order(motion, target)
    if len(order) == 3:
        return np.degrees(matrix_to_euler(m_t, order))
    full = np.degrees(matrix_to_euler(m_t, order + "".join(a for a in "XYZ" if a not in order)))
    return full[:, : len(order)]


def mirrored_phase(skeleton, motion, severity, rng, donors=()) -> Defect:
    """An arm or leg given the mirror image of the opposite limb's motion for 1, 2 or 4 s (cross-faded
    over 0.15 s), so that both arms (or legs) move in phase: a copy-and-mirror edit gone wrong."""
    severity = _check_severity(severity)
    limb = ARM_LEG_LIMBS[int(rng.integers(len(ARM_LEG_LIMBS)))]
    targets = _present(motion, LIMBS[limb])
    sources = _present(motion, LIMBS[OPPOSITE_LIMB[limb]])
    rate, n = motion.frame_rate, motion.n_frames
    start = _span(rng, n, _frames(4.0, rate))
    length = _frames((1.0, 2.0, 4.0)[severity - 1], rate)
    index = np.arange(start, start + length)
    env = _envelope(length, _frames(0.15, rate))
    out = motion.copy()
    for src, dst in zip(sources, targets):
        cols = motion.rotation_columns(dst)
        here = motion.channels[dst][np.ix_(index, cols)]
        there = mirror_rotation(skeleton, motion, src, dst, index)
        out.channels[dst][np.ix_(index, cols)] = here + env[:, None] * wrap_deg(there - here)
    bones = _changed_bones(motion, out, targets)
    return Defect(out, _truth("mirrored_phase", severity, bones, _ranges(index, motion), limb=limb))


def time_reversal(skeleton, motion, severity, rng, donors=()) -> Defect:
    """A segment of 0.5, 1 or 2 s played backwards, every channel; a linear correction keeps both ends of
    the segment in place so there is no jump, only velocities (and the root's travel) reversed."""
    severity = _check_severity(severity)
    rate, n = motion.frame_rate, motion.n_frames
    start = _span(rng, n, _frames(2.0, rate))
    length = 2 * (_frames((0.5, 1.0, 2.0)[severity - 1], rate) // 2)  # even: no frame stays on itself
    a, b = start, start + length - 1
    k = np.arange(length)[:, None]
    ramp = 1.0 - 2.0 * k / (length - 1)
    out = motion.copy()
    for bone, values in motion.channels.items():
        rot = np.array([d in ROTATION_DOFS for d in motion.dofs[bone]])
        u = np.where(rot, _unwrapped(values), values)
        seg = u[a:b + 1][::-1] + (u[a] - u[b]) * ramp
        out.channels[bone][a:b + 1] = seg - (u[a:b + 1] - values[a:b + 1])
    return Defect(out, _truth("time_reversal", severity, _changed_bones(motion, out, motion.channels),
                              _ranges(np.arange(a + 1, b), motion), localised_bones=False, seconds=(length - 1) / rate))


# -------------------------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class DefectSpec:
    kind: str
    category: str
    natural: bool
    generate: Callable[..., Defect]
    needs_donor: bool = False

    @property
    def description(self) -> str:
        return " ".join((self.generate.__doc__ or "").strip().split("\n\n")[0].split())


DEFECTS: dict[str, DefectSpec] = {s.kind: s for s in (
    DefectSpec("natural", CATEGORY_POSITIVE, True, natural),
    DefectSpec("small_noise", CATEGORY_POSITIVE, True, small_noise),
    DefectSpec("good_transition", CATEGORY_POSITIVE, True, good_transition, needs_donor=True),
    DefectSpec("ik_limb_edit", CATEGORY_EDITED, False, ik_limb_edit),
    DefectSpec("keyframed", CATEGORY_KEYFRAMED, False, keyframed),
    DefectSpec("sinusoidal_noise", CATEGORY_NOISE, False, sinusoidal_noise),
    DefectSpec("perlin_noise", CATEGORY_NOISE, False, perlin_noise),
    DefectSpec("bad_transition", CATEGORY_TRANSITION, False, bad_transition, needs_donor=True),
    DefectSpec("knee_not_extending", CATEGORY_BAD_CAPTURE, False, knee_not_extending),
    DefectSpec("knee_swing_out", CATEGORY_BAD_CAPTURE, False, knee_swing_out),
    DefectSpec("pops", CATEGORY_BAD_CAPTURE, False, pops),
    DefectSpec("flipped_joint", CATEGORY_BAD_CAPTURE, False, flipped_joint),
    DefectSpec("euler_flip", CATEGORY_BAD_CAPTURE, False, euler_flip),
    DefectSpec("slowed", CATEGORY_SLOWED, False, slowed),
    DefectSpec("frozen_joint", CATEGORY_OTHER, False, frozen_joint),
    DefectSpec("foot_skating", CATEGORY_OTHER, False, foot_skating),
    DefectSpec("limb_transplant", CATEGORY_OTHER, False, limb_transplant, needs_donor=True),
    DefectSpec("jitter", CATEGORY_OTHER, False, jitter),
    DefectSpec("mirrored_phase", CATEGORY_OTHER, False, mirrored_phase),
    DefectSpec("time_reversal", CATEGORY_OTHER, False, time_reversal),
)}
NEGATIVE_KINDS = tuple(k for k, s in DEFECTS.items() if not s.natural)


def make_defect(kind: str, skeleton: Skeleton, motion: Motion, severity: int, rng: np.random.Generator,
                donors=()) -> Defect:
    """Run the generator of ``kind`` (see ``DEFECTS``)."""
    if kind not in DEFECTS:
        raise DefectError(f"expected a defect kind among {', '.join(DEFECTS)}, found {kind!r}")
    if motion.angle_unit != "deg":
        raise DefectError(f"expected a motion in degrees, found {motion.angle_unit!r}")
    spec = DEFECTS[kind]
    defect = spec.generate(skeleton, motion, severity, rng, donors)
    if not spec.natural:
        moved = largest_displacement(skeleton, motion, defect.motion)
        if moved <= INVISIBLE_DISPLACEMENT_M:
            # a 10-degree pop on a wrist, a reversed stretch where the body stood still, a knee that
            # barely bends: by the standard of the invisible-noise positives, no defect at all
            raise DefectError(f"expected the {kind} defect to move some joint by more than "
                              f"{INVISIBLE_DISPLACEMENT_M * 100:g} cm (the visibility threshold), found at most "
                              f"{moved * 100:.2f} cm on this clip")
        defect.truth.params["largest_displacement_m"] = round(moved, 4)  # how visible: the report bands it
    return defect


def largest_displacement(skeleton: Skeleton, before: Motion, after: Motion) -> float:
    """The farthest any joint (or the root) of ``after`` lies from where it is in ``before`` on the same
    frame, in metres, over the frames both have."""
    n = min(before.n_frames, after.n_frames)
    a = forward_kinematics(skeleton, before.take(slice(0, n))).ends
    b = forward_kinematics(skeleton, after.take(slice(0, n))).ends
    return float(np.sqrt(np.max(np.sum((a - b) ** 2, axis=-1))))
