"""An edit judged against the clip it was made from: did the edit make the motion less natural, and where?

An animator checking an edited clip usually has the original capture. Scoring the edit alone asks whether
it is natural, against every natural motion of the training subjects; scoring it beside its original asks
what the edit changed, against the same person's same motion. Each member's score (a z-score on the
training data, ``scoring.ScoreResult.models``) of the edit less the original's: the lowest of those
changes is the comparison's statistic, and an edit is worse than its original where some member fell by
more than ``DROP_THRESHOLD``. Where both clips have the same windows (the same frames: an edit in place),
the windows whose members fell that far say when (narrowed to a jump's or a turned limb's frames where the
edit's own ranges are), and the members' joints which bones.

``DROP_THRESHOLD`` is the equal error rate, on the validation subjects' suite (`bench accuracy --subjects 29
61`), of the suite's defects against its invisible noise and good transitions, each against its own
source clip. On the test subjects' suite at that threshold: invisible noise never flagged, 13.6% of
noise and good transitions together, 77.9% of the defects caught (the clip alone, at its shipped threshold:
54.9%); AUC 0.957 against invisible noise alone, where the clip's own score reaches 0.849
(docs/accuracy-notes.md, session 15). A good transition is flagged more often than noise: the motion after
it is another clip's, natural but different, which a comparison cannot tell from an edit by size alone.
Pure Python and NumPy, no bpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import ensemble
from .core.errors import NaturalnessError
from .evidence import JUMP
from .features import groups as fgroups

#: A member's score this many standard deviations (of its training scores) lower in the edit than in its
#: original makes the edit worse than the original (module docstring).
DROP_THRESHOLD = -1.27


class CompareError(NaturalnessError, ValueError):
    """Two results that cannot be compared (scored with different methods)."""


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
                "windows": [dict(w, bones=list(w["bones"])) for w in self.windows], "notes": list(self.notes)}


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


def compare(edited, original, *, threshold: float = DROP_THRESHOLD) -> Comparison:
    """``edited`` against ``original`` (two ``scoring.ScoreResult`` of one method)."""
    if edited.method != original.method or set(edited.models) != set(original.models):
        raise CompareError(f"expected the edit and its original scored with one method, found {edited.method!r} "
                           f"and {original.method!r}")
    change = {g: float(edited.models[g]) - float(original.models[g]) for g in edited.models}
    member = min(change, key=change.get)
    drop = change[member]
    worse = drop < threshold
    bones = [{"bone": b, "drop": d} for b, d in ensemble.flag_bones(change, threshold)] if worse else []
    windows, notes = [], []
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
    return Comparison(against=original.clip, drop=drop, member=member, worse=worse, threshold=threshold,
                      bones=bones, windows=windows, notes=notes)
