"""Why a range of frames is flagged, in the animator's terms: which member's evidence it rests on.

A flagged range is made of the windows some member scores below the window threshold; the worst of those
members is what gives the frames away, and each kind of member judges one thing: a joint's or limb's poses
(the thesis's models), the texture of its motion for its speed, a planted foot sliding, a flight that does
not fall, two limbs copying each other, a procedural oscillation, a limb moving too roughly for its speed,
traces of a retiming, the whole body's velocities stepping at one frame, a hinge or a twist beyond its
natural range. A range that jumps alone explain
(``pinpoint``) rests on the jumps, and a range a range-of-motion member reports beyond every window
(``scoring``) on that member. The same worst-member rule narrows a range to a range member's frames
(``scoring._narrowed_to_range_findings``).

Every flagged range of a ``scoring.ScoreResult`` carries ``member`` (the group whose evidence it is, or
``JUMP``) and ``why`` (``what_fails`` of it); the CLI prints it beside the frames and Blender lists it with
the range.
"""
from __future__ import annotations

import numpy as np

from .features import groups as fgroups

#: ``member`` of a range that jumps alone explain (``pinpoint``): no one member, the jumps' frames.
JUMP = "jump"


def _name(part: str) -> str:
    return part.replace("_", " ")


def what_fails(member: str) -> str:
    """A few words for what a member (a group name, or ``JUMP``) found wrong in the frames it flags: "a jump",
    "right foot slides while planted", "rtibia texture for its speed", "right arm pose"..."""
    if member == JUMP:
        return "a jump"
    joint = member.partition(".")[0]
    if fgroups.is_contact(member):
        return f"{_name(joint)} slides while planted"
    if fgroups.is_flight(member):
        return "a flight that defies gravity"
    if member == fgroups.RESAMPLING_GROUP:
        return "traces of a retiming"
    if fgroups.is_kink(member):
        return "velocities step across the body (a splice, a reversal, linear keys)"
    if fgroups.is_twist(member):
        return f"{joint} turned over"
    if fgroups.is_range(member):
        return f"{joint} beyond its range"
    if fgroups.is_symmetry(member):
        return f"left and right {joint} copy each other"
    if fgroups.is_oscillation(member):
        return f"{_name(joint)} oscillates"
    if fgroups.is_roughness(member):
        return f"{_name(joint)} too rough for its speed"
    if fgroups.is_fine(member):
        return f"{joint} texture at 120 Hz"
    if member.endswith(fgroups.DYNAMICS_SUFFIX):
        return f"{joint} texture for its speed"
    if member in ("full_body", fgroups.ALL):
        return "whole-body pose"
    return f"{_name(member)} pose"  # a joint's, a limb's or the root's poses (and velocities): the thesis's models


def worst_member(window_range: dict, groups: list[str], z_windows: np.ndarray, spans: np.ndarray) -> str | None:
    """The group whose window score is lowest over the windows overlapping ``window_range`` ({start, end}
    clip frames), or None when no window overlaps it. ``z_windows`` is members x windows, in ``groups``'
    order; ``spans`` the windows' first and last clip frames."""
    spans = np.asarray(spans).reshape(-1, 2)
    over = np.flatnonzero((spans[:, 0] <= window_range["end"]) & (spans[:, 1] >= window_range["start"]))
    if not over.size or not len(groups):
        return None
    return groups[int(np.argmin(np.asarray(z_windows)[:, over].min(axis=1)))]


def explained(windows: list[dict], groups: list[str], z_windows: np.ndarray, spans: np.ndarray) -> list[dict]:
    """``windows`` (flagged ranges), each with ``member`` and ``why``: those already set (a jump, a range
    member's frames) kept, the others the worst member over the windows behind the range."""
    out = []
    for w in windows:
        member = w.get("member") or worst_member(w, groups, z_windows, spans)
        out.append({**w, "member": member, "why": what_fails(member) if member else ""})
    return out
