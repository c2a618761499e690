"""PCA of poses (thesis §4.3): mean pose, eigenposes, variance explained, mean-pose symmetry.

The covariance is accumulated clip by clip (sums of x and x x^T about a fixed shift, float64), so PCA of
the whole corpus never needs its frames at once. Components come from ``numpy.linalg.eigh`` of the
(population, ddof=0) covariance, sorted by decreasing variance; each component's sign is fixed so that
its largest-magnitude coefficient is positive.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.asf import Skeleton
from ..core.cmu import TABLE_4_1
from ..core.rotations import euler_to_matrix
from .corpus import CorpusError

#: Thesis §4.3 figures for the whole CMU database (XYZ fixed angles).
THESIS_DIMS_95, THESIS_DIMS_99, THESIS_SIX_EIGENPOSES = 22, 28, 0.64


class CovarianceAccumulator:
    def __init__(self, dim: int):
        self.dim, self.n = dim, 0
        self._shift = None
        self._sum = np.zeros(dim)
        self._outer = np.zeros((dim, dim))

    def add(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise CorpusError(f"expected poses of shape (frames, {self.dim}), found {x.shape}")
        if x.shape[0] == 0:
            return
        if self._shift is None:
            self._shift = x.mean(axis=0)  # a shift near the mean keeps x x^T free of cancellation
        d = x - self._shift
        self._sum += d.sum(axis=0)
        self._outer += d.T @ d
        self.n += x.shape[0]

    def finish(self) -> tuple[np.ndarray, np.ndarray, int]:
        """(mean, covariance with ddof=0, frames)."""
        if self.n == 0:
            raise CorpusError("expected at least one pose, found none")
        m = self._sum / self.n
        cov = self._outer / self.n - np.outer(m, m)
        return self._shift + m, (cov + cov.T) / 2, self.n


@dataclass
class PCA:
    mean: np.ndarray  # (d,)
    components: np.ndarray  # (d, d): row i is the i-th eigenpose direction
    variances: np.ndarray  # (d,) decreasing
    frames: int = 0

    @property
    def explained(self) -> np.ndarray:
        """Fraction of the total variance explained by each component."""
        total = self.variances.sum()
        return self.variances / total if total > 0 else np.zeros_like(self.variances)

    @property
    def cumulative(self) -> np.ndarray:
        return np.cumsum(self.explained)

    def dims_for(self, fraction: float) -> int:
        """The fewest components whose cumulative explained variance reaches ``fraction``."""
        return int(np.searchsorted(self.cumulative, fraction - 1e-12) + 1)

    def project(self, x: np.ndarray, k: int) -> np.ndarray:
        return (np.asarray(x) - self.mean) @ self.components[:k].T

    def reconstruct(self, x: np.ndarray, k: int) -> np.ndarray:
        return self.mean + self.project(x, k) @ self.components[:k]

    def eigenposes(self, count: int = 6, sigmas=(-2, -1, 0, 1, 2)) -> np.ndarray:
        """(count, len(sigmas), d): the mean pose moved ``s`` standard deviations along each component."""
        s = np.asarray(sigmas, dtype=np.float64)
        std = np.sqrt(np.maximum(self.variances[:count], 0))
        return self.mean + s[None, :, None] * (std[:, None, None] * self.components[:count, None, :])


def pca_from_covariance(mean, cov, frames: int = 0) -> PCA:
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w, v = np.maximum(w[order], 0.0), v[:, order].T
    flip = v[np.arange(v.shape[0]), np.argmax(np.abs(v), axis=1)] < 0
    v[flip] *= -1
    return PCA(np.asarray(mean, dtype=np.float64), v, w, frames)


def fit_pca(clips) -> PCA:
    """PCA of an iterable of (frames, d) arrays (or one array)."""
    if isinstance(clips, np.ndarray):
        clips = [clips]
    acc = None
    for x in clips:
        x = np.asarray(x)
        if acc is None:
            acc = CovarianceAccumulator(x.shape[1])
        acc.add(x)
    if acc is None:
        raise CorpusError("expected at least one clip, found none")
    return pca_from_covariance(*acc.finish())


# ------------------------------------------------------------------------------------ symmetry
#: Table 4.4: the thesis's |left - right| of the mean pose, keyed by (right bone, dof).
THESIS_TABLE_4_4 = {
    ("rhumerus", "rx"): 0.037, ("rhumerus", "ry"): 0.066, ("rhumerus", "rz"): 0.101,
    ("rradius", "rx"): 0.012, ("rwrist", "ry"): 0.021, ("rhand", "rx"): 0.037,
    ("rfemur", "rx"): 0.005, ("rfemur", "ry"): 0.037, ("rfemur", "rz"): 0.030,
    ("rtibia", "rx"): 0.012, ("rfoot", "rx"): 0.017, ("rfoot", "rz"): 0.113,
}
_MIRROR = np.diag([-1.0, 1.0, 1.0])  # the sagittal plane of the CMU world is x = 0 (x points left)


def mirror_signs(skeleton: Skeleton, right: str, left: str) -> np.ndarray:
    """Per local axis X, Y, Z: +1 or -1 mapping a left joint angle onto the right one under the mirror.

    A rotation by t about local axis e of the left bone, reflected in the sagittal plane, is a rotation by
    t about ``-P e`` in the right bone's frame, ``P = C_R^T M C_L`` (M the reflection, C the ASF axes;
    a reflection turns the rotation's sense). For CMU P = M, so X keeps its sign and Y, Z change it:
    the thesis's "we negate these joint angles".
    """
    c = {b: euler_to_matrix(np.asarray(skeleton.bones[b].axis) * skeleton.units.to_radians,
                            skeleton.bones[b].axis_order) for b in (right, left)}
    p = c[right].T @ _MIRROR @ c[left]
    diagonal = -np.diag(p)
    if np.any(np.abs(np.abs(diagonal) - 1) > 0.05):
        raise CorpusError(f"expected {left} to mirror {right} axis by axis, found P diagonal {np.round(-diagonal, 3)}")
    return np.sign(diagonal)


def mean_pose_symmetry(mean_pose: np.ndarray, skeleton: Skeleton) -> list[dict]:
    """Table 4.4: for each right/left DOF pair, both mean angles and |right - sign * left| in radians."""
    index = {(bone, dof): i for i, (_id, _g, _n, bone, dof) in enumerate(TABLE_4_1)}
    out = []
    for (bone, dof), i in index.items():
        if not bone.startswith("r") or ("l" + bone[1:], dof) not in index:
            continue
        left = "l" + bone[1:]
        j = index[(left, dof)]
        sign = mirror_signs(skeleton, bone, left)["xyz".index(dof[1])]
        out.append({"joint": TABLE_4_1[i][2].replace("Right ", ""), "dof": dof, "right_id": i + 1, "left_id": j + 1,
                    "right": float(mean_pose[i]), "left": float(mean_pose[j]), "sign": int(sign),
                    "difference": float(abs(mean_pose[i] - sign * mean_pose[j])),
                    "thesis": THESIS_TABLE_4_4.get((bone, dof))})
    return out
