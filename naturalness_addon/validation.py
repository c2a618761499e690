"""Batch validation: score every clip in a folder (or every action of a .blend) into one JSON report.

The report (schema ``naturalness.validation`` version 2)::

    {"schema", "version", "method", "threshold", "false_alarms", "originals", "inputs": [...],
     "items": [{"name", "source", "kind": "clip" | "action", "natural", "score", "threshold", "models",
                "flagged_bones", "windows", "notes", "original", "against", "error"}],
     "summary": {"items", "natural", "unnatural", "errors", "compared", "worse"}}

``false_alarms``: null, or --false-alarms / 100. ``error``: null, or the message (then no score).
``originals``: null, or the --originals folder; then each item's ``original`` is the clip it is compared with
(null when none has its name: judged alone, with a note) and ``against`` the comparison
(``compare.Comparison.to_json``). Version 2 added ``originals``, ``original``, ``against``, ``compared`` and
``worse``.

``exit_status``: 0 when every item passes, 1 when some item does not, 2 when any input could not be scored
(one bad input never stops the others). An item passes when it is natural or, compared with its original,
when it is no worse than it. Inputs are only read. Pure Python: the Blender layer supplies the items of a
.blend (``blend_items``) as :class:`Item` loaders like the ones made here for files.
"""
from __future__ import annotations

import json
import sys
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from .core.amc import CMU_FRAME_RATE
from .core.errors import NaturalnessError, naming
from .core.fileio import atomic_write_text

SCHEMA = "naturalness.validation"
SCHEMA_VERSION = 2
CLIP_SUFFIXES = (".amc", ".amc.gz", ".amc.xz")


class ValidationError(NaturalnessError, ValueError):
    """An input that cannot be validated at all (no such path, nothing to score in it)."""


@dataclass
class Item:
    """One thing to score: ``load()`` gives ``(skeleton, motion)`` (errors are reported per item)."""

    name: str
    source: str
    kind: str  # "clip" or "action"
    load: Callable[[], tuple]
    key: str = ""  # how its original is found: its path under its input folder without suffix, or its name

    def __post_init__(self):
        self.key = self.key or self.name


def is_clip(path) -> bool:
    return str(path).lower().endswith(CLIP_SUFFIXES)


def clip_item(path, asf=None, frame_rate: float = CMU_FRAME_RATE) -> Item:
    path = Path(path)

    def load():
        from .scoring import read_clip

        return read_clip(path, asf, frame_rate=frame_rate)

    name = path.name
    for suffix in sorted(CLIP_SUFFIXES, key=len, reverse=True):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
            break
    return Item(name=name, source=str(path), kind="clip", load=load)


def folder_items(folder, asf=None, frame_rate: float = CMU_FRAME_RATE) -> list[Item]:
    """Every clip under ``folder`` (recursively, sorted), each with the ASF beside it unless ``asf``."""
    from .originals import clip_key

    folder = Path(folder)
    clips = sorted(p for p in folder.rglob("*") if p.is_file() and is_clip(p))
    if not clips:
        raise ValidationError(f"expected .amc, .amc.gz or .amc.xz clips under {folder}, found none")
    items = [clip_item(p, asf, frame_rate) for p in clips]
    for item, p in zip(items, clips):
        item.key = clip_key(p.relative_to(folder))
    return items


def input_items(paths, *, asf=None, blend_items=None, frame_rate: float = CMU_FRAME_RATE) -> tuple[list[Item], list[dict]]:
    """(items, errors) for command-line inputs: folders, clips and (with ``blend_items``) .blend files."""
    items, errors = [], []
    for raw in paths:
        path = Path(raw)
        try:
            if path.is_dir():
                items.extend(folder_items(path, asf, frame_rate))
            elif path.suffix.lower() == ".blend":
                if not path.is_file():
                    raise ValidationError(f"expected a .blend file at {path}, found none")
                if blend_items is None:
                    raise ValidationError(f"{path}: scoring the actions of a .blend needs Blender's bpy module, "
                                          "found none (run it inside Blender: blender -b FILE -c naturalness validate)")
                items.extend(blend_items(path))
            elif is_clip(path):
                if not path.is_file():
                    raise ValidationError(f"expected a clip at {path}, found no such file")
                items.append(clip_item(path, asf, frame_rate))
            else:
                raise ValidationError(f"expected a folder, a clip (.amc, .amc.gz, .amc.xz) or a .blend file, "
                                      f"found {path}" + ("" if path.exists() else " (no such path)"))
        except (NaturalnessError, OSError) as exc:
            errors.append(_error_entry(path.name, str(path), "input", exc))
    return items, errors


def _error_entry(name, source, kind, exc) -> dict:
    message = str(exc) or type(exc).__name__
    return {"name": name, "source": source, "kind": kind, "natural": None, "score": None, "threshold": None,
            "models": {}, "flagged_bones": [], "windows": [], "notes": [], "original": None, "against": None,
            "error": message}


class _OriginalScores:
    """The originals' results, each scored once for the edits made from it that come together (the last
    ``KEPT`` are kept: a batch of long takes must not hold every original's motion)."""

    KEPT = 8

    def __init__(self, method, originals, asf, frame_rate):
        self.method, self.originals, self.asf, self.frame_rate = method, originals, asf, frame_rate
        self.results: OrderedDict = OrderedDict()

    def of(self, item: Item):
        """(path, result, skeleton, motion) of ``item``'s original, or (None, None, None, None) without one;
        errors name the original."""
        from .scoring import read_clip, score_motion

        path = self.originals.find(item.key)
        if path is None:
            return None, None, None, None
        if path not in self.results:
            try:
                skeleton, motion = read_clip(path, self.asf, frame_rate=self.frame_rate)
                self.results[path] = score_motion(self.method, skeleton, motion, clip=str(path)), skeleton, motion
            except (NaturalnessError, OSError) as exc:
                self.results[path] = exc
        self.results.move_to_end(path)
        found = self.results[path]
        while len(self.results) > self.KEPT:  # the least recently used go first
            self.results.popitem(last=False)
        if isinstance(found, Exception):
            raise ValidationError(f"its original could not be scored: {naming(path, found)}")
        return (path, *found)


def score_items(method, items: Iterable[Item], *, progress=None, errors=(), inputs=(), originals=None,
                asf=None, frame_rate: float = CMU_FRAME_RATE) -> dict:
    """Score every item with ``method`` (a loaded ``ensemble.Method``); the report (see the module doc).
    ``originals``: an ``originals.Originals``; each item is then also compared with its original (read with
    ``asf`` and ``frame_rate`` like the items)."""
    from .compare import judge
    from .scoring import score_motion

    items = list(items)
    entries = list(errors)
    scored_originals = _OriginalScores(method, originals, asf, frame_rate) if originals is not None else None
    for i, item in enumerate(items):
        if progress:
            progress(i, len(items), item.name)
        try:
            skeleton, motion = item.load()
            scored = score_motion(method, skeleton, motion, clip=item.source)
            result = scored.to_json()
            entry = {"name": item.name, "source": item.source, "kind": item.kind,
                     "natural": result["natural"], "score": result["score"],
                     "threshold": result["threshold"], "models": result["models"],
                     "flagged_bones": result["flagged_bones"], "windows": result["windows"],
                     "notes": result["notes"], "original": None, "against": None, "error": None}
            if scored_originals is not None:
                path, original, original_skeleton, original_motion = scored_originals.of(item)
                if path is None:
                    entry["notes"].append(f"no original named {item.key} under {originals.folder}: judged alone")
                elif Path(path).resolve() == Path(item.source).resolve():
                    entry["notes"].append("it is its own original: judged alone")
                else:
                    entry["original"] = str(path)
                    entry["against"] = judge(scored, skeleton, motion, original, original_motion,
                                             lambda stretch: score_motion(method, original_skeleton, stretch,
                                                                          clip=str(path))).to_json()
            entries.append(entry)
        except (NaturalnessError, OSError) as exc:
            entries.append(_error_entry(item.name, item.source, item.kind, exc))
    if progress:
        progress(len(items), len(items), "done")
    return make_report(method.name, method.threshold, entries, inputs, false_alarms=method.false_alarms,
                       originals=None if originals is None else str(originals.folder))


def passes(entry: dict) -> bool | None:
    """Whether a report item passes: no worse than its original if compared with one, else natural (None for an
    error)."""
    if entry["error"] is not None:
        return None
    return not entry["against"]["worse"] if entry.get("against") else bool(entry["natural"])


def make_report(method_name: str, threshold, entries: list[dict], inputs=(), *, false_alarms=None,
                originals=None) -> dict:
    summary = {"items": len(entries), "natural": sum(e["natural"] is True for e in entries),
               "unnatural": sum(e["natural"] is False for e in entries),
               "errors": sum(e["error"] is not None for e in entries),
               "compared": sum(bool(e.get("against")) for e in entries),
               "worse": sum(bool(e.get("against")) and e["against"]["worse"] for e in entries)}
    return {"schema": SCHEMA, "version": SCHEMA_VERSION, "method": method_name, "threshold": threshold,
            "false_alarms": false_alarms, "originals": originals, "inputs": [str(p) for p in inputs],
            "items": entries, "summary": summary}


def exit_status(report: dict) -> int:
    """0 every item passes (``passes``), 1 some does not, 2 any error (or nothing scored at all)."""
    s = report["summary"]
    if s["errors"] or s["items"] == 0:
        return 2
    return 0 if all(passes(e) for e in report["items"]) else 1


def format_table(report: dict, *, width: int = 28) -> str:
    """A short table: one line per item (verdict, score, name, worst bones, flagged frames with what gives
    each away) and a total. With originals, a column for the change against each item's original; an item
    compared is WORSE or 'no worse', with the comparison's bones and frames when worse."""
    compared = report.get("originals") is not None
    change = f" {'change':>7s}" if compared else ""
    lines = [f"{'verdict':9s} {'score':>7s}{change}  {'name':{width}s} {'bones':24s} frames"]
    for e in report["items"]:
        name = e["name"] if len(e["name"]) <= width else e["name"][: width - 3] + "..."
        if e["error"] is not None:
            blank = f" {'-':>7s}" if compared else ""
            lines.append(f"{'ERROR':9s} {'-':>7s}{blank}  {name:{width}s} {e['error'][:80]}")
            continue
        against = e.get("against")
        if against:
            verdict = "WORSE" if against["worse"] else "no worse"
        else:
            verdict = "natural" if e["natural"] else "UNNATURAL"
        bones, windows = e["flagged_bones"], e["windows"]
        if against and against["worse"]:
            bones, windows = against["bones"], against["windows"]
        bones = ",".join(b["bone"] for b in bones[:3]) or "-"
        frames = ", ".join(f"{w['start']}-{w['end']}" + (f" ({w['why']})" if w.get("why") else "")
                           for w in windows[:3]) or "-"
        shown_change = (f" {against['drop']:+7.2f}" if against else f" {'-':>7s}") if compared else ""
        lines.append(f"{verdict:9s} {e['score']:7.2f}{shown_change}  {name:{width}s} {bones[:24]:24s} {frames}")
    s = report["summary"]
    threshold = report["threshold"]
    shown = f"{threshold:.3f}" if isinstance(threshold, (int, float)) else str(threshold)
    at = f" at {report['false_alarms']:.0%} false alarms" if report.get("false_alarms") is not None else ""
    total = (f"{s['items']} scored with {report['method']} (threshold {shown}{at}): "
             f"{s['natural']} natural, {s['unnatural']} unnatural, {s['errors']} errors")
    if compared:
        alone = s["items"] - s["compared"] - s["errors"]
        total += (f"; {s['compared']} compared with their originals in {report['originals']}: {s['worse']} worse"
                  + (f" ({alone} without one, judged alone)" if alone else ""))
    lines.append(total)
    return "\n".join(lines)


def write_report(path, report: dict) -> Path:
    path = Path(path)
    atomic_write_text(path, json.dumps(report, indent=1) + "\n")
    return path


def stderr_progress(done: int, total: int, label: str = "") -> None:
    """``[done/total] label`` lines on stderr (a log, not a redrawn bar: pipelines keep it readable)."""
    if done < total:
        print(f"[{done + 1}/{total}] {label}", file=sys.stderr, flush=True)


def run(paths, *, method_name: str, models_dir=None, asf=None, report_path=None, as_json: bool = False,
        blend_items=None, out=None, progress=stderr_progress, frame_rate: float = CMU_FRAME_RATE,
        false_alarms: float | None = None, originals=None, items=None) -> int:
    """The ``validate`` command shared by ``python -m naturalness_addon`` and Blender's ``-c naturalness``:
    score, print the table on stdout (or the JSON report with ``as_json``), write the report to
    ``report_path`` if given, return the exit status. ``frame_rate``: the AMC clips' (they do not record it);
    ``false_alarms``: thresholds that fail that share of the method's natural validation clips (0.01 for 1%);
    ``originals``: a folder of the clips the inputs were edited from (``originals``); ``items``: items to score
    instead of reading ``paths`` (Blender's open file), whose ``paths`` are then only named in the report."""
    from .originals import Originals
    from .scoring import load_method

    out = out or sys.stdout
    try:
        method = load_method(method_name, models_dir, false_alarms=false_alarms)
        originals = Originals(originals) if originals is not None else None
    except NaturalnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if items is None:
        items, errors = input_items(paths, asf=asf, blend_items=blend_items, frame_rate=frame_rate)
    else:
        errors = []
    for e in errors:
        print(f"error: {e['error']}", file=sys.stderr)
    report = score_items(method, items, progress=progress, errors=errors, inputs=paths, originals=originals,
                         asf=asf, frame_rate=frame_rate)
    for e in report["items"][len(errors):]:
        if e["error"]:
            print(f"error: {e['source']}: {e['error']}", file=sys.stderr)
    print(json.dumps(report) if as_json else format_table(report), file=out, flush=True)
    if report_path:
        write_report(report_path, report)
    return exit_status(report)
