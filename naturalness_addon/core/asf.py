"""Acclaim Skeleton File (ASF): parse and write.

The skeleton is kept in the file's own units (length unit, degrees or radians) so that writing it back
reproduces the file; helpers convert to radians and metres where the kinematics needs them.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from .errors import InvalidDataError, ParseError, shorten
from .fileio import atomic_write_text, line_of_offset, source_bytes

_LINE_BREAK = re.compile(r"\r\n|\r|\n")

#: One CMU length unit is 1/0.45 inch: metres = value * (1 / length) * 0.0254.
INCH = 0.0254
ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
VALID_DOFS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)
MAX_ASF_BYTES = 16 * 1024 * 1024
MAX_BONES = 512
MAX_NAME_CHARS = 200
_ASCII_INT = re.compile(r"[+-]?[0-9]{1,18}")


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
    line: int = field(default=0, compare=False)  # where the bone's block begins, for error messages only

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
        seen: set[str] = set()
        stack = list(reversed(self.children.get("root", [])))
        while stack:
            name = stack.pop()
            if name in seen:  # only a hand-built skeleton can have a cycle; never loop on it
                continue
            seen.add(name)
            out.append(name)
            stack.extend(reversed(self.children.get(name, [])))
        return out


# --------------------------------------------------------------------------------------------- parse
class _Lines:
    """Numbered, comment-free lines split into tokens (spaces or tabs), with one line of lookahead."""

    def __init__(self, data: bytes, path):
        self.path = path
        # bytes.splitlines breaks only at \n, \r\n and \r, so line numbers match what an editor shows
        raw_lines = data.splitlines()
        try:
            decoded = [line.decode("utf-8") for line in raw_lines]
        except UnicodeDecodeError:
            decoded = [line.decode("latin-1") for line in raw_lines]  # old files carry Latin-1 comments
        self.items: list[tuple[int, str]] = []
        for number, raw in enumerate(decoded, start=1):
            line = raw.strip()
            if line and not line.startswith("#"):
                self.items.append((number, line))
        self.pos = 0
        self.total = len(raw_lines)

    def peek(self):
        return self.items[self.pos] if self.pos < len(self.items) else (None, None)

    def next(self):
        item = self.peek()
        self.pos += 1
        return item

    def at_section(self) -> bool:
        line = self.peek()[1]
        return line is None or line.startswith(":")

    def last_line(self) -> int:
        return max(self.total, 1)


def _keyword(line: str) -> tuple[str, list[str]]:
    tokens = line.split()
    return tokens[0].lower(), tokens[1:]


def _floats(lines: _Lines, number: int, tokens: list[str], count: int, what: str, allow_inf=False):
    if len(tokens) != count:
        raise ParseError(lines.path, number, f"{count} number{'s' * (count > 1)} for {what}",
                         f"{len(tokens)}: {shorten(' '.join(tokens))}")
    values = []
    for token in tokens:
        value = _number(token)
        if value is None:
            raise ParseError(lines.path, number, f"a number for {what}", f"not a number: {shorten(token)}")
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            what_it_is = "a NaN" if math.isnan(value) else "a value too large for a float"
            raise ParseError(lines.path, number, f"finite numbers for {what}", f"{what_it_is}: {shorten(token)}")
        values.append(value)
    return values


def _number(token: str):
    """``float(token)`` for plain ASCII numbers; None otherwise (float() also takes '1_0' and '١')."""
    if not token.isascii() or "_" in token:
        return None
    try:
        return float(token)
    except ValueError:
        return None


def _axis_order(lines: _Lines, number: int, token: str) -> str:
    order = token.upper()
    if len(order) != 3 or sorted(order) != ["X", "Y", "Z"]:
        raise ParseError(lines.path, number, "an axis order such as XYZ", shorten(token))
    return order


def _once(lines: _Lines, seen: dict, key: str, number: int, where: str, noun: str = "line"):
    if key in seen:
        raise ParseError(lines.path, number, f"one '{key}' {noun} in {where}", f"a second one (the first at line {seen[key]})")
    seen[key] = number


def _parse_units(lines: _Lines) -> Units:
    values: dict = {}
    seen: dict = {}
    while not lines.at_section():
        number, line = lines.next()
        key, rest = _keyword(line)
        if key in ("mass", "length", "angle"):
            _once(lines, seen, key, number, ":units")
        if key == "mass":
            values["mass"] = _floats(lines, number, rest, 1, "units mass")[0]
        elif key == "length":
            length = _floats(lines, number, rest, 1, "units length")[0]
            if length <= 0:
                raise ParseError(lines.path, number, "a positive length unit", shorten(line))
            values["length"] = length
        elif key == "angle":
            if len(rest) != 1 or rest[0].lower() not in ("deg", "rad"):
                raise ParseError(lines.path, number, "'angle deg' or 'angle rad'", shorten(line))
            values["angle"] = rest[0].lower()
        else:
            raise ParseError(lines.path, number, "mass, length or angle in :units", shorten(line))
    return Units(**values)


def _parse_root(lines: _Lines) -> Root:
    values: dict = {}
    seen: dict = {}
    while not lines.at_section():
        number, line = lines.next()
        key, rest = _keyword(line)
        if key in ("order", "axis", "position", "orientation"):
            _once(lines, seen, key, number, ":root")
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


_BONE_KEYS = ("id", "name", "direction", "length", "axis", "dof", "limits", "bodymass", "cofmass")


def _parse_bone(lines: _Lines, begin_line: int) -> Bone:
    fields: dict = {"line": begin_line}
    seen: dict = {}
    where = f"the bone that begins at line {begin_line}"
    while True:
        number, line = lines.next()
        if line is None:
            raise ParseError(lines.path, lines.last_line(), f"'end' closing {where}", "the end of the file")
        if line.lower() == "end":
            break
        if line.startswith(":") or line.lower() == "begin":
            raise ParseError(lines.path, number, f"'end' closing {where}", shorten(line))
        key, rest = _keyword(line)
        if key in _BONE_KEYS:
            _once(lines, seen, key, number, where)
        if key == "id":
            if len(rest) != 1 or not _ASCII_INT.fullmatch(rest[0]):
                raise ParseError(lines.path, number, "a whole-number bone id", shorten(line))
            fields["id"] = int(rest[0])
        elif key == "name":
            if len(rest) != 1:
                raise ParseError(lines.path, number, "one bone name without spaces", shorten(line))
            name = rest[0]
            if name.lower() == "root" or name[0] in "#:" or len(name) > MAX_NAME_CHARS:
                # '#' would read as a comment and ':' as a section where the name begins a :hierarchy line
                raise ParseError(lines.path, number,
                                 f"a bone name other than 'root', not beginning with '#' or ':', "
                                 f"of at most {MAX_NAME_CHARS} characters", shorten(name))
            fields["name"] = name
        elif key == "direction":
            d = _floats(lines, number, rest, 3, "bone direction")
            norm = math.hypot(*d)  # hypot scales, so 1e300 or 1e-300 components still normalise
            if not norm > 0 or not math.isfinite(norm):
                raise ParseError(lines.path, number, "a non-zero bone direction", shorten(line))
            # a direction that is already unit length (to rounding) is kept as written, so that
            # writing and reading again gives the same bits instead of drifting by an ulp
            fields["direction"] = tuple(d) if abs(norm - 1.0) < 1e-12 else tuple(x / norm for x in d)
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
            if "dofs" not in fields:
                raise ParseError(lines.path, number, "'dof' before 'limits'", shorten(line))
            fields["limits"] = _parse_limits(lines, number, line[len("limits"):], len(fields["dofs"]))
        elif key in ("bodymass", "cofmass"):
            _floats(lines, number, rest, 1, key)  # checked, not needed by the kinematics
        elif line.startswith("("):
            count = len(fields.get("dofs", ()))
            raise ParseError(lines.path, number, f"{_pairs(count)}, one per dof ({' '.join(fields.get('dofs', ()))})",
                             f"another pair {shorten(line)}")
        else:
            raise ParseError(lines.path, number, "id, name, direction, length, axis, dof or limits in a bone", shorten(line))
    for required in ("name", "direction", "length", "axis"):
        if required not in fields:
            raise ParseError(lines.path, begin_line, f"a '{required}' line in the bone beginning here", "none")
    fields.setdefault("id", 0)
    return Bone(**fields)


def _pairs(count: int) -> str:
    return f"{count} limit pair{'s' * (count != 1)}"


_PAIR = re.compile(r"\(([^()]*)\)")


def _parse_limits(lines: _Lines, number: int, text: str, count: int) -> tuple[tuple[float, float], ...]:
    """``count`` pairs '(lo hi)', on the 'limits' line and the lines after it (several per line allowed)."""
    limits: list[tuple[float, float]] = []
    while True:
        rest = text.strip()
        while rest:
            match = _PAIR.match(rest)
            if match is None:
                raise ParseError(lines.path, number, "a limit pair such as (-10.0 170.0)", shorten(rest))
            if len(limits) == count:
                raise ParseError(lines.path, number, f"{_pairs(count)}, one per dof", f"another pair {shorten(match.group(0))}")
            lo, hi = _floats(lines, number, match.group(1).split(), 2, "a limit pair", allow_inf=True)
            if lo > hi:
                raise ParseError(lines.path, number, "a limit pair with lower <= upper", shorten(match.group(0)))
            limits.append((lo, hi))
            rest = rest[match.end():].lstrip()
        if len(limits) == count:
            return tuple(limits)
        next_number, next_line = lines.peek()
        if next_line is None or not next_line.startswith("("):
            found = shorten(next_line) if next_line is not None else "the end of the file"
            raise ParseError(lines.path, next_number or lines.last_line(),
                             f"{_pairs(count)}, one per dof (have {len(limits)})", found)
        number, text = lines.next()


def _parse_hierarchy(lines: _Lines, names: set[str], at: int) -> tuple[dict[str, str], dict[str, int]]:
    if not names:
        raise ParseError(lines.path, at, "a :bonedata section with bones before :hierarchy", "none")
    number, line = lines.next()
    if line is None or line.lower() != "begin":
        raise ParseError(lines.path, number or lines.last_line(), "'begin' after :hierarchy",
                         shorten(line) if line is not None else "the end of the file")
    parent: dict[str, str] = {}
    edge_line: dict[str, int] = {}
    while True:
        number, line = lines.next()
        if line is None:
            raise ParseError(lines.path, lines.last_line(), "'end' closing :hierarchy", "the end of the file")
        if line.lower() == "end":
            break
        if line.startswith(":"):
            raise ParseError(lines.path, number, "'end' closing :hierarchy", shorten(line))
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
                raise ParseError(lines.path, number, f"one parent for {kid}",
                                 f"a second parent {par} (the first, {parent[kid]}, at line {edge_line[kid]})")
            parent[kid] = par
            edge_line[kid] = number
    return parent, edge_line


def _check_tree(path, parent: dict[str, str], edge_line: dict[str, int], bones: dict[str, Bone], line: int):
    """Every bone hangs from the root through a chain of parents, without cycles. Linear time."""
    for name in bones:
        if name not in parent:
            raise ParseError(path, line, f"bone {name} to appear as a child in :hierarchy", "no parent")
    reaches_root = {"root"}
    for name in bones:
        chain: list[str] = []
        on_chain: set[str] = set()
        node = name
        while node not in reaches_root:
            if node in on_chain:
                loop = chain[chain.index(node):] + [node]
                raise ParseError(path, edge_line[node], "a tree in :hierarchy (every bone reached from root)",
                                 "a cycle " + shorten(" -> ".join(reversed(loop)), 200))
            chain.append(node)
            on_chain.add(node)
            node = parent[node]
        reaches_root.update(chain)


def parse_asf(source, *, path=None) -> Skeleton:
    """Parse an ASF file (a path, also ``.asf.gz``/``.asf.xz``), ASF text (a ``str``) or bytes.

    Raises :class:`ParseError` on bad input, naming the file, the line, what was expected and what was found.
    """
    data, path = source_bytes(source, path, kind="ASF", max_bytes=MAX_ASF_BYTES)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]  # a UTF-8 byte order mark, as some Windows editors write
    if len(data) > MAX_ASF_BYTES:
        raise ParseError(path, None, f"an ASF file under {MAX_ASF_BYTES // 2**20} MB", f"{len(data)} bytes")
    nul = data.find(b"\x00")
    if nul >= 0:
        raise ParseError(path, line_of_offset(data, nul), "a text ASF file", f"binary data (a NUL byte at offset {nul})")
    lines = _Lines(data, path)
    if not lines.items:
        raise ParseError(path, 1, "an ASF skeleton", "an empty file" if not data.strip() else "only comments")

    name, version, documentation = "", "1.10", []
    units, root = Units(), None
    bones: dict[str, Bone] = {}
    parent = edge_line = None
    hierarchy_line = 1
    sections: dict = {}
    while True:
        number, line = lines.next()
        if line is None:
            break
        if not line.startswith(":"):
            raise ParseError(path, number, "a section keyword such as :bonedata", shorten(line))
        keyword, rest = _split_keyword(line)
        if keyword in (":version", ":name", ":units", ":documentation", ":root", ":bonedata", ":hierarchy"):
            _once(lines, sections, keyword, number, "the file", "section")
        if keyword == ":version":
            version = rest.strip()
        elif keyword == ":name":
            name = rest.strip()
        elif keyword == ":units":
            units = _parse_units(lines)
        elif keyword == ":documentation":
            while not lines.at_section():
                documentation.append(lines.next()[1])
        elif keyword == ":root":
            root = _parse_root(lines)
        elif keyword == ":bonedata":
            while not lines.at_section():
                number, line = lines.next()
                if line.lower() != "begin":
                    raise ParseError(path, number, "'begin' of a bone", shorten(line))
                if len(bones) == MAX_BONES:
                    raise ParseError(path, number, f"at most {MAX_BONES} bones", "more")
                bone = _parse_bone(lines, number)
                if bone.name in bones:
                    raise ParseError(path, number, "distinct bone names",
                                     f"a second bone named {bone.name} (the first at line {bones[bone.name].line})")
                bones[bone.name] = bone
        elif keyword == ":hierarchy":
            hierarchy_line = number
            parent, edge_line = _parse_hierarchy(lines, set(bones), number)
        elif keyword == ":skin":
            while not lines.at_section():
                lines.next()
        else:
            raise ParseError(path, number, "an ASF section (:version :name :units :documentation :root :bonedata :hierarchy)",
                             shorten(keyword))
    if root is None:
        raise ParseError(path, lines.last_line(), "a :root section", "none")
    if not bones:
        raise ParseError(path, lines.last_line(), "a :bonedata section with bones", "none")
    if parent is None:
        raise ParseError(path, lines.last_line(), "a :hierarchy section", "none (the file ends without one)")
    _check_tree(path, parent, edge_line, bones, hierarchy_line)
    return Skeleton(name=name, units=units, root=root, bones=bones, parent=parent, version=version,
                    documentation="\n".join(documentation), path=str(path) if path else None)


def _split_keyword(line: str) -> tuple[str, str]:
    parts = line.split(None, 1)  # a tab may separate the keyword from its value
    return parts[0].lower(), parts[1] if len(parts) > 1 else ""


# --------------------------------------------------------------------------------------------- write
def _text_lines(text: str) -> list[str]:
    """``text`` cut where the parser cuts a file into lines (``bytes.splitlines``: at \\n, \\r\\n and \\r); the
    ``str.splitlines`` of a round trip would also cut at \\v, \\f and other separators the parser keeps."""
    return _LINE_BREAK.split(text)


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def _check_writable(s: Skeleton) -> None:
    """Refuse what would not parse back to the same skeleton (InvalidDataError), before anything is written."""
    def bad(expected, found):
        raise InvalidDataError(f"skeleton {s.name!r}: expected {expected}, found {found}")

    def finite(what, values):
        if not all(math.isfinite(float(v)) for v in values):
            bad(f"finite numbers for {what}", list(values))

    def token(what, text):
        if not isinstance(text, str) or not text or len(text.split()) != 1 or text != text.split()[0] \
                or text[0] in "#:" or len(text) > MAX_NAME_CHARS:
            bad(f"{what} as one word of at most {MAX_NAME_CHARS} characters, not beginning with '#' or ':'", repr(text))

    if s.units.angle not in ("deg", "rad"):
        bad("units angle 'deg' or 'rad'", repr(s.units.angle))
    finite("units", (s.units.mass, s.units.length))
    if not s.units.length > 0:
        bad("a positive length unit", s.units.length)
    if not s.root.order or len(set(s.root.order)) != len(s.root.order) or \
            any(d not in ROTATION_DOFS + TRANSLATION_DOFS for d in s.root.order):
        bad("a root order of distinct tx ty tz rx ry rz", s.root.order)
    finite("the root position and orientation", tuple(s.root.position) + tuple(s.root.orientation))
    for line in _text_lines(s.documentation):
        if line.strip().startswith(":"):
            bad("documentation lines that do not begin with ':' (they would read as a section)", repr(line))
    for text, what in ((s.name, "the skeleton name"), (s.version, "the version")):
        if "\n" in text or "\r" in text:
            bad(f"{what} on one line", repr(text))
    for name, b in s.bones.items():
        token("a bone name", b.name)
        if name != b.name or name.lower() == "root":
            bad("bones keyed by their own name, none called 'root'", f"{name!r} -> {b.name!r}")
        finite(f"bone {name}", tuple(b.direction) + (b.length, *b.axis))
        if not any(b.direction) or b.length < 0:
            bad(f"a non-zero direction and a length of 0 or more for {name}", (b.direction, b.length))
        if len(set(b.dofs)) != len(b.dofs) or any(d not in VALID_DOFS for d in b.dofs):
            bad(f"distinct dofs among {' '.join(VALID_DOFS)} for {name}", b.dofs)
        if b.limits and len(b.limits) != len(b.dofs):
            bad(f"{len(b.dofs)} limit pairs for {name}", len(b.limits))
        for lo, hi in b.limits:
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                bad(f"limit pairs with lower <= upper for {name}", (lo, hi))
        if len(b.axis_order) != 3 or sorted(b.axis_order) != ["X", "Y", "Z"]:
            bad(f"an axis order such as XYZ for {name}", repr(b.axis_order))
        node, steps = name, 0
        while node != "root":
            par = s.parent.get(node)
            if par is None or (par != "root" and par not in s.bones) or steps > len(s.bones):
                bad(f"a chain of parents from {name} to the root", f"{node!r} -> {par!r}")
            node, steps = par, steps + 1


def _children_of(s: Skeleton, par: str) -> list[str]:
    """``par``'s children as ``s.parent`` says, in ``s.children``'s order where it lists them."""
    listed = [k for k in s.children.get(par, []) if s.parent.get(k) == par]
    return listed + [k for k, p in s.parent.items() if p == par and k not in listed]


def format_asf(skeleton: Skeleton) -> str:
    """ASF text for ``skeleton``; ``parse_asf`` of it gives the same skeleton (numbers written exactly).

    Raises :class:`InvalidDataError` for a skeleton that could not be read back (a NaN, a name with a space).
    """
    s = skeleton
    _check_writable(s)
    out = ["# ASF file written by Naturalness", f":version {s.version}"]
    if s.name:
        out.append(f":name {s.name}")
    out += [":units", f"  mass {_num(s.units.mass)}", f"  length {_num(s.units.length)}", f"  angle {s.units.angle}"]
    if s.documentation:
        out.append(":documentation")
        out += ["  " + line for line in _text_lines(s.documentation)]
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
        kids = _children_of(s, par)
        if kids:
            out.append(f"    {par} " + " ".join(kids))
    out += ["  end", ""]
    return "\n".join(out)


def write_asf(path, skeleton: Skeleton) -> None:
    """Write atomically (``.gz``/``.xz`` suffixes compress): a failure leaves any existing file untouched."""
    atomic_write_text(path, format_asf(skeleton))
