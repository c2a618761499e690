"""Regenerate the broken files in this folder from ../good/tiny.asf and ../good/tiny.amc.

Every file is a small, deliberate breakage of the hand-written tiny skeleton and clip (no captured data).
The expected error for each is in tests/test_bad_input.py. Run: python tests/data/bad/make_corpus.py
"""
from __future__ import annotations

import gzip
import lzma
from pathlib import Path

HERE = Path(__file__).resolve().parent
GOOD = HERE.parent / "good"


def lines_of(name: str) -> list[str]:
    return (GOOD / name).read_text().splitlines()


def edit(lines: list[str], replace: dict[int, str] | None = None, insert: dict[int, list[str]] | None = None,
         delete: set[int] | None = None) -> str:
    """Lines numbered from 1: replace line n, insert before line n, delete line n."""
    out = []
    for number, line in enumerate(lines, start=1):
        out += (insert or {}).get(number, [])
        if number in (delete or set()):
            continue
        out.append((replace or {}).get(number, line))
    out += (insert or {}).get(len(lines) + 1, [])
    return "\n".join(out) + "\n"


def line_no(lines: list[str], text: str, after: int = 0) -> int:
    """Number of the first line after ``after`` whose stripped text is ``text``."""
    for number, line in enumerate(lines, start=1):
        if number > after and line.strip() == text:
            return number
    raise KeyError(text)


def main() -> None:
    amc = lines_of("tiny.amc")
    asf = lines_of("tiny.asf")
    amc_text = (GOOD / "tiny.amc").read_bytes()
    files: dict[str, bytes | str] = {}

    # ------------------------------------------------------------------------------------- AMC
    files["truncated_mid_frame.amc"] = "\n".join(amc[:18]) + "\n"
    files["truncated_mid_line.amc"] = "\n".join(amc[:17]) + "\nthigh 15.0 2."
    files["wrong_dof_count.amc"] = edit(amc, replace={13: "shin 12.0 3.0"})
    # one value too many on line 8 and one too few on line 14: the totals agree, the lines do not
    files["wrong_dof_count_compensated.amc"] = edit(amc, replace={8: "foot -16.0 0.925 1.0", 14: "foot -15.5"})
    files["unknown_bone.amc"] = edit(amc, insert={13: ["tail 1.0 2.0 3.0"]})
    files["bone_without_dofs.amc"] = edit(amc, insert={13: ["hip 0.0"]})
    files["nan_value.amc"] = edit(amc, replace={13: "shin nan"})
    files["inf_value.amc"] = edit(amc, replace={6: "thigh 16.0 inf 30.0"})
    files["huge_value.amc"] = edit(amc, replace={19: "shin 1e400"})
    files["non_numeric.amc"] = edit(amc, replace={14: "foot -15.5 abc"})
    files["comma_decimal.amc"] = edit(amc, replace={19: "shin 12,5"})
    files["repeated_frame_number.amc"] = edit(amc, replace={16: "2"})
    files["decreasing_frames.amc"] = edit(amc, replace={10: "3", 16: "2"})
    files["missing_bone_in_frame.amc"] = edit(amc, delete={15})
    files["duplicate_bone_line.amc"] = edit(amc, insert={13: ["thigh 15.5 2.25 29.5"]})
    files["bone_before_frame.amc"] = edit(amc, delete={4})
    files["unknown_header.amc"] = edit(amc, replace={3: ":DEGREE"})
    files["both_angle_units.amc"] = edit(amc, insert={4: [":RADIANS"]})
    files["header_only.amc"] = "\n".join(amc[:3]) + "\n"
    files["empty.amc"] = b""
    files["blank.amc"] = "   \n\n\t\n"
    files["huge_frame_number.amc"] = edit(amc, replace={10: "99999999999999999999"})
    files["fractional_first_frame.amc"] = edit(amc, replace={4: "1.5"})
    files["binary_junk.amc"] = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x01\x00" + bytes(range(256))
    files["latin1_byte.amc"] = edit(amc, replace={7: "shin 11.5"}).replace("shin 11.5", "shin 11.5\xe9").encode("latin-1")
    files["not_compressed.amc.gz"] = amc_text
    files["not_compressed.amc.xz"] = amc_text
    xz = lzma.compress(amc_text)
    files["truncated.amc.xz"] = xz[: len(xz) // 2]
    damaged = bytearray(xz)
    damaged[len(xz) // 2] ^= 0xFF
    files["damaged.amc.xz"] = bytes(damaged)
    gz = bytearray(gzip.compress(amc_text, mtime=0))
    gz[-8] ^= 0xFF  # the CRC
    files["bad_crc.amc.gz"] = bytes(gz)
    deflate = bytearray(gzip.compress(amc_text * 50, mtime=0))
    deflate[len(deflate) // 2] ^= 0xFF  # inside the deflate stream: zlib itself fails
    files["damaged_deflate.amc.gz"] = bytes(deflate)

    # ------------------------------------------------------------------------------------- ASF
    hierarchy = line_no(asf, ":hierarchy")
    h_begin = hierarchy + 1
    first = {name: line_no(asf, f"name {name}") for name in ("hip", "thigh", "shin", "foot", "spine")}
    files["empty.asf"] = b""
    files["comments_only.asf"] = "# nothing but\n# comments\n"
    files["missing_hierarchy.asf"] = "\n".join(asf[: hierarchy - 1]) + "\n"
    files["missing_root.asf"] = edit(asf, delete=set(range(line_no(asf, ":root"), line_no(asf, ":bonedata"))))
    files["missing_bonedata.asf"] = edit(asf, delete=set(range(line_no(asf, ":bonedata"), hierarchy)))
    tree = {h_begin + 1: "    root hip spine", h_begin + 2: "    hip thigh", h_begin + 3: "    thigh shin",
            h_begin + 4: "    shin foot"}
    files["hierarchy_cycle.asf"] = edit(asf, replace={**tree, h_begin + 1: "    root spine"},
                                        insert={h_begin + 5: ["    foot hip"]})
    files["hierarchy_self_parent.asf"] = edit(asf, replace={h_begin + 2: "    hip shin", h_begin + 3: "    thigh thigh"})
    files["two_parents.asf"] = edit(asf, insert={h_begin + 5: ["    spine thigh"]})
    files["orphan_bone.asf"] = edit(asf, delete={h_begin + 4})
    files["root_as_child.asf"] = edit(asf, insert={h_begin + 5: ["    spine root"]})
    files["unknown_bone_in_hierarchy.asf"] = edit(asf, replace={h_begin + 4: "    shin foot toe"})
    files["hierarchy_without_end.asf"] = "\n".join(asf[:-1]) + "\n"
    thigh_limits = line_no(asf, "limits (-160.0 20.0)")
    files["limits_too_few.asf"] = edit(asf, delete={thigh_limits + 2})
    shin_limits = line_no(asf, "limits (-10.0 170.0)")
    files["limits_too_many.asf"] = edit(asf, insert={shin_limits + 1: ["           (-5.0 5.0)"]})
    files["limits_reversed.asf"] = edit(asf, replace={shin_limits: "    limits (170.0 -10.0)"})
    files["limits_nan.asf"] = edit(asf, replace={shin_limits: "    limits (nan 170.0)"})
    files["limits_not_a_pair.asf"] = edit(asf, replace={shin_limits: "    limits -10.0 170.0"})
    files["bad_dof.asf"] = edit(asf, replace={first["thigh"] + 4: "    dof rx rw rz"})
    files["bad_axis_order.asf"] = edit(asf, replace={first["shin"] + 3: "     axis 0 0 20 XXY"})
    files["non_numeric_length.asf"] = edit(asf, replace={first["shin"] + 2: "     length abc"})
    files["nan_direction.asf"] = edit(asf, replace={first["foot"] + 1: "     direction nan 0 1"})
    files["huge_length.asf"] = edit(asf, replace={first["foot"] + 2: "     length 1e400"})
    files["zero_direction.asf"] = edit(asf, replace={first["hip"] + 1: "     direction 0 0 0"})
    files["duplicate_bone.asf"] = edit(asf, replace={first["spine"]: "     name thigh"})
    files["bone_without_end.asf"] = edit(asf, delete={hierarchy - 1})
    files["bone_without_length.asf"] = edit(asf, delete={first["hip"] + 2})
    files["duplicate_field.asf"] = edit(asf, insert={first["shin"] + 3: ["     length 7.25"]})
    files["unknown_section.asf"] = edit(asf, replace={line_no(asf, ":bonedata"): ":bonedatas"})
    files["bad_angle_unit.asf"] = edit(asf, replace={line_no(asf, "angle deg"): "  angle grad"})
    files["text_before_sections.asf"] = "hello\n" + "\n".join(asf) + "\n"
    files["unicode_digit_id.asf"] = edit(asf, replace={first["shin"] - 1: "     id \u00b2"})
    files["two_hierarchies.asf"] = "\n".join(asf + asf[hierarchy - 1:]) + "\n"
    files["binary_junk.asf"] = b"\x7fELF\x02\x01\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00" + bytes(range(256))

    for name, content in files.items():
        (HERE / name).write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    print(f"wrote {len(files)} files to {HERE}")


if __name__ == "__main__":
    main()
