"""Flagged ranges narrowed to the frames of a jump, where one jump is all the flagged windows see.

A window is 2 s long, so a flagged range cannot say by itself whether a defect lasts two seconds or one
frame: a pop, a flipped key or a capture glitch is reported as 2 s of motion (docs/accuracy-notes.md,
sessions 10 and 13). This asks the models a counterfactual instead. Within a flagged range, take the joint
whose texture member fails worst, find the feature row where its velocity turns most (the peak of its
angular acceleration) and, if that row (or it and a neighbour) lies out of line with the rows about it
(``_is_jump``: a pose off the joint's path, not a change of speed), replace it by the interpolation of its
neighbours. If, after at most ``MAX_JUMPS`` such repairs (more in a long range), every member that flagged a window of the range
finds those windows natural again, the range *is* those jumps: it is reported as their frames (each a range
of its own, the repaired joint its bone). Otherwise the range stays as it was: the defect is in the motion
itself (a knee that never straightens, a limb pasted from another clip, a blend), not in a few frames of it.

Members that read the clip's feature rows, the capture-rate rows behind them or the limbs' ends can be asked
(pose, texture at 30 and 120 Hz, symmetry, range, retiming and roughness members: a repair interpolates all
three, the limbs' ends linearly over the repaired rows); a range that a foot-contact or flight member also
flags is left whole, since repairing rows would not change what those members see.

A jump can also be too small for any window to be flagged (a pop of 30 degrees on a walking hip), or fall
between the rows (a glitch of one to three capture frames: the rows keep every fourth frame of a 120 Hz
clip), and still be plain to see: ``scan`` finds every row (or pair of rows) far off its joint's path, with
a stricter test than a repair's, ``scan_capture`` every one to four frames at the clip's own rate, and
``unflagged_jumps`` reports those outside the flagged ranges as ranges worth a look. They do not change the
verdict, which is the models'. Pure NumPy, no bpy.
"""
from __future__ import annotations

import numpy as np

from .core import rotations as rot
from .core.cmu import JOINTS
from .evidence import JUMP
from .features import groups as fgroups

#: The most jumps one range may be explained by: ``MAX_JUMPS``, or ``JUMPS_PER_WINDOW`` per window length
#: of the range's windows if more (a clip with three pops in two seconds has three; a long stretch of
#: pops a pop every second).
MAX_JUMPS = 6
JUMPS_PER_WINDOW = 3
#: A jump is a pose out of line with its neighbours, not a change of speed: the rows repaired must lie at
#: least this far (degrees) from the interpolation that replaces them, and at least ``JUMP_RATIO`` times
#: the joint's own motion per row about them. The seam of a pasted limb or a blend is a kink the
#: interpolation also smooths away, but its rows lie on the way (1-2 rows' motion from it); a pop lies off it.
#: A jump lasts one or two 30 Hz rows (a pop of one 120 Hz frame lands in one row, an Euler flip of 8
#: frames in two): longer repairs would also smooth away the 0.1 s cross-fade of a pasted limb.
JUMP_MIN_DEG = 5.0
JUMP_RATIO = 3.0
#: A jump no window flags is still reported (``scan``, a range of its own; the verdict is not changed) when
#: it lies at least this far off the joint's path and this many times its motion per row about it: a pop of
#: 30 degrees on a walking hip, which moves its windows by z = -1 only. The natural capture holds such jumps
#: of its own (capture glitches, which an animator wants to see too; feet and wrists most): in the rows 136 in
#: 48 of the training subjects' 251 clips, 17 in 10 of the held-out subjects' 102 (docs/accuracy-notes.md,
#: session 14).
SCAN_MIN_DEG = 15.0
SCAN_RATIO = 5.0


def _repairable(member, features) -> bool:
    """Whether a repair of the clip's rows changes what the member sees: it reads the feature rows, or the
    capture-rate rows behind them or the limbs' ends where the clip has them; not the feet's contact rows, nor
    the kinks (a jump is a spike in velocity, not the step they judge: they barely see one)."""
    g = member.group
    if fgroups.is_contact(g) or fgroups.is_flight(g) or fgroups.is_kink(g):  # kinks: computed from the 120 Hz FK
        return False
    if fgroups.is_roughness(g):
        return len(features.limb_ends) == len(features.segments)
    return not fgroups.is_fine(g) or len(features.fine) == len(features.segments)


def _texture_joint(member) -> str | None:
    """The joint of a texture member ("<joint>.dynamics" at 30 Hz, "<joint>.dynamics120" at 120 Hz), else None."""
    g = member.group
    for suffix, statistic in ((fgroups.DYNAMICS_SUFFIX, "joint"), (fgroups.FINE_SUFFIX, "joint_fine")):
        if g.endswith(suffix) and getattr(member.model, "statistic", "") == statistic:
            joint = g[: -len(suffix)]
            return joint if joint in JOINTS else None
    return None


def _inputs(member, rows: np.ndarray, fine: np.ndarray | None, ends: np.ndarray | None = None) -> np.ndarray:
    """The member's input rows from a segment's feature rows, capture-rate rows and limb-end rows
    (``Member.inputs``)."""
    g = member.group
    if fgroups.is_roughness(g):
        return ends[:, list(fgroups.ROUGHNESS_COLUMNS[g])]
    if fgroups.is_fine(g):
        return fine.reshape(len(fine), -1) if g == fgroups.RESAMPLING_GROUP else fine[:, fgroups.fine_joint(g)]
    return member.project(rows)


def _window_z(member, x: np.ndarray, start: int, length: int) -> float:
    """The member's normalised score of the window x[start:start+length] of its inputs (``Method.normalise``)."""
    # the window given by its start in the whole segment, as ``models.forward`` scores it: members that judge
    # a window on the rows about it (oscillation, retiming) see those rows
    raw = member.model._window_log_likelihood(x, np.array([start], dtype=np.intp), length)[0] / length
    return float((raw - member.window_mean) / member.window_std)


def _repaired_fine(fine: np.ndarray, joint: str, first: int, last: int) -> np.ndarray:
    """A copy of a segment's capture-rate rows (rows, 18, 16) with the joint's capture frames behind rows
    first..last interpolated between the capture frames either side (each row holds four)."""
    j = JOINTS.index(joint)
    out = np.array(fine, dtype=np.float64)
    frames = out[:, j].reshape(-1, 4)  # the joint's capture frames in order
    a, b = 4 * first - 1, 4 * (last + 1)
    q0, q1 = frames[a], frames[b] if frames[a] @ frames[b] >= 0 else -frames[b]
    t = (np.arange(a + 1, b) - a) / (b - a)
    frames[a + 1:b] = rot.quat_normalize((1 - t)[:, None] * q0 + t[:, None] * q1)
    out[:, j] = frames.reshape(len(out), 16)
    return out


def _repaired_ends(ends: np.ndarray, first: int, last: int) -> np.ndarray:
    """A copy of a segment's limb-end rows with rows first..last interpolated linearly between rows first-1
    and last+1 (``_repaired`` keeps clear of the segment's edges)."""
    out = np.array(ends, dtype=np.float64)
    t = (np.arange(first, last + 1) - (first - 1)) / (last + 2 - first)
    out[first:last + 1] = (1 - t)[:, None] * out[first - 1] + t[:, None] * out[last + 1]
    return out


def _peak_row(rows: np.ndarray, joint: str, start: int, length: int) -> int:
    """The row of the window where the joint's velocity turns most (its angular acceleration peaks)."""
    cols = list(fgroups.joint_columns(joint, velocity=False))
    q = rows[start:start + length, cols]
    omega = rot.quat_to_expmap(rot.quat_mul(rot.quat_conj(q[:-1]), q[1:]))
    return start + 1 + int(np.argmax(np.linalg.norm(np.diff(omega, axis=0), axis=-1)))


def _repaired(rows: np.ndarray, joint: str, first: int, last: int) -> np.ndarray | None:
    """A copy of ``rows`` with the joint's orientation in rows first..last interpolated between rows first-1
    and last+1, and the velocity columns that read them recomputed; None where that needs rows beyond the
    segment."""
    if first < 2 or last > len(rows) - 3:
        return None
    cols = fgroups.joint_columns(joint)
    pose, vel = list(cols[:4]), list(cols[4:])
    out = rows.copy()
    q0, q1 = rows[first - 1, pose], rows[last + 1, pose]
    q1 = q1 if q0 @ q1 >= 0 else -q1
    t = (np.arange(first, last + 1) - (first - 1)) / (last + 2 - first)
    q = rot.quat_normalize((1 - t)[:, None] * q0 + t[:, None] * q1)
    out[first:last + 1, pose] = q  # on its neighbours' side (a segment never crosses hemispheres)
    k = np.arange(first - 1, last + 2)
    v = rot.quat_mul(rot.quat_conj(out[k - 1][:, pose]), out[k + 1][:, pose])
    out[k[:, None], vel] = np.where(v[:, :1] < 0, -v, v)  # the identity's half, as rows are
    return out


def _angles_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)))


def _motion_about(step: np.ndarray, first, last) -> np.ndarray:
    """The joint's mean motion per row about runs of rows first..last (arrays or ints): the two steps before
    the row ahead of a run and the two after the row behind it (``step[k]`` is the angle from row k to k + 1),
    those that exist (0 where none does). The steps into and out of the run are left out: a jump's own."""
    idx = np.stack(np.broadcast_arrays(np.asarray(first) - 3, np.asarray(first) - 2,
                                       np.asarray(last) + 1, np.asarray(last) + 2))
    inside = (idx >= 0) & (idx < len(step))
    taken = np.where(inside, step[np.clip(idx, 0, max(len(step) - 1, 0))] if len(step) else 0.0, 0.0)
    return taken.sum(axis=0) / np.maximum(inside.sum(axis=0), 1)


def _is_jump(rows: np.ndarray, repaired: np.ndarray, joint: str, first: int, last: int) -> bool:
    """Whether the repaired rows were out of line (``JUMP_MIN_DEG``, ``JUMP_RATIO``), not on the way."""
    cols = list(fgroups.joint_columns(joint, velocity=False))
    off = float(_angles_deg(rows[first:last + 1][:, cols], repaired[first:last + 1][:, cols]).max())
    q = rows[:, cols]
    step = float(_motion_about(_angles_deg(q[:-1], q[1:]), first, last))
    return off >= JUMP_MIN_DEG and off >= JUMP_RATIO * step


def _repair_at(rows: np.ndarray, joint: str, peak: int) -> tuple[int, int, np.ndarray] | None:
    """(first row, last row, repaired rows) of the jump at ``peak``: that row, or it and the neighbour that is
    out of line too (a two-row flip); None when neither is a jump (``_is_jump``)."""
    one = _repaired(rows, joint, peak, peak)
    if one is not None and _is_jump(rows, one, joint, peak, peak):
        for n in (peak - 1, peak + 1):
            again = _repaired(one, joint, n, n)
            if again is not None and _is_jump(one, again, joint, n, n):
                two = _repaired(rows, joint, min(peak, n), max(peak, n))
                if two is not None:
                    return min(peak, n), max(peak, n), two
        return peak, peak, one
    for first, last in ((peak - 1, peak), (peak, peak + 1)):  # a flip whose first row is not the peak
        two = _repaired(rows, joint, first, last)
        if two is not None and _is_jump(rows, two, joint, first, last):
            return first, last, two
    return None


def jumps_in(method, features, layout, z_windows: np.ndarray, window_range: dict) -> list[tuple[str, int, int, int]] | None:
    """[(joint, segment, first row, last row)] of the jumps that explain the flagged windows overlapping
    ``window_range`` (a ``flagged_ranges`` dict), or None when they do not (module docstring).

    ``layout`` is ``ensemble.window_layout`` of the clip's segments (window -> (segment, start row)), in the
    order of ``z_windows`` (members x windows, normalised) and of the raw scores' window spans."""
    spans = np.array([[features.spans[s][a, 0], features.spans[s][a + method.window_length - 1, 1]]
                      for s, a in layout]).reshape(-1, 2)
    over = [w for w in range(len(layout)) if spans[w, 0] <= window_range["end"] and spans[w, 1] >= window_range["start"]]
    threshold, length = method.window_threshold, method.window_length
    flaggers = sorted({i for i in range(len(method.members)) for w in over if z_windows[i, w] < threshold})
    segments = {layout[w][0] for w in over}
    if not flaggers or len(segments) != 1 or not any(_texture_joint(method.members[i]) for i in flaggers):
        return None
    if not all(_repairable(method.members[i], features) for i in flaggers):
        return None
    s = segments.pop()
    rows = np.asarray(features.segments[s], dtype=np.float64)
    fine = np.asarray(features.fine[s], dtype=np.float64) if any(fgroups.is_fine(method.members[i].group)
                                                                  for i in flaggers) else None
    ends = np.asarray(features.limb_ends[s], dtype=np.float64) if any(
        fgroups.is_roughness(method.members[i].group) for i in flaggers) else None
    jumps: list[tuple[str, int, int]] = []
    # the scores before any repair are the method's own; after one, only the windows that read the repaired
    # rows (and the velocities beside them) are scored again
    z = {(i, w): float(z_windows[i, w]) for i in flaggers for w in over}
    most = max(MAX_JUMPS, JUMPS_PER_WINDOW * len(over) * method.window_step // length)
    while True:
        failing = [iw for iw, v in z.items() if v < threshold]
        if not failing:
            return [(joint, s, a, b) for joint, a, b in jumps]
        texture = [iw for iw in failing if _texture_joint(method.members[iw[0]])]
        if not texture or len(jumps) == most:
            return None  # what is left is not a texture member's jump
        i, w = min(texture, key=z.get)
        start = layout[w][1]
        joint = _texture_joint(method.members[i])
        repair = _repair_at(rows, joint, _peak_row(rows, joint, start, length))
        if repair is None:
            return None  # the peak is no jump: what fails the window is not a few frames
        # kept even if the window scores no better yet: judged given its speed, a window with three pops
        # may look no more natural until all of them are gone (each pop also speeds the joint up)
        first, last, rows = repair
        if fine is not None:
            fine = _repaired_fine(fine, joint, first, last)
        if ends is not None:
            ends = _repaired_ends(ends, first, last)
        jumps.append((joint, first, last))
        for i, w in z:
            if layout[w][1] <= last + 1 and layout[w][1] + length > first - 1:
                z[(i, w)] = _window_z(method.members[i], _inputs(method.members[i], rows, fine, ends), layout[w][1],
                                      length)


def pinpointed(method, features, z_windows: np.ndarray, windows: list[dict]):
    """(``windows`` with each flagged range that jumps explain replaced by the jumps' frames, a note per such
    range, every jump found as (joint, segment, first row, last row) for ``repaired_features``)."""
    from .ensemble import window_layout

    layout = window_layout([len(seg) for seg in features.segments], method.window_length, method.window_step)
    if not windows or len(layout) != z_windows.shape[1]:  # a short clip scored as one window: nothing to narrow
        return windows, [], []
    out, notes, found = [], [], []
    for window_range in windows:
        jumps = jumps_in(method, features, layout, z_windows, window_range)
        if not jumps:
            out.append(window_range)
            continue
        found += [j for j in jumps if j not in found]
        merged: list[list] = []
        frames = [(joint, int(features.spans[s][a, 0]), int(features.spans[s][b, 1])) for joint, s, a, b in jumps]
        for joint, a, b in sorted(frames, key=lambda j: j[1]):
            if merged and merged[-1][0] == joint and a <= merged[-1][2] + 1:
                merged[-1][2] = max(merged[-1][2], b)
            else:
                merged.append([joint, a, b])
        # two ranges that share windows may be explained by the same jump: it is reported once
        seen = {(w["start"], w["end"], tuple(w["bones"])) for w in out}
        out += [{"start": a, "end": b, "score": window_range["score"], "bones": [joint], "member": JUMP}
                for joint, a, b in merged
                if (a, b, (joint,)) not in seen]
        where = ", ".join(f"{joint} frames {a}-{b}" for joint, a, b in merged)
        one = len(merged) == 1
        notes.append(f"{'a jump' if one else f'{len(merged)} jumps'} at {where} (a pop, a flipped key or a capture "
                     f"glitch): with {'it' if one else 'them'} interpolated, the windows flagged about "
                     f"{'it' if one else 'them'} (frames {window_range['start']}-{window_range['end']}) are natural")
    return sorted(out, key=lambda w: w["start"]), notes, found


def repaired_features(features, jumps):
    """A copy of a clip's features with every jump ((joint, segment, first row, last row), ``pinpointed``)
    interpolated away, in its feature rows and in the capture-rate rows and limb-end rows beside them where
    there are any (as ``jumps_in`` repaired them)."""
    from dataclasses import replace

    segments = [np.array(seg, dtype=np.float64) for seg in features.segments]
    fine = [np.array(f, dtype=np.float64) for f in features.fine]
    ends = [np.array(e, dtype=np.float64) for e in features.limb_ends]
    for joint, s, first, last in jumps:
        segments[s] = _repaired(segments[s], joint, first, last)
        if fine:
            fine[s] = _repaired_fine(fine[s], joint, first, last)
        if ends:
            ends[s] = _repaired_ends(ends[s], first, last)
    return replace(features, segments=segments, fine=fine, limb_ends=ends)


def _aligned(q: np.ndarray, to: np.ndarray) -> np.ndarray:
    return q * np.where(np.sum(q * to, axis=-1) < 0, -1.0, 1.0)[..., None]


def _off_path(q: np.ndarray, width: int, first=None) -> np.ndarray:
    """Degrees every one of rows r..r + width - 1 of a joint's unit quaternions q (T, 4) lies, at least, from
    the interpolation between rows r - 1 and r + width (nlerp: the rows about a jump are close), for the
    first rows r in ``first`` (default every one, 1 to T - width - 1: entry r - 1). At least: a jump of two
    rows moves both (a flick of one row is a one-row jump or none)."""
    r = np.arange(1, len(q) - width) if first is None else np.asarray(first, dtype=np.intp)
    a, b = q[r - 1], _aligned(q[r + width], q[r - 1])
    off = np.full(len(r), np.inf)
    for k in range(width):
        t = (k + 1) / (width + 1)
        off = np.minimum(off, _angles_deg(q[r + k], rot.quat_normalize((1 - t) * a + t * b)))
    return off


def _hits(q: np.ndarray, step: np.ndarray, width: int, min_deg: float, ratio: float, edges: bool = False):
    """(first rows r, their runs' degrees off, whether each is a jump) for runs of ``width`` rows of one
    joint's unit quaternions q (T, 4); ``step`` the angle from each row to the next. With ``edges``
    the run must also step ``min_deg`` into it and out of it (the frame beside a longer pop lies off the path
    too, by half the pop, but steps in or out of it by the joint's own motion only), and only the runs that
    do are measured and returned (a capture-rate scan: captured motion almost never steps that far)."""
    if len(q) < width + 6:  # a run needs three rows on either side
        return np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros(0, dtype=bool)
    r = np.arange(3, len(q) - 2 - width)  # first rows with the rows about them inside
    if edges:
        r = r[(step[r - 1] >= min_deg) & (step[r + width - 1] >= min_deg)]
    off = _off_path(q, width, r)
    around = _motion_about(step, r, r + width - 1)  # all four steps exist for these rows
    return r, off, (off >= min_deg) & (off >= ratio * around)


def _jumps_in(q: np.ndarray, min_deg: float, ratio: float, widths=(1, 2), edges: bool = False) -> list[tuple[int, int, float]]:
    """[(first, last, degrees off)] of the jumps in one joint's unit quaternions q (T, 4): runs of ``widths``
    rows, every one at least ``min_deg`` off the interpolation of the rows either side and ``ratio`` times the
    joint's motion per row about them (the two rows beyond the run on either side, as ``_is_jump`` measures a
    repair). Narrower runs come first (a row out of line alone is not also part of a wider run); jumps that
    touch are one, if no wider than the widest width (wider: a shake, not a jump)."""
    step = _angles_deg(q[:-1], q[1:])  # row k to k + 1
    jumps: list[tuple[int, int, float]] = []
    for width in widths:
        r, off, hit = _hits(q, step, width, min_deg, ratio, edges)
        for i in np.flatnonzero(hit):
            a, b = int(r[i]), int(r[i]) + width - 1
            if not any(a <= y and b >= x for x, y, _ in jumps):
                jumps.append((a, b, float(off[i])))
    merged: list[list] = []  # a two-row flip whose rows are each out of line alone is one jump
    for a, b, d in sorted(jumps):
        if merged and a <= merged[-1][1] + 1:
            merged[-1][1:] = [max(merged[-1][1], b), max(merged[-1][2], d)]
        else:
            merged.append([a, b, d])
    return [(a, b, d) for a, b, d in merged if b - a < max(widths)]


def scan(features, min_deg: float = SCAN_MIN_DEG, ratio: float = SCAN_RATIO) -> list[tuple[str, int, int, int, float]]:
    """[(joint, segment, first row, last row, degrees off the path)] of every jump of one or two rows in the
    clip's feature rows (``_jumps_in``), in row order per segment. A row out of line alone is a one-row jump;
    two rows out of line together (a two-row flip), where neither is alone, a two-row jump."""
    found = []
    for s, rows in enumerate(features.segments):
        rows = np.asarray(rows, dtype=np.float64)
        for joint in JOINTS:
            q = rows[:, list(fgroups.joint_columns(joint, velocity=False))]
            found += [(joint, s, a, b, d) for a, b, d in _jumps_in(q, min_deg, ratio)]
    return sorted(found, key=lambda j: (j[1], j[2], JOINTS.index(j[0])))


def scan_capture(joint_q: np.ndarray, frame_numbers, min_deg: float = SCAN_MIN_DEG, ratio: float = SCAN_RATIO):
    """[(joint, first frame, last frame, degrees off the path)] of the jumps of one to four frames in a clip's
    joint orientations at its own rate (``joint_q`` (F, 18, 4), ``frame_numbers`` (F,)): the feature rows
    keep every fourth frame of a 120 Hz clip, so a glitch of one to three capture frames can fall between
    them and be seen by no 30 Hz member at all, and one of four be split between two rows. A run must step
    into and out of its jump (``_hits``' edges): at this rate a longer pop's neighbours lie off the path too."""
    q, frames = np.asarray(joint_q, dtype=np.float64), np.asarray(frame_numbers)
    widths = (1, 2, 3, 4)  # up to a row's worth: a pop of four frames straddling two rows is found to the frame
    # a jump steps min_deg into it (the edges' test), which captured motion almost never does in one frame
    # (1800 degrees a second at 120 Hz): only the joints that do are looked at
    steps = (_angles_deg(q[:-1], q[1:]) >= min_deg).any(axis=0)
    found = [(JOINTS[j], int(frames[a]), int(frames[b]), d) for j in np.flatnonzero(steps)
             for a, b, d in _jumps_in(q[:, j], min_deg, ratio, widths, edges=True)]
    return sorted(found, key=lambda x: (x[1], JOINTS.index(x[0])))


def unflagged_jumps(features, windows: list[dict], spans: np.ndarray, window_score: np.ndarray,
                    threshold: float, margin: int = 0, capture=None) -> tuple[list[dict], list[str]]:
    """(ranges, notes) for the jumps ``scan`` finds in the feature rows, and ``scan_capture`` in ``capture``
    ((joint orientations, frame numbers) at the clip's own rate, or None), outside every flagged range in
    ``windows`` and more than ``margin`` frames from it (the rows either side of a limb turned over are part
    of it): each jump a range of its own (member ``JUMP``; its score the lowest of the windows about it, at or
    above the window ``threshold`` since none is flagged), one note for them all. ``spans`` and
    ``window_score`` are every window's first and last clip frame and its score (the minimum over members)."""
    spans, window_score = np.asarray(spans).reshape(-1, 2), np.asarray(window_score, dtype=np.float64)
    found = [(joint, int(features.spans[s][a, 0]), int(features.spans[s][b, 1]), degrees)
             for joint, s, a, b, degrees in scan(features)]
    if capture is not None:  # after the rows' jumps, which they join or complete to the frame
        found += scan_capture(*capture)
    ranges, degrees_of = [], []
    for joint, first, last, degrees in found:
        if any(w["start"] - margin <= last and w["end"] + margin >= first for w in windows):
            continue
        near = [i for i, w in enumerate(ranges) if w["bones"] == [joint] and w["start"] - margin <= last
                and w["end"] + margin >= first]
        if near:  # the same glitch seen in the rows and between them (a pop's edge): one range
            w = ranges[near[0]]
            w["start"], w["end"] = min(w["start"], first), max(w["end"], last)
            degrees_of[near[0]] = max(degrees_of[near[0]], degrees)
            continue
        if any(w["start"] <= last and w["end"] >= first for w in ranges):
            continue
        ranges.append({"start": first, "end": last, "score": 0.0, "bones": [joint], "member": JUMP})
        degrees_of.append(degrees)
    if not ranges:
        return [], []
    for w in ranges:
        about = window_score[(spans[:, 0] <= w["end"]) & (spans[:, 1] >= w["start"])]
        w["score"] = max(float(about.min()), threshold) if about.size else threshold
    said = [f"{w['bones'][0]} frames {w['start']}-{w['end']} ({d:.0f} degrees)"
            for w, d in sorted(zip(ranges, degrees_of), key=lambda wd: wd[0]["start"])]
    many = len(said) > 1
    where = ", ".join(said[:4]) + (f" and {len(said) - 4} more" if len(said) > 4 else "")
    return sorted(ranges, key=lambda w: w["start"]), [
        f"{'jumps' if many else 'a jump'} off the path no window flags, worth a look (a pop, a flipped key or a "
        f"capture glitch): {where}"]
