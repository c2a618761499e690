"""Acclaim Skeleton File (ASF): parse and write.

The skeleton is kept in the file's own units (length unit, degrees or radians) so that writing it back
reproduces the file; helpers convert to radians and metres where the kinematics needs them.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ParseError, shorten

#: One CMU length unit is 1/0.45 inch: metres = value * (1 / length) * 0.0254.
INCH = 0.0254
ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
VALID_DOFS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)
MAX_ASF_BYTES = 16 * 1024 * 1024
MAX_BONES = 512


@dataclass(frozen=True)
class Units:
    mass: float = 1.0
    length: float = 0.45
    angle: str = "deg"  # "deg" or "rad"

    @property
    def to_radians(self) -> float:
        """Factor turning this file's angles into radians."""
        return math.pi / 180.0 if self.angle == "deg" else 1.0

    @property
    def to_metres(self) -> float:
        """Factor turning this file's lengths into metres (CMU: length 0.45 means 1/0.45 inch)."""
        return INCH / self.length


@dataclass(frozen=True)
class Bone:
    id: int
    name: str
    direction: tuple[float, float, float]
    length: float
    axis: tuple[float, float, float]  # in the file's angle unit
    axis_order: str  # e.g. "XYZ": rotation about X applied first
    dofs: tuple[str, ...] = ()
    limits: tuple[tuple[float, float], ...] = ()
    line: int = 0  # where the bone's block begins, for error messages

    @property
    def rotation_dofs(self) -> tuple[str, ...]:
        return tuple(d for d in self.dofs if d in ROTATION_DOFS)


@dataclass(frozen=True)
class Root:
    order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
    axis_order: str = "XYZ"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class Skeleton:
    name: str
    units: Units
    root: Root
    bones: dict[str, Bone]
    parent: dict[str, str]  # bone name -> parent name ("root" for the root's children)
    version: str = "1.10"
    documentation: str = ""
    path: str | None = None
    children: dict[str, list[str]] = field(default_factory=dict)

    def __post_init__(self):
        if not self.children:
            children: dict[str, list[str]] = {"root": []}
            for name in self.bones:
                children.setdefault(name, [])
            for child, par in self.parent.items():
                children.setdefault(par, []).append(child)
            self.children = children

    def dofs(self, bone: str) -> tuple[str, ...]:
        """The channel names a bone's AMC line carries, in file order."""
        if bone == "root":
            return self.root.order
        return self.bones[bone].dofs

    def channel_layout(self) -> list[tuple[str, tuple[str, ...]]]:
        """Root first, then every bone with dofs, in ASF order: the canonical AMC line order."""
        layout = [("root", self.root.order)]
        layout += [(b.name, b.dofs) for b in self.bones.values() if b.dofs]
        return layout

    def topological_order(self) -> list[str]:
        """Bone names with every parent before its children (depth first from the root)."""
        out: list[str] = []
        stack = list(reversed(self.children.get("root", [])))
        while stack:
            name = stack.pop()
            out.append(name)
            stack.extend(reversed(self.children.get(name, [])))
        return out


# --------------------------------------------------------------------------------------------- parse
class _Lines:
    """Numbered, comment-free, stripped lines with one token of lookahead."""

    def __init__(self, text: str, path):
        self.path = path
        self.items: list[tuple[int, str]] = []
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if line and not line.startswith("#"):
                self.items.append((number, line))
        self.pos = 0

    def peek(self):
        return self.items[self.pos] if self.pos < len(self.items) else (None, None)

    def next(self):
        item = self.peek()
        self.pos += 1
        return item

    def last_line(self) -> int:
        return self.items[-1][0] if self.items else 1


def _floats(lines: _Lines, number: int, tokens: list[str], count: int, what: str, allow_inf=False):
    if len(tokens) != count:
        raise ParseError(lines.path, number, f"{count} numbers for {what}", f"{len(tokens)}: {shorten(' '.join(tokens))}")
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise ParseError(lines.path, number, f"numbers for {what}", shorten(" ".join(tokens))) from None
    for v in values:
        if math.isnan(v) or (math.isinf(v) and not allow_inf):
            raise ParseError(lines.path, number, f"finite numbers for {what}", shorten(" ".join(tokens)))
    return values


def _axis_order(lines: _Lines, number: int, token: str) -> str:
    order = token.upper()
    if len(order) != 3 or sorted(order) != ["X", "Y", "Z"]:
        raise ParseError(lines.path, number, "an axis order such as XYZ", shorten(token))
    return order


def _parse_units(lines: _Lines) -> Units:
    mass, length, angle = 1.0, 0.45, "deg"
    while True:
        number, line = lines.peek()
        if line is None or line.startswith(":"):
            break
        lines.next()
        key, *rest = line.split()
        if key == "mass":
            mass = _floats(lines, number, rest, 1, "units mass")[0]
        elif key == "length":
            length = _floats(lines, number, rest, 1, "units length")[0]
            if length <= 0:
                raise ParseError(lines.path, number, "a positive length unit", shorten(line))
        elif key == "angle":
            if len(rest) != 1 or rest[0].lower() not in ("deg", "rad"):
                raise ParseError(lines.path, number, "'angle deg' or 'angle rad'", shorten(line))
            angle = rest[0].lower()
        else:
            raise ParseError(lines.path, number, "mass, length or angle in :units", shorten(line))
    return Units(mass=mass, length=length, angle=angle)


def _parse_root(lines: _Lines) -> Root:
    values = {}
    while True:
        number, line = lines.peek()
        if line is None or line.startswith(":"):
            break
        lines.next()
        key, *rest = line.split()
        key = key.lower()
        if key == "order":
            order = tuple(t.lower() for t in rest)
            if not order or any(t not in ROTATION_DOFS + TRANSLATION_DOFS for t in order) or len(set(order)) != len(order):
                raise ParseError(lines.path, number, "root order of distinct TX TY TZ RX RY RZ", shorten(line))
            values["order"] = order
        elif key == "axis":
            if len(rest) != 1:
                raise ParseError(lines.path, number, "root axis such as XYZ", shorten(line))
            values["axis_order"] = _axis_order(lines, number, rest[0])
        elif key == "position":
            values["position"] = tuple(_floats(lines, number, rest, 3, "root position"))
        elif key == "orientation":
            values["orientation"] = tuple(_floats(lines, number, rest, 3, "root orientation"))
        else:
            raise ParseError(lines.path, number, "order, axis, position or orientation in :root", shorten(line))
    return Root(**values)


def _parse_bone(lines: _Lines, begin_line: int) -> Bone:
    fields: dict = {"line": begin_line}
    while True:
        number, line = lines.next()
        if line is None:
            raise ParseError(lines.path, lines.last_line(), "'end' closing the bone that begins at line %d" % begin_line, "end of file")
        if line == "end":
            break
        key, *rest = line.split()
        key = key.lower()
        if key == "id":
            if len(rest) != 1 or not rest[0].lstrip("-").isdigit():
                raise ParseError(lines.path, number, "a whole-number bone id", shorten(line))
            fields["id"] = int(rest[0])
        elif key == "name":
            if len(rest) != 1:
                raise ParseError(lines.path, number, "one bone name without spaces", shorten(line))
            fields["name"] = rest[0]
        elif key == "direction":
            d = np.array(_floats(lines, number, rest, 3, "bone direction"))
            norm = float(np.linalg.norm(d))
            if norm < 1e-12:
                raise ParseError(lines.path, number, "a non-zero bone direction", shorten(line))
            fields["direction"] = tuple(float(x) for x in d / norm)
        elif key == "length":
            length = _floats(lines, number, rest, 1, "bone length")[0]
            if length < 0:
                raise ParseError(lines.path, number, "a bone length of 0 or more", shorten(line))
            fields["length"] = length
        elif key == "axis":
            if len(rest) != 4:
                raise ParseError(lines.path, number, "axis with three angles and an order (e.g. '0 0 20 XYZ')", shorten(line))
            fields["axis"] = tuple(_floats(lines, number, rest[:3], 3, "bone axis"))
            fields["axis_order"] = _axis_order(lines, number, rest[3])
        elif key == "dof":
            dofs = tuple(t.lower() for t in rest)
            bad = [t for t in dofs if t not in VALID_DOFS]
            if not dofs or bad or len(set(dofs)) != len(dofs):
                raise ParseError(lines.path, number, "distinct dofs among rx ry rz tx ty tz l", shorten(line))
            fields["dofs"] = dofs
        elif key == "limits":
            limits = []
            text = " ".join(rest)
            count = len(fields.get("dofs", ()))
            if count == 0:
                raise ParseError(lines.path, number, "'dof' before 'limits'", shorten(line))
            while True:
                limits.append(_parse_limit(lines, number, text))
                if len(limits) == count:
                    break
                number, text = lines.next()
                if text is None or not text.startswith("("):
                    raise ParseError(lines.path, number or lines.last_line(), f"{count} limit pairs (one per dof)", f"{len(limits)}")
            fields["limits"] = tuple(limits)
        elif key in ("bodymass", "cofmass"):
            _floats(lines, number, rest, 1, key)  # checked, not needed by the kinematics
        else:
            raise ParseError(lines.path, number, "id, name, direction, length, axis, dof or limits in a bone", shorten(line))
    for required in ("name", "direction", "length", "axis"):
        if required not in fields:
            raise ParseError(lines.path, begin_line, f"a '{required}' line in the bone beginning here", "none")
    fields.setdefault("id", 0)
    return Bone(**fields)


def _parse_limit(lines: _Lines, number: int, text: str) -> tuple[float, float]:
    inner = text.strip()
    if not (inner.startswith("(") and inner.endswith(")")):
        raise ParseError(lines.path, number, "a limit pair such as (-10.0 170.0)", shorten(text))
    lo, hi = _floats(lines, number, inner[1:-1].split(), 2, "a limit pair", allow_inf=True)
    if lo > hi:
        raise ParseError(lines.path, number, "a limit pair with lower <= upper", shorten(text))
    return (lo, hi)


def _parse_hierarchy(lines: _Lines, names: set[str]) -> dict[str, str]:
    number, line = lines.next()
    if line != "begin":
        raise ParseError(lines.path, number or lines.last_line(), "'begin' after :hierarchy", shorten(line or "end of file"))
    parent: dict[str, str] = {}
    while True:
        number, line = lines.next()
        if line is None:
            raise ParseError(lines.path, lines.last_line(), "'end' closing :hierarchy", "end of file")
        if line == "end":
            break
        tokens = line.split()
        if len(tokens) < 2:
            raise ParseError(lines.path, number, "a parent followed by its children", shorten(line))
        par, kids = tokens[0], tokens[1:]
        for name in [par] + kids:
            if name != "root" and name not in names:
                raise ParseError(lines.path, number, "bone names defined in :bonedata", f"unknown bone {shorten(name)}")
        for kid in kids:
            if kid == "root":
                raise ParseError(lines.path, number, "the root never to be a child", shorten(line))
            if kid in parent:
                raise ParseError(lines.path, number, f"one parent for {kid}", f"a second parent {par} (first: {parent[kid]})")
            parent[kid] = par
    return parent


def _check_tree(path, parent: dict[str, str], bones: dict[str, Bone], line: int):
    for name in bones:
        if name not in parent:
            raise ParseError(path, line, f"bone {name} to appear as a child in :hierarchy", "no parent")
        seen = {name}
        node = parent[name]
        while node != "root":
            if node in seen:
                raise ParseError(path, line, "a tree in :hierarchy", f"a cycle through {node}")
            seen.add(node)
            node = parent[node]


def parse_asf(source, *, path=None) -> Skeleton:
    """Parse an ASF file (a path) or ASF text (a ``str``), raising :class:`ParseError` on bad input."""
    if isinstance(source, (str, os.PathLike)) and not (isinstance(source, str) and "\n" in source):
        path = Path(source)
        size = path.stat().st_size
        if size > MAX_ASF_BYTES:
            raise ParseError(path, None, f"an ASF file under {MAX_ASF_BYTES // 2**20} MB", f"{size} bytes")
        data = path.read_bytes()
    else:
        data = source.encode() if isinstance(source, str) else bytes(source)
    if b"\x00" in data:
        raise ParseError(path, None, "a text ASF file", "binary data (NUL bytes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    lines = _Lines(text, path)
    if not lines.items:
        raise ParseError(path, 1, "an ASF skeleton", "an empty file")

    name, version, documentation = "", "1.10", []
    units, root = Units(), None
    bones: dict[str, Bone] = {}
    parent = None
    hierarchy_line = 1
    seen_sections = set()
    while True:
        number, line = lines.next()
        if line is None:
            break
        if not line.startswith(":"):
            raise ParseError(path, number, "a section keyword such as :bonedata", shorten(line))
        keyword, _, rest = line.partition(" ")
        keyword = keyword.lower()
        seen_sections.add(keyword)
        if keyword == ":version":
            version = rest.strip()
        elif keyword == ":name":
            name = rest.strip()
        elif keyword == ":units":
            units = _parse_units(lines)
        elif keyword == ":documentation":
            while lines.peek()[1] is not None and not lines.peek()[1].startswith(":"):
                documentation.append(lines.next()[1])
        elif keyword == ":root":
            root = _parse_root(lines)
        elif keyword == ":bonedata":
            while True:
                number, line = lines.peek()
                if line is None or line.startswith(":"):
                    break
                lines.next()
                if line != "begin":
                    raise ParseError(path, number, "'begin' of a bone", shorten(line))
                bone = _parse_bone(lines, number)
                if bone.name in bones or bone.name == "root":
                    raise ParseError(path, number, "distinct bone names", f"a second bone named {bone.name}")
                if bone.limits and len(bone.limits) != len(bone.dofs):
                    raise ParseError(path, number, f"{len(bone.dofs)} limit pairs for {bone.name}", f"{len(bone.limits)}")
                bones[bone.name] = bone
                if len(bones) > MAX_BONES:
                    raise ParseError(path, number, f"at most {MAX_BONES} bones", "more")
        elif keyword == ":hierarchy":
            hierarchy_line = number
            parent = _parse_hierarchy(lines, set(bones))
        elif keyword == ":skin":
            while lines.peek()[1] is not None and not lines.peek()[1].startswith(":"):
                lines.next()
        else:
            raise ParseError(path, number, "an ASF section (:version :name :units :documentation :root :bonedata :hierarchy)", shorten(keyword))
    if root is None:
        raise ParseError(path, lines.last_line(), "a :root section", "none")
    if not bones:
        raise ParseError(path, lines.last_line(), "a :bonedata section with bones", "none")
    if parent is None:
        raise ParseError(path, lines.last_line(), "a :hierarchy section", "none")
    _check_tree(path, parent, bones, hierarchy_line)
    return Skeleton(name=name, units=units, root=root, bones=bones, parent=parent, version=version,
                    documentation="\n".join(documentation), path=str(path) if path else None)


# --------------------------------------------------------------------------------------------- write
def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def format_asf(skeleton: Skeleton) -> str:
    s = skeleton
    out = ["# ASF file written by Naturalness", f":version {s.version}", f":name {s.name or 'VICON'}", ":units",
           f"  mass {_num(s.units.mass)}", f"  length {_num(s.units.length)}", f"  angle {s.units.angle}"]
    if s.documentation:
        out.append(":documentation")
        out += ["  " + line for line in s.documentation.splitlines()]
    r = s.root
    out += [":root", "   order " + " ".join(d.upper() for d in r.order), f"   axis {r.axis_order}",
            "   position " + " ".join(map(_num, r.position)), "   orientation " + " ".join(map(_num, r.orientation)),
            ":bonedata"]
    for b in s.bones.values():
        out += ["  begin", f"     id {b.id}", f"     name {b.name}", "     direction " + " ".join(map(_num, b.direction)),
                f"     length {_num(b.length)}", "     axis " + " ".join(map(_num, b.axis)) + f" {b.axis_order}"]
        if b.dofs:
            out.append("    dof " + " ".join(b.dofs))
        for i, (lo, hi) in enumerate(b.limits):
            out.append(("    limits " if i == 0 else "           ") + f"({_num(lo)} {_num(hi)})")
        out.append("  end")
    out += [":hierarchy", "  begin"]
    for par in ["root"] + list(s.bones):
        kids = s.children.get(par, [])
        if kids:
            out.append(f"    {par} " + " ".join(kids))
    out += ["  end", ""]
    return "\n".join(out)


def write_asf(path, skeleton: Skeleton) -> None:
    """Write atomically: a failure leaves any existing file untouched."""
    from .fileio import atomic_write_text

    atomic_write_text(path, format_asf(skeleton))
