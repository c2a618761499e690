import numpy as np
import pytest

from naturalness_addon.core.runs import true_runs


def _by_loop(mask):
    """The runs walked frame by frame: what true_runs must agree with."""
    out, start = [], None
    for i, v in enumerate(mask):
        if v and start is None:
            start = i
        if not v and start is not None:
            out.append((start, i))
            start = None
    if start is not None:
        out.append((start, len(mask)))
    return out


def test_runs_at_both_ends_and_single_frames():
    assert true_runs([1, 1, 0, 1, 0, 0, 1]) == [(0, 2), (3, 4), (6, 7)]
    assert true_runs([]) == []
    assert true_runs(np.zeros(5, bool)) == []
    assert true_runs(np.ones(4, bool)) == [(0, 4)]


def test_runs_agree_with_a_frame_by_frame_walk():
    rng = np.random.default_rng(3)
    for _ in range(200):
        mask = rng.random(int(rng.integers(0, 40))) < rng.random()
        assert true_runs(mask) == _by_loop(mask.tolist())


def test_runs_refuse_a_2d_mask():
    with pytest.raises(ValueError, match=r"1-D mask, found shape \(2, 2\)"):
        true_runs(np.ones((2, 2), bool))
