"""Poses from 42-D pose vectors rendered by Blender (Fig. 4.8, 4.10): what moves on screen is what the pose
moves, contact sheets have their layout, and the stats command writes the renders (also inside Blender)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

from naturalness_addon.__main__ import main
from naturalness_addon.blender import cli_command, pose_render
from naturalness_addon.stats.corpus import POSE_DOFS
from naturalness_addon.stats.pca import PCA
from tests.conftest import REPO

ELBOW = POSE_DOFS.index(("rradius", "rx"))
FOREARM = ("rradius", "rwrist", "rhand", "rfingers", "rthumb")  # what a right-elbow bend moves


def _state():
    return {k: sorted(getattr(bpy.data, k).keys()) for k in
            ("objects", "meshes", "materials", "armatures", "cameras", "lights", "worlds", "actions", "scenes", "images")}


def _figure(image):
    """Pixels unlike the background (the corner's colour)."""
    return (np.abs(image.astype(int) - image[0, 0].astype(int)) > 20).any(axis=2)


def _elbow_pca(sigma: float = 0.5) -> PCA:
    """A synthetic basis whose first component bends the right elbow only (variance sigma^2)."""
    components = np.eye(42)
    components[[0, ELBOW]] = components[[ELBOW, 0]]
    variances = np.r_[sigma ** 2, np.full(41, 0.01 ** 2)]
    mean = np.zeros(42)
    mean[POSE_DOFS.index(("rhumerus", "rz"))] = 0.3  # a slightly lowered arm, not the rest pose exactly
    return PCA(mean, components, variances, frames=100)


@pytest.fixture
def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield
    bpy.ops.wm.read_factory_settings(use_empty=True)


def test_contact_sheet_layout():
    rows, cols, h, w, gap = 3, 5, 7, 9, pose_render.GAP
    tiles = np.zeros((rows, cols, h, w, 3), np.uint8)
    for r in range(rows):
        for c in range(cols):
            tiles[r, c] = (10 * r, 10 * c, 1)
    sheet = pose_render.contact_sheet(tiles)
    assert sheet.shape == (rows * (h + gap) + gap, cols * (w + gap) + gap, 3)
    for r in range(rows):
        for c in range(cols):
            y, x = gap + r * (h + gap), gap + c * (w + gap)
            assert (sheet[y:y + h, x:x + w] == (10 * r, 10 * c, 1)).all()
    assert (sheet[:gap] == 255).all() and (sheet[:, gap + w:2 * gap + w] == 255).all()
    with pytest.raises(pose_render.PoseRenderError, match=r"expected uint8 tiles of shape \(rows, columns, h, w, 3\)"):
        pose_render.contact_sheet(tiles[0])


def test_elbow_eigenpose_changes_pixels_only_around_the_right_forearm(fresh):
    model = _elbow_pca()
    poses = model.eigenposes(1, (0, 2))[0]  # the mean, and +2 sigma: the elbow bent by 1 rad
    assert np.flatnonzero(poses[1] - poses[0]).tolist() == [ELBOW]
    size = 96
    before = _state()
    with pose_render.PoseRenderer(size=size) as renderer:
        images = renderer.render(poses)
        scene, cam, rig = renderer._scene, renderer._camera, renderer._armature
        pad = 0.07 / cam.data.ortho_scale * size + 2  # the capsules' radius (m) in pixels, and anti-aliasing
        points = []
        for frame in (1, 2):
            scene.frame_set(frame)
            for name in FOREARM:
                bone = rig.pose.bones[name]
                for p in (bone.head, bone.tail):
                    x, y, _ = world_to_camera_view(scene, cam, rig.matrix_world @ Vector(p))
                    points.append((x * size, (1 - y) * size))
        assert renderer.renders == 2
    assert _state() == before and bpy.context.scene.name == "Scene"  # nothing left behind, the scene restored
    assert images.shape == (2, size, size, 3) and images.dtype == np.uint8
    assert _figure(images[0]).sum() > 800  # the whole figure is in the picture
    changed = (np.abs(images[0].astype(int) - images[1].astype(int)) > 8).any(axis=2)
    assert changed.sum() > 40
    rows, cols = np.nonzero(changed)
    pts = np.array(points)
    assert cols.min() >= pts[:, 0].min() - pad and cols.max() <= pts[:, 0].max() + pad
    assert rows.min() >= pts[:, 1].min() - pad and rows.max() <= pts[:, 1].max() + pad
    box = (pts[:, 0].max() - pts[:, 0].min() + 2 * pad) * (pts[:, 1].max() - pts[:, 1].min() + 2 * pad)
    assert box < 0.3 * _figure(images[0]).any(axis=0).sum() * _figure(images[0]).any(axis=1).sum()


def test_pca_sheets_have_their_layout(fresh, tmp_path):
    rng = np.random.default_rng(5)
    q, _ = np.linalg.qr(rng.normal(size=(42, 42)))
    model = PCA(rng.normal(scale=0.2, size=42), q.T, np.geomspace(0.3, 1e-4, 42), frames=10)
    size = 40
    paths = pose_render.render_pca_poses(model, tmp_path, size=size)
    assert set(paths) == {"eigenposes", "mean_pose"}
    sheet, mean = pose_render.read_rgb(paths["eigenposes"]), pose_render.read_rgb(paths["mean_pose"])
    gap = pose_render.GAP
    assert sheet.shape == (6 * (size + gap) + gap, 5 * (size + gap) + gap, 3)
    assert mean.shape == (2 * size + 2 * gap, 2 * (2 * size + gap) + gap, 3)
    tiles = np.array([[sheet[gap + r * (size + gap):gap + r * (size + gap) + size,
                             gap + c * (size + gap):gap + c * (size + gap) + size] for c in range(5)] for r in range(6)])
    assert all(_figure(t).sum() > 50 for t in tiles.reshape(-1, size, size, 3))
    for r in range(1, 6):  # sigma 0 is the mean pose in every row, and one camera frames the sheet
        np.testing.assert_array_equal(tiles[r, 2], tiles[0, 2])
    assert not np.array_equal(tiles[0, 0], tiles[0, 4])  # +-2 sigma of the largest component differ
    front, side = mean[gap:gap + 2 * size, gap:gap + 2 * size], mean[gap:gap + 2 * size, 2 * gap + 2 * size:-gap]
    assert _figure(front).sum() > 200 and _figure(side).sum() > 100 and not np.array_equal(front, side)


@pytest.mark.parametrize("engine", ["eevee", "cycles"])
def test_other_engines_draw_the_same_figure(fresh, engine, tmp_path):
    pose = np.zeros(42)
    with pose_render.PoseRenderer(size=64) as workbench:
        reference = _figure(workbench.render(pose)[0])
    with pose_render.PoseRenderer(engine=engine, size=64, samples=4) as other:
        image = other.render(pose)[0]
    pose_render.write_png(tmp_path / f"{engine}.png", image)
    assert image[0, 0].min() > 240  # a white world
    mask = _figure(image)
    assert (mask & reference).sum() / (mask | reference).sum() > 0.6


def test_renderer_refuses_bad_requests(fresh):
    with pytest.raises(pose_render.PoseRenderError, match="expected an engine among workbench, eevee, cycles, found 'povray'"):
        pose_render.PoseRenderer(engine="povray")
    with pytest.raises(pose_render.PoseRenderError, match="expected a tile size of 16 to 4096 pixels, found 4"):
        pose_render.PoseRenderer(size=4)
    before = _state()
    with pose_render.PoseRenderer(size=32) as renderer:
        with pytest.raises(pose_render.PoseRenderError, match="expected a view among"):
            renderer.render(np.zeros(42), view="top")
        with pytest.raises(Exception, match=r"expected pose vectors of shape \(42,\)"):
            renderer.render(np.zeros(41))
    assert _state() == before


def test_stats_cli_renders_mean_pose_and_eigenposes_of_real_clips(cmu_dir, tmp_path, fresh):
    out = tmp_path / "stats"
    assert main(["stats", "--data", str(cmu_dir), "--trials", "02_01,02_03,05_03", "--out", str(out),
                 "--no-comparisons", "--render-eigenposes", "--pose-size", "48"]) == 0
    for name in ("eigenposes.png", "mean_pose.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pose_render.read_rgb(out / "eigenposes.png").shape == (6 * 52 + 4, 5 * 52 + 4, 3)
    report = (out / "report.md").read_text()
    assert "![eigenposes](eigenposes.png)" in report and "![mean pose, front and side](mean_pose.png)" in report
    assert "Blender (workbench)" in report
    assert len(json.loads((out / "pca.json").read_text())["mean_pose"]) == 42


def _run(args, cwd, code=None):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    command = [sys.executable, "-c", code, *args] if code else [sys.executable, *args]
    return subprocess.run(command, capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def test_stats_cli_without_bpy_says_so_and_still_works(cmu_dir, tmp_path):
    no_bpy = ("import sys; sys.modules['bpy'] = None; from naturalness_addon.__main__ import main; "
              "sys.exit(main(sys.argv[1:]))")
    run = _run(["stats", "--data", str(cmu_dir), "--trials", "02_01", "--out", str(tmp_path / "x"),
                "--render-eigenposes"], tmp_path, no_bpy)
    assert run.returncode == 1 and "expected its Python module bpy" in run.stderr
    assert not (tmp_path / "x").exists()  # refused before any work
    run = _run(["stats", "--data", str(cmu_dir), "--trials", "02_01", "--json"], tmp_path, no_bpy)
    assert run.returncode == 0, run.stderr[-2000:]
    assert len(run.stdout.splitlines()) == 42


def test_blender_command_forwards_to_stats(cmu_dir, tmp_path, capsys):
    assert cli_command.execute(["stats", "--data", str(cmu_dir), "--trials", "02_01,02_02", "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["bone"], r["dof"]) for r in records] == list(POSE_DOFS)
    assert cli_command.execute(["stats", "--data", str(tmp_path), "--json"]) == 1
    assert "expected a corpus folder" in capsys.readouterr().err
    run = _run(["-m", "naturalness_addon.blender.cli_command", "stats", "--help"], tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "--render-eigenposes" in run.stdout and "--engine" in run.stdout
    # what `blender -b -c naturalness stats ... --render-eigenposes --json` does: renders, and stdout stays JSON
    out = tmp_path / "inside"
    run = _run(["-m", "naturalness_addon.blender.cli_command", "stats", "--data", str(cmu_dir), "--trials", "02_01",
                "--out", str(out), "--no-comparisons", "--render-eigenposes", "--pose-size", "32", "--json"], tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert [json.loads(line)["id"] for line in run.stdout.splitlines()] == list(range(1, 43))
    assert "rendered 32 poses with workbench" in run.stderr
    assert (out / "eigenposes.png").is_file() and "eigenposes.png" in (out / "report.md").read_text()
