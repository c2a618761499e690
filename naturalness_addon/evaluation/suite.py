"""The accuracy suite: natural clips of held-out subjects, and unnatural versions of them, from one seed.

``generate_suite(data_dir, out_dir, config)`` cuts the held-out subjects' trials into clips of
``config.clip_seconds``, keeps ``config.n_sources`` of them (round-robin over subjects and trials, in a
seeded order), and writes for each clip:

- the natural clip itself (a positive) and, for shares of them, a version with small invisible noise
  (``defects.small_noise``) and one with a good transition into another clip (``defects.good_transition``),
  also positives, as in thesis §3.1;
- for every defect kind and severity, ``config.per_kind_severity`` defective versions of different clips
  (negatives), each with its ground truth.

Every clip is an AMC file numbered from frame 1, in ``out_dir/clips/<subject>/``, beside a copy of the
subject's ASF (so ``scoring.find_asf`` pairs them), and ``out_dir/manifest.json`` lists them with their
source (trial and frame range), label, defect kind, category, severity and ground truth. The clips are
derived from CMU data: write them outside the repository.

A natural clip must be natural: a stretch of a trial where a modelled joint has lost its markers (CMU's
solver then repeats the last solved values, ``features.holds``) is badly cleaned capture, which the
thesis counts as unnatural, so no clip is cut across it; the manifest lists the windows left out
(``left_out_sources``).

Held-out subjects: ``default_test_subjects`` reads the training split's test subjects from the trained
model files (``info["split"]["test"]``), so the suite never contains a subject the models were trained
on; without model files it falls back to ``FALLBACK_TEST_SUBJECTS``.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..core.amc import Motion, parse_amc, write_amc
from ..core.asf import parse_asf
from ..core.errors import NaturalnessError
from ..core.fileio import atomic_write_text
from ..features import holds
from . import defects as dfx

SCHEMA = "naturalness.accuracy_suite"
SCHEMA_VERSION = 1
DEFAULT_SEED = 2006
#: Used when no trained model records its split: the test subjects that ``training.split_subjects``
#: draws from the shared corpus with its default seed (20061), and a varied set on their own: 02 (walk,
#: run, jump, punch, swordplay, washing), 14 (boxing, drinking, jumping jacks, cleaning windows, mopping),
#: 18 (chicken dance), 49 (walk, jumps, run and leap, cartwheels, dance).
FALLBACK_TEST_SUBJECTS = ("02", "14", "18", "49")


class SuiteError(NaturalnessError, ValueError):
    """A suite that cannot be generated or read as asked."""


@dataclass
class SuiteConfig:
    subjects: tuple[str, ...] | None = None  # None: default_test_subjects()
    seed: int = DEFAULT_SEED
    clip_seconds: float = 6.0
    n_sources: int = 60  # natural clips cut from the held-out trials
    small_noise_share: float = 0.5  # of the natural clips, also given small invisible noise
    good_transition_share: float = 0.25  # ... and also given a good transition into another clip
    per_kind_severity: int = 4  # defective clips per defect kind and severity
    kinds: tuple[str, ...] = dfx.NEGATIVE_KINDS
    severities: tuple[int, ...] = dfx.SEVERITIES
    skip_seconds: float = 0.5  # the start of each trial (T-poses, settling) is not used

    @classmethod
    def quick(cls, **overrides) -> "SuiteConfig":
        """A short suite for CI: 6 clips of 4 s, every defect kind once at severities 2 and 3."""
        base = dict(n_sources=6, clip_seconds=4.5, small_noise_share=0.5, per_kind_severity=1, severities=(2, 3))
        base.update(overrides)
        return cls(**base)


@dataclass
class Source:
    """A natural clip cut from a trial (0-based frame indices into the trial)."""

    subject: str
    trial: str
    amc: Path
    first: int
    last: int  # inclusive


def default_test_subjects(models_dir=None) -> tuple[tuple[str, ...], str]:
    """(subjects, where they came from): the test split recorded in the trained model files, else the
    documented fallback. Model files that disagree about the split are an error."""
    try:
        from ..scoring import default_models_dir
        folder = Path(models_dir) if models_dir else default_models_dir()
    except ImportError:  # scoring not available: no trained models to ask
        folder = None
    found: dict[tuple[str, ...], list[str]] = {}
    if folder is not None and folder.is_dir():
        for path in sorted(folder.glob("*.npz")):
            split = _recorded_split(path)
            if split:
                found.setdefault(tuple(sorted(split)), []).append(path.name)
    if len(found) > 1:
        detail = "; ".join(f"{', '.join(v)}: {list(k)}" for k, v in found.items())
        raise SuiteError(f"expected the model files in {folder} to share one training split, found several ({detail})")
    if found:
        (subjects, files), = found.items()
        return subjects, f"the test split recorded in {folder} ({', '.join(files)})"
    return FALLBACK_TEST_SUBJECTS, "the documented fallback list (no trained model file records a split)"


def _recorded_split(path: Path) -> list[str] | None:
    try:
        from .. import ensemble
        info = ensemble.load(path).info
    except Exception:  # not a method file, or an unreadable one: it records no split
        return None
    split = (info or {}).get("split") or {}
    test = split.get("test")
    return [str(s) for s in test] if test else None


def subject_folder(data_dir, subject: str) -> Path:
    """Where ``subject``'s ASF and trials are: the corpus's ``subjects/NN/``, else the one folder under
    ``data_dir`` holding ``NN.asf`` (a user's own folder, flat or not); the corpus's path when neither (or two
    such folders) is found, so that ``trials_of`` says what was expected."""
    corpus = Path(data_dir) / "subjects" / subject
    if corpus.is_dir():
        return corpus
    found = sorted({p.parent for p in Path(data_dir).rglob(f"{subject}.asf")})
    return found[0] if len(found) == 1 else corpus


def trials_of(data_dir: Path, subject: str, *, folder: Path | None = None) -> list[Path]:
    """The subject's trials in ``folder`` (default: ``subject_folder``, which may search ``data_dir``)."""
    folder = subject_folder(data_dir, subject) if folder is None else Path(folder)
    trials = sorted(p for p in folder.glob(f"{subject}_*.amc*") if p.name.split(".")[0].count("_") == 1)
    if not (folder / f"{subject}.asf").is_file() or not trials:
        raise SuiteError(f"expected {subject}.asf and {subject}_NN.amc[.xz] trials in {folder} (the corpus's "
                         f"subjects/{subject}/, or one folder holding {subject}.asf), found "
                         f"{'no ASF' if not (folder / f'{subject}.asf').is_file() else 'no trials'}")
    return trials


def _trial_name(path: Path) -> str:
    return path.name.split(".")[0]


def _stable_seed(*parts) -> list[int]:
    return [zlib.crc32(str(p).encode()) for p in parts]


def choose_sources(data_dir, subjects, config: SuiteConfig, frame_counts: dict[Path, int],
                   held: dict[Path, list[tuple[str, int, int]]] | None = None,
                   left_out: list | None = None) -> list[Source]:
    """Non-overlapping clips of the trials, ``config.n_sources`` of them, spread over subjects then trials.

    ``held`` (per trial, ``features.holds.held_runs``: joints repeating their values, lost markers): a window
    that overlaps a run is not used, and is appended to ``left_out`` with the reason. Windows are dropped
    after the seeded shuffle, so the other trials' choices do not move."""
    rate = 120.0
    length = int(round(config.clip_seconds * rate))
    skip = int(round(config.skip_seconds * rate))
    rng = np.random.default_rng(_stable_seed(config.seed, "sources"))
    per_subject = []
    for subject in subjects:
        queues = []
        for amc in trials_of(data_dir, subject):
            n = frame_counts[amc]
            starts = list(range(skip, n - length + 1, length))
            rng.shuffle(starts)
            runs = (held or {}).get(amc, [])
            kept = []
            for s in starts:
                inside = [(j, max(a, s), min(b, s + length - 1)) for j, a, b in runs if a < s + length and b >= s]
                if not inside:
                    kept.append(s)
                elif left_out is not None:
                    still = np.zeros(length, dtype=bool)
                    for _, a, b in inside:
                        still[a - s:b - s + 1] = True
                    joints = ", ".join(dict.fromkeys(j for j, _, _ in inside))
                    left_out.append({"trial": _trial_name(amc), "first": s + 1, "last": s + length,
                                     "reason": f"{joints} held exactly still for {still.sum() / rate:.1f} s "
                                               "(lost markers)"})
            starts = kept
            if starts:
                queues.append([Source(subject, _trial_name(amc), amc, s, s + length - 1) for s in starts])
        rng.shuffle(queues)
        order = []
        while any(queues):  # one clip of every trial, then a second of every trial, ...
            for q in queues:
                if q:
                    order.append(q.pop())
        per_subject.append(order)
    chosen = []
    while len(chosen) < config.n_sources and any(per_subject):
        for queue in per_subject:
            if queue and len(chosen) < config.n_sources:
                chosen.append(queue.pop(0))
    if not chosen:
        raise SuiteError(f"expected trials of at least {config.clip_seconds + config.skip_seconds:g} s for "
                         f"subjects {', '.join(subjects)}, found none")
    return chosen


def generate_suite(data_dir, out_dir, config: SuiteConfig | None = None, *, models_dir=None, progress=None) -> dict:
    """Write the suite's clips and manifest into ``out_dir`` (see the module docstring); returns the manifest."""
    config = config or SuiteConfig()
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    if config.subjects:
        subjects, provenance = tuple(config.subjects), "given on the command line"
    else:
        subjects, provenance = default_test_subjects(models_dir)
    unknown = [k for k in config.kinds if k not in dfx.NEGATIVE_KINDS]
    if unknown:
        raise SuiteError(f"expected defect kinds among {', '.join(dfx.NEGATIVE_KINDS)}, found {', '.join(unknown)}")
    started = time.time()
    for subject in subjects:
        trials_of(data_dir, subject)  # a clear error for a subject that is not in the corpus
    _check_replaceable(out_dir)
    final_dir = out_dir
    # built beside the target and moved into place at the end: a failure leaves no half-written suite
    out_dir = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.partial-", dir=_ensure_parent(final_dir)))
    os.chmod(out_dir, 0o755)  # mkdtemp's folder is private; a suite is meant to be read by any tool
    try:
        manifest = _generate(data_dir, out_dir, config, subjects, provenance, started, progress)
    except BaseException:
        shutil.rmtree(out_dir, ignore_errors=True)
        raise
    if final_dir.exists():
        shutil.rmtree(final_dir)
    os.replace(out_dir, final_dir)
    return manifest


def _ensure_parent(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.parent


def _check_replaceable(out_dir: Path) -> None:
    """Only an empty folder or a previous suite (a manifest of this schema) may be replaced."""
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise SuiteError(f"expected a folder for the suite at {out_dir}, found a file")
    contents = list(out_dir.iterdir())
    if not contents:
        return
    try:
        previous = json.loads((out_dir / "manifest.json").read_text(encoding="utf-8")).get("schema")
    except (OSError, ValueError, AttributeError):
        previous = None
    if previous != SCHEMA:
        raise SuiteError(f"expected an empty folder or a previous suite at {out_dir} (it is replaced), "
                         f"found {len(contents)} other entries there")


def _generate(data_dir: Path, out_dir: Path, config: SuiteConfig, subjects, provenance, started, progress) -> dict:
    folders = {s: subject_folder(data_dir, s) for s in subjects}  # once: a user's folder is searched for NN.asf
    skeletons = {s: parse_asf(folders[s] / f"{s}.asf") for s in subjects}
    trials: dict[Path, Motion] = {}
    for s in subjects:
        for amc in trials_of(data_dir, s, folder=folders[s]):
            trials[amc] = parse_amc(amc, skeletons[s])
    left_out: list[dict] = []
    sources = choose_sources(data_dir, subjects, config, {p: m.n_frames for p, m in trials.items()},
                             held={p: holds.held_runs(m) for p, m in trials.items()}, left_out=left_out)
    left_out.sort(key=lambda x: (x["trial"], x["first"]))
    clips_dir = out_dir / "clips"
    for s in {src.subject for src in sources}:
        (clips_dir / s).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(folders[s] / f"{s}.asf", clips_dir / s / f"{s}.asf")

    def cut(src: Source) -> Motion:
        m = trials[src.amc].take(slice(src.first, src.last + 1))
        m.frame_numbers = np.arange(1, m.n_frames + 1, dtype=np.int64)
        m.comments = []
        return m

    def donors_for(src: Source) -> list[Motion]:
        others = [m for p, m in trials.items() if p.parent.name == src.subject and p != src.amc]
        if others:
            return others
        # a subject with one trial: the parts of that trial before and after the source clip (not joined:
        # the join would be a jump of its own)
        whole = trials[src.amc]
        parts = [whole.take(slice(0, src.first)), whole.take(slice(src.last + 1, whole.n_frames))]
        return [p for p in parts if p.n_frames > 0]

    entries, skipped = [], []
    rng_noise = np.random.default_rng(_stable_seed(config.seed, "small-noise"))
    noisy = set(rng_noise.permutation(len(sources))[: int(round(config.small_noise_share * len(sources)))].tolist())
    # (kind, severity, sources to try in order, how many clips to make)
    jobs = [("natural", 1, [i], 1) for i in range(len(sources))]
    jobs += [("small_noise", 1, [i], 1) for i in sorted(noisy)]
    rng_good = np.random.default_rng(_stable_seed(config.seed, "good-transition"))
    good = rng_good.permutation(len(sources))[: int(round(config.good_transition_share * len(sources)))]
    jobs += [("good_transition", 1, [int(i)], 1) for i in sorted(good.tolist())]
    pick = np.random.default_rng(_stable_seed(config.seed, "negatives"))
    for kind in config.kinds:
        for severity in config.severities:
            jobs.append((kind, severity, pick.permutation(len(sources)).tolist(), config.per_kind_severity))
    total = sum(job[3] for job in jobs)
    done = 0
    for kind, severity, attempts, wanted in jobs:
        made = 0
        for i in attempts:
            if made == wanted:
                break
            src = sources[i]
            rng = np.random.default_rng(_stable_seed(config.seed, kind, severity, src.trial, src.first))
            try:
                defect = dfx.make_defect(kind, skeletons[src.subject], cut(src), severity, rng,
                                         donors=donors_for(src) if dfx.DEFECTS[kind].needs_donor else ())
            except dfx.DefectError as exc:
                skipped.append({"kind": kind, "severity": severity, "source": src.trial, "first": src.first + 1,
                                "reason": str(exc)})
                continue
            entries.append(_write_clip(clips_dir, src, defect, len(entries)))
            made += 1
            done += 1
            if progress:
                progress(done, total, "writing the suite")
        if made < wanted:
            skipped.append({"kind": kind, "severity": severity, "source": None,
                            "reason": f"only {made} of {wanted} clips could take this defect"})
    manifest = {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION,
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
        "subjects": list(subjects), "subjects_from": provenance, "data_dir": str(data_dir),
        "frame_rate": 120.0, "categories": list(dfx.CATEGORIES),
        "defects": {k: {"category": s.category, "natural": s.natural, "description": s.description}
                    for k, s in dfx.DEFECTS.items()},
        "sources": [{"subject": s.subject, "trial": s.trial, "first": s.first + 1, "last": s.last + 1} for s in sources],
        "left_out_sources": left_out,
        "clips": entries, "skipped": skipped, "seconds_to_generate": round(time.time() - started, 2),
    }
    atomic_write_text(out_dir / "manifest.json", json.dumps(manifest, indent=1))
    return manifest


def _write_clip(clips_dir: Path, src: Source, defect: dfx.Defect, number: int) -> dict:
    truth = defect.truth
    name = f"{src.trial}-f{src.first + 1:05d}-{truth.kind}-s{truth.severity}"
    path = clips_dir / src.subject / f"{name}.amc"
    motion = defect.motion
    motion.comments = [f"# Naturalness accuracy suite: {truth.kind} (severity {truth.severity}, "
                       f"{'natural' if truth.natural else 'unnatural'}) from CMU trial {src.trial} frames "
                       f"{src.first + 1}-{src.last + 1} (mocap.cs.cmu.edu)"]
    write_amc(path, motion, precision=10)
    return {"id": name, "file": str(path.relative_to(clips_dir.parent)),
            "asf": f"clips/{src.subject}/{src.subject}.asf", "subject": src.subject, "source_trial": src.trial,
            "source_frames": [src.first + 1, src.last + 1], "frames": motion.n_frames,
            "natural": truth.natural, "kind": truth.kind, "category": truth.category, "severity": truth.severity,
            "truth": truth.to_json()}


def load_manifest(path) -> dict:
    """The manifest at ``path`` (a suite folder or its manifest.json), checked for its schema."""
    path = Path(path)
    if path.is_dir():
        path = path / "manifest.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SuiteError(f"expected a suite manifest at {path}, found no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SuiteError(f"expected a JSON suite manifest at {path}, found unreadable data ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("schema") != SCHEMA:
        raise SuiteError(f"expected a manifest with schema {SCHEMA!r} at {path}, found "
                         f"{manifest.get('schema') if isinstance(manifest, dict) else type(manifest).__name__!r}")
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise SuiteError(f"expected suite schema version {SCHEMA_VERSION} at {path}, found {manifest.get('schema_version')!r}")
    manifest["_root"] = str(path.parent)
    return manifest


def iter_clips(manifest: dict):
    """(entry, skeleton, motion) for every clip of a loaded manifest, in manifest order."""
    root = Path(manifest["_root"])
    skeletons = {}
    for entry in manifest["clips"]:
        asf = root / entry["asf"]
        if asf not in skeletons:
            skeletons[asf] = parse_asf(asf)
        yield entry, skeletons[asf], parse_amc(root / entry["file"], skeletons[asf])
