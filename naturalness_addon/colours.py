"""Fig. 3.5's colour code: bones below the threshold run from red (just unnatural) to yellow (most unnatural)."""
from __future__ import annotations

RED = (1.0, 0.0, 0.0, 1.0)
YELLOW = (1.0, 0.9, 0.0, 1.0)


def flag_colour(score: float, threshold: float, worst: float) -> tuple[float, float, float, float]:
    """RGBA for a flagged bone: red at ``threshold``, yellow at ``worst`` (the lowest score flagged)."""
    span = threshold - worst
    t = 1.0 if span <= 0 else min(max((threshold - score) / span, 0.0), 1.0)
    return tuple(r + (y - r) * t for r, y in zip(RED, YELLOW))


def flagged_bone_colours(flagged_bones, threshold: float) -> dict[str, tuple]:
    """{bone: RGBA} for a result's ``flagged_bones`` ({bone, score} dicts, any order)."""
    if not flagged_bones:
        return {}
    worst = min(b["score"] for b in flagged_bones)
    return {b["bone"]: flag_colour(b["score"], threshold, worst) for b in flagged_bones}
