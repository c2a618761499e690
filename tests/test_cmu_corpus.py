"""The shared CMU corpus (../shared/data/cmu): every ASF and every trial parses, and a real clip round-trips.

Nothing from the corpus is copied into the repository; round trips write to tmp_path only.
"""
from __future__ import annotations

import csv
import functools
import gzip
import lzma

import numpy as np
import pytest

from .conftest import CMU, cmu_trials
from naturalness_addon.core import amc as amc_module
from naturalness_addon.core.amc import format_amc, parse_amc, write_amc
from naturalness_addon.core.asf import format_asf, parse_asf, write_asf

TRIALS = cmu_trials()
CMU_BONES = 30  # CMU skeletons: 30 bones besides the root (31 segments with it)


@functools.lru_cache(maxsize=None)
def index() -> dict[str, int]:
    with open(CMU / "index.tsv", newline="") as fh:
        return {row["trial"]: int(row["frames"]) for row in csv.DictReader(fh, delimiter="\t")}


@functools.lru_cache(maxsize=None)
def skeleton_of(asf_path):
    return parse_asf(asf_path)


def trial_name(amc_path) -> str:
    return amc_path.name.split(".")[0]


def test_the_corpus_is_all_there(cmu_dir):
    """353 trials of 20 subjects, exactly those index.tsv lists (so the tests below cannot pass vacuously)."""
    assert len(TRIALS) == 353
    assert len({asf for asf, _ in TRIALS}) == 20
    assert sorted(trial_name(amc) for _, amc in TRIALS) == sorted(index())


@pytest.mark.parametrize("asf", sorted({asf for asf, _ in TRIALS}), ids=lambda p: p.name)
def test_every_asf_parses_with_30_bones(asf):
    skeleton = parse_asf(asf)
    assert len(skeleton.bones) == CMU_BONES
    assert skeleton.units.angle == "deg" and skeleton.units.length == pytest.approx(0.45)
    assert sorted(skeleton.topological_order()) == sorted(skeleton.bones)
    assert sum(len(b.dofs) for b in skeleton.bones.values()) + len(skeleton.root.order) == 62
    again = parse_asf(format_asf(skeleton).encode())
    assert again.bones == skeleton.bones and again.parent == skeleton.parent and again.root == skeleton.root


@pytest.mark.parametrize("asf, amc", TRIALS, ids=[trial_name(amc) for _, amc in TRIALS])
def test_every_trial_parses_on_the_fast_path(asf, amc, monkeypatch):
    """n frames as index.tsv says, every bone with dofs present, all finite; and the vectorised path is the
    one that read it (a CMU file falling back to the slow reader would be a performance bug)."""
    def no_fallback(*args, **kwargs):
        raise AssertionError(f"{amc.name}: the vectorised path declined a regular CMU file")

    monkeypatch.setattr(amc_module, "_parse_line_by_line", no_fallback)
    skeleton = skeleton_of(asf)
    motion = parse_amc(amc, skeleton)
    assert motion.n_frames == index()[trial_name(amc)]
    np.testing.assert_array_equal(motion.frame_numbers, np.arange(1, motion.n_frames + 1))
    layout = {b: d for b, d in skeleton.channel_layout() if d}
    assert set(motion.channels) == set(layout)  # in the file's line order, which is not the ASF's
    for bone, values in motion.channels.items():
        assert values.shape == (motion.n_frames, len(layout[bone]))
        assert np.isfinite(values).all()


@pytest.mark.parametrize("trial", ["02_01", "14_02", "131_01"])
def test_fast_path_matches_the_line_by_line_reader(cmu_dir, trial):
    """The vectorised conversion against the plain float()-per-token reader, on real files."""
    subject = trial.split("_")[0]
    skeleton = skeleton_of(cmu_dir / "subjects" / subject / f"{subject}.asf")
    from naturalness_addon.core.fileio import read_maybe_compressed

    lines = read_maybe_compressed(cmu_dir / "subjects" / subject / f"{trial}.amc.xz").splitlines()
    start = amc_module._header(lines, None, "deg")[3]
    layout = {b: d for b, d in skeleton.channel_layout() if d}
    fast = amc_module._parse_regular(lines, start, layout)
    slow = amc_module._parse_line_by_line(lines, start, layout, skeleton, None)
    assert fast is not None
    np.testing.assert_array_equal(fast[1], slow[1])
    assert list(fast[0]) == list(slow[0])
    for bone in slow[0]:
        np.testing.assert_array_equal(fast[0][bone], slow[0][bone])


@pytest.mark.parametrize("suffix", [".amc", ".amc.gz", ".amc.xz"])
def test_a_real_clip_round_trips(cmu_dir, tmp_path, suffix):
    asf = cmu_dir / "subjects" / "02" / "02.asf"
    skeleton = parse_asf(asf)
    motion = parse_amc(cmu_dir / "subjects" / "02" / "02_01.amc.xz", skeleton)
    write_asf(tmp_path / "02.asf", skeleton)
    write_amc(tmp_path / f"02_01{suffix}", motion)
    skeleton_again = parse_asf(tmp_path / "02.asf")
    assert skeleton_again.bones == skeleton.bones and skeleton_again.parent == skeleton.parent
    again = parse_amc(tmp_path / f"02_01{suffix}", skeleton_again)
    assert again.n_frames == motion.n_frames == index()["02_01"]
    np.testing.assert_array_equal(again.frame_numbers, motion.frame_numbers)
    for bone, values in motion.channels.items():
        np.testing.assert_allclose(again.channels[bone], values, rtol=1e-6, atol=0)
        # CMU writes at most 6 significant digits, so 12 reproduce every value exactly
        np.testing.assert_array_equal(again.channels[bone], values)
    raw = (tmp_path / f"02_01{suffix}").read_bytes()
    unpacked = {".amc": lambda b: b, ".amc.gz": gzip.decompress, ".amc.xz": lzma.decompress}[suffix](raw)
    assert unpacked == format_amc(motion)  # really compressed as the suffix says (else decompress raises)
