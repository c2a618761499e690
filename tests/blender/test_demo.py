"""The README demo, run exactly as the README says (a subprocess), on the shipped models."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def test_demo_flags_the_broken_walk_and_renders_it(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.run([sys.executable, "-m", "naturalness_addon", "demo", "--out", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads((out / "report.json").read_text())
    natural, broken = report["clips"]
    truth = report["ground_truth"]
    assert natural["natural"] is True and natural["windows"] == []
    assert broken["natural"] is False
    first, last = truth["frames"]
    assert any(w["start"] <= last and w["end"] >= first for w in broken["windows"])
    flagged = {b for w in broken["windows"] for b in w["bones"]} | {b["bone"] for b in broken["flagged_bones"]}
    assert flagged & set(truth["bones"])
    assert "UNNATURAL" in proc.stdout

    import bpy

    image = bpy.data.images.load(str(out / "demo.png"))
    try:
        w, h = image.size
        px = np.array(image.pixels[:]).reshape(h, w, 4)
    finally:
        bpy.data.images.remove(image)
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    warm = (r > 0.35) & (r > 1.6 * b) & (g < r * 1.05)  # red to yellow, not grey
    assert warm.sum() > 100
    # the flagged colour is on the broken walker, drawn on the right half
    assert np.nonzero(warm)[1].mean() > w / 2
    assert (out / "demo.blend").is_file()
