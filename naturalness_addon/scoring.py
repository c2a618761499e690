"""Scoring clips with a trained method: the pure Python API the CLI and the Blender layer share.

    method = load_method("hybrid")                      # models/hybrid.npz beside the add-on
    result = score_motion(method, skeleton, motion)     # a ScoreResult
    result.natural, result.flagged_bones, result.windows, result.curve

Needs NumPy only (no scikit-learn, no hmmlearn).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ensemble, evidence, operating_point, pinpoint
from .core.amc import CMU_FRAME_RATE
from .core.errors import NaturalnessError
from .core.fileio import without_compression
from .core.runs import true_runs
from .features import dynamics, holds, kinks
from .features import groups as fgroups
from .features.quaternion_features import check_cmu_motion, clip_features, joint_quaternions

#: The best method on the accuracy suite (docs/accuracy-notes.md): ens-slds members + dynamics members.
DEFAULT_METHOD = "hybrid"
#: Runs of frames beyond a joint's range this many 30 Hz rows apart or closer are one run (``range_findings``).
RUN_GAP_ROWS = 3
#: Where the shipped model files live: <repository or extension root>/models, unless overridden.
MODELS_ENV = "NATURALNESS_MODELS"


def default_models_dir() -> Path:
    if os.environ.get(MODELS_ENV):
        return Path(os.environ[MODELS_ENV])
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "models", here / "models_data"):
        if candidate.is_dir():
            return candidate
    return here.parent / "models"


_CACHE: dict[tuple[str, float], ensemble.Method] = {}


def load_method(name: str = DEFAULT_METHOD, models_dir=None, *, false_alarms: float | None = None) -> ensemble.Method:
    """The trained method ``name`` (one of ``ensemble.METHODS``) from ``models_dir`` (cached per file), its
    thresholds at ``false_alarms`` of its natural validation clips failed (None: the file's)."""
    from .operating_point import at_false_alarms

    if name not in ensemble.METHODS:
        raise NaturalnessError(f"expected a method among {', '.join(ensemble.METHODS)}, found {name!r}")
    path = ensemble.method_path(Path(models_dir) if models_dir else default_models_dir(), name)
    if not path.is_file():
        raise ensemble.MethodFileError(f"expected a trained model file for method {name!r} at {path}, found none "
                                       f"(train one with `python -m naturalness_addon train --methods {name}`)")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _CACHE:
        _CACHE[key] = ensemble.load(path)
    return at_false_alarms(_CACHE[key], false_alarms)


@dataclass
class ScoreResult:
    """The verdict on one clip. Frame numbers are the clip's own (1-based, as in its AMC file)."""

    clip: str
    method: str
    score: float  # min over models of their combined clip scores (eq. 3.2 under the thesis rule); higher is more natural
    threshold: float
    natural: bool
    models: dict[str, float]  # group -> combined clip score (Method.combine)
    flagged_bones: list[dict]  # {bone, score}, ASF bone names, worst first
    #: flagged frame ranges {start, end, score, bones, member, why} (flagged_ranges, pinpoint, _with_range_findings;
    #: member and why: ``evidence``)
    windows: list[dict]
    window_threshold: float
    window_score: float  # the worst window's score (NaN when the clip has no full window)
    frame_numbers: np.ndarray = field(repr=False)  # (n,) the clip's frames
    curve: np.ndarray = field(repr=False)  # (n,) per frame: min over models and covering windows (NaN: none)
    window_spans: np.ndarray = field(repr=False)  # (n_windows, 2) first and last frame of every window
    window_scores: dict[str, np.ndarray] = field(repr=False)  # group -> (n_windows,) normalised
    split_frames: list[int] = field(default_factory=list)  # frames where a hemisphere split begins a segment
    notes: list[str] = field(default_factory=list)  # what the user should know about this verdict
    #: the clip's score with every jump found interpolated (``pinpoint``), for a clip that fails and has
    #: jumps; None otherwise. At or above the threshold: the jumps are all that is wrong with it.
    score_without_jumps: float | None = None
    #: None: the method file's thresholds; else the share of its natural validation clips they fail
    #: (``operating_point.at_false_alarms``)
    false_alarms: float | None = None
    #: the comparison's threshold for this result against an original's (``compare``): the method file's, at
    #: its share of false alarms (``operating_point.drop_threshold``); None for a file that records none
    drop_threshold: float | None = None

    def frames_text(self, limit: int = 6) -> str:
        """The flagged ranges for a one-line report, each with what gives it away: "65-304 (the right foot
        slides while planted)"; "-" without any. A natural clip's ranges are below the window threshold but
        not enough to fail it, and the text says so."""
        shown = [f"{w['start']}-{w['end']}" + (f" ({w['why']})" if w.get("why") else "") for w in self.windows[:limit]]
        more = f" and {len(self.windows) - limit} more" if len(self.windows) > limit else ""
        if not shown:
            return "-"
        return ("worth a look, the clip passes: " if self.natural else "") + ", ".join(shown) + more

    def to_json(self) -> dict:
        """The CLI's JSON object (plain types only)."""
        return {"clip": self.clip, "method": self.method, "score": _finite(self.score),
                "threshold": self.threshold, "natural": bool(self.natural),
                "window_score": _finite(self.window_score) if np.isfinite(self.window_score) else None,
                "window_threshold": self.window_threshold,
                "models": {g: _finite(s) for g, s in self.models.items()},
                "flagged_bones": [{"bone": b["bone"], "score": _finite(b["score"])} for b in self.flagged_bones],
                "windows": [{"start": w["start"], "end": w["end"], "score": _finite(w["score"]),
                             "bones": list(w["bones"]), "member": w.get("member"), "why": w.get("why", "")}
                            for w in self.windows],
                "notes": list(self.notes),
                "score_without_jumps": None if self.score_without_jumps is None else _finite(self.score_without_jumps),
                "false_alarms": self.false_alarms}


def _finite(x: float) -> float:
    x = float(x)
    return x if np.isfinite(x) else (-1e300 if x < 0 else 1e300)


def range_findings(method: ensemble.Method, features) -> list[tuple[ensemble.Member, float, int, int]]:
    """(member, worst excess in degrees, first and last clip frame) for every run of frames in which a
    range-of-motion member's joint (hinge or twist) goes beyond its natural range by more than the member's
    tolerance (what it scores), in frame order per member. Runs in consecutive segments (a turned-over limb
    is cut into segments where its quaternion jumps) are one run when at most ``RUN_GAP_ROWS`` rows apart."""
    found = []
    gap = math.ceil(RUN_GAP_ROWS * features.factor)
    for member in method.members:
        if not fgroups.is_range_of_motion(member.group):
            continue
        model, runs = member.model, []
        for k, span in enumerate(features.spans):
            excess = model.excess(member.inputs(features, k))
            for a, b in true_runs(excess > model.tolerance):
                first, last, worst = int(span[a, 0]), int(span[b - 1, 1]), float(excess[a:b].max())
                if runs and first <= runs[-1][2] + 1 + gap:
                    runs[-1] = [max(runs[-1][0], worst), runs[-1][1], max(runs[-1][2], last)]
                else:
                    runs.append([worst, first, last])
        found += [(member, worst, first, last) for worst, first, last in runs]
    return found


def range_notes(method: ensemble.Method, features, findings=None) -> list[str]:
    """Why a range-of-motion member fails, in the animator's terms: which hinge (or shoulder or hip, by its
    twist) goes how far beyond its natural range, and where (clip frame numbers; ``range_findings``)."""
    notes = []
    for member, worst, first, last in (range_findings(method, features) if findings is None else findings):
        model, joint = member.model, member.group.split(".")[0]
        if fgroups.is_twist(member.group):
            notes.append(f"{joint} twists up to {worst:.0f} degrees beyond its natural range ({model.low_:.0f} to "
                         f"{model.high_:.0f} degrees about the bone; a limb turned over, its elbow or knee bending "
                         f"the wrong way), frames {first}-{last}")
        else:
            notes.append(f"{joint} goes up to {worst:.0f} degrees beyond its natural range ({model.low_:.0f} to "
                         f"{model.high_:.0f} degrees of flexion; a knee or elbow bent backwards or folded too far), "
                         f"frames {first}-{last}")
    return notes


def _narrowed_to_range_findings(windows: list[dict], findings, groups: list[str], z_windows: np.ndarray,
                                spans: np.ndarray) -> list[dict]:
    """The flagged ranges, each one whose worst window member is a range-of-motion member replaced by that
    member's runs of frames beyond its range inside the windows (a limb turned over for 0.1 s is flagged by 2 s
    windows, but its twist member knows the frames it is turned over)."""
    out = []
    for w in windows:
        worst, runs = evidence.worst_member(w, groups, z_windows, spans), []
        if worst is not None and fgroups.is_range_of_motion(worst):
            over = [(a, b) for a, b in spans if a <= w["end"] and b >= w["start"]]
            lo, hi = min(a for a, _ in over), max(b for _, b in over)
            runs = [(first, last, member.group.split(".")[0]) for member, _, first, last in findings
                    if member.group == worst and first <= hi and last >= lo]
        if not runs:
            out.append(w)
        for first, last, joint in runs:  # two ranges that share windows may name the same run: once
            if not any((o["start"], o["end"], o["bones"]) == (first, last, [joint]) for o in out):
                out.append({"start": first, "end": last, "score": w["score"], "bones": [joint], "member": worst})
    return sorted(out, key=lambda w: w["start"])


#: A frame counts as a kink when its log F lies this many standard deviations of the kink check's natural
#: windows above their mean (their sharpest frame's): the frames a kinked range is narrowed to.
KINK_FRAME_SD = 2.0


def _narrowed_to_kinks(windows: list[dict], method: ensemble.Method, features, z_windows: np.ndarray,
                       spans: np.ndarray) -> list[dict]:
    """The flagged ranges, each one whose worst window member is the kink check narrowed to its kinks: from
    its first kinked frame to its last (a segment played backwards steps at both ends), or the half-width
    either side of a lone one (a splice)."""
    groups = method.groups
    if fgroups.KINK_GROUP not in groups or not features.kinks:
        return windows
    model = method.members[groups.index(fgroups.KINK_GROUP)].model
    level = float(model.upper_level(KINK_FRAME_SD)[0])
    frames = kinks.kink_frames(features.kinks, features.spans, level)
    half = int(round(kinks.KINK_HALF_WIDTH * features.factor / kinks.PER_ROW))  # clip frames
    spans = np.asarray(spans).reshape(-1, 2)
    out = []
    for w in windows:
        # the kinks inside the windows behind the range: a range keeps the frames where their evidence
        # concentrates, and a segment's other end may lie beyond them
        over = spans[(spans[:, 0] <= w["end"]) & (spans[:, 1] >= w["start"])]
        first, last = (int(over[:, 0].min()), int(over[:, 1].max())) if len(over) else (w["start"], w["end"])
        inside = frames[(frames >= first) & (frames <= last)]
        if evidence.worst_member(w, groups, z_windows, spans) != fgroups.KINK_GROUP or not inside.size:
            out.append(w)
            continue
        lo, hi = int(inside.min()), int(inside.max())
        if hi - lo <= 2 * half:  # one kink (or a few frames of one)
            lo, hi = lo - half, hi + half
        narrowed = {**w, "start": max(lo, first), "end": min(hi, last), "member": fgroups.KINK_GROUP}
        if not any((o["start"], o["end"]) == (narrowed["start"], narrowed["end"]) for o in out):  # two ranges, one pair
            out.append(narrowed)
    return sorted(out, key=lambda w: w["start"])


def _with_range_findings(windows: list[dict], findings, models: dict, threshold: float) -> list[dict]:
    """The flagged ranges plus, for a range member that fails the clip where no flagged range lies (a limb
    turned over for a second is a segment too short for any window), the frames beyond its range."""
    extra = [{"start": first, "end": last, "score": models[member.group], "bones": [member.group.split(".")[0]],
              "member": member.group}
             for member, _, first, last in findings
             if models[member.group] < threshold and not any(w["start"] <= last and w["end"] >= first for w in windows)]
    return sorted(windows + extra, key=lambda w: w["start"]) if extra else windows


def score_motion(method: ensemble.Method | str, skeleton, motion, *, clip: str | None = None,
                 false_alarms: float | None = None) -> ScoreResult:
    """Score ``motion`` (a ``core.amc.Motion`` on ``skeleton``) with ``method`` (a Method or its name), at its
    thresholds or, with ``false_alarms`` (0.01 for 1%), at those that fail that share of its natural
    validation clips (``operating_point``)."""
    if isinstance(method, str):
        method = load_method(method)
    method = operating_point.at_false_alarms(method, false_alarms)
    check_cmu_motion(skeleton, motion)
    features = clip_features(skeleton, motion, method.reference, capture_rate=method.uses_capture_rate)
    raw = method.raw_scores(features, allow_short=True)
    notes = []
    if raw.short:
        seconds = (raw.window_spans[0, 1] - raw.window_spans[0, 0] + 1) / motion.frame_rate
        notes.append(f"shorter than the method's {method.window_length / 30.0:g} s window: scored as one window "
                     f"of {seconds:.2f} s, a less reliable verdict")
    if raw.left_out:
        notes.append(f"not judged by {', '.join(raw.left_out)}: {'they read' if len(raw.left_out) > 1 else 'it reads'} "
                     f"the capture-rate rows, and the clip is at "
                     f"{motion.frame_rate:g} fps, not 120 Hz or a multiple (scored as natural)")
    if not features.on_floor and any(fgroups.is_contact(g) for g in method.groups):
        notes.append(f"foot contacts not judged: no toe comes within {dynamics.GROUND_TOLERANCE_M * 100:g} cm of the "
                     f"floor (height 0) often enough to stand on it (hanging, climbing, a platform, or a rig whose "
                     f"floor is not at 0)")
    findings = range_findings(method, features)
    notes += range_notes(method, features, findings)
    runs = holds.held_runs(motion)
    if runs:  # why a frozen joint is flagged, and where to look: an edit's hold or the capture's lost markers
        frames = np.asarray(motion.frame_numbers)
        where = ", ".join(f"{j} frames {frames[a]}-{frames[b]}" for j, a, b in runs[:4])
        notes.append(f"held exactly still for {holds.HELD_SECONDS:g} s or more (a frozen channel, a constant "
                     f"F-curve or lost markers): {where}{f' and {len(runs) - 4} more' if len(runs) > 4 else ''}")
    z_clip, z_windows = method.combine(raw)  # per member, under the method's score rule
    groups = method.groups
    score = float(np.min(z_clip))
    models = dict(zip(groups, map(float, z_clip)))
    bones = [{"bone": b, "score": s} for b, s in ensemble.flag_bones(models, method.threshold)]
    window_score = z_windows.min(axis=0) if z_windows.size else np.zeros(0)
    flagged = window_score < method.window_threshold
    window_bones = [ensemble.flag_bones(dict(zip(groups, z_windows[:, w])), method.window_threshold)
                    if flagged[w] else [] for w in range(z_windows.shape[1])]
    windows = ensemble.flagged_ranges(features.clip_frames, raw.window_spans, window_score,
                                      method.window_threshold, window_bones)
    without = None
    if not raw.short:  # a range that jumps alone explain is their frames (``pinpoint``)
        windows, jump_notes, jumps = pinpoint.pinpointed(method, features, z_windows, windows)
        notes += jump_notes
        if jumps and score < method.threshold:  # is that all that is wrong with it?
            repaired = method.raw_scores(pinpoint.repaired_features(features, jumps), allow_short=True)
            without = float(np.min(method.combine(repaired)[0]))
            if without >= method.threshold:
                notes.append(f"with its {len(jumps)} jump{'s' if len(jumps) > 1 else ''} interpolated the clip scores "
                             f"natural ({without:.2f}, threshold {method.threshold:.2f}): fix those frames and it passes")
    windows = _narrowed_to_range_findings(windows, findings, groups, z_windows, raw.window_spans)
    windows = _narrowed_to_kinks(windows, method, features, z_windows, raw.window_spans)
    windows = _with_range_findings(windows, findings, models, method.threshold)
    if not raw.short:  # a jump no window flags is still worth a look (the verdict is the models')
        # at a multiple of 30 Hz the rows keep every k-th frame: the frames between are scanned too
        capture = ((joint_quaternions(skeleton, motion), motion.frame_numbers)
                   if isinstance(features.factor, int) and features.factor > 1 else None)
        jumps_seen, seen_notes = pinpoint.unflagged_jumps(features, windows, raw.window_spans, window_score,
                                                          method.window_threshold,
                                                          math.ceil(RUN_GAP_ROWS * features.factor), capture)
        windows = sorted(windows + jumps_seen, key=lambda w: w["start"])
        notes += seen_notes
    windows = evidence.explained(windows, groups, z_windows, raw.window_spans)
    return ScoreResult(
        clip=clip or (motion.path or "<motion>"), method=method.name, score=score, threshold=method.threshold,
        natural=bool(score >= method.threshold), models=models, flagged_bones=bones, windows=windows,
        window_threshold=method.window_threshold,
        window_score=float(window_score.min()) if window_score.size else float("nan"), frame_numbers=np.asarray(features.clip_frames),
        curve=ensemble.frame_curve(features.clip_frames, raw.window_spans, window_score),
        window_spans=raw.window_spans, window_scores={g: z_windows[i] for i, g in enumerate(groups)},
        split_frames=list(features.split_frames), notes=notes, score_without_jumps=without,
        false_alarms=method.false_alarms, drop_threshold=operating_point.drop_threshold(method))


def find_asf(clip) -> Path:
    """The skeleton beside a clip: ``NN.asf`` for ``NN_TT.amc[.gz|.xz]``, else the only ``.asf`` there."""
    clip = Path(clip)
    name = without_compression(clip.name)
    stem = name[:-4] if name.lower().endswith(".amc") else name
    subject = stem.split("_")[0]
    candidate = clip.parent / f"{subject}.asf"
    if candidate.is_file():
        return candidate
    others = sorted(clip.parent.glob("*.asf"))
    if len(others) == 1:
        return others[0]
    raise NaturalnessError(f"{clip}: expected its skeleton {candidate.name} beside it (or pass --asf), "
                           f"found {len(others)} other .asf files there")


def read_clip(clip, asf=None, *, frame_rate: float = CMU_FRAME_RATE):
    """``(skeleton, motion)`` of ``clip`` (``.amc``, ``.amc.gz``, ``.amc.xz``; at ``frame_rate`` Hz), with the
    skeleton ``asf`` or the one beside it (``find_asf``)."""
    from .core.amc import parse_amc
    from .core.asf import parse_asf

    skeleton = parse_asf(Path(asf) if asf else find_asf(clip))
    return skeleton, parse_amc(Path(clip), skeleton, frame_rate=frame_rate)


def score_file(method: ensemble.Method, clip, asf=None, *, frame_rate: float = CMU_FRAME_RATE,
               false_alarms: float | None = None) -> ScoreResult:
    """Parse ``clip`` (``read_clip``) and score it."""
    skeleton, motion = read_clip(clip, asf, frame_rate=frame_rate)
    return score_motion(method, skeleton, motion, clip=str(clip), false_alarms=false_alarms)
