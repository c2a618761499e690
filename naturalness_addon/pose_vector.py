"""A 42-D pose vector (Table 4.1 order, radians) as AMC channels of a skeleton.

The inverse of :func:`stats.corpus.pose_vectors` for one skeleton: the mean pose and eigenposes of the PCA
(thesis §4.3) become motions that can be posed on an armature, rendered or written as AMC. Every channel
outside Table 4.1 (the root's translation and orientation, clavicles, fingers, toes...) is zero.
"""
from __future__ import annotations

import numpy as np

from .core.amc import CMU_FRAME_RATE, Motion
from .core.asf import Skeleton
from .core.errors import NaturalnessError
from .stats.corpus import POSE_DOFS


class PoseVectorError(NaturalnessError, ValueError):
    """Pose vectors that cannot be put on the skeleton as given."""


def pose_vector_to_motion(skeleton: Skeleton, vectors, *, frame_rate: float = CMU_FRAME_RATE) -> Motion:
    """A motion with one frame per pose vector: ``vectors`` is (42,) or (frames, 42), radians.

    Angles are written in the skeleton's unit (degrees for CMU), every other channel of the skeleton
    is zero, frames are numbered from 1.
    """
    v = np.asarray(vectors, dtype=np.float64)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != len(POSE_DOFS) or v.shape[0] == 0:
        raise PoseVectorError(f"expected pose vectors of shape (42,) or (frames, 42) with frames >= 1, "
                              f"found {np.shape(vectors)}")
    if not np.isfinite(v).all():
        frame, column = (int(i) for i in np.argwhere(~np.isfinite(v))[0])
        raise PoseVectorError(f"expected finite angles, found {v[frame, column]} in pose {frame} "
                              f"({POSE_DOFS[column][0]}.{POSE_DOFS[column][1]})")
    layout = dict(skeleton.channel_layout())
    missing = [f"{b}.{d}" for b, d in POSE_DOFS if d not in layout.get(b, ())]
    if missing:
        raise PoseVectorError(f"{skeleton.path or skeleton.name}: expected the 42 Table 4.1 dofs, found no "
                              f"{', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''}")
    frames = v.shape[0]
    channels = {bone: np.zeros((frames, len(dofs))) for bone, dofs in layout.items() if dofs}
    to_radians = skeleton.units.to_radians
    for j, (bone, dof) in enumerate(POSE_DOFS):
        # dividing by the radians-per-unit factor round-trips through pose_vectors most often bit for bit
        channels[bone][:, layout[bone].index(dof)] = v[:, j] / to_radians
    return Motion(channels=channels, dofs={b: tuple(layout[b]) for b in channels},
                  frame_numbers=np.arange(1, frames + 1, dtype=np.int64), angle_unit=skeleton.units.angle,
                  fully_specified=True, comments=["pose vectors (Table 4.1 order), other channels zero"],
                  frame_rate=float(frame_rate))
