"""Joints held exactly still: the channels of a frozen edit or of lost markers.

No one holds a joint still to a millionth of a degree: captured motion always carries some noise. A joint
whose rotation channels repeat the same values (within ``HELD_TOLERANCE_DEG``) for ``HELD_SECONDS`` or more
is either an edit (a frozen channel, a constant F-curve) or capture whose markers were lost (CMU's solver
repeats its last values while they are missing: 14_10's left arm, 13 s in all). A joint at exactly its zero
pose is at its stop instead (the solver clamps straight knees and elbows there) and does not count.

``held_runs`` lists the stretches per joint of ``core.cmu.JOINTS``.
"""
from __future__ import annotations

import numpy as np

from ..core.cmu import JOINTS
from ..core.runs import true_runs

HELD_SECONDS = 1.0
HELD_TOLERANCE_DEG = 1e-6


def held_runs(motion, seconds: float = HELD_SECONDS) -> list[tuple[str, int, int]]:
    """(joint, first, last) 0-based inclusive frame indices of each stretch of at least ``seconds`` (at the
    motion's frame rate) where a joint of ``JOINTS`` repeats its rotation channel values off its zero pose,
    in joint order, then time."""
    n = motion.n_frames
    shortest = max(2, int(round(seconds * motion.frame_rate)))
    out = []
    for joint in (j for j in JOINTS if j in motion.channels):
        cols = motion.rotation_columns(joint)
        if not cols or n < shortest:
            continue
        values = motion.channels[joint][:, cols]
        same = np.all(np.abs(np.diff(values, axis=0)) <= HELD_TOLERANCE_DEG, axis=1)
        same &= np.any(np.abs(values[1:]) > HELD_TOLERANCE_DEG, axis=1)  # not resting at its stop
        for a, b in true_runs(same):  # frames a .. b all repeat frame a's values
            if b - a + 1 >= shortest:
                out.append((joint, int(a), int(b)))
    return out

