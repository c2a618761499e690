"""A small real method for tests: the ensemble HMM of ``training`` (quick profile) fitted on three CMU clips.

The natural test clip is one of the training clips (a model this small cannot generalise); scoring goes through the real code (``scoring.score_motion``); only the model is small. The threshold sits
just below the lowest member score of the natural test clip, so that clip is natural and a limb corrupted
by large noise is flagged on exactly that limb's joints (the other joints' features do not change).
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from tests.conftest import CMU, load_trial

TRAIN = ("02_01", "02_05", "02_04", "08_01", "09_01")
NATURAL = "02_05"
LEFT_ARM = ("lhumerus", "lradius", "lwrist")


@functools.lru_cache(maxsize=None)
def tiny_method(name: str = "ens-hmm"):
    from naturalness_addon import scoring, training
    from naturalness_addon.features import quaternion_features as qf

    clips = [load_trial(t) for t in TRAIN]
    reference = training.fit_reference([training.LoadedClip(None, s, m) for s, m in clips])
    features = [qf.clip_features(s, m, reference) for s, m in clips]
    method = training.fit_method(name, features, reference, profile="quick", jobs=1, seed=5)
    method.threshold, method.window_threshold = 0.0, 0.0
    skeleton, motion = load_trial(NATURAL)
    result = scoring.score_motion(method, skeleton, motion)
    method.threshold = min(result.models.values()) - 1.0
    window_curve = result.curve[np.isfinite(result.curve)]
    method.window_threshold = float(window_curve.min()) - 1.0
    return method


def save_tiny_method(folder, name: str = "ens-hmm") -> Path:
    from naturalness_addon import ensemble

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return tiny_method(name).save(ensemble.method_path(folder, name))


def corrupt_limb(motion, bones=LEFT_ARM, frames=(900, 1140), degrees: float = 35.0, seed: int = 3):
    """A copy of ``motion`` with Gaussian noise on ``bones``' rotation dofs over clip ``frames`` (inclusive)."""
    out = motion.copy()
    rng = np.random.default_rng(seed)
    sel = (out.frame_numbers >= frames[0]) & (out.frame_numbers <= frames[1])
    for bone in bones:
        rot = [k for k, d in enumerate(out.dofs[bone]) if d.startswith("r")]
        block = out.channels[bone][np.ix_(sel, rot)]
        out.channels[bone][np.ix_(sel, rot)] = block + rng.normal(0.0, degrees, block.shape)
    return out


def subject_dir(trial: str = NATURAL) -> Path:
    return CMU / "subjects" / trial.split("_")[0]
