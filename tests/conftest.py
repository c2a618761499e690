"""Shared fixtures: where the CMU corpus is (``<repo>/../shared/data/cmu``, as in CI) and small loaders."""
from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CMU = Path(os.environ.get("NATURALNESS_CMU", REPO.parent / "shared" / "data" / "cmu"))


def cmu_trials() -> list[tuple[Path, Path]]:
    """(asf, amc) for every trial of the shared corpus, sorted."""
    out = []
    for asf in sorted((CMU / "subjects").glob("*/*.asf")):
        for amc in sorted(asf.parent.glob(asf.stem + "_*.amc*")):
            out.append((asf, amc))
    return out


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    if not (CMU / "subjects").is_dir():
        pytest.fail(f"expected the CMU corpus at {CMU} (../shared/data/cmu beside the repository); not found")
    return CMU


@functools.lru_cache(maxsize=None)
def load_trial(trial: str):
    """(Skeleton, Motion) of a trial such as '02_01'."""
    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf

    subject = trial.split("_")[0]
    skeleton = parse_asf(CMU / "subjects" / subject / f"{subject}.asf")
    return skeleton, parse_amc(CMU / "subjects" / subject / f"{trial}.amc.xz", skeleton)


def saved_arrays(model) -> dict:
    """``model.to_arrays()`` written to an in-memory .npz and read back as a model file is read."""
    import io

    import numpy as np

    buffer = io.BytesIO()
    np.savez(buffer, **model.to_arrays())
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}
