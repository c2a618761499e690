"""Pairing a batch of edited clips with the originals they were made from (``validate --originals DIR``).

A pipeline keeps its raw takes in one folder and the edits in another under the same names
(``raw/02_05.amc`` and ``edited/02_05.amc``, or ``raw/walks/02_05.amc`` and ``edited/walks/02_05.amc.xz``).
An edit's original is the clip under DIR at the same path relative to the input folder, else the one clip
under DIR with the same name (an action's name for the actions of a .blend). Compression suffixes never
matter. Two clips of that name elsewhere under DIR and none at the same path is an error, not a guess.
Pure Python, no bpy.
"""
from __future__ import annotations

from pathlib import Path

from .core.errors import NaturalnessError


class OriginalsError(NaturalnessError, ValueError):
    """A folder of originals that cannot be used, or an edit whose original is ambiguous."""


def clip_key(path) -> str:
    """A clip's path without its clip suffix (``walks/02_05.amc.xz`` -> ``walks/02_05``), '/'-separated."""
    from .validation import CLIP_SUFFIXES

    text = Path(path).as_posix()
    for suffix in sorted(CLIP_SUFFIXES, key=len, reverse=True):
        if text.lower().endswith(suffix):
            return text[: -len(suffix)]
    return text


class Originals:
    """Every clip under ``folder``, found by relative path or by name."""

    def __init__(self, folder):
        from .validation import is_clip

        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise OriginalsError(f"expected a folder of original clips for --originals, found "
                                 f"{'a file' if self.folder.exists() else 'no such folder'} at {self.folder}")
        clips = sorted(p for p in self.folder.rglob("*") if p.is_file() and is_clip(p))
        if not clips:
            raise OriginalsError(f"expected .amc, .amc.gz or .amc.xz clips under {self.folder} (--originals), "
                                 "found none")
        self.by_key: dict[str, Path] = {}
        self.by_name: dict[str, list[Path]] = {}
        for p in clips:
            key = clip_key(p.relative_to(self.folder))
            if key in self.by_key:
                raise OriginalsError(f"expected one original per name under {self.folder}, found both "
                                     f"{self.by_key[key].name} and {p.name} in {p.parent}")
            self.by_key[key] = p
            self.by_name.setdefault(key.rsplit("/", 1)[-1], []).append(p)

    def __len__(self) -> int:
        return len(self.by_key)

    def find(self, key: str) -> Path | None:
        """The original of the edit at ``key`` (its path relative to its input, without suffix), or None."""
        if key in self.by_key:
            return self.by_key[key]
        found = self.by_name.get(key.rsplit("/", 1)[-1], [])
        if len(found) > 1:
            shown = ", ".join(p.relative_to(self.folder).as_posix() for p in found[:4])
            raise OriginalsError(f"expected one original named {key.rsplit('/', 1)[-1]} under {self.folder} "
                                 f"(or one at {key}), found {len(found)}: {shown}")
        return found[0] if found else None
