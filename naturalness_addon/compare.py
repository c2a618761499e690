"""An edit judged against the clip it was made from: did the edit make the motion less natural, and where?

An animator checking an edited clip usually has the original capture. Scoring the edit alone asks whether
it is natural, against every natural motion of the training subjects; scoring it beside its original asks
what the edit changed, against the same person's same motion. Each member's score (a z-score on the
training data, ``scoring.ScoreResult.models``) of the edit less the original's: the lowest of those
changes is the comparison's statistic, and an edit is worse than its original where some member fell by
more than the comparison's threshold. Where both clips have the same windows (the same frames: an edit in
place), the windows whose members fell that far say when (narrowed to a jump's or a turned limb's frames
where the edit's own ranges are), and the members' joints which bones.

The threshold is the method file's (``ScoreResult.drop_threshold``, ``operating_point.drop_threshold``): the
equal error rate, on its validation subjects' accuracy suite, of the suite's defects against its harmless
edits (invisible noise and good transitions), each against its own source clip (`train --comparison-only`
records it with the drops behind it; the hybrid's is -1.26, hybrid120's -1.79: its members fall further
for a natural change). At a share of false alarms (``--false-alarms``) it moves to where that share of the
harmless edits fall. A file without one is compared at ``DROP_THRESHOLD``, the shipped hybrid's, and the
comparison says so. On the test subjects' suite at the hybrid's: invisible noise never flagged, 13.6% of
noise and good transitions together, 77.9% of the defects caught (the clip alone, at its shipped threshold:
54.9%); AUC 0.957 against invisible noise alone, where the clip's own score reaches 0.849
(docs/accuracy-notes.md, sessions 15-17). A good transition is flagged more often than noise: the motion
after it is another clip's, natural but different, which a comparison cannot tell from an edit by size alone.

Given the two motions too (``changes``: which bones the edit turned by more than ``CHANGE_DEGREES``, and on
which frames), the comparison keeps only the bones the edit changed and, inside each window that fell, only
the frames it changed on them: the edit's own frames, where the windows are 2 s. On the suites' defects
(test / validation / second draw) window IoU 0.397 / 0.378 / 0.376 -> 0.537 / 0.523 / 0.524, the share of
the bones named that were altered 0.84 / 0.81 / 0.85 -> 0.91 / 0.92 / 0.92 (session 16).
An edit that is a stretch of its original (a trimmed export keeps the take's frame numbers) is judged
against the same stretch of the original (``judge``), so that its windows, frames and changes line up.
Pure Python and NumPy, no bpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import ensemble
from .core.cmu import JOINTS
from .core.errors import NaturalnessError
from .core.runs import true_runs
from .evidence import JUMP
from .features import groups as fgroups

#: A member's score this many standard deviations (of its training scores) lower in the edit than in its
#: original makes the edit worse than the original, for a method file that records no threshold of its own
#: (``operating_point.drop_threshold``; `train --comparison-only` records one): the shipped hybrid's.
DROP_THRESHOLD = -1.27

#: A bone the edit turned by more than this (degrees, its local rotation) on a frame was changed there: twice
#: the suite's invisible noise (0.25 degrees a channel), far below any edit an animator sees.
CHANGE_DEGREES = 0.5
#: The root moved by more than this (metres) was changed (``defects.INVISIBLE_DISPLACEMENT_M``).
CHANGE_METRES = 0.01


class CompareError(NaturalnessError, ValueError):
    """Two results that cannot be compared (scored with different methods)."""


def drop_threshold(edited) -> tuple[float, str | None]:
    """(threshold, note) for comparing the result ``edited``: its method file's (at its share of false alarms),
    else ``DROP_THRESHOLD`` with a note that says so."""
    own = getattr(edited, "drop_threshold", None)
    if own is not None:
        return float(own), None
    return DROP_THRESHOLD, (f"{edited.method}'s model file records no comparison threshold: compared at the shipped "
                            f"hybrid's, {DROP_THRESHOLD:g} (`train --comparison-only` records one)")


@dataclass
class Changes:
    """Where an edit differs from its original: per bone, the frames it changed (same frames in both)."""

    frame_numbers: np.ndarray  # (frames,) the edit's
    bones: dict[str, np.ndarray]  # bone -> (frames,) bool, only bones changed somewhere

    def frames(self, bones) -> np.ndarray:
        """(frames,) bool: changed on any of ``bones``."""
        out = np.zeros(len(self.frame_numbers), dtype=bool)
        for b in bones:
            if b in self.bones:
                out |= self.bones[b]
        return out


def changes(skeleton, edited_motion, original_motion, *, degrees: float = CHANGE_DEGREES) -> Changes | None:
    """Which bones ``edited_motion`` turned by more than ``degrees`` against ``original_motion`` (both of
    ``skeleton``), frame by frame; None when they do not have the same frames and channels (then nothing is
    narrowed)."""
    from .core.kinematics import local_rotation_matrices

    if (edited_motion.n_frames != original_motion.n_frames or edited_motion.dofs != original_motion.dofs
            or not np.array_equal(edited_motion.frame_numbers, original_motion.frame_numbers)):
        return None
    edited, original = local_rotation_matrices(skeleton, edited_motion), local_rotation_matrices(skeleton, original_motion)
    cos_limit = np.cos(np.radians(degrees))
    out = {}
    for bone, m in edited.items():
        cos = (np.einsum("fij,fij->f", m, original[bone]) - 1.0) / 2.0  # cos of the angle between the rotations
        changed = cos < cos_limit
        if bone == "root":
            moved = [i for i, d in enumerate(edited_motion.dofs.get("root", ())) if d.lower().startswith("t")]
            if moved:
                shift = edited_motion.channels["root"][:, moved] - original_motion.channels["root"][:, moved]
                changed |= np.linalg.norm(shift, axis=1) * skeleton.units.to_metres > CHANGE_METRES
        if changed.any():
            out[bone] = changed
    return Changes(frame_numbers=np.asarray(edited_motion.frame_numbers), bones=out)


def _within_changes(windows: list[dict], found: Changes) -> list[dict]:
    """Each range cut to the frames the edit changed on its bones (on any changed bone if none of its own
    changed); a range on no changed frame is kept as it is."""
    out: list[dict] = []
    numbers = found.frame_numbers
    for w in windows:
        own = [b for b in w["bones"] if b in found.bones]
        inside = (numbers >= w["start"]) & (numbers <= w["end"]) & found.frames(own or list(found.bones))
        runs = [(int(numbers[a]), int(numbers[b - 1])) for a, b in true_runs(inside)]
        for start, end in runs or [(w["start"], w["end"])]:
            if not any((o["start"], o["end"]) == (start, end) for o in out):
                out.append({"start": start, "end": end, "drop": w["drop"], "bones": own or list(w["bones"])})
    return sorted(out, key=lambda r: r["start"])


@dataclass
class Comparison:
    """An edit's ``scoring.ScoreResult`` against its original's. Frame numbers are the edit's."""

    against: str  # the original clip
    drop: float  # the lowest change of any member's clip score (edit less original); 0 for identical clips
    member: str  # the member that fell most
    worse: bool  # drop below ``threshold``
    threshold: float
    bones: list[dict]  # {bone, drop}: the joints of the members that fell below the threshold, worst first
    windows: list[dict]  # {start, end, drop, bones}: where windows fell below it (clips with the same windows)
    notes: list[str] = field(default_factory=list)
    changed: list[str] = field(default_factory=list)  # the bones the edit changed, when its motions were given

    def text(self) -> str:
        """One line: 'worse than ORIGINAL (lfemur.dynamics 8.1 lower; bones: lfemur; frames: 901-1100)'."""
        if not self.worse:
            return f"no worse than {self.against} (lowest change {self.drop:+.2f}, threshold {self.threshold:.2f})"
        bones = ", ".join(b["bone"] for b in self.bones[:6]) or "-"
        frames = ", ".join(f"{w['start']}-{w['end']}" for w in self.windows[:6]) or "-"
        return (f"worse than {self.against} ({self.member} {-self.drop:.2f} lower, threshold {self.threshold:.2f}; "
                f"bones: {bones}; frames: {frames})")

    def to_json(self) -> dict:
        return {"against": self.against, "drop": float(self.drop), "member": self.member, "worse": bool(self.worse),
                "threshold": self.threshold, "bones": [dict(b) for b in self.bones],
                "windows": [dict(w, bones=list(w["bones"])) for w in self.windows], "notes": list(self.notes),
                "changed": list(self.changed)}


def _narrowed(windows: list[dict], edited_ranges: list[dict]) -> list[dict]:
    """The comparison's ranges, each replaced by the edit's own ranges inside it that are narrowed to a jump's
    or a turned limb's frames (``pinpoint``, ``scoring``) and name one of its bones: a window is 2 s, a pop
    one frame."""
    out: list[dict] = []
    for w in windows:
        narrow = [e for e in edited_ranges
                  if (e.get("member") == JUMP or fgroups.is_range_of_motion(e.get("member") or ""))
                  and e["start"] <= w["end"] and e["end"] >= w["start"] and set(e["bones"]) & set(w["bones"])]
        for r in narrow or [w]:
            if not any((o["start"], o["end"]) == (r["start"], r["end"]) for o in out):
                out.append({"start": r["start"], "end": r["end"], "drop": w["drop"], "bones": list(r["bones"])})
    return sorted(out, key=lambda r: r["start"])


def compare(edited, original, *, threshold: float | None = None, changed: Changes | None = None) -> Comparison:
    """``edited`` against ``original`` (two ``scoring.ScoreResult`` of one method), at ``threshold`` (default:
    the edit's result's, ``drop_threshold``). ``changed``: where the edit differs from the original (``changes``), to
    name only the bones and frames it changed."""
    if edited.method != original.method or set(edited.models) != set(original.models):
        raise CompareError(f"expected the edit and its original scored with one method, found {edited.method!r} "
                           f"and {original.method!r}")
    windows, notes = [], []
    if threshold is None:
        threshold, note = drop_threshold(edited)
        notes += [note] if note else []
    change = {g: float(edited.models[g]) - float(original.models[g]) for g in edited.models}
    member = min(change, key=change.get)
    drop = change[member]
    worse = drop < threshold
    bones = [{"bone": b, "drop": d} for b, d in ensemble.flag_bones(change, threshold)] if worse else []
    if not np.array_equal(edited.window_spans, original.window_spans):  # shapes too
        notes.append(f"the edit's windows are not the original's frames ({len(edited.frame_numbers)} and "
                     f"{len(original.frame_numbers)} frames): compared as whole clips, without frame ranges")
    elif worse and len(edited.window_spans):
        groups = list(edited.window_scores)
        per_window = np.stack([np.asarray(edited.window_scores[g]) - np.asarray(original.window_scores[g])
                               for g in groups])  # (members, windows)
        window_bones = [ensemble.flag_bones(dict(zip(groups, per_window[:, w])), threshold)
                        for w in range(per_window.shape[1])]
        windows = _narrowed([{"start": w["start"], "end": w["end"], "drop": w["score"], "bones": list(w["bones"])}
                             for w in ensemble.flagged_ranges(edited.frame_numbers, edited.window_spans,
                                                              per_window.min(axis=0), threshold, window_bones)],
                            edited.windows)
    if changed is not None and worse:
        bones = [b for b in bones if b["bone"] in changed.bones] or bones
        windows = _within_changes(windows, changed)
    return Comparison(against=original.clip, drop=drop, member=member, worse=worse, threshold=threshold,
                      bones=bones, windows=windows, notes=notes,
                      changed=sorted(changed.bones) if changed is not None else [])


def original_stretch(edited_motion, original_motion):
    """The original over the edit's frames when the edit is a shorter stretch of it (the same frame numbers,
    one run of them), else None (the same frames: nothing to cut; or frames the original does not hold)."""
    edited, original = np.asarray(edited_motion.frame_numbers), np.asarray(original_motion.frame_numbers)
    if not 0 < len(edited) < len(original) or edited_motion.frame_rate != original_motion.frame_rate:
        return None
    start = np.flatnonzero(original == edited[0])
    if not start.size or start[0] + len(edited) > len(original):
        return None
    a = int(start[0])
    if not np.array_equal(original[a:a + len(edited)], edited):
        return None
    return original_motion.take(slice(a, a + len(edited)))


def judge(edited, skeleton, edited_motion, original, original_motion, rescore, *,
          threshold: float | None = None) -> Comparison:
    """``compare`` an edit (its result and motion on ``skeleton``) with its original (result and motion), with
    the frames the edit changed; an edit that is a stretch of its original against that stretch, scored by
    ``rescore(motion) -> ScoreResult`` (the caller's method, the original's clip name). ``original`` None: the
    original is scored by ``rescore`` too, only if the edit is not a stretch of it (one score, not two)."""
    stretch = original_stretch(edited_motion, original_motion)
    note = None
    if stretch is not None:
        frames = np.asarray(stretch.frame_numbers)
        found = changes(skeleton, edited_motion, stretch)
        if _lines_up(found):
            comparison = compare(edited, rescore(stretch), threshold=threshold, changed=found)
            comparison.notes.append(f"compared with the original's frames {frames[0]}-{frames[-1]}, the edit's")
            return comparison
        note = (f"the original's frames {frames[0]}-{frames[-1]} do not hold the edit (every joint differs on most "
                "of them: renumbered?)")
    original = rescore(original_motion) if original is None else original
    comparison = compare(edited, original, threshold=threshold, changed=changes(skeleton, edited_motion, original_motion))
    if note:
        comparison.notes.insert(0, note)
    return comparison


def _lines_up(found: Changes | None) -> bool:
    """Whether a stretch of the original holds the edit: one of the joints the models read is the same on at
    least half the frames (an edit leaves most of a take alone; a stretch at the wrong frames differs nearly
    everywhere; fingers and clavicles, often never moving, say nothing)."""
    if found is None:
        return False
    return any(b not in found.bones or found.bones[b].mean() < 0.5 for b in ("root",) + JOINTS)
