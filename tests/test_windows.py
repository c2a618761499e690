import numpy as np
import pytest

from naturalness_addon.core.windows import window_starts, windows_problem
from naturalness_addon.features import dynamics, oscillation


def test_windows_inside_pass_and_outside_say_what_was_expected():
    assert windows_problem(100, window_starts([0, 40]), 60) is None
    assert windows_problem(100, window_starts([]), 60) is None  # no windows: nothing to refuse
    assert windows_problem(100, window_starts([41]), 60) == (
        "expected windows of 60 rows inside the 100 rows, found starts 41..41")
    assert windows_problem(100, window_starts([-1, 5]), 60, unit="frames") == (
        "expected windows of 60 frames inside the 100 frames, found starts -1..5")
    assert windows_problem(100, window_starts([0]), 4, minimum=6) == "expected windows of at least 6 rows, found 4"
    assert window_starts([[1, 2], [3, 4]]).tolist() == [1, 2, 3, 4]


def test_every_window_statistic_refuses_the_same_windows_with_the_same_words():
    q = np.tile([1.0, 0.0, 0.0, 0.0], (30, 1))
    message = "expected windows of 60 rows inside the 30 rows, found starts 0..0"
    with pytest.raises(dynamics.DynamicsError, match=message):
        dynamics.joint_statistics(q, [0], 60)
    with pytest.raises(oscillation.OscillationError, match=message):
        oscillation.oscillation_statistics(q, [0], 60)
    # (a range of motion says it too: tests/test_range_of_motion.py)
