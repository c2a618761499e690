"""Behaviour subsets of the corpus, chosen from the CMU index descriptions.

Descriptions come from ``index.tsv`` (trial, subject, frames, seconds, description, source) and, for
trials it lacks, from CMU's full index ``cmu-mocap-index-text.txt`` (lines ``NN_TT<TAB>description``).
Before matching, a description is lower-cased and CamelCase is split ("JumpForward" -> "jump forward").

The thesis's subsets are walking, running, forward jumping and swing dancing. The shared corpus has one
swing (lindy hop) clip, so ``dance`` (every dance) and ``salsa`` (a partner dance, 30 clips) stand in.
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

from .corpus import CorpusError


@dataclass(frozen=True)
class Behaviour:
    name: str
    include: str  # regular expression a normalised description must match ...
    exclude: str = ""  # ... and must not match
    summary: str = ""


BEHAVIOURS: dict[str, Behaviour] = {b.name: b for b in (
    Behaviour("walk", r"\bwalk", r"\b(run|jog|jump|hop|danc)",
              "every walk, styled ones included, without running, jumping or dancing"),
    Behaviour("forward_walk", r"^(normal |slow |quick |casual quick )?walk( straight| forward)?$", "",
              "plain straight walking (thesis Fig. 4.13)"),
    Behaviour("run", r"\b(run|jog)", r"\b(jump|jumping|duck|dive|over|walk|leap)",
              "running and jogging, turns and stops included, without obstacles"),
    Behaviour("jump", r"\b(jump|hop|leap)", r"\b(jumping jacks|lindy)", "every jump, hop or leap"),
    Behaviour("forward_jump", r"\b(forward jumps?|jump (small )?forward)\b", "",
              "forward jumps (thesis Fig. 4.14)"),
    Behaviour("dance", r"\b(danc|salsa|lindy)", "", "every dance: salsa, ballet-like, lindy hop, ..."),
    Behaviour("salsa", r"\bsalsa", "", "salsa partner dancing (stand-in for the thesis's swing dancing)"),
)}


def normalise(description: str) -> str:
    text = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", description)
    return re.sub(r"\s+", " ", text.lower()).strip()


def matches(behaviour: Behaviour, description: str) -> bool:
    text = normalise(description)
    if not re.search(behaviour.include, text):
        return False
    return not (behaviour.exclude and re.search(behaviour.exclude, text))


def read_descriptions(data_dir) -> dict[str, str]:
    """trial -> description, from index.tsv, completed from cmu-mocap-index-text.txt where present."""
    data_dir = Path(data_dir)
    out: dict[str, str] = {}
    text_index = data_dir / "cmu-mocap-index-text.txt"
    if text_index.is_file():
        for line in text_index.read_text(encoding="utf-8", errors="replace").splitlines():
            m = re.match(r"^(\d+_\d+)\t(.*)$", line.strip("\r"))
            if m:
                out[m.group(1)] = m.group(2).strip()
    tsv = data_dir / "index.tsv"
    if tsv.is_file():
        with open(tsv, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh, delimiter="\t")
            if not reader.fieldnames or not {"trial", "description"} <= set(reader.fieldnames):
                raise CorpusError(f"{tsv}: expected columns trial and description, found {reader.fieldnames}")
            for row in reader:
                if row["description"] and row["description"].strip():
                    out[row["trial"]] = row["description"].strip()
    if not out:
        raise CorpusError(f"expected index.tsv or cmu-mocap-index-text.txt in {data_dir}, found neither")
    return out


def select(name: str, descriptions: dict[str, str], available=None) -> list[str]:
    """Sorted trials whose description fits behaviour ``name`` (among ``available``, if given)."""
    if name not in BEHAVIOURS:
        raise CorpusError(f"expected a behaviour among {', '.join(BEHAVIOURS)}, found {name!r}")
    pool = descriptions if available is None else {t: descriptions.get(t, "") for t in available}
    return sorted(t for t, d in pool.items() if matches(BEHAVIOURS[name], d))
