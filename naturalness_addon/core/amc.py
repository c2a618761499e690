"""Acclaim Motion Capture (AMC) files: parse and write.

Parsing has two paths. The fast path assumes the regular layout every CMU file has (the same bone lines
in the same order in every frame) and converts each bone's column of lines with one NumPy call. Anything
irregular falls back to a line-by-line reader that either copes (bones in another order, blank lines) or
raises a :class:`ParseError` naming the file, the line, what was expected and what was found.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .asf import Skeleton
from .errors import ParseError, SkeletonMismatchError, shorten
from .fileio import atomic_write_bytes, read_maybe_compressed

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
def _decode(data: bytes, path) -> str:
    if b"\x00" in data[:65536] or b"\x00" in data:
        raise ParseError(path, None, "a text AMC file", "binary data (NUL bytes)")
    try:
        return data.decode("ascii")
    except UnicodeDecodeError:
        pass
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        at = data.find(next(bytes([b]) for b in data if b > 127))
        line = data.count(b"\n", 0, at) + 1
        raise ParseError(path, line, "ASCII text", f"a non-text byte at offset {at}") from None


def _is_int(token: str) -> bool:
    return token.isdigit() or (token[:1] in "+-" and token[1:].isdigit())


def _header(lines: list[str], path):
    comments, angle_unit, fully, start = [], "deg", False, 0
    for i, raw in enumerate(lines):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            comments.append(raw.rstrip())
            continue
        if line.startswith(":"):
            key = line.split()[0].upper()
            if key == ":FULLY-SPECIFIED":
                fully = True
            elif key == ":DEGREES":
                angle_unit = "deg"
            elif key == ":RADIANS":
                angle_unit = "rad"
            else:
                raise ParseError(path, i + 1, ":FULLY-SPECIFIED, :DEGREES or :RADIANS", shorten(line))
            continue
        if not _is_int(line):
            raise ParseError(path, i + 1, "a frame number (a whole number) to begin the first frame", shorten(line))
        start = i
        break
    else:
        raise ParseError(path, max(len(lines), 1), "at least one frame", "no frames")
    return comments, angle_unit, fully, start


def parse_amc(source, skeleton: Skeleton, *, path=None, frame_rate: float = CMU_FRAME_RATE) -> Motion:
    """Parse an AMC clip (a path to ``.amc``/``.amc.gz``/``.amc.xz``, or bytes/str) against its skeleton."""
    if isinstance(source, (str, Path)) and not (isinstance(source, str) and "\n" in source):
        path = Path(source)
        data = read_maybe_compressed(path)
    else:
        data = source.encode() if isinstance(source, str) else bytes(source)
    if not data.strip():
        raise ParseError(path, 1, "an AMC clip", "an empty file")
    text = _decode(data, path)
    lines = text.splitlines()
    comments, angle_unit, fully, start = _header(lines, path)
    layout = dict(skeleton.channel_layout())
    motion = _parse_regular(lines, start, layout, path) or _parse_line_by_line(lines, start, layout, path)
    channels, frame_numbers = motion
    _check_finite(channels, frame_numbers, lines, start, path)
    missing = [b for b, d in layout.items() if d and b not in channels]
    if missing:
        raise SkeletonMismatchError(
            f"{path or '<data>'}: expected every bone with dofs in the skeleton to have values, "
            f"found none for {', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''}")
    return Motion(channels=channels, dofs={b: layout[b] for b in channels}, frame_numbers=frame_numbers,
                  angle_unit=angle_unit, fully_specified=fully, comments=comments, frame_rate=frame_rate,
                  path=str(path) if path else None)


def _parse_regular(lines, start, layout, path):
    """The vectorised path. Returns None where the layout is not regular (the slow path decides)."""
    body = lines[start:]
    while body and not body[-1].strip():
        body.pop()
    k = 1
    while k < len(body) and not _is_int(body[k].strip()):
        k += 1
    if k == 1 or len(body) % k:
        return None
    n_frames = len(body) // k
    try:
        frame_numbers = np.array(body[0::k], dtype=np.int64)
    except ValueError:
        return None
    channels = {}
    for j in range(1, k):
        column = body[j::k]
        name = column[0].partition(" ")[0]
        dofs = layout.get(name)
        if dofs is None or name in channels:
            return None
        prefix = name + " "
        if not all(line.startswith(prefix) for line in column):
            return None
        cut = len(prefix)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a short read is detected by the size check below
            values = np.fromstring(" ".join([line[cut:] for line in column]), sep=" ")
        if values.size != n_frames * len(dofs):
            return None
        channels[name] = values.reshape(n_frames, len(dofs))
    if np.any(np.diff(frame_numbers) <= 0):
        return None
    return channels, frame_numbers


def _parse_line_by_line(lines, start, layout, path):
    """Slow but exact: copes with irregular layouts and reports the first problem precisely."""
    rows: dict[str, list] = {}
    frame_numbers: list[int] = []
    current: set[str] | None = None
    frame_line = None

    def close_frame(at_line):
        if current is None:
            return
        absent = [b for b in (rows or layout) if layout.get(b) and b not in current]
        if frame_numbers and len(frame_numbers) > 1 and absent:
            raise ParseError(path, at_line, f"values for {absent[0]} in frame {frame_numbers[-1]} (begun at line {frame_line})",
                             "the frame ended without them" if at_line <= len(lines) else "the end of the file")

    for i in range(start, len(lines)):
        line = lines[i].strip()
        number = i + 1
        if not line:
            continue
        tokens = line.split()
        if len(tokens) == 1 and _is_int(tokens[0]):
            close_frame(number)
            value = int(tokens[0])
            if frame_numbers and value <= frame_numbers[-1]:
                raise ParseError(path, number, f"a frame number above {frame_numbers[-1]}", str(value))
            if len(frame_numbers) == 1:
                # the first frame fixes which bones every frame must carry
                for b in layout:
                    if layout[b] and b not in current:
                        raise ParseError(path, number, f"values for {b} in frame {frame_numbers[0]} (begun at line {frame_line})", "the frame ended without them")
            frame_numbers.append(value)
            frame_line = number
            current = set()
            continue
        if current is None:
            raise ParseError(path, number, "a frame number", shorten(line))
        name = tokens[0]
        if name not in layout:
            raise ParseError(path, number, "a bone of the skeleton", f"unknown bone {shorten(name)}")
        if name in current:
            raise ParseError(path, number, f"one line for {name} in frame {frame_numbers[-1]}", "a second one")
        dofs = layout[name]
        if len(tokens) - 1 != len(dofs):
            raise ParseError(path, number, f"{len(dofs)} values for {name} ({' '.join(dofs) or 'no dofs'})",
                             f"{len(tokens) - 1}: {shorten(line)}")
        try:
            values = [float(t) for t in tokens[1:]]
        except ValueError:
            bad = next(t for t in tokens[1:] if not _float_ok(t))
            raise ParseError(path, number, f"numbers for {name}", f"{shorten(bad)}") from None
        rows.setdefault(name, [None] * (len(frame_numbers) - 1)).append(values)
        if len(rows[name]) != len(frame_numbers):
            raise ParseError(path, number, f"{name} in every frame", f"it missing before frame {frame_numbers[-1]}")
        current.add(name)
    close_frame(len(lines) + 1)
    if not frame_numbers:
        raise ParseError(path, len(lines), "at least one frame", "no frames")
    n = len(frame_numbers)
    channels = {}
    for name, vals in rows.items():
        if len(vals) != n:
            raise ParseError(path, len(lines), f"values for {name} in all {n} frames", f"{len(vals)}")
        channels[name] = np.asarray(vals, dtype=np.float64).reshape(n, len(layout[name]))
    return channels, np.asarray(frame_numbers, dtype=np.int64)


def _float_ok(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def _check_finite(channels, frame_numbers, lines, start, path):
    for name, values in channels.items():
        bad = ~np.isfinite(values)
        if bad.any():
            frame = int(np.argwhere(bad)[0][0])
            number = _find_line(lines, start, int(frame_numbers[frame]), name)
            raise ParseError(path, number, f"finite values for {name}",
                             f"{values[frame].tolist()} in frame {int(frame_numbers[frame])}")


def _find_line(lines, start, frame_number, bone):
    in_frame = False
    for i in range(start, len(lines)):
        tokens = lines[i].split()
        if len(tokens) == 1 and _is_int(tokens[0]):
            in_frame = int(tokens[0]) == frame_number
        elif in_frame and tokens and tokens[0] == bone:
            return i + 1
    return None


# --------------------------------------------------------------------------------------------- write
def format_amc(motion: Motion, *, precision: int = 12) -> bytes:
    """AMC text for ``motion``. ``precision`` significant digits (12 reproduces CMU's values exactly)."""
    header = list(motion.comments) or ["# AMC file written by Naturalness"]
    header.append(":FULLY-SPECIFIED")
    header.append(":RADIANS" if motion.angle_unit == "rad" else ":DEGREES")
    fmt = f"%.{precision}g"
    template_lines = ["%d"]
    columns = [motion.frame_numbers[:, None].astype(np.float64)]
    for bone, values in motion.channels.items():
        template_lines.append(bone + "".join(" " + fmt for _ in range(values.shape[1])))
        columns.append(values)
    template = "\n".join(template_lines) + "\n"
    table = np.concatenate(columns, axis=1)
    frame_numbers = motion.frame_numbers.tolist()
    rows = table.tolist()
    parts = []
    for number, row in zip(frame_numbers, rows):
        row[0] = number
        parts.append(template % tuple(row))
    return ("\n".join(header) + "\n" + "".join(parts)).encode("ascii")


def write_amc(path, motion: Motion, *, precision: int = 12) -> None:
    """Write atomically (``.gz``/``.xz`` suffixes compress): a failure leaves no partial file."""
    import gzip
    import lzma

    path = Path(path)
    data = format_amc(motion, precision=precision)
    if path.suffix.lower() == ".gz":
        data = gzip.compress(data)
    elif path.suffix.lower() == ".xz":
        data = lzma.compress(data)
    atomic_write_bytes(path, data)


def check_motion_fits(motion: Motion, skeleton: Skeleton) -> None:
    """Raise :class:`SkeletonMismatchError` if ``motion``'s channels do not match ``skeleton``'s dofs."""
    layout = dict(skeleton.channel_layout())
    for bone, dofs in motion.dofs.items():
        if bone not in layout:
            raise SkeletonMismatchError(f"expected bones of skeleton {skeleton.name!r}, found unknown bone {bone!r}")
        if tuple(layout[bone]) != tuple(dofs):
            raise SkeletonMismatchError(f"expected dofs {layout[bone]} for {bone}, found {dofs}")
