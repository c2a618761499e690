"""Acclaim Motion Capture (AMC) files: parse and write.

Parsing has two paths. The fast path assumes the regular layout every CMU file has (the same bone lines
in the same order in every frame, one space after each name) and converts each bone's column of lines
with one NumPy call; a NaN marker after every line proves each line had exactly its bone's number of
values. Anything irregular or invalid falls back to a line-by-line reader that either copes (bones in
another order, blank lines, comments, tabs) or raises a :class:`ParseError` naming the file, the line,
what was expected and what was found. The fast path never accepts what the line-by-line reader would
reject (tests/test_parser_properties.py checks this on damaged files).
"""
from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from .asf import ROTATION_DOFS, Skeleton
from .errors import InvalidDataError, ParseError, SkeletonMismatchError, shorten
from .fileio import atomic_write_bytes, compress_for, line_of_offset, source_bytes

CMU_FRAME_RATE = 120.0


@dataclass
class Motion:
    """Channel values of one clip, in the file's units, keyed by bone name in AMC line order."""

    channels: dict[str, np.ndarray]  # bone -> (frames, dofs) float64
    dofs: dict[str, tuple[str, ...]]
    frame_numbers: np.ndarray  # (frames,) int64, as written in the file (CMU: 1, 2, ...)
    angle_unit: str = "deg"
    fully_specified: bool = True
    comments: list[str] = field(default_factory=list)
    frame_rate: float = CMU_FRAME_RATE
    path: str | None = None

    @property
    def n_frames(self) -> int:
        return int(self.frame_numbers.shape[0])

    @property
    def bones(self) -> list[str]:
        return list(self.channels)

    def channel(self, bone: str, dof: str) -> np.ndarray:
        """One channel (frames,) in file units; a dof the bone does not have reads as zeros."""
        dofs = self.dofs.get(bone, ())
        if dof in dofs:
            return self.channels[bone][:, dofs.index(dof)]
        return np.zeros(self.n_frames)

    def rotation_columns(self, bone: str) -> list[int]:
        """The indices of ``bone``'s rotation dofs (rx, ry, rz) in its channels; none for a bone it lacks."""
        return [i for i, d in enumerate(self.dofs.get(bone, ())) if d in ROTATION_DOFS]

    def take(self, index, frame_rate: float | None = None) -> "Motion":
        """A new motion with the frames at ``index`` (a slice or an integer array)."""
        return Motion(
            channels={b: v[index].copy() for b, v in self.channels.items()},
            dofs=dict(self.dofs),
            frame_numbers=self.frame_numbers[index].copy(),
            angle_unit=self.angle_unit,
            fully_specified=self.fully_specified,
            comments=list(self.comments),
            frame_rate=self.frame_rate if frame_rate is None else frame_rate,
            path=self.path,
        )

    def copy(self) -> "Motion":
        return self.take(slice(None))



# --------------------------------------------------------------------------------------------- parse
#: frame numbers are whole numbers well inside int64 (and exact as float64, which the fast path uses)
MAX_FRAME_DIGITS = 15
_WHOLE_NUMBER = re.compile(rb"[+-]?[0-9]+")


def _check_text(data: bytes, path) -> None:
    nul = data.find(b"\x00")
    if nul >= 0:
        raise ParseError(path, line_of_offset(data, nul), "a text AMC file", f"binary data (a NUL byte at offset {nul})")
    if not data.isascii():
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ParseError(path, line_of_offset(data, exc.start), "ASCII or UTF-8 text",
                             f"the byte 0x{data[exc.start]:02x} at offset {exc.start}, which is not text") from None


_TOO_LONG = "too long"  # what _frame_number gives for a whole number of more than MAX_FRAME_DIGITS digits


def _frame_number(token: bytes):
    """The frame number ``token`` spells, None if it is not a whole number, _TOO_LONG if it has too many digits."""
    if not _WHOLE_NUMBER.fullmatch(token):
        return None
    if len(token.lstrip(b"+-")) > MAX_FRAME_DIGITS:
        return _TOO_LONG  # int() would refuse above 4300 digits, and int64 overflows above 18
    return int(token)


def _header(lines: list[bytes], path, default_angle: str):
    comments, units, fully = [], {}, False
    for i, raw in enumerate(lines):
        line = raw.strip()
        if not line:
            continue
        if line.startswith(b"#"):
            comments.append(raw.decode("utf-8").rstrip())
            continue
        if line.startswith(b":"):
            key = line.split()[0].upper()
            if key == b":FULLY-SPECIFIED":
                fully = True
            elif key in (b":DEGREES", b":RADIANS"):
                units[key.decode()] = i + 1
                if len(units) == 2:
                    raise ParseError(path, i + 1, "one of :DEGREES and :RADIANS",
                                     f"both (:DEGREES at line {units[':DEGREES']}, :RADIANS at line {units[':RADIANS']})")
            else:
                raise ParseError(path, i + 1, ":FULLY-SPECIFIED, :DEGREES or :RADIANS", shorten(line))
            continue
        first = _frame_number(line)
        if first is None:
            raise ParseError(path, i + 1, "a frame number (a whole number) to begin the first frame", shorten(line))
        if first is _TOO_LONG:
            raise ParseError(path, i + 1, f"a first frame number of at most {MAX_FRAME_DIGITS} digits",
                             f"{len(line)} characters: {shorten(line)}")
        angle = "rad" if ":RADIANS" in units else "deg" if ":DEGREES" in units else default_angle
        return comments, angle, fully, i
    raise ParseError(path, max(len(lines), 1), "at least one frame (a frame number, then a line per bone)",
                     "the end of the file after the header")


def parse_amc(source, skeleton: Skeleton, *, path=None, frame_rate: float = CMU_FRAME_RATE) -> Motion:
    """Parse an AMC clip (a path to ``.amc``/``.amc.gz``/``.amc.xz``, or bytes/str) against its skeleton.

    Every frame must carry one line for the root and for every bone with dofs, with exactly that bone's
    number of finite values; frame numbers must increase. Without :DEGREES or :RADIANS the angles are in
    the skeleton's unit. Anything else raises :class:`ParseError` naming the file, the line, what was
    expected and what was found.
    """
    data, path = source_bytes(source, path, kind="AMC")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]  # a UTF-8 byte order mark
    if not data.strip():
        raise ParseError(path, 1, "an AMC clip", "an empty file" if not data else "only white space")
    _check_text(data, path)
    lines = data.splitlines()  # breaks at \n, \r\n and \r only: line numbers match an editor's
    comments, angle_unit, fully, start = _header(lines, path, skeleton.units.angle)
    layout = {bone: dofs for bone, dofs in skeleton.channel_layout() if dofs}
    parsed = _parse_regular(lines, start, layout)
    if parsed is None:
        parsed = _parse_line_by_line(lines, start, layout, skeleton, path)
    channels, frame_numbers = parsed
    return Motion(channels=channels, dofs={b: layout[b] for b in channels}, frame_numbers=frame_numbers,
                  angle_unit=angle_unit, fully_specified=fully, comments=comments, frame_rate=frame_rate,
                  path=str(path) if path else None)


def _parse_regular(lines: list[bytes], start: int, layout: dict[str, tuple[str, ...]]):
    """The vectorised path: one NumPy conversion per bone column.

    Returns None unless the layout is regular (every frame the same bone lines in the same order, single
    spaces after the names, every value finite); the line-by-line reader then either copes or reports.
    """
    body = lines[start:]
    while body and not body[-1].strip():
        body.pop()
    k = 1
    while k < len(body) and _frame_number(body[k].strip()) is None:
        k += 1
    if k == 1 or len(body) % k or k - 1 != len(layout):
        return None
    n_frames = len(body) // k
    frame_lines = body[0::k]
    if max(map(len, frame_lines)) > MAX_FRAME_DIGITS:
        return None
    joined = b"\n".join(frame_lines)
    if not joined.replace(b"\n", b"").isdigit():  # only digits: no signs, blanks, dots or exponents
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # np.fromstring warns where it stops early; the size check sees it
        frame_values = np.fromstring(joined, sep=" ")
    if frame_values.size != n_frames:  # an empty frame line
        return None
    frame_numbers = frame_values.astype(np.int64)
    if n_frames > 1 and np.any(np.diff(frame_numbers) <= 0):
        return None
    channels = {}
    for j in range(1, k):
        column = body[j::k]
        name_bytes = column[0].partition(b" ")[0]
        try:
            name = name_bytes.decode("utf-8")
        except UnicodeDecodeError:
            return None
        dofs = layout.get(name)
        if dofs is None or name in channels:
            return None
        prefix = name_bytes + b" "
        joined = b"\n".join(column)
        if not joined.startswith(prefix) or joined.count(b"\n" + prefix) != n_frames - 1:
            return None
        # a NaN after each line's values: where a line has one value too many or too few, a NaN lands
        # among the values (or a number among the NaNs), so a miscount cannot be hidden by another line
        text = joined[len(prefix):].replace(b"\n" + prefix, b" nan ") + b" nan"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            values = np.fromstring(text, sep=" ")
        width = len(dofs) + 1
        if values.size != n_frames * width:
            return None
        values = values.reshape(n_frames, width)
        if not np.isnan(values[:, -1]).all() or not np.isfinite(values[:, :-1]).all():
            return None
        channels[name] = np.ascontiguousarray(values[:, :-1])
    return channels, frame_numbers


def _parse_line_by_line(lines: list[bytes], start: int, layout: dict[str, tuple[str, ...]], skeleton: Skeleton, path):
    """Slow but exact: copes with irregular layouts (bones in another order, blank lines, tabs, comments)
    and raises a ParseError at the first problem."""
    rows: dict[str, list[list[float]]] = {}
    frame_numbers: list[int] = []
    frame_line = 0
    current: set[str] | None = None

    def close_frame(at_line: int, found: str):
        if current is None:
            return
        for bone in layout:
            if bone not in current:
                raise ParseError(path, at_line, f"a line for {bone} in frame {frame_numbers[-1]} (begun at line {frame_line})",
                                 found)

    for i in range(start, len(lines)):
        number = i + 1
        text = lines[i].strip()
        if not text or text.startswith(b"#"):
            continue
        tokens = text.split()
        if len(tokens) == 1:
            value = _frame_number(tokens[0])
            if value is _TOO_LONG:
                raise ParseError(path, number, f"a frame number of at most {MAX_FRAME_DIGITS} digits",
                                 f"{len(tokens[0])} characters: {shorten(tokens[0])}")
            if value is not None:
                close_frame(number, f"the next frame number, {value}")
                if frame_numbers and value <= frame_numbers[-1]:
                    raise ParseError(path, number, f"a frame number above {frame_numbers[-1]} (frame numbers increase)",
                                     str(value))
                frame_numbers.append(value)
                frame_line = number
                current = set()
                continue
        name = tokens[0].decode("utf-8")
        dofs = layout.get(name)
        if dofs is None:
            if name in skeleton.bones:
                raise ParseError(path, number, "a line for a bone with dofs (or a frame number)",
                                 f"{shorten(name)}, which has no dofs in the skeleton")
            raise ParseError(path, number, f"a bone of skeleton {skeleton.name or '(unnamed)'} or a frame number",
                             f"unknown bone {shorten(name)}")
        if name in current:
            raise ParseError(path, number, f"one line for {name} in frame {frame_numbers[-1]} (begun at line {frame_line})",
                             "a second one")
        if len(tokens) - 1 != len(dofs):
            raise ParseError(path, number, f"{len(dofs)} value{'s' * (len(dofs) > 1)} for {name} ({' '.join(dofs)})",
                             f"{len(tokens) - 1}: {shorten(text)}")
        values = []
        for token in tokens[1:]:
            value = _number(token)
            if value is None:
                raise ParseError(path, number, f"numbers for {name}", f"not a number: {shorten(token)}")
            if not math.isfinite(value):
                kind = "a NaN" if math.isnan(value) else "an infinite or too large value"
                raise ParseError(path, number, f"finite values for {name}", f"{kind}: {shorten(token)}")
            values.append(value)
        rows.setdefault(name, []).append(values)
        current.add(name)
    close_frame(len(lines), "the end of the file (is it truncated?)")
    channels = {name: np.asarray(vals, dtype=np.float64).reshape(len(frame_numbers), len(layout[name]))
                for name, vals in rows.items()}
    return channels, np.asarray(frame_numbers, dtype=np.int64)


def _number(token: bytes):
    """``float(token)`` for plain ASCII numbers, None otherwise (float() would also take b'1_0')."""
    if not token.isascii() or b"_" in token:
        return None
    try:
        return float(token)
    except ValueError:
        return None


# --------------------------------------------------------------------------------------------- write
def _check_writable(motion: Motion) -> None:
    """Refuse, before anything is written, a motion that would not parse back the same (InvalidDataError)."""
    where = motion.path or "motion"

    def bad(expected, found):
        raise InvalidDataError(f"{where}: expected {expected}, found {found}")

    if motion.angle_unit not in ("deg", "rad"):
        bad("angle_unit 'deg' or 'rad'", repr(motion.angle_unit))
    frames = np.asarray(motion.frame_numbers)
    if frames.ndim != 1 or frames.size == 0:
        bad("at least one frame number in a 1-D array", f"shape {frames.shape}")
    if not np.issubdtype(frames.dtype, np.integer):
        if not np.all(np.isfinite(frames)) or not np.all(frames == np.round(frames)):
            bad("whole frame numbers", frames.dtype)
    if np.any(np.abs(frames) >= 10.0 ** MAX_FRAME_DIGITS):
        bad(f"frame numbers of at most {MAX_FRAME_DIGITS} digits", int(np.max(np.abs(frames))))
    if frames.size > 1 and np.any(np.diff(frames) <= 0):
        at = int(np.argmax(np.diff(frames) <= 0))
        bad("increasing frame numbers", f"{frames[at]} then {frames[at + 1]}")
    if not motion.channels:
        bad("at least one bone", "none")
    for bone, values in motion.channels.items():
        if not isinstance(bone, str) or not bone or len(bone.encode("utf-8").split()) != 1 \
                or bone != bone.strip() or bone.startswith("#"):
            bad("bone names of one word, not beginning with '#'", repr(bone))
        values = np.asarray(values)
        if values.ndim != 2 or values.shape[0] != frames.size or values.shape[1] == 0:
            bad(f"({frames.size} frames, dofs) values for {bone}", f"shape {values.shape}")
        dofs = motion.dofs.get(bone)
        if dofs is not None and len(dofs) != values.shape[1]:
            bad(f"{len(dofs)} values per frame for {bone} ({' '.join(dofs)})", values.shape[1])
        if not np.isfinite(values).all():
            frame = int(np.argwhere(~np.isfinite(values))[0][0])
            bad(f"finite values for {bone}", f"{values[frame].tolist()} in frame {frames[frame]}")


def format_amc(motion: Motion, *, precision: int = 12) -> bytes:
    """AMC text for ``motion``. ``precision`` significant digits (12 reproduces CMU's values exactly).

    Raises :class:`InvalidDataError` for a motion that could not be read back (a NaN, no frames, ...).
    """
    _check_writable(motion)
    header = []
    for comment in motion.comments or ["# AMC file written by Naturalness"]:
        for line in str(comment).splitlines() or [""]:
            header.append(line if line.startswith("#") else "# " + line)  # never let a comment become data
    header.append(":FULLY-SPECIFIED")
    header.append(":RADIANS" if motion.angle_unit == "rad" else ":DEGREES")
    fmt = f"%.{int(precision)}g"
    template_lines = ["%d"]
    columns = [np.asarray(motion.frame_numbers, dtype=np.float64)[:, None]]
    for bone, values in motion.channels.items():
        template_lines.append(bone.replace("%", "%%") + "".join(" " + fmt for _ in range(values.shape[1])))
        columns.append(np.asarray(values, dtype=np.float64))
    template = "\n".join(template_lines) + "\n"
    rows = np.concatenate(columns, axis=1).tolist()
    parts = []
    for number, row in zip(np.asarray(motion.frame_numbers).astype(np.int64).tolist(), rows):
        row[0] = number
        parts.append(template % tuple(row))
    return ("\n".join(header) + "\n" + "".join(parts)).encode("utf-8")


def write_amc(path, motion: Motion, *, precision: int = 12) -> None:
    """Write atomically (``.gz``/``.xz`` suffixes compress): a failure leaves no partial file."""
    data = format_amc(motion, precision=precision)
    atomic_write_bytes(path, compress_for(path, data))


def check_motion_fits(motion: Motion, skeleton: Skeleton) -> None:
    """Raise :class:`SkeletonMismatchError` if ``motion``'s channels do not match ``skeleton``'s dofs."""
    layout = dict(skeleton.channel_layout())
    for bone, dofs in motion.dofs.items():
        if bone not in layout:
            raise SkeletonMismatchError(f"expected bones of skeleton {skeleton.name!r}, found unknown bone {bone!r}")
        if tuple(layout[bone]) != tuple(dofs):
            raise SkeletonMismatchError(f"expected dofs {layout[bone]} for {bone}, found {dofs}")
