"""A naturalness method: a set of (feature group, PCA, model) members, their normalisation, and its file.

Scoring follows thesis eq. 3.1-3.2. Each member ``i`` scores a clip ``D`` of ``T`` feature rows as
``s_i = log P(D | theta_i) / T`` (the sum over the clip's continuous segments), normalised with the trimmed
mean and standard deviation of the same score over the training clips: ``z_i = (s_i - mu_i) / sigma_i``.
The clip's score is ``min_i z_i``; the clip is natural when that is at least the method's threshold (set at
the equal error rate on validation data).

Beyond the thesis (its §3.4 suggestion), sliding windows of ``window_length`` rows (``window_step`` apart,
plus one window flush with the end of each segment) are scored the same way, each as an independent
sequence, and normalised per member with training statistics of windows of the same length. A window's
score is the minimum over members; windows below ``window_threshold`` are flagged, and the frames where
their evidence concentrates are the flagged frame ranges (``flagged_ranges``); the per-frame curve is, for
every frame of the clip, the minimum over the windows covering it.

Which bones a result names (``flag_bones``): every member scoring below the threshold describes some bones.
- a joint model (or the root model) names its joint;
- a limb model names its joints (the torso limb also the root) only when none of that limb's own joint
  models (nor, for the torso, the root model) is already below the threshold: otherwise those explain it;
  a limb's roughness names only the limb's joint whose own models score lowest;
- the full-body model (and the single 151-D model of the non-ensemble methods) names all its joints only
  when no smaller model is below the threshold.
A bone's score is the lowest score among the members that name it; bones are listed worst first.

Score rule (``Method.combination``). ``"thesis"`` is the above. ``"selfref"`` (the ensembles' default since
docs/accuracy-notes.md) combines, per member, two terms z-scored with natural clips of the VALIDATION
subjects: the clip term ``(s_i - val_clip_mean_i) / val_clip_std_i`` and the self-referenced term
``(r_i - selfref_mean_i) / selfref_std_i``, where ``r_i`` is the member's worst window minus its median window
on the same clip (windows normalised with ``window_mean``/``window_std``). The member's combined score is the
minimum of the two terms, and the clip's score is the minimum over members as before. A clip with fewer than
two windows has no self-referenced term: its members use the clip term alone. ``"val-z"`` (the rule of the
methods with dynamics members) is the clip term alone. The limbs' roughness members take their training
statistics for the clip term (``Member.judged_on_training_spread``). Windows, the per-frame curve and the window
threshold are the same under every rule.

Dynamics members (``models.window_gaussian``, groups ``"<joint>.dynamics"``, the foot contact groups, the
mirror pairs' ``"<joint>.symmetry"`` and the limbs' ``"<limb>.roughness"``; ``models.flight_gravity`` for ``"body.flight"``) score windows
only: their clip score ``s_i`` is their worst window's log density, normalised like the rest.
A ``"composite"`` method (``METHODS``) holds the members of other methods, each with its own statistics.
An *optional* member (``Member.optional``: a capture-rate check natural motion never fails, the retiming
check ``"body.resampling120"``, and the kink check ``"body.kinks120"``) is judged only where a clip has what it reads
(120 Hz rows) and otherwise scores its natural value, z = 0, and is named in ``RawScores.left_out``: so the default
method carries it without moving any natural score or normalisation at other rates (nor, for the retiming check,
the threshold; the kink check is rarely a natural clip's lowest member, see ``Member.optional``).

A method file is one ``.npz`` written atomically and read with ``allow_pickle=False``: a ``header`` array
holding UTF-8 JSON (schema name and version, method, members and their statistics, thresholds, windows,
training split and sizes), ``reference`` (18, 4) joint reference quaternions, and each member's PCA and model
arrays under ``m<i>.pca.*`` and ``m<i>.model.*``. Anything else gives a :class:`MethodFileError`.
"""
from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .core.cmu import GROUPS, JOINTS
from .core.errors import NaturalnessError
from .core.fileio import atomic_write_bytes
from .core.runs import true_runs
from .features import groups as fgroups
from .features.pca import PCA
from .features.quaternion_features import ClipFeatures

SCHEMA = "naturalness.method"
SCHEMA_VERSION = 1
MAX_METHOD_FILE_BYTES = 256 * 2**20

#: The seven methods of Table 3.1 and ours: model kind and feature groups. "window_checks" members each judge
#: windows by one statistic, the check chosen by group (``training.make_estimator``: a Gaussian over window
#: statistics, a range of motion, gravity in flight); "composite" methods hold other methods' members.
METHODS: dict[str, tuple[str, tuple[str, ...]]] = {
    "naive_bayes": ("naive_bayes", (fgroups.ALL,)),
    "mog": ("mog", (fgroups.ALL,)),
    "ens-mog": ("mog", GROUPS),
    "hmm": ("hmm", (fgroups.ALL,)),
    "ens-hmm": ("hmm", GROUPS),
    "slds": ("slds", (fgroups.ALL,)),
    "ens-slds": ("slds", GROUPS),
    # beyond the thesis: window statistics of each joint's dynamics, of each foot's contacts, of whether a
    # limb copies its mirror image, whether flights fall with gravity (FlightGravity, not a Gaussian) and
    # whether knees and elbows stay within their natural range, shoulders and hips within their twist's
    # (RangeOfMotion), and whether a limb moves more roughly than natural motion at its speed
    "dynamics": ("window_checks", fgroups.DYNAMICS_GROUPS + fgroups.CONTACT_GROUPS + fgroups.SYMMETRY_GROUPS
                 + (fgroups.FLIGHT_GROUP,) + fgroups.OSCILLATION_GROUPS + fgroups.RANGE_GROUPS
                 + fgroups.TWIST_GROUPS + fgroups.ROUGHNESS_GROUPS),
    # the joints' dynamics at the capture rate, and the traces of a retiming there (clips at 120 Hz only:
    # raw mocap, pipelines)
    "dynamics120": ("window_checks", fgroups.FINE_GROUPS + (fgroups.RESAMPLING_GROUP,)),
    # the retiming check alone, at the capture rate: part of the default, judged where a clip has 120 Hz rows
    "retiming120": ("window_checks", (fgroups.RESAMPLING_GROUP,)),
    # whether the whole body's velocities step at a frame (a splice, a reversal): judged likewise
    "kinks120": ("window_checks", (fgroups.KINK_GROUP,)),
    # the members of other methods together ("composite": the groups name those methods)
    "hybrid": ("composite", ("ens-slds", "dynamics", "retiming120", "kinks120")),
    "hybrid120": ("composite", ("ens-slds", "dynamics", "dynamics120", "kinks120")),
}
#: Model kinds whose groups are reduced with PCA first (thesis §3.2).
PCA_KINDS = ("hmm", "slds")
DEFAULT_WINDOW_LENGTH = 60  # rows at 30 Hz: 2 s
DEFAULT_WINDOW_STEP = 15
#: The fewest feature rows (0.5 s at 30 Hz) a clip shorter than the window is scored from (one window).
MIN_SHORT_ROWS = 15
TRIM = 0.05
#: Score rules (module docstring); files without a ``combination`` are "thesis".
COMBINATIONS = ("thesis", "selfref", "val-z")
#: The per-member statistics the "selfref" rule needs.
SELFREF_FIELDS = ("val_clip_mean", "val_clip_std", "selfref_mean", "selfref_std")


def uses_capture_rate(name: str) -> bool:
    """Whether the method ``name`` (of ``METHODS``) has members on the 120 Hz rows (``ClipFeatures.fine``
    or ``kinks``)."""
    kind, groups = METHODS[name]
    if kind == "composite":
        return any(uses_capture_rate(part) for part in groups)
    return any(fgroups.is_capture_rate(g) for g in groups)


class MethodFileError(NaturalnessError, ValueError):
    """A method file that is corrupted, truncated, foreign or of another schema version."""


class ClipTooShortError(NaturalnessError, ValueError):
    """A clip with fewer feature rows than the method's window."""


# ------------------------------------------------------------------------------------------ statistics
def trimmed_mean_std(values, trim: float = TRIM) -> tuple[float, float]:
    """Mean and standard deviation after dropping ``trim`` of the values at each end (thesis §3.2)."""
    v = np.sort(np.asarray(values, dtype=np.float64).ravel())
    if v.size == 0:
        raise NaturalnessError("expected at least one training score to normalise with, found none")
    cut = int(np.floor(trim * v.size))
    if v.size - 2 * cut >= 2:
        v = v[cut: v.size - cut]
    std = float(v.std())
    return float(v.mean()), max(std, 1e-9)


def roc_auc(positive, negative) -> float:
    """Area under the ROC curve with higher = positive (ties count half): the Mann-Whitney statistic."""
    pos, neg = np.asarray(positive, float).ravel(), np.asarray(negative, float).ravel()
    if pos.size == 0 or neg.size == 0:
        return float("nan")
    ranks = _ranks(np.concatenate([pos, neg]))
    return float((ranks[: pos.size].sum() - pos.size * (pos.size + 1) / 2) / (pos.size * neg.size))


def _ranks(x):
    order = np.argsort(x, kind="mergesort")
    ranks = np.empty(x.size)
    sorted_x = x[order]
    i = 0
    while i < x.size:
        j = i
        while j + 1 < x.size and sorted_x[j + 1] == sorted_x[i]:
            j += 1
        ranks[order[i: j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def equal_error_threshold(positive, negative) -> tuple[float, float]:
    """(threshold, accuracy at it): scores >= threshold are called natural, where the share of natural
    clips rejected is closest to the share of unnatural ones accepted (the equal error rate)."""
    pos, neg = np.sort(np.asarray(positive, float).ravel()), np.sort(np.asarray(negative, float).ravel())
    if pos.size == 0 or neg.size == 0:
        raise NaturalnessError(f"expected natural and unnatural validation scores, found {pos.size} and {neg.size}")
    candidates = np.unique(np.concatenate([pos, neg, [np.inf]]))
    false_reject = np.searchsorted(pos, candidates, side="left") / pos.size      # pos < t
    false_accept = 1.0 - np.searchsorted(neg, candidates, side="left") / neg.size  # neg >= t
    best = int(np.argmin(np.abs(false_reject - false_accept) + 1e-9 * candidates.clip(-1e9, 1e9)))
    t = candidates[best]
    # halfway to the next lower score, so that the threshold does not sit on a validation clip
    below = candidates[best - 1] if best > 0 else t - 1.0
    threshold = float((t + below) / 2.0) if np.isfinite(t) else float(below + 1.0)
    accuracy = 1.0 - (false_reject[best] + false_accept[best]) / 2.0
    return threshold, float(accuracy)


# ----------------------------------------------------------------------------------------------- members
@dataclass
class Member:
    """One model of a method: its feature group, optional PCA, the estimator and its training statistics."""

    group: str
    model: object  # a models.base.SequenceModel
    pca: PCA | None = None
    clip_mean: float = 0.0
    clip_std: float = 1.0
    window_mean: float = 0.0
    window_std: float = 1.0
    # "selfref" rule only (None otherwise): validation statistics of the raw clip score and of the
    # self-referenced score (module docstring)
    val_clip_mean: float | None = None
    val_clip_std: float | None = None
    selfref_mean: float | None = None
    selfref_std: float | None = None

    def project(self, rows: np.ndarray) -> np.ndarray:
        x = fgroups.select(rows, self.group)
        return self.pca.transform(x) if self.pca is not None else x

    def inputs(self, features: ClipFeatures, segment: int) -> np.ndarray:
        """The member's input rows for one segment of a clip's features."""
        if fgroups.is_capture_rate(self.group):
            if not self.available(features):
                raise NaturalnessError(
                    f"expected a clip at {fgroups.FINE_RATE:g} Hz (or a multiple) for the capture-rate member "
                    f"{self.group!r}, found one at {30 * features.factor:g} Hz (methods without '120' score any rate)")
            if fgroups.is_kink(self.group):
                return features.kinks[segment]
            fine = features.fine[segment]
            if self.group == fgroups.RESAMPLING_GROUP:  # every joint's capture frames, side by side
                return fine.reshape(len(fine), -1)
            return fine[:, fgroups.fine_joint(self.group)]
        # rows computed beside the feature rows from the clip's forward kinematics: the feet's, the limbs' ends
        if fgroups.is_contact(self.group) or fgroups.is_flight(self.group):
            what, rows, columns = "foot contact", features.contacts, fgroups.row_columns(self.group)
        elif fgroups.is_roughness(self.group):
            what, rows, columns = "limb-end", features.limb_ends, fgroups.ROUGHNESS_COLUMNS[self.group]
        else:
            return self.project(features.segments[segment])
        if len(rows) != len(features.segments):
            raise NaturalnessError(f"member {self.group!r} needs the clip's {what} rows, found features without them "
                                   "(compute them with features.quaternion_features.clip_features)")
        return rows[segment][:, list(columns)]

    def spread(self, values, trim: float = TRIM) -> tuple[float, float]:
        """Trimmed mean and standard deviation of natural scores of this member, the deviation at least the
        model's ``min_spread``: a check that natural motion never fails (``WindowGaussian`` with a dead
        zone) scores every natural clip alike, and its failures are measured in its own units instead."""
        mean, std = trimmed_mean_std(values, trim)
        return mean, max(std, float(getattr(self.model, "min_spread", 0.0) or 0.0))

    @property
    def windows_only(self) -> bool:
        """True for members that score windows, not frames: their clip score is their worst window."""
        return bool(getattr(self.model, "WINDOWS_ONLY", False))

    @property
    def min_frames(self) -> int:
        return int(getattr(self.model, "MIN_FRAMES", 1))

    @property
    def optional(self) -> bool:
        """A check natural motion never fails (its model has a ``min_spread``: every natural clip scores it
        alike) that reads the 120 Hz rows, as the retiming check does: judged where a clip has them and left
        out elsewhere, scored as its natural value, which moves no natural clip's score, normalisation or
        threshold at any rate. The kink check is left out likewise though natural motion can fail it: it is
        rarely a natural clip's lowest member (natural clips failed at the threshold are the same with it and
        without, docs/accuracy-notes.md, session 20), so a clip at another rate is judged by the threshold
        as before, by the other members."""
        if fgroups.is_kink(self.group):
            return True
        return fgroups.is_fine(self.group) and float(getattr(self.model, "min_spread", 0.0) or 0.0) > 0

    @property
    def judged_on_training_spread(self) -> bool:
        """A limb's roughness is z-scored with the training clips' statistics under every rule, not the validation
        subjects': the two validation subjects' limbs are far smoother than the fourteen training subjects'
        (their roughness minima spread a third as wide). Z-scored on them, the test subjects' natural clips sat
        at a median of -1.1 and their whole clips failed 10.4% of the time, against 7.5% before the members;
        z-scored on the training clips they fail as often as before (docs/accuracy-notes.md, session 19). A
        Gaussian of a few parameters fitted on thousands of windows is not flattered by scoring its own
        training clips, as the pose models are."""
        return fgroups.is_roughness(self.group)

    def available(self, features: ClipFeatures) -> bool:
        """Whether the clip's features hold what the member reads (only capture-rate members may lack it)."""
        if fgroups.is_kink(self.group):
            return len(features.kinks) == len(features.segments)
        return not fgroups.is_fine(self.group) or len(features.fine) == len(features.segments)


@dataclass
class RawScores:
    """Unnormalised member scores of one clip: clip-level (n_members,) and windows (n_members, n_windows)."""

    clip: np.ndarray
    windows: np.ndarray
    window_spans: np.ndarray  # (n_windows, 2) first and last clip frame number of each window
    n_rows: int
    short: bool = False  # a clip shorter than the window, scored as one window of its own length
    left_out: tuple[str, ...] = ()  # optional members the clip could not be judged by (Member.optional)


def window_layout(segment_lengths, length: int, step: int) -> list[tuple[int, int]]:
    """(segment, start row) of every window: every ``step`` rows, plus one flush with the segment's end."""
    out = []
    for s, n in enumerate(segment_lengths):
        if n < length:
            continue
        starts = list(range(0, n - length + 1, step))
        if starts[-1] != n - length:
            starts.append(n - length)
        out += [(s, a) for a in starts]
    return out


@dataclass
class Method:
    """A trained naturalness method (see the module docstring)."""

    name: str
    members: list[Member]
    reference: np.ndarray  # (18, 4) joint reference orientations of the training data
    threshold: float = 0.0
    window_threshold: float = 0.0
    window_length: int = DEFAULT_WINDOW_LENGTH
    window_step: int = DEFAULT_WINDOW_STEP
    info: dict = field(default_factory=dict)  # training split, sizes, configuration, validation results
    combination: str = "thesis"  # the score rule, one of COMBINATIONS (module docstring)
    #: None: the thresholds are the file's (the validation equal error rate); else the share of natural
    #: validation clips they fail (``operating_point.at_false_alarms``; not saved)
    false_alarms: float | None = None

    @property
    def groups(self) -> list[str]:
        return [m.group for m in self.members]

    @property
    def uses_capture_rate(self) -> bool:
        """Whether some member reads the 120 Hz rows, which ``clip_features`` then has to compute."""
        return any(fgroups.is_capture_rate(g) for g in self.groups)

    @property
    def n_parameters(self) -> int:
        total = 0
        for m in self.members:
            total += int(m.model.n_parameters)
            if m.pca is not None:
                total += m.pca.components.size + m.pca.mean.size
        return total

    # -------------------------------------------------------------------------------------- scoring
    def raw_scores(self, features: ClipFeatures, *, windows: bool = True, allow_short: bool = False) -> RawScores:
        """Each member's eq. 3.1 score of the whole clip and of each window (before normalisation).

        A clip with fewer rows than the window raises :class:`ClipTooShortError`, unless ``allow_short``
        and its longest continuous segment has at least ``MIN_SHORT_ROWS``: then that segment is scored as
        one window of its own length (``RawScores.short``), normalised with the full windows' statistics,
        so the verdict is less reliable (training and thresholds never use short clips)."""
        length, step = self.window_length, self.window_step
        windows = windows or any(m.windows_only for m in self.members)  # their clip score is a window's
        min_frames = max(m.min_frames for m in self.members)
        usable = [i for i, seg in enumerate(features.segments) if len(seg) >= min_frames]
        n_rows = int(sum(len(features.segments[i]) for i in usable))
        short = False
        if n_rows < length:
            longest = max((len(features.segments[i]) for i in usable), default=0)
            floor = max(MIN_SHORT_ROWS, min_frames)
            f = features.factor
            if not allow_short or longest < floor:
                least = f"{floor / 30.0:g} s ({math.ceil((floor + 2) * f)} frames at {30 * f:g} Hz) scored as one " \
                    "window, " if allow_short else ""
                raise ClipTooShortError(
                    f"expected a clip of at least {least}{length / 30.0:g} s ({math.ceil((length + 2) * f)} frames at "
                    f"{30 * f:g} Hz) for method {self.name!r}'s full windows, found {len(features.clip_frames)} "
                    f"frames ({n_rows} usable feature rows at 30 Hz, the longest continuous run {longest})")
            length = step = longest
            windows, short = True, True
        layout = window_layout([len(s) for s in features.segments], length, step) if windows else []
        spans = np.array([[features.spans[s][a, 0], features.spans[s][a + length - 1, 1]] for s, a in layout],
                         dtype=np.int64).reshape(-1, 2)
        from .models.forward import frame_log_likelihood_many, score_windows_many

        left_out = [i for i, m in enumerate(self.members) if m.optional and not m.available(features)]
        active = [i for i in range(len(self.members)) if i not in left_out]
        if not active:  # a method of optional members only (retiming120) has nothing to judge this clip by
            raise NaturalnessError(
                f"expected a clip at {fgroups.FINE_RATE:g} Hz (or a multiple) for method {self.name!r}, whose members "
                f"all read the capture-rate rows; found one at {30 * features.factor:g} Hz")
        models = [self.members[i].model for i in active]
        # a windows-only member's clip score is its worst window, so it needs frame terms only where the clip
        # has no full window (segments all shorter than the window: their frame terms stand in)
        windowed = {s for s in usable if windows and len(features.segments[s]) >= length}  # segments with a full window
        framed = [j for j, i in enumerate(active) if not (windowed and self.members[i].windows_only)]
        totals = np.zeros(len(active))
        columns = []
        for s in usable:
            inputs = [self.members[i].inputs(features, s) for i in active]
            # the members' recursions run as one batch per state count (models.forward)
            lls = frame_log_likelihood_many([models[j] for j in framed], [inputs[j] for j in framed])
            totals[framed] += [float(ll.sum()) for ll in lls]
            if s in windowed:
                starts = [a for seg, a in layout if seg == s]
                columns.append(np.stack(score_windows_many(models, inputs, length, step)))
                if len(starts) > columns[-1].shape[1]:  # the extra window flush with the segment's end
                    tail = [x[starts[-1]: starts[-1] + length] for x in inputs]
                    columns.append(np.stack(score_windows_many(models, tail, length, length)))
        # a member left out scores its natural value: 0 once normalised, under every rule
        clip = np.array([m.val_clip_mean if m.val_clip_mean is not None else m.clip_mean for m in self.members])
        n_windows = sum(c.shape[1] for c in columns)
        win = np.repeat(np.array([[m.window_mean] for m in self.members], dtype=np.float64), n_windows, axis=1)
        clip[active] = totals / n_rows
        if columns:
            win[active] = np.concatenate(columns, axis=1)
        only = [i for i in active if self.members[i].windows_only]
        if only and win.shape[1]:
            clip[only] = win[only].min(axis=1)
        # a check of single rows (a joint's range) also judges the segments too short for a window, however
        # short: a limb turned over for a second, or for a tenth of one (three rows), is such a segment, cut
        # from the rest where its quaternion jumps
        rows = [j for j, i in enumerate(active) if getattr(models[j], "ROW_CHECK", False)]
        for s in (range(len(features.segments)) if rows else []):
            if s not in windowed and len(features.segments[s]):
                for j in rows:
                    x = self.members[active[j]].inputs(features, s)
                    worst = float(models[j].window_log_density(x, np.zeros(1, dtype=np.intp), len(x))[0])
                    clip[active[j]] = min(clip[active[j]], worst)
        return RawScores(clip=clip, windows=win, window_spans=spans, n_rows=n_rows, short=short,
                         left_out=tuple(self.members[i].group for i in left_out))

    def normalise(self, raw: RawScores) -> tuple[np.ndarray, np.ndarray]:
        """(z clip (n_members,), z windows (n_members, n_windows))."""
        cm = np.array([m.clip_mean for m in self.members])
        cs = np.array([m.clip_std for m in self.members])
        wm = np.array([m.window_mean for m in self.members])[:, None]
        ws = np.array([m.window_std for m in self.members])[:, None]
        return (raw.clip - cm) / cs, (raw.windows - wm) / ws

    def self_referenced(self, raw: RawScores) -> np.ndarray | None:
        """(n_members,) each member's worst minus median normalised window, or None under two windows."""
        if raw.windows.shape[1] < 2:
            return None
        _, z = self.normalise(raw)
        return z.min(axis=1) - np.median(z, axis=1)

    def combine(self, raw: RawScores) -> tuple[np.ndarray, np.ndarray]:
        """(per-member combined clip scores (n_members,) whose minimum is the clip score, z windows) under
        the method's ``combination`` rule (module docstring)."""
        z_clip, z_windows = self.normalise(raw)
        if self.combination == "thesis":
            return z_clip, z_windows
        if self.combination not in ("selfref", "val-z"):
            raise NaturalnessError(f"expected a combination among {', '.join(COMBINATIONS)}, found {self.combination!r}")
        missing = [f for f in SELFREF_FIELDS if any(getattr(m, f) is None for m in self.members)]
        if missing:
            raise NaturalnessError(f"method {self.name!r}: the selfref rule needs {', '.join(missing)} on every "
                                   "member, found them missing (run `train --thresholds-only`)")
        vm = np.array([m.val_clip_mean for m in self.members])
        vs = np.array([m.val_clip_std for m in self.members])
        combined = (raw.clip - vm) / vs
        r = self.self_referenced(raw) if self.combination == "selfref" else None
        if r is not None:
            rm = np.array([m.selfref_mean for m in self.members])
            rs = np.array([m.selfref_std for m in self.members])
            combined = np.minimum(combined, (r - rm) / rs)
        return combined, z_windows

    def set_selfref_statistics(self, raws: list[RawScores], trim: float = TRIM) -> None:
        """The "selfref" rule's statistics from raw scores of natural VALIDATION clips (never test clips);
        the self-referenced ones from the clips with at least two windows. A member ``judged_on_training_spread``
        keeps its training statistics as its clip term's."""
        refs = [r for r in map(self.self_referenced, raws) if r is not None]
        if not raws or not refs:
            raise NaturalnessError(f"expected natural validation clips with at least two windows, found "
                                   f"{len(raws)} clips, {len(refs)} with two windows or more")
        for i, member in enumerate(self.members):
            if member.judged_on_training_spread:
                member.val_clip_mean, member.val_clip_std = member.clip_mean, member.clip_std
            else:
                member.val_clip_mean, member.val_clip_std = member.spread([r.clip[i] for r in raws], trim)
            member.selfref_mean, member.selfref_std = member.spread([r[i] for r in refs], trim)

    def set_statistics(self, raws: list[RawScores], trim: float = TRIM) -> None:
        """Normalisation statistics from the raw scores of the training clips."""
        for i, member in enumerate(self.members):
            member.clip_mean, member.clip_std = member.spread([r.clip[i] for r in raws], trim)
            windows = np.concatenate([r.windows[i] for r in raws])
            if windows.size == 0:
                windows = np.array([r.clip[i] for r in raws])
            member.window_mean, member.window_std = member.spread(windows, trim)

    # ---------------------------------------------------------------------------------------- files
    def header(self) -> dict:
        return {
            "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "method": self.name,
            "groups": self.groups, "threshold": self.threshold, "window_threshold": self.window_threshold,
            "window_length": self.window_length, "window_step": self.window_step, "feature_rate": 30.0,
            "members": [{"group": m.group, "kind": str(np.asarray(m.model.to_arrays()["kind"])),
                         "pca_components": None if m.pca is None else m.pca.n_components,
                         "n_parameters": int(m.model.n_parameters),
                         "clip_mean": m.clip_mean, "clip_std": m.clip_std,
                         "window_mean": m.window_mean, "window_std": m.window_std,
                         **{f: getattr(m, f) for f in SELFREF_FIELDS if getattr(m, f) is not None}}
                        for m in self.members],
            "combination": self.combination,
            "n_parameters": self.n_parameters,
            "info": self.info,
        }

    def to_bytes(self) -> bytes:
        arrays = {"header": np.frombuffer(json.dumps(self.header(), sort_keys=True).encode(), dtype=np.uint8),
                  "reference": np.asarray(self.reference, dtype=np.float64)}
        for i, m in enumerate(self.members):
            for k, v in m.model.to_arrays().items():
                arrays[f"m{i}.model.{k}"] = np.asarray(v)
            if m.pca is not None:
                for k, v in m.pca.to_arrays().items():
                    arrays[f"m{i}.pca.{k}"] = np.asarray(v)
        for k, v in arrays.items():
            if v.dtype.kind == "O":
                raise NaturalnessError(f"refusing to write an object array ({k}) into a method file")
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        return buffer.getvalue()

    def save(self, path) -> Path:
        if self.false_alarms is not None:  # the file's thresholds are its validation's equal error rate
            raise NaturalnessError(f"refusing to save method {self.name} with its thresholds moved to "
                                   f"{self.false_alarms:.1%} false alarms: save the method as loaded")
        path = Path(path)
        atomic_write_bytes(path, self.to_bytes())
        return path


def method_path(models_dir, name: str) -> Path:
    return Path(models_dir) / f"{name}.npz"


def load(path) -> Method:
    """Read a method file (see the module docstring); never unpickles, never executes anything."""
    path = Path(path)
    if not path.is_file():
        raise MethodFileError(f"expected a method file at {path}, found none")
    if path.stat().st_size > MAX_METHOD_FILE_BYTES:
        raise MethodFileError(f"{path}: expected a method file under {MAX_METHOD_FILE_BYTES >> 20} MB, "
                              f"found {path.stat().st_size} bytes")
    try:
        npz = np.load(path, allow_pickle=False)
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise MethodFileError(f"{path}: expected an .npz archive of arrays, found a single array")
        with npz:
            arrays = {k: npz[k] for k in npz.files}
    except MethodFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError, RuntimeError) as exc:
        raise MethodFileError(f"{path}: expected a Naturalness method file (.npz of plain arrays), "
                              f"found unreadable data ({type(exc).__name__}: {exc})") from None
    try:
        return method_from_arrays(arrays, source=str(path))
    except MethodFileError:
        raise
    except NaturalnessError as exc:
        raise MethodFileError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise MethodFileError(f"{path}: expected a consistent method file, found a problem "
                              f"({type(exc).__name__}: {exc})") from None


def _read_header(arrays, source) -> dict:
    if "header" not in arrays:
        raise MethodFileError(f"{source}: expected a 'header' array, found only {sorted(arrays)[:8]}")
    raw = arrays["header"]
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise MethodFileError(f"{source}: expected the header as a 1-D uint8 array, found {raw.dtype} {raw.shape}")
    try:
        header = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MethodFileError(f"{source}: expected a JSON header, found undecodable bytes ({exc})") from None
    if not isinstance(header, dict) or header.get("schema") != SCHEMA:
        found = header.get("schema") if isinstance(header, dict) else type(header).__name__
        raise MethodFileError(f"{source}: expected schema {SCHEMA!r}, found {found!r}")
    if header.get("schema_version") != SCHEMA_VERSION:
        raise MethodFileError(f"{source}: expected schema_version {SCHEMA_VERSION}, "
                              f"found {header.get('schema_version')!r}")
    return header


def method_from_arrays(arrays: dict, source: str = "<arrays>") -> Method:
    from .models import load_model

    header = _read_header(arrays, source)
    for k, v in arrays.items():
        if v.dtype.kind not in "fiuUb":
            raise MethodFileError(f"{source}: expected plain numeric or string arrays, found {k} of dtype {v.dtype}")
    reference = np.asarray(arrays.get("reference"), dtype=np.float64)
    if reference.shape != (len(JOINTS), 4) or not np.all(np.isfinite(reference)):
        raise MethodFileError(f"{source}: expected 'reference' of shape (18, 4), finite, found {reference.shape}")
    members = []
    entries = header.get("members")
    if not isinstance(entries, list) or not entries:
        raise MethodFileError(f"{source}: expected a non-empty list of members in the header, found {entries!r}")
    for i, entry in enumerate(entries):
        group = entry.get("group")
        if group not in fgroups.COLUMNS and not (fgroups.is_contact(group) or fgroups.is_capture_rate(group)
                                                 or fgroups.is_flight(group) or fgroups.is_roughness(group)):
            raise MethodFileError(f"{source}: expected member {i}'s group among the feature groups, found {group!r}")
        model_arrays = {k[len(f"m{i}.model."):]: v for k, v in arrays.items() if k.startswith(f"m{i}.model.")}
        pca_arrays = {k[len(f"m{i}.pca."):]: v for k, v in arrays.items() if k.startswith(f"m{i}.pca.")}
        if not model_arrays:
            raise MethodFileError(f"{source}: expected arrays m{i}.model.* for member {i} ({group}), found none")
        model = load_model(model_arrays)
        pca = PCA.from_arrays(pca_arrays) if pca_arrays else None
        width = fgroups.width(group)
        if pca is not None and pca.mean.shape[0] != width:
            raise MethodFileError(f"{source}: expected member {i}'s PCA over {width} features, found {pca.mean.shape[0]}")
        expected = pca.n_components if pca is not None else width
        if getattr(model, "n_features_", expected) != expected:
            raise MethodFileError(f"{source}: expected member {i}'s model over {expected} features, "
                                  f"found {model.n_features_}")
        stats = [float(entry[k]) for k in ("clip_mean", "clip_std", "window_mean", "window_std")]
        if not all(np.isfinite(stats)) or stats[1] <= 0 or stats[3] <= 0:
            raise MethodFileError(f"{source}: expected finite statistics with positive spreads for member {i}, "
                                  f"found {stats}")
        extra = {f: float(entry[f]) for f in SELFREF_FIELDS if entry.get(f) is not None}
        if not all(np.isfinite(list(extra.values()))) or any(extra.get(f, 1.0) <= 0 for f in ("val_clip_std", "selfref_std")):
            raise MethodFileError(f"{source}: expected finite selfref statistics with positive spreads for member "
                                  f"{i}, found {extra}")
        members.append(Member(group=group, model=model, pca=pca, clip_mean=stats[0], clip_std=stats[1],
                              window_mean=stats[2], window_std=stats[3], **extra))
    length, step = int(header["window_length"]), int(header["window_step"])
    if length < 1 or step < 1:
        raise MethodFileError(f"{source}: expected a positive window length and step, found {length}, {step}")
    combination = header.get("combination", "thesis")  # older files: the thesis rule
    if combination not in COMBINATIONS:
        raise MethodFileError(f"{source}: expected a combination among {', '.join(COMBINATIONS)}, found {combination!r}")
    if combination in ("selfref", "val-z"):
        missing = [f for f in SELFREF_FIELDS if any(getattr(m, f) is None for m in members)]
        if missing:
            raise MethodFileError(f"{source}: expected {', '.join(missing)} on every member for the selfref rule, "
                                  "found them missing")
    return Method(name=str(header["method"]), members=members, reference=reference,
                  threshold=float(header["threshold"]), window_threshold=float(header["window_threshold"]),
                  window_length=length, window_step=step, info=dict(header.get("info") or {}),
                  combination=combination)


# ------------------------------------------------------------------------------------------ flagging
def flag_bones(z_by_group: dict[str, float], threshold: float) -> list[tuple[str, float]]:
    """(bone, score) named by the members below ``threshold``, worst first (rule: module docstring)."""
    below = {g: float(s) for g, s in z_by_group.items() if s < threshold}
    named: dict[str, float] = {}

    def name(bones, score):
        for b in bones:
            named[b] = min(score, named.get(b, np.inf))

    for g, s in below.items():
        if fgroups.group_level(g) == 0:
            name(fgroups.BONES[g], s)
    # the bones the joint-level members below name (a joint's dynamics, range or twist as well as its pose)
    small_below = {b for g in below if fgroups.group_level(g) == 0 for b in fgroups.BONES[g]}
    for g, s in below.items():
        if fgroups.group_level(g) == 1 and not (set(fgroups.BONES[g]) & small_below):
            name(_worst_joint(z_by_group, fgroups.BONES[g]) if fgroups.is_roughness(g) else fgroups.BONES[g], s)
    if not any(fgroups.group_level(g) < 2 for g in below):
        for g, s in below.items():
            if fgroups.group_level(g) == 2:
                name(fgroups.BONES[g], s)
    order = {b: i for i, b in enumerate(("root",) + JOINTS)}
    return sorted(named.items(), key=lambda item: (item[1], order.get(item[0], 99)))


def _worst_joint(z_by_group: dict[str, float], bones) -> tuple[str]:
    """Of a limb's ``bones``, the one whose own (joint-level) members score lowest: a rough limb shakes from
    one joint, and naming all three halves the precision (docs/accuracy-notes.md, Session 20). The first
    bone when none of them has a member of its own."""
    def floor(bone):
        own = [s for g, s in z_by_group.items() if fgroups.group_level(g) == 0 and bone in fgroups.BONES.get(g, ())]
        return min(own, default=np.inf)
    return (min(bones, key=floor),)


#: Within a stretch of flagged windows, a frame is reported when its evidence (how far below the window
#: threshold the windows covering it lie, summed) is at least this share of the stretch's strongest frame's.
#: Windows are 2 s long and overlap: the plain union reports up to 2 s of natural motion either side of a
#: short defect. Chosen on the validation suite (0.3-0.6 within 0.005 of each other in IoU with the altered
#: frames; 0.5 flags fewer natural frames): docs/accuracy-notes.md, Session 10.
RANGE_EVIDENCE_SHARE = 0.5


def flagged_ranges(clip_frames: np.ndarray, spans: np.ndarray, scores: np.ndarray, threshold: float,
                   bones: list[list[tuple[str, float]]], share: float = RANGE_EVIDENCE_SHARE) -> list[dict]:
    """The clip frames a result reports as unnatural: list of {start, end, score, bones}, in frame order.

    Windows scoring below ``threshold`` are flagged; overlapping or adjacent flagged windows form a stretch;
    within a stretch the frames whose evidence is at least ``share`` of its maximum are kept (see
    ``RANGE_EVIDENCE_SHARE``; ``share=0`` keeps the whole stretch). A range's score is the lowest of the
    flagged windows overlapping it, its bones theirs (each at its lowest score), worst first.
    """
    frames = np.asarray(clip_frames)
    spans, scores = np.asarray(spans), np.asarray(scores, dtype=np.float64)
    flagged = np.flatnonzero(scores < threshold)
    if not flagged.size:
        return []
    lo = np.searchsorted(frames, spans[:, 0], "left")
    hi = np.searchsorted(frames, spans[:, 1], "right")
    evidence = np.zeros(len(frames))
    covered = np.zeros(len(frames) + 1, dtype=np.int64)
    for w in flagged:
        evidence[lo[w]:hi[w]] += threshold - scores[w]
        covered[lo[w]] += 1
        covered[hi[w]] -= 1
    # stretches: runs of frames covered by some flagged window, adjacent windows joined (frame numbers)
    inside = np.cumsum(covered[:-1]) > 0
    joined: list[list[int]] = []
    for a, stop in true_runs(inside):
        b = stop - 1  # inclusive from here on
        if joined and frames[a] <= frames[joined[-1][1]] + 1:
            joined[-1][1] = b
        else:
            joined.append([a, b])
    out = []
    for a, b in joined:
        e = evidence[a:b + 1]
        for i, j in ((a + i, a + k - 1) for i, k in true_runs(e >= share * e.max())):
            ws = [w for w in flagged if lo[w] <= j and hi[w] - 1 >= i]
            named: dict[str, float] = {}
            for w in ws:
                for bone, s in bones[w]:
                    named[bone] = min(s, named.get(bone, np.inf))
            out.append({"start": int(frames[i]), "end": int(frames[j]), "score": float(min(scores[w] for w in ws)),
                        "bones": [bone for bone, _ in sorted(named.items(), key=lambda kv: kv[1])]})
    return out


def frame_curve(clip_frames: np.ndarray, spans: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """Per clip frame: the minimum score of the windows covering it (NaN where no window does)."""
    curve = np.full(len(clip_frames), np.inf)
    frames = np.asarray(clip_frames)
    for (a, b), s in zip(spans, scores):
        lo, hi = np.searchsorted(frames, a, "left"), np.searchsorted(frames, b, "right")
        curve[lo:hi] = np.minimum(curve[lo:hi], s)
    curve[np.isinf(curve)] = np.nan
    return curve
