"""Broken ASF and AMC files: each gives one clear NaturalnessError naming file, line, expected and found.

The corpus in tests/data/bad/ is made by tests/data/bad/make_corpus.py from the hand-written tiny skeleton
and clip in tests/data/good/ (no captured data). Huge inputs are generated in tmp_path here.
"""
from __future__ import annotations

import gzip
import lzma
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from naturalness_addon.core.amc import format_amc, parse_amc, write_amc
from naturalness_addon.core.asf import MAX_BONES, format_asf, parse_asf, write_asf
from naturalness_addon.core.errors import InvalidDataError, NaturalnessError, ParseError
from naturalness_addon.core.fileio import atomic_write_bytes, read_maybe_compressed

DATA = Path(__file__).resolve().parent / "data"
BAD = DATA / "bad"
TINY_ASF = DATA / "good" / "tiny.asf"
TINY_AMC = DATA / "good" / "tiny.amc"


@pytest.fixture(scope="module")
def tiny():
    return parse_asf(TINY_ASF)


def one_clear_error(call, path, line, expected, found, kind=ParseError):
    """Run ``call``; it must raise exactly one ``kind`` (no chained exception from deep inside) whose
    message is 'FILE:LINE: expected ..., found ...' with the given pieces."""
    with pytest.raises(NaturalnessError) as info:
        call()
    error = info.value
    assert type(error) is kind, f"{type(error).__name__}: {error}"
    # one error, not 'during handling of the above exception another exception occurred'
    assert error.__cause__ is None and (error.__context__ is None or error.__suppress_context__), repr(error.__context__)
    message = str(error)
    assert "\n" not in message
    assert Path(path).name in message
    if line is None:
        assert message.startswith(f"{path}: expected ")
    else:
        assert f"{Path(path).name}:{line}: expected " in message
        assert error.line == line
    expected_part, _, found_part = message.partition(", found ")
    assert expected.lower() in expected_part.lower(), message
    assert found.lower() in found_part.lower(), message
    return error


# file, line (None where the file has no lines to point at), a piece of "expected", a word of "found"
AMC_CASES = [
    ("truncated_mid_frame.amc", 18, "a line for shin in frame 3", "end of the file"),
    ("truncated_mid_line.amc", 18, "3 values for thigh", "2"),
    ("wrong_dof_count.amc", 13, "1 value for shin", "2"),
    ("wrong_dof_count_compensated.amc", 8, "2 values for foot", "3"),
    ("unknown_bone.amc", 13, "a bone of skeleton tiny", "unknown bone 'tail'"),
    ("bone_without_dofs.amc", 13, "a bone with dofs", "no dofs"),
    ("nan_value.amc", 13, "finite values for shin", "nan"),
    ("inf_value.amc", 6, "finite values for thigh", "inf"),
    ("huge_value.amc", 19, "finite values for shin", "1e400"),
    ("non_numeric.amc", 14, "numbers for foot", "abc"),
    ("comma_decimal.amc", 19, "numbers for shin", "12,5"),
    ("repeated_frame_number.amc", 16, "a frame number above 2", "2"),
    ("decreasing_frames.amc", 16, "a frame number above 3", "2"),
    ("missing_bone_in_frame.amc", 15, "a line for spine in frame 2", "next frame number"),
    ("duplicate_bone_line.amc", 13, "one line for thigh in frame 2", "second"),
    ("bone_before_frame.amc", 4, "a frame number", "root"),
    ("unknown_header.amc", 3, ":DEGREES or :RADIANS", ":DEGREE"),
    ("both_angle_units.amc", 4, "one of :DEGREES and :RADIANS", "both"),
    ("header_only.amc", 3, "at least one frame", "end of the file"),
    ("empty.amc", 1, "an AMC clip", "empty"),
    ("blank.amc", 1, "an AMC clip", "white space"),
    ("huge_frame_number.amc", 10, "at most 15 digits", "99999999999999999999"),
    ("fractional_first_frame.amc", 4, "a frame number (a whole number)", "1.5"),
    ("binary_junk.amc", 3, "a text AMC file", "binary"),
    ("latin1_byte.amc", 7, "UTF-8 text", "0xe9"),
    ("not_compressed.amc.gz", None, ".gz compressed data", "signature"),
    ("not_compressed.amc.xz", None, ".xz compressed data", "signature"),
    ("truncated.amc.xz", None, "undamaged compressed stream", "damaged"),
    ("damaged.amc.xz", None, "undamaged compressed stream", "damaged"),
    ("bad_crc.amc.gz", None, "undamaged compressed stream", "crc"),
    ("damaged_deflate.amc.gz", None, "undamaged compressed stream", "damaged"),
]

ASF_CASES = [
    ("empty.asf", 1, "an ASF skeleton", "empty"),
    ("comments_only.asf", 1, "an ASF skeleton", "only comments"),
    ("missing_hierarchy.asf", 63, "a :hierarchy section", "none"),
    ("missing_root.asf", 65, "a :root section", "none"),
    ("missing_bonedata.asf", 15, "a :bonedata section", "none"),
    ("hierarchy_cycle.asf", 70, "a tree in :hierarchy", "cycle 'hip -> thigh -> shin -> foot -> hip'"),
    ("hierarchy_self_parent.asf", 68, "a tree in :hierarchy", "cycle 'thigh -> thigh'"),
    ("two_parents.asf", 70, "one parent for thigh", "second parent spine"),
    ("orphan_bone.asf", 64, "bone foot to appear as a child", "no parent"),
    ("root_as_child.asf", 70, "the root never to be a child", "spine root"),
    ("unknown_bone_in_hierarchy.asf", 69, "bone names defined in :bonedata", "unknown bone 'toe'"),
    ("hierarchy_without_end.asf", 69, "'end' closing :hierarchy", "end of the file"),
    ("limits_too_few.asf", 32, "3 limit pairs", "end"),
    ("limits_too_many.asf", 42, "1 limit pair", "another pair"),
    ("limits_reversed.asf", 41, "lower <= upper", "(170.0 -10.0)"),
    ("limits_nan.asf", 41, "finite numbers for a limit pair", "nan"),
    ("limits_not_a_pair.asf", 41, "a limit pair such as", "-10.0 170.0"),
    ("bad_dof.asf", 29, "distinct dofs among", "rw"),
    ("bad_axis_order.asf", 39, "an axis order such as XYZ", "XXY"),
    ("non_numeric_length.asf", 38, "a number for bone length", "abc"),
    ("nan_direction.asf", 46, "finite numbers for bone direction", "nan"),
    ("huge_length.asf", 47, "finite numbers for bone length", "1e400"),
    ("zero_direction.asf", 19, "a non-zero bone direction", "0 0 0"),
    ("duplicate_bone.asf", 53, "distinct bone names", "second bone named thigh"),
    ("bone_without_end.asf", 63, "'end' closing the bone that begins at line 53", ":hierarchy"),
    ("bone_without_length.asf", 16, "a 'length' line", "none"),
    ("duplicate_field.asf", 39, "one 'length' line", "second"),
    ("unknown_section.asf", 15, "an ASF section", ":bonedatas"),
    ("bad_angle_unit.asf", 7, "'angle deg' or 'angle rad'", "grad"),
    ("text_before_sections.asf", 1, "a section keyword", "hello"),
    ("unicode_digit_id.asf", 35, "a whole-number bone id", "\u00b2"),
    ("two_hierarchies.asf", 71, "one ':hierarchy' section", "second"),
    ("binary_junk.asf", 1, "a text ASF file", "binary"),
]


def test_the_corpus_is_complete():
    """Every broken file has a case below and every case has its file (make_corpus.py writes them)."""
    on_disk = {p.name for p in BAD.iterdir() if p.suffix != ".py"}
    listed = {case[0] for case in AMC_CASES + ASF_CASES}
    assert on_disk == listed


def test_the_good_files_parse(tiny):
    motion = parse_amc(TINY_AMC, tiny)
    assert list(tiny.bones) == ["hip", "thigh", "shin", "foot", "spine"]
    assert motion.n_frames == 3 and motion.frame_numbers.tolist() == [1, 2, 3]
    assert motion.channels["foot"][2].tolist() == [-15.0, 1.075]


@pytest.mark.parametrize("name, line, expected, found", AMC_CASES, ids=[c[0] for c in AMC_CASES])
def test_bad_amc(tiny, name, line, expected, found):
    path = BAD / name
    one_clear_error(lambda: parse_amc(path, tiny), path, line, expected, found)


@pytest.mark.parametrize("name, line, expected, found", ASF_CASES, ids=[c[0] for c in ASF_CASES])
def test_bad_asf(name, line, expected, found):
    path = BAD / name
    one_clear_error(lambda: parse_asf(path), path, line, expected, found)


PLAIN_AMC_CASES = [case for case in AMC_CASES if case[0].endswith(".amc")]


@pytest.mark.parametrize("name, line, expected, found", PLAIN_AMC_CASES, ids=[c[0] for c in PLAIN_AMC_CASES])
def test_bad_amc_given_as_bytes_reports_the_path_it_is_told(tiny, name, line, expected, found):
    """The same errors when the caller read the file (e.g. from a zip) and passes bytes plus a name."""
    path = BAD / name
    one_clear_error(lambda: parse_amc(path.read_bytes(), tiny, path=path), path, line, expected, found)


@pytest.mark.parametrize("name, line", [("truncated_mid_frame.amc", 18), ("wrong_dof_count.amc", 13),
                                        ("nan_value.amc", 13), ("decreasing_frames.amc", 16)])
def test_crlf_keeps_the_line_numbers(tiny, tmp_path, name, line):
    path = tmp_path / name
    path.write_bytes((BAD / name).read_bytes().replace(b"\n", b"\r\n"))
    with pytest.raises(ParseError) as info:
        parse_amc(path, tiny)
    assert info.value.line == line


def test_missing_files_and_folders(tiny, tmp_path):
    one_clear_error(lambda: parse_amc(tmp_path / "none.amc", tiny), tmp_path / "none.amc", None, "an existing file", "no such file")
    one_clear_error(lambda: parse_asf(tmp_path / "none.asf"), tmp_path / "none.asf", None, "an existing file", "no such file")
    one_clear_error(lambda: parse_amc(tmp_path, tiny), tmp_path, None, "an existing file", "folder")
    long_name = tmp_path / ("x" * 300 + ".amc")
    one_clear_error(lambda: parse_amc(long_name, tiny), long_name, None, "a readable file", "name too long")


def test_amc_of_another_skeleton(tiny):
    """A clip paired with the wrong skeleton: the first line whose dofs do not fit."""
    other = parse_asf(TINY_ASF.read_text().replace("dof rx rz", "dof rx ry rz").replace(
        "limits (-45.0 90.0)\n           (-70.0 20.0)", "limits (-45.0 90.0)\n (-1 1)\n (-70.0 20.0)"), path="other.asf")
    one_clear_error(lambda: parse_amc(TINY_AMC, other), TINY_AMC, 8, "3 values for foot (rx ry rz)", "2")


# ------------------------------------------------------------------------------------ absurd sizes
def tiny_asf_with_bones(count: int) -> str:
    text = TINY_ASF.read_text()
    head, _, tail = text.partition(":hierarchy")
    extra = "".join(f"  begin\n     id {100 + i}\n     name extra{i}\n     direction 0 1 0\n     length 1\n"
                    f"     axis 0 0 0 XYZ\n  end\n" for i in range(count))
    return head + extra + ":hierarchy" + tail


def test_asf_with_100000_bones(tmp_path):
    path = tmp_path / "many.asf"
    path.write_text(tiny_asf_with_bones(100_000))
    begins = [n for n, line in enumerate(path.read_text().splitlines(), start=1) if line.strip() == "begin"]
    one_clear_error(lambda: parse_asf(path), path, begins[MAX_BONES], f"at most {MAX_BONES} bones", "more")


def test_asf_with_a_million_character_name(tmp_path):
    path = tmp_path / "long_name.asf"
    path.write_text(TINY_ASF.read_text().replace("name shin", "name " + "s" * 1_000_000))
    error = one_clear_error(lambda: parse_asf(path), path, 36, "at most 200 characters", "sss")
    assert len(str(error)) < 500


def test_asf_with_a_million_digit_number(tmp_path):
    path = tmp_path / "long_number.asf"
    path.write_text(TINY_ASF.read_text().replace("length 7.25", "length " + "7" * 1_000_000))
    one_clear_error(lambda: parse_asf(path), path, 38, "finite numbers for bone length", "777")


def test_asf_over_the_size_limit(tmp_path):
    path = tmp_path / "huge.asf"
    with open(path, "wb") as fh:
        fh.truncate(17 * 2**20)  # sparse: no disk used
    one_clear_error(lambda: parse_asf(path), path, None, "under 16 MB", "bytes")


def test_amc_with_a_million_character_lines(tiny, tmp_path):
    good = TINY_AMC.read_text()
    cases = [("shin 11.5", "shin " + "1" * 1_000_000, "finite values for shin", "111"),
             ("shin 11.5", "x" * 1_000_000, "a bone of skeleton tiny", "xxx"),
             ("shin 11.5", "shin" + " 1" * 500_000, "1 value for shin", "500000"),
             ("\n1\n", "\n" + "1" * 1_000_000 + "\n", "a first frame number of at most 15 digits", "1000000 characters")]
    for old, new, expected, found in cases:
        path = tmp_path / "long.amc"
        path.write_text(good.replace(old, new, 1))
        line = 7 if old == "shin 11.5" else 4
        error = one_clear_error(lambda: parse_amc(path, tiny), path, line, expected, found)
        assert len(str(error)) < 500


def test_amc_truncated_after_many_frames(tiny, tmp_path):
    """A long clip cut mid-frame: the fast path gives up on the partial frame and the slow path names it."""
    frame = "\n".join(TINY_AMC.read_text().splitlines()[4:9])
    body = "".join(f"{i}\n{frame}\n" for i in range(1, 20_001))
    text = ":FULLY-SPECIFIED\n:DEGREES\n" + body + "20001\nroot 1 2 3 4 5 6\nthigh 1 2\n"
    path = tmp_path / "long_truncated.amc"
    path.write_text(text)
    n_lines = text.count("\n")
    one_clear_error(lambda: parse_amc(path, tiny), path, n_lines, "3 values for thigh", "2")
    path.write_text(text.rsplit("thigh", 1)[0])
    one_clear_error(lambda: parse_amc(path, tiny), path, n_lines - 1, "a line for thigh in frame 20001", "end of the file")
    path.write_text(text.rsplit("20001", 1)[0])
    assert parse_amc(path, tiny).n_frames == 20_000


def test_decompression_bomb_is_refused(tmp_path):
    path = tmp_path / "bomb.amc.gz"
    path.write_bytes(gzip.compress(b"1\n" * 2_000_000))
    assert len(path.read_bytes()) < 100_000
    one_clear_error(lambda: read_maybe_compressed(path, max_bytes=2**20), path, None, "decompressed data under 1 MB", "more")
    path.write_bytes(b"x" * 2000)
    one_clear_error(lambda: read_maybe_compressed(path, max_bytes=1000), path, None, "a file of at most 1000 bytes", "2000 bytes")


def test_compression_is_recognised_by_content(tiny, tmp_path):
    """A gzip file named .xz (or plain .amc) still reads: the content decides, the name only warns."""
    data = TINY_AMC.read_bytes()
    for name, content in [("a.amc.xz", gzip.compress(data)), ("b.amc", lzma.compress(data)), ("c.amc.gz", lzma.compress(data))]:
        (tmp_path / name).write_bytes(content)
        assert parse_amc(tmp_path / name, tiny).n_frames == 3


# ------------------------------------------------------------------------------- odd but valid input
def test_odd_but_valid_amc_layouts_give_the_same_numbers(tiny, tmp_path):
    reference = parse_amc(TINY_AMC, tiny)
    text = TINY_AMC.read_text()
    lines = text.splitlines()
    variants = {
        "crlf": text.replace("\n", "\r\n"),
        "old_mac_cr": text.replace("\n", "\r"),
        "tabs": text.replace(" ", "\t"),
        "bom": "\ufeff" + text,
        "blank_lines_and_comments": text.replace("\n2\n", "\n\n# a comment between frames\n2\n"),
        "trailing_spaces": text.replace("\n", "  \n"),
        "leading_spaces": "\n".join("  " + line for line in lines) + "\n",
        # frame 2 (lines 11-15) lists its bones backwards: the fast path declines, the slow path copes
        "bones_reordered": "\n".join(lines[:10] + lines[10:15][::-1] + lines[15:]) + "\n",
        "no_final_newline": text.rstrip("\n"),
        "exponents": text.replace("16.25", "1.625e1").replace("2.0 ", "+2.0E0 "),
    }
    for name, variant in variants.items():
        motion = parse_amc(variant.encode("utf-8"), tiny, path=name)
        assert motion.n_frames == 3, name
        for bone in reference.channels:
            np.testing.assert_array_equal(motion.channels[bone], reference.channels[bone], err_msg=name)


def test_radians_and_the_skeleton_default(tiny):
    text = TINY_AMC.read_text()
    assert parse_amc(text.replace(":DEGREES", ":RADIANS"), tiny).angle_unit == "rad"
    assert parse_amc(text.replace(":DEGREES\n", ""), tiny).angle_unit == "deg"
    radian_skeleton = parse_asf(TINY_ASF.read_text().replace("angle deg", "angle rad"))
    assert parse_amc(text.replace(":DEGREES\n", ""), radian_skeleton).angle_unit == "rad"
    assert parse_amc(text, radian_skeleton).angle_unit == "deg"  # the clip's own header wins


def test_odd_but_valid_asf_layouts(tiny):
    text = TINY_ASF.read_text()
    variants = {
        "crlf": text.replace("\n", "\r\n"),
        "tabs": text.replace(" ", "\t"),
        "bom": "\ufeff" + text,
        "limits_on_one_line": text.replace("limits (-160.0 20.0)\n           (-70.0 70.0)\n           (-60.0 70.0)",
                                           "limits (-160.0 20.0) (-70.0 70.0)\n (-60.0 70.0)"),
        "limits_spaced": text.replace("(-10.0 170.0)", "( -10.0   170.0 )"),
        "latin1_comment": None,
    }
    for name, variant in variants.items():
        data = variant.encode("utf-8") if variant is not None else ("# caf\xe9\n" + text).encode("latin-1")
        skeleton = parse_asf(data, path=name)
        assert skeleton.bones == tiny.bones, name
        assert skeleton.parent == tiny.parent and skeleton.root == tiny.root, name
    infinite = parse_asf(text.replace("(-10.0 170.0)", "(-inf inf)"))
    assert infinite.bones["shin"].limits == ((-np.inf, np.inf),)


# ---------------------------------------------------------------------------------------- writing
def test_writers_refuse_what_would_not_read_back(tiny, tmp_path):
    motion = parse_amc(TINY_AMC, tiny)
    broken = motion.copy()
    broken.channels["shin"][1, 0] = np.nan
    with pytest.raises(InvalidDataError, match="expected finite values for shin, found"):
        format_amc(broken)
    target = tmp_path / "out.amc"
    target.write_bytes(b"previous")
    with pytest.raises(InvalidDataError):
        write_amc(target, broken)
    assert target.read_bytes() == b"previous" and sorted(p.name for p in tmp_path.iterdir()) == ["out.amc"]

    renamed = motion.copy()
    renamed.channels["my bone"] = renamed.channels.pop("shin")
    with pytest.raises(InvalidDataError, match="bone names of one word"):
        format_amc(renamed)
    reversed_frames = motion.copy()
    reversed_frames.frame_numbers = reversed_frames.frame_numbers[::-1].copy()
    with pytest.raises(InvalidDataError, match="increasing frame numbers"):
        format_amc(reversed_frames)
    with pytest.raises(InvalidDataError, match="at least one frame"):
        format_amc(motion.take(slice(0, 0)))
    short = motion.copy()
    short.channels["thigh"] = short.channels["thigh"][:2]
    with pytest.raises(InvalidDataError, match="values for thigh"):
        format_amc(short)

    from dataclasses import replace
    bad_skeleton = parse_asf(TINY_ASF)
    bad_skeleton.bones["shin"] = replace(bad_skeleton.bones["shin"], length=float("nan"))
    with pytest.raises(InvalidDataError, match="finite numbers for bone shin"):
        write_asf(tmp_path / "out.asf", bad_skeleton)
    assert not (tmp_path / "out.asf").exists()


def test_writer_keeps_odd_but_legal_names_and_comments(tiny):
    motion = parse_amc(TINY_AMC, tiny)
    motion.comments = ["not a comment mark", "# two\nlines"]
    motion.channels = {("b%d" if b == "shin" else b): v for b, v in motion.channels.items()}
    text = format_amc(motion).decode()
    assert text.splitlines()[:3] == ["# not a comment mark", "# two", "# lines"]
    assert "\nb%d 11.5\n" in text


def test_atomic_write_leaves_nothing_behind_on_failure(tmp_path):
    target = tmp_path / "file.bin"
    target.write_bytes(b"old")

    with pytest.raises(TypeError):
        atomic_write_bytes(target, object())  # fails inside the write
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["file.bin"]
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    umask = os.umask(0o022)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600


def test_parse_errors_survive_pickling():
    """A worker process can send a ParseError back intact (multiprocessing pickles it)."""
    error = ParseError("a.amc", 3, "x", "y")
    again = pickle.loads(pickle.dumps(error))
    assert str(again) == str(error) and again.line == 3 and again.path == "a.amc"


def test_round_trip_of_the_tiny_files(tiny, tmp_path):
    for suffix in ("", ".gz", ".xz"):
        write_asf(tmp_path / f"t.asf{suffix}", tiny)
        again = parse_asf(tmp_path / f"t.asf{suffix}")
        assert again.bones == tiny.bones and again.parent == tiny.parent and again.units == tiny.units
        motion = parse_amc(TINY_AMC, tiny)
        write_amc(tmp_path / f"t.amc{suffix}", motion)
        back = parse_amc(tmp_path / f"t.amc{suffix}", again)
        for bone in motion.channels:
            np.testing.assert_array_equal(back.channels[bone], motion.channels[bone])
    assert format_asf(parse_asf(format_asf(tiny))) == format_asf(tiny)
    shutil.rmtree(tmp_path)
