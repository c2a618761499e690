"""Clips of a CMU-style corpus and their 42-D pose vectors in Table 4.1 order (radians).

A corpus folder looks like ``../shared/data/cmu``: ``subjects/NN/NN.asf`` and ``subjects/NN/NN_TT.amc[.xz]``
plus ``index.tsv`` (see :mod:`.behaviours`). Clips are loaded one at a time so every statistic can be
accumulated per clip and combined (the whole corpus is 516k frames).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from ..core.amc import Motion, parse_amc
from ..core.asf import Skeleton, parse_asf
from ..core.cmu import TABLE_4_1
from ..core.errors import NaturalnessError

#: (bone, dof) of the 42 pose-vector entries, Table 4.1 order.
POSE_DOFS: tuple[tuple[str, str], ...] = tuple((bone, dof) for _, _, _, bone, dof in TABLE_4_1)
#: The 20 joints (CMU bones) of Table 4.1, in order of first appearance.
POSE_BONES: tuple[str, ...] = tuple(dict.fromkeys(bone for bone, _ in POSE_DOFS))


class CorpusError(NaturalnessError, ValueError):
    """A corpus folder, trial list or clip does not have what the statistics need."""


@dataclass
class Clip:
    trial: str  # e.g. "02_01"
    skeleton: Skeleton
    motion: Motion


def wrap_angles(angles) -> np.ndarray:
    """Angles into (-pi, pi]."""
    a = np.asarray(angles, dtype=np.float64)
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def pose_vectors(skeleton: Skeleton, motion: Motion, wrap: bool = True) -> np.ndarray:
    """(frames, 42) joint angles in radians, Table 4.1 order, from the AMC channels.

    ``wrap``: into (-pi, pi] (the default, as the thesis's tables are). Some CMU clips carry angles far
    outside it (29_20's right shoulder Z reaches 1695 degrees, i.e. -105): the same rotation, but raw
    they would dominate every variance. Derivatives unwrap along time before differencing.
    """
    scale = np.pi / 180.0 if motion.angle_unit == "deg" else 1.0
    missing = [f"{b}.{d}" for b, d in POSE_DOFS if d not in motion.dofs.get(b, ())]
    if missing:
        raise CorpusError(f"{motion.path or '<motion>'}: expected the 42 Table 4.1 channels, "
                          f"found none for {', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''}")
    angles = np.stack([motion.channel(b, d) for b, d in POSE_DOFS], axis=1) * scale
    return wrap_angles(angles) if wrap else angles


def trial_files(data_dir) -> dict[str, tuple[Path, Path]]:
    """trial -> (asf, amc) for every clip under ``data_dir/subjects``, sorted by trial name."""
    subjects = Path(data_dir) / "subjects"
    if not subjects.is_dir():
        raise CorpusError(f"expected a corpus folder with subjects/NN/NN.asf, found no {subjects}")
    out = {}
    for asf in sorted(subjects.glob("*/*.asf")):
        for amc in sorted(asf.parent.glob(asf.stem + "_*.amc*")):
            out[amc.name.split(".")[0]] = (asf, amc)
    if not out:
        raise CorpusError(f"expected AMC clips under {subjects}, found none")
    return out


def iter_clips(data_dir, trials: Iterable[str] | None = None) -> Iterator[Clip]:
    """Load the named trials (default: all) one at a time; each subject's ASF is parsed once."""
    files = trial_files(data_dir)
    names = list(files) if trials is None else list(trials)
    unknown = [t for t in names if t not in files]
    if unknown:
        raise CorpusError(f"expected trials present under {data_dir}, found unknown {', '.join(unknown[:6])}")
    skeletons: dict[Path, Skeleton] = {}
    for trial in names:
        asf, amc = files[trial]
        if asf not in skeletons:
            skeletons[asf] = parse_asf(asf)
        yield Clip(trial, skeletons[asf], parse_amc(amc, skeletons[asf]))
