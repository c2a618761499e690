"""Fig. 3.5's colour code: bones below the threshold run from red (just unnatural) to yellow (most unnatural)."""
from __future__ import annotations

RED = (1.0, 0.0, 0.0, 1.0)
YELLOW = (1.0, 0.9, 0.0, 1.0)


def flag_colour(score: float, threshold: float, worst: float) -> tuple[float, float, float, float]:
    """RGBA for a flagged bone: red at ``threshold`` (and above it: a range worth a look that no window
    flags), yellow at ``worst`` (the lowest score flagged)."""
    if score >= threshold:
        return RED
    span = threshold - worst
    t = 1.0 if span <= 0 else min(max((threshold - score) / span, 0.0), 1.0)
    return tuple(r + (y - r) * t for r, y in zip(RED, YELLOW))


def flagged_bone_colours(flagged_bones, threshold: float) -> dict[str, tuple]:
    """{bone: RGBA} for a result's ``flagged_bones`` ({bone, score} dicts, any order)."""
    if not flagged_bones:
        return {}
    worst = min(b["score"] for b in flagged_bones)
    return {b["bone"]: flag_colour(b["score"], threshold, worst) for b in flagged_bones}


def result_bone_colours(result) -> dict[str, tuple]:
    """Colours for a ``scoring.ScoreResult``: its flagged bones, or else the bones of its worst flagged window
    (coloured by their own joint model's score in that window where there is one)."""
    if result.flagged_bones:
        return flagged_bone_colours(result.flagged_bones, result.threshold)
    if not result.windows:
        return {}
    worst = min(result.windows, key=lambda w: w["score"])
    spans = [tuple(map(int, span)) for span in result.window_spans]
    # the flagged windows behind the range (a range may be shorter than a window: ``ensemble.flagged_ranges``)
    inside = [i for i, (a, b) in enumerate(spans) if a <= worst["end"] and b >= worst["start"]
              and min(float(v[i]) for v in result.window_scores.values()) < result.window_threshold]
    scored = []
    for bone in worst["bones"]:
        per_window = result.window_scores.get(bone)
        score = min(float(per_window[i]) for i in inside) if per_window is not None and inside else worst["score"]
        scored.append({"bone": bone, "score": score})
    return flagged_bone_colours(scored, result.window_threshold)
