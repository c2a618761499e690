"""Soft joint limits (thesis §4.2): widget geometry from the Gaussian statistics, and where a pose sits in them.

The statistics are :meth:`stats.twist_swing.RangeOfMotionAccumulator.summary` per joint (a joint's rotation
``q = swing * twist``; the twist an angle about the local axis nearest the bone, the swing a 2-D exponential
map in the basis ``(e1, e2)`` perpendicular to it) plus the per-dof Euler-angle percentiles of Table 4.2.

Widgets, all in the joint's local ASF frame (the frame its dofs rotate in), lengths in units of ``radius``:

- ``swing_shell``: for ball (and 2-dof saddle) joints, the patch of the sphere the bone points into, as a
  grid in Mahalanobis polar coordinates out to 3 sigma, each vertex coloured by the swing density there;
- ``swing_cone``: the 1, 2 and 3 sigma density contours of that patch as rims joined to the joint by spokes;
- ``hinge_arc``: for a joint whose swing varies about one axis only (a knee), the fan of bone directions
  from -3 to +3 sigma about that axis;
- ``twist_arc``: a ring around the twist axis spanning the twist angle's +-3 sigma.

Pure NumPy: tested without Blender; the Blender layer only turns :class:`Widget` arrays into meshes or gpu
batches.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .core.errors import NaturalnessError
from .core.fileio import atomic_write_text
from .core.rotations import expmap_to_quat, quat_to_matrix
from .stats.twist_swing import decompose

SCHEMA = "naturalness.joint_limits"
SCHEMA_VERSION = 1
SIGMAS = (1.0, 2.0, 3.0)
#: Below this standard deviation (rad) a swing axis or the twist counts as not moving (a missing dof).
STILL = 1e-4
#: Density colour map, from the mean (likely) to 3 sigma (unlikely): green, yellow, red.
COLOUR_STOPS = ((0.0, (0.10, 0.75, 0.25, 1.0)), (0.5, (0.95, 0.85, 0.15, 1.0)), (1.0, (0.85, 0.10, 0.08, 1.0)))


class LimitsError(NaturalnessError, ValueError):
    """A joint-limits file or summary that does not hold what the widgets need."""


@dataclass
class Widget:
    """One piece of widget geometry for one joint (local ASF frame of the joint, radius 1 unless scaled)."""

    joint: str
    kind: str  # swing_shell, swing_cone, hinge_arc, twist_arc
    vertices: np.ndarray  # (N, 3)
    edges: np.ndarray  # (E, 2) int
    faces: np.ndarray  # (F, 3) int (triangles; empty for line widgets)
    colours: np.ndarray  # (N, 4) RGBA by density
    density: np.ndarray  # (N,) relative density exp(-d^2/2) in [0, 1]
    sigmas: tuple = SIGMAS
    info: dict = field(default_factory=dict)


# ------------------------------------------------------------------------------------------ colours
def density_colour(distance) -> np.ndarray:
    """RGBA (..., 4) for Mahalanobis distances: green at the mean, yellow at 1.5 sigma, red from 3 sigma."""
    t = np.clip(np.asarray(distance, dtype=np.float64) / SIGMAS[-1], 0.0, 1.0)
    stops = np.array([s for s, _ in COLOUR_STOPS])
    colours = np.array([c for _, c in COLOUR_STOPS])
    return np.stack([np.interp(t, stops, colours[:, k]) for k in range(4)], axis=-1)


# ------------------------------------------------------------------------------------------ joints
def joint_kind(joint: dict) -> dict:
    """Which widgets a joint gets: {"swing": "ball" | "hinge" | None, "twist": bool}."""
    _, _, cov, _ = _swing_gaussian(joint)
    sd = np.sqrt(np.clip(np.linalg.eigvalsh(cov), 0.0, None))
    moving = int((sd > STILL).sum())
    swing = "ball" if moving == 2 else ("hinge" if moving == 1 else None)
    return {"swing": swing, "twist": float(joint["twist"]["sigma"]) > STILL}


def _swing_gaussian(joint: dict):
    try:
        axis = np.asarray(joint["twist_axis"], dtype=np.float64)
        basis = np.asarray(joint["swing_basis"], dtype=np.float64)
        mean = np.asarray(joint["swing"]["mean"], dtype=np.float64)
        cov = np.asarray(joint["swing"]["covariance"], dtype=np.float64)
        float(joint["twist"]["mean"]), float(joint["twist"]["sigma"])
    except (KeyError, TypeError, ValueError) as exc:
        raise LimitsError(f"expected a joint summary with twist_axis, swing_basis, swing mean/covariance and "
                          f"twist mean/sigma, found {sorted(joint) if isinstance(joint, dict) else type(joint).__name__}"
                          f" ({exc})") from None
    if axis.shape != (3,) or basis.shape != (2, 3) or mean.shape != (2,) or cov.shape != (2, 2):
        raise LimitsError(f"expected twist_axis (3,), swing_basis (2, 3), swing mean (2,) and covariance (2, 2), "
                          f"found {axis.shape}, {basis.shape}, {mean.shape}, {cov.shape}")
    if not (np.all(np.isfinite(cov)) and np.all(np.isfinite(mean))):
        raise LimitsError("expected finite swing statistics, found NaN or infinity")
    return axis / np.linalg.norm(axis), basis, (cov + cov.T) / 2, mean


def _sqrt_cov(cov: np.ndarray) -> np.ndarray:
    """L with L L^T = cov, tolerant of a singular covariance (missing dofs)."""
    w, v = np.linalg.eigh(cov)
    return v * np.sqrt(np.clip(w, 0.0, None))


def swing_direction(swing_2d, axis, basis, pointer=None) -> np.ndarray:
    """Unit directions (..., 3): ``pointer`` (default the twist axis; pass the bone's own local direction,
    which for CMU's limbs is minus the axis) turned by the swing exponential map ``swing_2d``."""
    s = np.asarray(swing_2d, dtype=np.float64)
    rotvec = s[..., :1] * basis[0] + s[..., 1:] * basis[1]
    pointer = axis if pointer is None else np.asarray(pointer, dtype=np.float64) / np.linalg.norm(pointer)
    return quat_to_matrix(expmap_to_quat(rotvec)) @ pointer


def _grid_faces(rings: int, segments: int, centre: int = 0) -> np.ndarray:
    """Triangles of a polar grid: a centre vertex then ``rings`` rings of ``segments`` vertices each."""
    faces = []
    for j in range(segments):
        faces.append((centre, 1 + j, 1 + (j + 1) % segments))
    for r in range(rings - 1):
        a0, b0 = 1 + r * segments, 1 + (r + 1) * segments
        for j in range(segments):
            a, a1 = a0 + j, a0 + (j + 1) % segments
            b, b1 = b0 + j, b0 + (j + 1) % segments
            faces.extend([(a, b, b1), (a, b1, a1)])
    return np.asarray(faces, dtype=np.int64).reshape(-1, 3)


def swing_shell(name: str, joint: dict, *, rings: int = 12, segments: int = 32, direction=None) -> Widget:
    """The sphere patch the bone points into out to 3 sigma, vertices coloured by swing density."""
    axis, basis, cov, mean = _swing_gaussian(joint)
    root = _sqrt_cov(cov)
    theta = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    rho = np.linspace(SIGMAS[-1] / rings, SIGMAS[-1], rings)
    polar = (rho[:, None, None] * circle[None]).reshape(-1, 2)
    swings = np.concatenate([mean[None], mean + polar @ root.T])
    distance = np.concatenate([[0.0], np.repeat(rho, segments)])
    vertices = swing_direction(swings, axis, basis, direction)
    faces = _grid_faces(rings, segments)
    edges = _face_edges(faces)
    return Widget(name, "swing_shell", vertices, edges, faces, density_colour(distance), np.exp(-distance ** 2 / 2),
                  info={"mean_direction": vertices[0].tolist()})


def swing_cone(name: str, joint: dict, *, segments: int = 48, spokes: int = 8, direction=None) -> Widget:
    """The 1, 2, 3 sigma swing contours as rims on the unit sphere joined to the joint (the origin)."""
    axis, basis, cov, mean = _swing_gaussian(joint)
    root = _sqrt_cov(cov)
    theta = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    vertices, distance, edges = [np.zeros(3)], [0.0], []
    for k in SIGMAS:
        start = len(vertices)
        vertices.extend(swing_direction(mean + k * circle @ root.T, axis, basis, direction))
        distance.extend([k] * segments)
        edges.extend((start + j, start + (j + 1) % segments) for j in range(segments))
        if k == SIGMAS[-1]:
            edges.extend((0, start + j) for j in range(0, segments, max(1, segments // spokes)))
    distance = np.asarray(distance)
    return Widget(name, "swing_cone", np.asarray(vertices), np.asarray(edges, dtype=np.int64),
                  np.zeros((0, 3), dtype=np.int64), density_colour(distance), np.exp(-distance ** 2 / 2))


def hinge_arc(name: str, joint: dict, *, steps: int = 48, direction=None) -> Widget:
    """A fan of bone directions along the one swing axis that moves, -3 to +3 sigma about the mean."""
    axis, basis, cov, mean = _swing_gaussian(joint)
    w, v = np.linalg.eigh(cov)
    sd = math.sqrt(max(w[-1], 0.0))
    t = np.linspace(-SIGMAS[-1], SIGMAS[-1], steps + 1)
    rim = swing_direction(mean + (t * sd)[:, None] * v[:, -1], axis, basis, direction)
    vertices = np.concatenate([np.zeros((1, 3)), rim])
    distance = np.concatenate([[0.0], np.abs(t)])
    faces = np.asarray([(0, 1 + i, 2 + i) for i in range(steps)], dtype=np.int64)
    edges = np.asarray([(1 + i, 2 + i) for i in range(steps)] + [(0, 1), (0, 1 + steps)], dtype=np.int64)
    return Widget(name, "hinge_arc", vertices, edges, faces, density_colour(distance), np.exp(-distance ** 2 / 2),
                  info={"sigma": sd, "mean": mean.tolist()})


def twist_arc(name: str, joint: dict, *, steps: int = 48, height: float = 0.35, ring: float = 0.25,
              direction=None) -> Widget:
    """A band around the twist axis at ``height`` along the bone (``direction``, default the axis), radius
    ``ring``, over the twist's +-3 sigma.

    Each point is ``e1`` turned about the twist axis by that twist angle (right-hand rule, the sense of
    ``stats.twist_swing``)."""
    axis, basis, _, _ = _swing_gaussian(joint)
    mu, sd = float(joint["twist"]["mean"]), float(joint["twist"]["sigma"])
    t = np.linspace(-SIGMAS[-1], SIGMAS[-1], steps + 1)
    angle = mu + t * sd
    e1 = basis[0]
    # rotating e1 about the axis by angle (Rodrigues; e1 is perpendicular to the axis)
    turned = np.cos(angle)[:, None] * e1 + np.sin(angle)[:, None] * np.cross(axis, e1)
    along = height * (axis if direction is None else np.sign(float(np.dot(direction, axis))) * axis)
    inner = along + ring * 0.8 * turned
    outer = along + ring * turned
    vertices = np.concatenate([inner, outer])
    n = steps + 1
    faces = [(i, n + i, n + i + 1) for i in range(steps)] + [(i, n + i + 1, i + 1) for i in range(steps)]
    faces = np.asarray(faces, dtype=np.int64)
    distance = np.concatenate([np.abs(t), np.abs(t)])
    return Widget(name, "twist_arc", vertices, _face_edges(faces), faces, density_colour(distance),
                  np.exp(-distance ** 2 / 2), info={"mean": mu, "sigma": sd})


def _face_edges(faces: np.ndarray) -> np.ndarray:
    if faces.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(pairs, axis=1), axis=0)


def joint_widgets(name: str, joint: dict, *, shell: bool = True, direction=None) -> list[Widget]:
    """Every widget of one joint (see :func:`joint_kind`): a shell and cones (or cones only), or a hinge
    arc; a twist arc. ``direction``: the bone's direction in its local frame (default: the twist axis)."""
    kind = joint_kind(joint)
    out = []
    if kind["swing"] == "ball":
        if shell:
            out.append(swing_shell(name, joint, direction=direction))
        out.append(swing_cone(name, joint, direction=direction))
    elif kind["swing"] == "hinge":
        out.append(hinge_arc(name, joint, direction=direction))
    if kind["twist"]:
        out.append(twist_arc(name, joint, direction=direction))
    return out


def transformed(widget: Widget, matrix, origin, scale: float) -> Widget:
    """The widget in another frame: ``origin + scale * matrix @ v`` for every vertex (matrix: 3x3)."""
    m = np.asarray(matrix, dtype=np.float64)[:3, :3]
    v = np.asarray(origin, dtype=np.float64) + scale * widget.vertices @ m.T
    return Widget(widget.joint, widget.kind, v, widget.edges, widget.faces, widget.colours, widget.density,
                  widget.sigmas, dict(widget.info))


# ------------------------------------------------------------------------------------ where a pose sits
def locate(joint: dict, q) -> dict:
    """Where the rotations ``q`` ((4,) or (n, 4), w x y z, the joint's AMC dof rotation) sit in the joint's
    distribution: twist z-score, swing Mahalanobis distance, the percentiles of both (the share of natural
    poses closer to the mean), and whether either lies outside 2 sigma."""
    axis, basis, cov, mean = _swing_gaussian(joint)
    q = np.asarray(q, dtype=np.float64)
    angle, swing = decompose(q, axis)
    mu, sd = float(joint["twist"]["mean"]), float(joint["twist"]["sigma"])
    twist_delta = (angle - mu + np.pi) % (2 * np.pi) - np.pi
    twist_z = np.where(sd > STILL, twist_delta / max(sd, STILL), 0.0)
    kind = joint_kind(joint)
    d = swing - mean
    if kind["swing"] == "ball":
        mahalanobis = np.sqrt(np.einsum("...i,ij,...j->...", d, np.linalg.pinv(cov), d))
        swing_pct = 1.0 - np.exp(-mahalanobis ** 2 / 2)  # chi-square, 2 dof
    elif kind["swing"] == "hinge":
        w, v = np.linalg.eigh(cov)
        mahalanobis = np.abs(d @ v[:, -1]) / math.sqrt(w[-1])
        swing_pct = np.vectorize(lambda x: math.erf(x / math.sqrt(2)))(mahalanobis)
    else:
        mahalanobis = np.zeros_like(angle)
        swing_pct = np.zeros_like(angle)
    twist_pct = np.vectorize(lambda x: math.erf(abs(x) / math.sqrt(2)))(twist_z)
    out = {"twist": angle, "twist_z": twist_z, "twist_percentile": 100 * twist_pct, "swing": swing,
           "swing_distance": mahalanobis, "swing_percentile": 100 * swing_pct,
           "outside_2_sigma": (np.abs(twist_z) > 2.0) | (mahalanobis > 2.0)}
    if q.ndim == 1:
        out = {k: (v.tolist() if k == "swing" else (bool(v) if k == "outside_2_sigma" else float(v)))
               for k, v in out.items()}
    return out


# ---------------------------------------------------------------------------------------- limits files
def build_limits(clips) -> dict:
    """The joint-limits document from an iterable of ``(skeleton, motion)``: twist-swing summary per joint
    (Table 4.1's 20 joints) and per-dof angle statistics with the 1st/99th percentiles (Table 4.2)."""
    from .stats.corpus import pose_vectors
    from .stats.joint_stats import JointStatsAccumulator, dof_records
    from .stats.twist_swing import RangeOfMotionAccumulator

    rom, dofs, n = RangeOfMotionAccumulator(), JointStatsAccumulator(), 0
    for skeleton, motion in clips:
        rom.add(skeleton, motion)
        dofs.add(pose_vectors(skeleton, motion), motion.frame_rate)
        n += 1
    if n == 0:
        raise LimitsError("expected at least one clip to compute joint limits from, found none")
    records = [{"bone": r["bone"], "dof": r["dof"], **{k: r["angle"][k] for k in ("mean", "sigma", "p1", "p99")}}
               for r in dof_records(dofs.finish())]
    return {"schema": SCHEMA, "version": SCHEMA_VERSION, "clips": n, "range_of_motion": rom.summary(),
            "dofs": records}


def write_limits(path, limits: dict) -> Path:
    check_limits(limits, str(path))
    atomic_write_text(Path(path), json.dumps(limits, indent=1))
    return Path(path)


def check_limits(limits, source: str = "<limits>") -> dict:
    if not isinstance(limits, dict) or limits.get("schema") != SCHEMA:
        raise LimitsError(f"{source}: expected a {SCHEMA} document, found "
                          f"{limits.get('schema') if isinstance(limits, dict) else type(limits).__name__!r}")
    if limits.get("version") != SCHEMA_VERSION:
        raise LimitsError(f"{source}: expected {SCHEMA} version {SCHEMA_VERSION}, found {limits.get('version')!r}")
    joints = (limits.get("range_of_motion") or {}).get("joints")
    if not isinstance(joints, dict) or not joints:
        raise LimitsError(f"{source}: expected range_of_motion.joints with per-joint statistics, found none")
    for name, joint in joints.items():
        try:
            _swing_gaussian(joint)
        except LimitsError as exc:
            raise LimitsError(f"{source}: joint {name!r}: {exc}") from None
    return limits


def load_limits(path) -> dict:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LimitsError(f"expected a joint-limits file at {path}, found none") from None
    try:
        limits = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LimitsError(f"{path}: expected JSON, found a syntax error at line {exc.lineno}") from None
    return check_limits(limits, str(path))


def default_limits_path() -> Path:
    """``models/joint_limits.json`` beside the add-on (where the shipped models are)."""
    from .scoring import default_models_dir

    return default_models_dir() / "joint_limits.json"


def hard_limits(limits: dict) -> dict[str, dict[str, tuple[float, float]]]:
    """bone -> dof -> (1st, 99th percentile) in radians: the "hard" limits of Table 4.2."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for r in limits.get("dofs", []):
        out.setdefault(r["bone"], {})[r["dof"]] = (float(r["p1"]), float(r["p99"]))
    return out


def corpus_limits(data_dir, trials=None) -> dict:
    """:func:`build_limits` over a CMU-style corpus folder (default: every trial in it)."""
    from .stats.corpus import iter_clips, trial_files

    trials = sorted(trial_files(data_dir)) if trials is None else list(trials)
    return build_limits((clip.skeleton, clip.motion) for clip in iter_clips(data_dir, trials))


if __name__ == "__main__":  # python -m naturalness_addon.limit_widgets [DATA_DIR] [OUT.json]
    import sys

    data = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/cmu"
    out = sys.argv[2] if len(sys.argv) > 2 else str(default_limits_path())
    limits = corpus_limits(data)
    print(f"{limits['clips']} clips -> {write_limits(out, limits)}")
