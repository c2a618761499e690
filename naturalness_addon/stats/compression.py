"""PCA compression in five pose representations, errors in virtual-marker space (thesis Fig. 4.11).

Every representation is made from the same 42 Table 4.1 angles of a frame (other dofs, the root's
translation and orientation included, are zero: a pose only):

- ``markers``: the three virtual markers (``core.kinematics.virtual_marker_offsets``) of each of the 20
  Table 4.1 body parts, metres, in the root's frame: 180 numbers;
- ``euler``: the 42 angles; ``normalized_euler``: each angle minus its mean over its standard deviation;
- ``expmap``: each joint's log map (|v| <= pi, tangent space at the identity): 60 numbers;
- ``quaternion``: each joint's unit quaternion on the hemisphere of its mean (Markley's eigenvector
  mean, as the thesis's [45]): 80 numbers; reconstructions are renormalised.

PCA is fitted in each representation; a pose is reconstructed from its first k components, turned back
into joint rotations, posed by forward kinematics and compared with the true pose's markers: the error
is the mean Euclidean distance over the 60 markers and the frames, in metres.
"""
from __future__ import annotations

import numpy as np

from ..core.asf import Skeleton
from ..core.kinematics import axis_matrices, virtual_marker_offsets
from ..core.rotations import (euler_to_matrix, expmap_to_quat, matrix_to_quat, quat_align_hemisphere, quat_to_expmap,
                              quat_to_matrix)
from .corpus import POSE_BONES, POSE_DOFS, CorpusError
from .pca import CovarianceAccumulator, pca_from_covariance

REPRESENTATIONS = ("markers", "euler", "normalized_euler", "expmap", "quaternion")


def joint_matrices(skeleton: Skeleton, poses: np.ndarray) -> dict[str, np.ndarray]:
    """bone -> (F, 3, 3) local dof rotation M_b of the 20 Table 4.1 joints from (F, 42) angles."""
    out = {}
    for bone in POSE_BONES:
        dofs = [d for d in skeleton.bones[bone].dofs if d in ("rx", "ry", "rz")]
        cols = [POSE_DOFS.index((bone, d)) if (bone, d) in POSE_DOFS else None for d in dofs]
        angles = np.stack([poses[:, c] if c is not None else np.zeros(len(poses)) for c in cols], axis=1)
        out[bone] = euler_to_matrix(angles, "".join(d[1].upper() for d in dofs))
    return out


_CHAINS: dict[int, tuple[Skeleton, tuple]] = {}  # id -> (skeleton, chain): Skeleton is not hashable


def _chain(skeleton: Skeleton):
    """Per bone, in topological order: (name, parent, C_p^-1 C_b, C_b^-1 d L in metres, marker offsets or None)."""
    cached = _CHAINS.get(id(skeleton))
    if cached is not None and cached[0] is skeleton:
        return cached[1]
    if len(_CHAINS) > 64:
        _CHAINS.clear()
    axes = axis_matrices(skeleton)
    offsets = virtual_marker_offsets(skeleton)
    to_m = skeleton.units.to_metres
    out = []
    for i, name in enumerate(skeleton.topological_order(), start=1):
        parent, bone = skeleton.parent[name], skeleton.bones[name]
        local = axes[name].T @ (np.asarray(bone.direction) * bone.length * to_m)
        out.append((name, parent, axes[parent].T @ axes[name], local, offsets[i].T if name in POSE_BONES else None))
    _CHAINS[id(skeleton)] = (skeleton, (axes["root"], tuple(out)))
    return axes["root"], tuple(out)


def pose_markers(skeleton: Skeleton, rotations: dict[str, np.ndarray]) -> np.ndarray:
    """(F, 20, 3, 3) virtual markers (metres, root frame, root at the origin) of the Table 4.1 body parts.

    Forward kinematics as in ``core.kinematics``: W_b = W_p C_p^-1 C_b M_b, a bone starts at its parent's
    end and ends at start + W_b C_b^-1 d L; bones with no given rotation keep M_b = I.
    """
    n = next(iter(rotations.values())).shape[0]
    root_axes, chain = _chain(skeleton)
    world = {"root": np.broadcast_to(root_axes, (n, 3, 3))}
    ends = {"root": np.zeros((n, 3))}
    markers = {}
    for name, parent, k, local, offsets in chain:
        w = world[parent] @ k
        if name in rotations:
            w = w @ rotations[name]
        world[name] = w
        start = ends[parent]
        ends[name] = start + w @ local
        if offsets is not None:
            markers[name] = start[:, None, :] + np.swapaxes(w @ offsets, 1, 2)
    return np.stack([markers[b] for b in POSE_BONES], axis=1)


CHUNK = 50_000  # frames encoded at a time: the marker representation of the whole corpus would take GBs


def _joint_quaternions(skeleton: Skeleton, poses: np.ndarray) -> np.ndarray:
    rotations = joint_matrices(skeleton, poses)
    return np.stack([matrix_to_quat(rotations[b]) for b in POSE_BONES], axis=1)  # (F, 20, 4)


def encoding_info(skeleton: Skeleton, poses: np.ndarray, representation: str, chunk: int = CHUNK) -> dict:
    """What a representation needs from the whole data set: z-scores, or each joint's mean quaternion."""
    if representation not in REPRESENTATIONS:
        raise CorpusError(f"expected a representation among {', '.join(REPRESENTATIONS)}, found {representation!r}")
    if representation == "normalized_euler":
        std = poses.std(0)
        return {"mean": poses.mean(0), "std": np.where(std > 1e-12, std, 1.0)}
    if representation == "quaternion":
        # Markley's mean (core.rotations.quat_mean) from the summed outer products, chunk by chunk
        scatter = np.zeros((len(POSE_BONES), 4, 4))
        for f0 in range(0, len(poses), chunk):
            q = _joint_quaternions(skeleton, poses[f0:f0 + chunk])
            scatter += np.einsum("fji,fjk->jik", q, q)
        ref = np.linalg.eigh(scatter)[1][:, :, -1]
        return {"reference": np.where(ref[:, :1] < 0, -ref, ref)}
    return {}


def encode(skeleton: Skeleton, poses: np.ndarray, representation: str, info: dict | None = None) -> tuple[np.ndarray, dict]:
    """(F, D) data in ``representation`` and what decoding needs (``info``: from :func:`encoding_info`
    of the whole data set; computed from ``poses`` when not given)."""
    poses = np.asarray(poses, dtype=np.float64)
    info = encoding_info(skeleton, poses, representation) if info is None else info
    if representation == "euler":
        return poses, info
    if representation == "normalized_euler":
        return (poses - info["mean"]) / info["std"], info
    if representation == "markers":
        return pose_markers(skeleton, joint_matrices(skeleton, poses)).reshape(len(poses), -1), info
    q = _joint_quaternions(skeleton, poses)
    if representation == "expmap":
        return quat_to_expmap(q).reshape(len(poses), -1), info
    ref = info["reference"]
    q = np.stack([quat_align_hemisphere(q[:, j], ref[j]) for j in range(q.shape[1])], axis=1)
    return q.reshape(len(poses), -1), info


def decode_markers(skeleton: Skeleton, data: np.ndarray, representation: str, info: dict) -> np.ndarray:
    """(F, 20, 3, 3) markers of (F, D) data in ``representation`` (the inverse of :func:`encode`)."""
    n = data.shape[0]
    if representation == "markers":
        return data.reshape(n, len(POSE_BONES), 3, 3)
    if representation in ("euler", "normalized_euler"):
        poses = data * info["std"] + info["mean"] if representation == "normalized_euler" else data
        return pose_markers(skeleton, joint_matrices(skeleton, poses))
    if representation == "expmap":
        q = expmap_to_quat(data.reshape(n, -1, 3))
    else:
        q = data.reshape(n, -1, 4)  # quat_to_matrix renormalises
    m = quat_to_matrix(q)
    return pose_markers(skeleton, {b: m[:, j] for j, b in enumerate(POSE_BONES)})


def compression_errors(skeleton: Skeleton, poses: np.ndarray, max_components: int = 42,
                       eval_frames: int = 1000, seed: int = 0, representations=REPRESENTATIONS) -> dict:
    """representation -> (max_components,) mean marker error (m) with 1..max_components eigenposes.

    PCA is fitted on all ``poses`` (encoded CHUNK frames at a time); errors are measured on a random subset of ``eval_frames`` of them.
    """
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != len(POSE_DOFS) or poses.shape[0] < 2:
        raise CorpusError(f"expected poses of shape (frames >= 2, {len(POSE_DOFS)}), found {poses.shape}")
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(poses), min(eval_frames, len(poses)), replace=False))
    truth = pose_markers(skeleton, joint_matrices(skeleton, poses[pick]))
    out = {}
    for rep in representations:
        info = encoding_info(skeleton, poses, rep)
        acc = None
        for f0 in range(0, len(poses), CHUNK):
            data, _ = encode(skeleton, poses[f0:f0 + CHUNK], rep, info)
            if acc is None:
                acc = CovarianceAccumulator(data.shape[1])
            acc.add(data)
        model = pca_from_covariance(*acc.finish())
        data, _ = encode(skeleton, poses[pick], rep, info)
        errors = []
        for k in range(1, max_components + 1):
            recon = model.reconstruct(data, min(k, data.shape[1]))
            markers = decode_markers(skeleton, recon, rep, info)
            errors.append(float(np.linalg.norm(markers - truth, axis=-1).mean()))
        out[rep] = np.array(errors)
    return out
