"""Property-based tests of the ASF and AMC parsers and writers (hypothesis).

1. Random valid skeletons and motions round-trip through format_* / parse_* (numbers to 1e-6 relative;
   the writers use repr / 12 significant digits, so in fact far closer).
2. The vectorised AMC path and the line-by-line reader agree on every valid file.
3. Random damage to valid files (a line deleted or repeated, a cut at any byte, random bytes inserted,
   tokens swapped or replaced) either parses to a valid object or raises a NaturalnessError: never any
   other exception, never a hang. Whatever parses also writes and reads back the same.
"""
from __future__ import annotations

import contextlib
import gzip
import lzma
import math
import signal
import string
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from naturalness_addon.core import amc as amc_module
from naturalness_addon.core.amc import Motion, format_amc, parse_amc
from naturalness_addon.core.asf import (ROTATION_DOFS, TRANSLATION_DOFS, VALID_DOFS, Bone, Root, Skeleton, Units,
                                        format_asf, parse_asf)
from naturalness_addon.core.errors import NaturalnessError

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
RTOL = 1e-6
HANG_SECONDS = 20


@contextlib.contextmanager
def no_hang(seconds: int = HANG_SECONDS):
    """Fail (instead of hanging CI) if the body runs longer than ``seconds``."""
    def alarm(signum, frame):
        raise AssertionError(f"the parser ran for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ------------------------------------------------------------------------------------- strategies
NAME_START = string.ascii_letters + "_" + "\u00e9\u00df\u6f22"
NAME_REST = NAME_START + string.digits + "-."
names = st.builds(lambda a, b: a + b, st.sampled_from(NAME_START), st.text(NAME_REST, max_size=10)).filter(
    lambda n: n.lower() != "root")
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, allow_subnormal=False)
wide = st.one_of(finite, st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False, allow_subnormal=False),
                 st.sampled_from([0.0, -0.0, 1e-300, 123456789.123456789, -1.6201e-14]))
axis_orders = st.permutations("XYZ").map("".join)
words = st.text(string.ascii_letters + string.digits + " .,-()", max_size=30).map(str.strip)


@st.composite
def limit_pair(draw):
    a = draw(st.one_of(finite, st.sampled_from([-math.inf, math.inf])))
    b = draw(st.one_of(finite, st.sampled_from([-math.inf, math.inf])))
    return (min(a, b), max(a, b))


@st.composite
def bones(draw, name: str, id_: int) -> Bone:
    direction = draw(st.tuples(finite, finite, finite).filter(lambda d: math.hypot(*d) > 1e-3))
    norm = math.hypot(*direction)
    dofs = tuple(draw(st.permutations(VALID_DOFS))[: draw(st.integers(0, len(VALID_DOFS)))])
    limits = tuple(draw(limit_pair()) for _ in dofs) if dofs and draw(st.booleans()) else ()
    return Bone(id=id_, name=name, direction=tuple(x / norm for x in direction), length=draw(st.floats(0, 1e6)),
                axis=draw(st.tuples(finite, finite, finite)), axis_order=draw(axis_orders), dofs=dofs, limits=limits)


@st.composite
def skeletons(draw, max_bones: int = 8) -> Skeleton:
    bone_names = draw(st.lists(names, min_size=1, max_size=max_bones, unique_by=str.lower))
    parent = {}
    for i, name in enumerate(bone_names):  # each parent is the root or an earlier bone: a tree
        parent[name] = draw(st.sampled_from(["root"] + bone_names[:i]))
    order = draw(st.permutations(bone_names))  # bonedata order need not follow the tree
    bone_map = {name: draw(bones(name, draw(st.integers(0, 10_000)))) for name in order}
    root_dofs = draw(st.permutations(TRANSLATION_DOFS + ROTATION_DOFS))[: draw(st.integers(1, 6))]
    root = Root(order=tuple(root_dofs), axis_order=draw(axis_orders), position=draw(st.tuples(finite, finite, finite)),
                orientation=draw(st.tuples(finite, finite, finite)))
    units = Units(mass=draw(st.floats(1e-3, 1e3)), length=draw(st.floats(1e-3, 1e3)), angle=draw(st.sampled_from(["deg", "rad"])))
    documentation = "\n".join(line for line in draw(st.lists(words, max_size=3)) if line)
    return Skeleton(name=draw(words), units=units, root=root, bones=bone_map, parent=parent,
                    version=draw(st.sampled_from(["1.10", "1.0"])), documentation=documentation)


@st.composite
def motions(draw, skeleton: Skeleton, max_frames: int = 12) -> Motion:
    n = draw(st.integers(1, max_frames))
    first = draw(st.one_of(st.just(1), st.integers(-1000, 10**9)))
    steps = draw(st.lists(st.integers(1, 5), min_size=n - 1, max_size=n - 1))
    frame_numbers = np.cumsum([first] + steps).astype(np.int64)
    channels, dofs = {}, {}
    layout = skeleton.channel_layout()
    for bone, bone_dofs in layout:
        if not bone_dofs:
            continue
        values = draw(st.lists(wide, min_size=n * len(bone_dofs), max_size=n * len(bone_dofs)))
        channels[bone] = np.array(values, dtype=np.float64).reshape(n, len(bone_dofs))
        dofs[bone] = bone_dofs
    comments = [("# " + c).rstrip() for c in draw(st.lists(words, max_size=2))]
    return Motion(channels=channels, dofs=dofs, frame_numbers=frame_numbers,
                  angle_unit=draw(st.sampled_from(["deg", "rad"])), comments=comments)


@st.composite
def skeleton_and_motion(draw):
    skeleton = draw(skeletons())
    return skeleton, draw(motions(skeleton))


# ------------------------------------------------------------------------------------- checks
def assert_same_skeleton(a: Skeleton, b: Skeleton):
    assert (a.name, a.version, a.documentation, a.units, a.root) == (b.name, b.version, b.documentation, b.units, b.root)
    assert list(a.bones) == list(b.bones) and a.parent == b.parent
    for name, x in a.bones.items():
        y = b.bones[name]
        assert (x.id, x.name, x.length, x.axis, x.axis_order, x.dofs, x.limits) == \
               (y.id, y.name, y.length, y.axis, y.axis_order, y.dofs, y.limits)
        np.testing.assert_allclose(x.direction, y.direction, rtol=RTOL, atol=1e-12)


def assert_same_motion(a: Motion, b: Motion):
    assert list(a.channels) == list(b.channels) and a.dofs == b.dofs
    np.testing.assert_array_equal(a.frame_numbers, b.frame_numbers)
    assert a.angle_unit == b.angle_unit
    for bone in a.channels:
        np.testing.assert_allclose(b.channels[bone], a.channels[bone], rtol=RTOL, atol=0)


def assert_valid_skeleton(s: Skeleton):
    assert s.bones and set(s.parent) == set(s.bones)
    assert sorted(s.topological_order()) == sorted(s.bones)  # every bone reached from the root: a tree


def assert_valid_motion(m: Motion, s: Skeleton):
    layout = {b: d for b, d in s.channel_layout() if d}
    assert set(m.channels) == set(layout)
    assert m.n_frames >= 1 and m.frame_numbers.dtype == np.int64
    assert np.all(np.diff(m.frame_numbers) > 0)
    for bone, values in m.channels.items():
        assert values.shape == (m.n_frames, len(layout[bone])) and values.dtype == np.float64
        assert np.isfinite(values).all()


# ------------------------------------------------------------------------------------- round trips
@settings(max_examples=200, **SETTINGS)
@given(skeletons())
def test_skeletons_round_trip(skeleton):
    text = format_asf(skeleton)
    again = parse_asf(text.encode("utf-8"), path="generated.asf")
    assert_same_skeleton(skeleton, again)
    assert format_asf(again) == text  # and the text is stable


def test_documentation_keeps_the_separators_the_parser_does_not_cut_lines_at():
    """Found by the damaged-skeleton property: a vertical tab inside a documentation line (the parser cuts
    files at \\n, \\r\\n and \\r only, as bytes.splitlines does; str.splitlines also cuts at \\v and \\f)."""
    text = (":version 1.10\n:units\n  mass 1.0\n  length 1.0\n  angle deg\n:documentation\n  0\n  0\x0b0\x0c1\n"
            ":root\n   order TX\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n:bonedata\n  begin\n"
            "     id 1\n     name a\n     direction 0 0 1\n     length 1\n     axis 0 0 0 XYZ\n  end\n"
            ":hierarchy\n  begin\n    root a\n  end\n")
    parsed = parse_asf(text.encode(), path="tab.asf")
    assert parsed.documentation == "0\n0\x0b0\x0c1"
    again = parse_asf(format_asf(parsed).encode(), path="again.asf")
    assert_same_skeleton(parsed, again)


@settings(max_examples=200, **SETTINGS)
@given(skeleton_and_motion())
def test_motions_round_trip(pair):
    skeleton, motion = pair
    data = format_amc(motion)
    again = parse_amc(data, parse_asf(format_asf(skeleton).encode()), path="generated.amc")
    assert_same_motion(motion, again)
    assert again.comments == (motion.comments or ["# AMC file written by Naturalness"])


@settings(max_examples=200, **SETTINGS)
@given(skeleton_and_motion(), st.sampled_from(["\n", "\r\n"]))
def test_fast_path_and_line_by_line_reader_agree(pair, newline):
    """The vectorised path accepts what the writer writes and gives the slow reader's numbers exactly."""
    skeleton, motion = pair
    data = format_amc(motion).replace(b"\n", newline.encode())
    lines = data.splitlines()
    start = amc_module._header(lines, None, "deg")[3]
    layout = {b: d for b, d in skeleton.channel_layout() if d}
    fast = amc_module._parse_regular(lines, start, layout)
    slow = amc_module._parse_line_by_line(lines, start, layout, skeleton, None)
    if motion.frame_numbers[0] >= 0:
        assert fast is not None  # the fast path must not give up on regular files
    if fast is not None:
        assert list(fast[0]) == list(slow[0])
        np.testing.assert_array_equal(fast[1], slow[1])
        for bone in slow[0]:
            np.testing.assert_array_equal(fast[0][bone], slow[0][bone])


# ------------------------------------------------------------------------------------- damage
@st.composite
def damaged(draw, data: bytes) -> bytes:
    """``data`` with one random kind of damage."""
    kind = draw(st.sampled_from(["delete_line", "repeat_line", "truncate", "insert_bytes", "swap_tokens",
                                 "replace_token", "flip_byte"]))
    lines = data.split(b"\n")
    if kind == "delete_line":
        i = draw(st.integers(0, len(lines) - 1))
        return b"\n".join(lines[:i] + lines[i + 1:])
    if kind == "repeat_line":
        i = draw(st.integers(0, len(lines) - 1))
        return b"\n".join(lines[: i + 1] + lines[i:])
    if kind == "truncate":
        return data[: draw(st.integers(0, len(data)))]
    if kind == "insert_bytes":
        at = draw(st.integers(0, len(data)))
        junk = draw(st.one_of(st.binary(min_size=1, max_size=8),
                              st.sampled_from([b" ", b"\n", b"\t", b"nan", b"inf", b"1e400", b"-", b"(", b")", b"#",
                                               b":", b"root", b"begin", b"end", b"\r", b"\xff", b"\x00", b"\xc3"])))
        return data[:at] + junk + data[at:]
    if kind == "flip_byte":
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        out = bytearray(data)
        if out:
            out[at] ^= 1 << draw(st.integers(0, 7))
        return bytes(out)
    tokens = [(i, j) for i, line in enumerate(lines) for j, _ in enumerate(line.split())]
    if not tokens:
        return data
    split = [line.split() for line in lines]
    i, j = draw(st.sampled_from(tokens))
    if kind == "swap_tokens":
        k, m = draw(st.sampled_from(tokens))
        split[i][j], split[k][m] = split[k][m], split[i][j]
    else:
        split[i][j] = draw(st.sampled_from([b"x", b"1.5", b"-0", b"99999999999999999999", b"nan", b"1e400", b"",
                                            b"rx", b"(1", b"2)", b"root", b"XYZ", b"10", b"end", b"begin"]))
    return b"\n".join(b" ".join(tokens_) for tokens_ in split)


@settings(max_examples=300, **SETTINGS)
@given(st.data())
def test_damaged_skeletons_parse_or_raise_a_naturalness_error(data):
    skeleton = data.draw(skeletons(max_bones=5))
    broken = data.draw(damaged(format_asf(skeleton).encode("utf-8")))
    with no_hang():
        try:
            result = parse_asf(broken, path="damaged.asf")
        except NaturalnessError as error:
            assert "damaged.asf" in str(error) and "expected" in str(error)
            return
    assert_valid_skeleton(result)
    assert_same_skeleton(result, parse_asf(format_asf(result).encode()))  # whatever parses, writes back


@settings(max_examples=300, **SETTINGS)
@given(st.data())
def test_damaged_motions_parse_or_raise_a_naturalness_error(data):
    skeleton = data.draw(skeletons(max_bones=5))
    motion = data.draw(motions(skeleton, max_frames=6))
    broken = data.draw(damaged(format_amc(motion)))
    with no_hang():
        try:
            result = parse_amc(broken, skeleton, path="damaged.amc")
        except NaturalnessError as error:
            assert "damaged.amc" in str(error) and "expected" in str(error)
            return
    assert_valid_motion(result, skeleton)
    assert_same_motion(result, parse_amc(format_amc(result), skeleton))


@settings(max_examples=300, **SETTINGS)
@given(st.data())
def test_fast_path_never_accepts_what_the_line_by_line_reader_rejects(data):
    """On damaged files too: whatever the vectorised path accepts, the exact reader reads the same."""
    skeleton = data.draw(skeletons(max_bones=4))
    motion = data.draw(motions(skeleton, max_frames=6))
    broken = data.draw(damaged(format_amc(motion)))
    lines = broken.splitlines()
    try:
        amc_module._check_text(broken, None)  # parse_amc's checks before the two readers
        start = amc_module._header(lines, None, "deg")[3]
    except NaturalnessError:
        return
    layout = {b: d for b, d in skeleton.channel_layout() if d}
    with no_hang():
        fast = amc_module._parse_regular(lines, start, layout)
    if fast is None:
        return
    slow = amc_module._parse_line_by_line(lines, start, layout, skeleton, None)  # must not raise
    np.testing.assert_array_equal(fast[1], slow[1])
    for bone in slow[0]:
        np.testing.assert_array_equal(fast[0][bone], slow[0][bone])


@settings(max_examples=100, **SETTINGS)
@given(st.data(), st.sampled_from([".amc.gz", ".amc.xz"]))
def test_damaged_compressed_files_parse_or_raise_a_naturalness_error(data, suffix):
    skeleton = data.draw(skeletons(max_bones=3))
    motion = data.draw(motions(skeleton, max_frames=4))
    raw = format_amc(motion)
    packed = gzip.compress(raw, mtime=0) if suffix.endswith("gz") else lzma.compress(raw)
    broken = data.draw(damaged(packed))
    with tempfile.TemporaryDirectory() as folder, no_hang():
        path = Path(folder) / ("clip" + suffix)
        path.write_bytes(broken)
        try:
            result = parse_amc(path, skeleton)
        except NaturalnessError as error:
            assert path.name in str(error)
            return
    assert_valid_motion(result, skeleton)
