"""AMC parse throughput (MB/s of decompressed text), ours beside a straightforward line-by-line parser.

- ours: ``core.amc.parse_amc`` (one ``np.fromstring`` per bone column, strict per-line checks).
- line-by-line: the obvious pure-Python reader below (split lines, ``float()`` each token, append to
  lists, one array per bone at the end), written here as the peer; both must give identical arrays.

Both run in the same process on the same real CMU clips, decompressed in memory first so that xz time is
not counted; the rows "with xz" add decompression (ours reads the ``.amc.xz`` path itself). Best of
``--repeat`` runs. Needs ../shared/data/cmu. ``python -m bench parse_throughput [--clips N] [--repeat N]``.
"""
from __future__ import annotations

import argparse
import lzma
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CMU = Path(os.environ.get("NATURALNESS_CMU", REPO.parent / "shared" / "data" / "cmu"))


def line_by_line_parse(data: bytes) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The straightforward AMC reader: every line split, every token through float()."""
    channels: dict[str, list[list[float]]] = {}
    frames: list[int] = []
    for raw in data.decode("ascii").splitlines():
        line = raw.strip()
        if not line or line[0] in "#:":
            continue
        tokens = line.split()
        if len(tokens) == 1 and tokens[0].isdigit():
            frames.append(int(tokens[0]))
            continue
        channels.setdefault(tokens[0], []).append([float(t) for t in tokens[1:]])
    return {name: np.array(rows, dtype=np.float64) for name, rows in channels.items()}, np.array(frames, dtype=np.int64)


def choose_clips(count: int) -> list[tuple[Path, Path]]:
    """``count`` trials spread evenly over the sorted corpus (all subjects, short and long clips)."""
    trials = []
    for asf in sorted((CMU / "subjects").glob("*/*.asf")):
        trials += [(asf, amc) for amc in sorted(asf.parent.glob(asf.stem + "_*.amc.xz"))]
    if not trials:
        raise SystemExit(f"expected the CMU corpus at {CMU}; not found")
    if count >= len(trials):
        return trials
    step = len(trials) / count
    return [trials[int(i * step)] for i in range(count)]


def best_of(repeat: int, run) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench parse_throughput", description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=24, help="how many CMU trials (spread over the corpus); 353 = all")
    parser.add_argument("--repeat", type=int, default=3, help="runs per parser; the best is reported")
    args = parser.parse_args(argv)

    from naturalness_addon.core.amc import parse_amc
    from naturalness_addon.core.asf import parse_asf

    clips = choose_clips(args.clips)
    skeletons = {asf: parse_asf(asf) for asf in {asf for asf, _ in clips}}
    start = time.perf_counter()
    texts = [lzma.decompress(amc.read_bytes()) for _, amc in clips]
    decompress_once = time.perf_counter() - start
    megabytes = sum(map(len, texts)) / 1e6
    frames = 0

    # the same numbers from both, clip by clip, before anything is timed
    for (asf, amc), text in zip(clips, texts):
        ours = parse_amc(text, skeletons[asf], path=amc)
        theirs, their_frames = line_by_line_parse(text)
        frames += ours.n_frames
        if not np.array_equal(ours.frame_numbers, their_frames) or set(ours.channels) != set(theirs) or \
                not all(np.array_equal(ours.channels[b], theirs[b]) for b in theirs):
            print(f"MISMATCH: the two parsers disagree on {amc.name}", file=sys.stderr)
            return 1

    def run_ours():
        for (asf, amc), text in zip(clips, texts):
            parse_amc(text, skeletons[asf], path=amc)

    def run_reference():
        for text in texts:
            line_by_line_parse(text)

    def run_ours_with_xz():
        for asf, amc in clips:
            parse_amc(amc, skeletons[asf])

    def run_reference_with_xz():
        for _, amc in clips:
            line_by_line_parse(lzma.decompress(amc.read_bytes()))

    def run_xz_only():
        for _, amc in clips:
            lzma.decompress(amc.read_bytes())

    reference = best_of(args.repeat, run_reference)
    rows = [
        ("line-by-line Python (in memory)", reference),
        ("naturalness parse_amc (in memory)", best_of(args.repeat, run_ours)),
        ("line-by-line Python + xz", best_of(args.repeat, run_reference_with_xz)),
        ("naturalness parse_amc(path) + xz", best_of(args.repeat, run_ours_with_xz)),
        ("xz decompression alone", best_of(args.repeat, run_xz_only)),
    ]
    print(f"{len(clips)} CMU clips, {frames} frames, {megabytes:.1f} MB decompressed AMC text "
          f"(first decompression {decompress_once:.2f} s); best of {args.repeat}; arrays identical: yes")
    print(f"{'parser':<36} {'MB':>7} {'seconds':>8} {'MB/s':>8} {'speed-up':>9}")
    for name, seconds in rows:
        peer = reference if "in memory" in name else rows[2][1]
        speedup = f"{peer / seconds:.1f}x" if "xz decompression" not in name else ""
        print(f"{name:<36} {megabytes:>7.1f} {seconds:>8.3f} {megabytes / seconds:>8.1f} {speedup:>9}")
    print("speed-up: against the line-by-line parser on the same input (in memory, or both with xz)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
