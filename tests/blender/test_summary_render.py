"""Summary images rendered by Blender (headless): a still pose's summary is its silhouette, counts add up
exactly, the renders agree with the NumPy rasteriser on a real clip, every engine renders in background
mode, and the panel operator and the CLI write the PNGs and leave nothing behind."""
import numpy as np
import pytest

import bpy
from naturalness_addon.blender import cli_command, summary_render as sr
from naturalness_addon.stats import corpus, summary_images as si
from naturalness_addon import summary_geometry as sg, synth


@pytest.fixture(scope="module")
def clip(cmu_dir):
    c = next(corpus.iter_clips(cmu_dir, ["02_01"]))
    return c.skeleton, c.motion


@pytest.fixture(scope="module")
def walk():
    """A synthetic walk (the project's own subject and motion, no corpus data): 1 s at 120 Hz."""
    skeleton = synth.demo_skeleton()
    return skeleton, synth.walk(skeleton, seconds=1.0)


def iou(a, b):
    return ((a > 0) & (b > 0)).sum() / ((a > 0) | (b > 0)).sum()


def posed_figure_mask(skeleton, motion, view, frame):
    """One Workbench render of the posed 3-D capsule figure, in place over the whole frame."""
    starts, ends, radii, _ = si.posed_segments(skeleton, motion)
    scale = frame.size / frame.span
    with sr.SummaryRenderer("workbench", frame, (view,), figure="capsule") as renderer:
        return renderer.render_mask(sg.view_points(starts, view, frame), sg.view_points(ends, view, frame),
                                    radii * scale, frame.size, frame.size)


def test_still_pose_summary_is_the_posed_figures_silhouette(blank, clip, state):
    skeleton, motion = clip
    before = state()
    still = motion.take(np.full(3, 150))
    result, stats = sr.render_summary([(skeleton, still)], size=192)
    assert result.frames == 3 and stats.renders == 1 and stats.figures == 6
    frame = result.frame
    for view in si.VIEWS:
        counts = result.counts[view]
        assert set(np.unique(counts)) == {0, 3}  # every pixel covered by all three copies or by none
        mask = posed_figure_mask(skeleton, motion.take([150]), view, frame)
        assert 1000 < mask.sum() < 0.5 * mask.size
        assert iou(counts, mask) > 0.98
        image = result.image(view)
        assert np.all(image[counts == 0] == 255) and np.all(image[counts > 0] == [128, 0, 0])
    assert state() == before  # the private scene, its camera, world, material and meshes are gone


def test_two_poses_count_one_and_two(blank, clip):
    skeleton, motion = clip
    a, _ = sr.render_summary([(skeleton, motion.take([10]))], size=160)
    b, _ = sr.render_summary([(skeleton, motion.take([200]))], size=160)
    both, _ = sr.render_summary([(skeleton, motion.take([10, 200]))], size=160)
    for view in si.VIEWS:
        ca, cb, cab = a.counts[view], b.counts[view], both.counts[view]
        assert ca.max() == 1 and cb.max() == 1
        assert (cab == 2).sum() > 100 and ((ca > 0) ^ (cb > 0)).sum() > 100  # the poses overlap, not entirely
        np.testing.assert_array_equal(cab, ca + cb)
        np.testing.assert_allclose(both.mean(view), (ca + cb) / 2)


def test_agrees_with_the_numpy_rasteriser_on_a_real_clip(blank, clip):
    skeleton, motion = clip
    result, stats = sr.render_summary([(skeleton, motion)], size=256, step=4, atlas=512)
    assert stats.ambiguous_pixels == 0
    reference = si.SummaryAccumulator(si.Frame(size=256))
    reference.add(skeleton, motion, 4)
    assert result.frames == reference.frames == 86 and stats.renders > 1  # several atlases of 512
    for view in si.VIEWS:
        ours, theirs = result.counts[view], reference.counts[view]
        assert ours.max() == theirs.max()
        assert iou(ours, theirs) > 0.98
        both = (ours > 0) & (theirs > 0)
        assert np.corrcoef(np.log(ours[both]), np.log(theirs[both]))[0, 1] > 0.98
        assert abs(ours.sum() / theirs.sum() - 1) < 0.02


@pytest.mark.parametrize("engine", ["eevee", "cycles"])
def test_each_engine_renders_headless(blank, clip, engine):
    skeleton, motion = clip
    poses = motion.take([40, 120, 250])
    workbench, _ = sr.render_summary([(skeleton, poses)], size=96)
    other, stats = sr.render_summary([(skeleton, poses)], engine=engine, size=96)
    assert stats.renders == 1
    for view in si.VIEWS:
        assert other.counts[view].max() == 3
        assert iou(other.counts[view], workbench.counts[view]) > 0.95
        assert np.mean(other.counts[view] == workbench.counts[view]) > 0.97


def test_layers_count_a_still_poses_overlapping_bones_once(blank, clip, state):
    """Eevee layers: five copies of one pose stacked in one cell give 0 or 5 everywhere (never more where the
    figure's own bones overlap), and the silhouette is Workbench's."""
    skeleton, motion = clip
    before = state()
    still = motion.take(np.full(5, 150))
    result, stats = sr.render_summary([(skeleton, still)], engine="eevee", size=128)
    assert stats.renders == 1 and stats.figures == 10 and stats.ambiguous_pixels == 0
    workbench, _ = sr.render_summary([(skeleton, motion.take([150]))], size=128)
    for view in si.VIEWS:
        counts = result.counts[view]
        assert set(np.unique(counts)) == {0, 5}
        assert iou(counts, workbench.counts[view]) > 0.98
    assert state() == before


def test_layers_equal_the_numpy_rasteriser_on_a_synthetic_walk(blank, walk):
    """The fast path (many poses stacked per render) against the NumPy reference and Workbench's atlases,
    on 120 poses at 128 pixels. Against NumPy, counts differ by less than 1% of their mass (boundary pixels:
    each bone is a polygon of 16 edges around its capsule; a pixel centre on a still outline differs in
    every pose); against Workbench's atlases of the same polygons, by less than 0.1%; splitting into many
    renders changes next to nothing."""
    skeleton, motion = walk
    result, stats = sr.render_summary([(skeleton, motion)], engine="eevee", size=128, atlas=512, layers=6)
    assert result.frames == 120 and stats.renders >= 3 and stats.ambiguous_pixels == 0
    reference = si.SummaryAccumulator(si.Frame(size=128))
    reference.add(skeleton, motion)
    one, one_stats = sr.render_summary([(skeleton, motion)], engine="eevee", size=128)
    workbench, _ = sr.render_summary([(skeleton, motion)], engine="workbench", size=128)
    assert one_stats.renders == 1
    for view in si.VIEWS:
        ours, theirs = result.counts[view], reference.counts[view]
        # in 1 render or in many, at other places of the canvas: the same but for a rare pixel whose centre
        # lies on an outline (the rasteriser's rounding of positions differs with the cell's place)
        split = np.abs(ours - one.counts[view])
        assert split.max() <= 1 and np.mean(split > 0) < 0.001
        assert np.abs(ours - theirs).sum() < 0.01 * theirs.sum()
        assert ours.max() == theirs.max() == 120
        assert iou(ours, theirs) > 0.99
        assert np.abs(ours - workbench.counts[view]).sum() < 0.001 * theirs.sum()
        np.testing.assert_allclose(result.mean(view), ours / 120)


def test_bad_requests_are_refused(blank, clip):
    skeleton, motion = clip
    with pytest.raises(sr.SummaryRenderError, match="engine"):
        sr.SummaryRenderer("povray")
    with pytest.raises(sr.SummaryRenderError, match="at least one frame"):
        sr.render_summary([], size=64)
    with pytest.raises(sr.SummaryRenderError, match="step"):
        sr.render_summary([(skeleton, motion)], size=64, step=0)
    with pytest.raises(sr.SummaryRenderError, match="expected engine 'eevee'.*found 'workbench'"):
        sr.SummaryRenderer("workbench", method="layers")
    with pytest.raises(sr.SummaryRenderError, match="method"):
        sr.SummaryRenderer("eevee", method="stacked")
    with pytest.raises(sr.SummaryRenderError, match="layers"):
        sr.SummaryRenderer("eevee", layers=5000)
    assert not [s for s in bpy.data.scenes if sr.TAG in s]


def test_panel_operator_writes_and_loads_the_images(blank, tmp_path, cmu_dir):
    s = bpy.context.scene.naturalness_summary
    s.source, s.trials, s.data_dir = "TRIALS", "02_01", str(cmu_dir)
    s.size, s.step, s.output_dir = 64, 30, str(tmp_path)
    assert bpy.ops.naturalness.render_summary() == {"FINISHED"}
    for view in si.VIEWS:
        assert (tmp_path / f"summary_02_01_{view}.png").is_file()
        image = bpy.data.images[f"summary_02_01_{view}.png"]
        assert tuple(image.size) == (64, 64)
    s.source = "ACTION"  # no active armature: a clear error, nothing written
    with pytest.raises(RuntimeError, match="expected an active armature"):
        bpy.ops.naturalness.render_summary()
    assert hasattr(bpy.types, "NATURALNESS_PT_summary")


def test_cli_summary_of_a_subset(blank, tmp_path, cmu_dir, capsys):
    status = cli_command.execute(["summary", "--data", str(cmu_dir), "--subset", "forward_jump", "--step", "60",
                                  "--size", "64", "--out", str(tmp_path)])
    assert status == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / f"summary_forward_jump_{v}.png") for v in si.VIEWS]
    assert cli_command.execute(["summary", "--data", str(tmp_path), "--all", "--out", str(tmp_path)]) == 2


class _Recorder:
    """A stand-in for a panel layout: records prop/operator calls and checks they name real things."""

    def __init__(self, calls):
        self.calls = calls

    def __getattr__(self, name):
        def call(*args, **kwargs):
            if name == "prop":
                assert args[1] in args[0].bl_rna.properties, args[1]
            elif name == "operator":
                group, op = args[0].split(".")
                assert hasattr(getattr(bpy.ops, group), op), args[0]
            self.calls.append((name, args, kwargs))
            return _Recorder(self.calls)
        return call


def test_active_action_from_the_panel(blank, tmp_path, cmu_dir, clip):
    from naturalness_addon.blender import import_asf_amc, summary_ops
    from naturalness_addon.blender.action_source import action_source

    imported = import_asf_amc.load(bpy.context, asf_path=cmu_dir / "subjects/02/02.asf",
                                   amc_paths=[cmu_dir / "subjects/02/02_01.amc.xz"])
    bpy.context.view_layer.objects.active = imported.armature
    s = bpy.context.scene.naturalness_summary
    s.source, s.size, s.step, s.output_dir = "ACTION", 128, 1, str(tmp_path)
    for source in ("ACTION", "TRIALS", "SUBSET", "CORPUS"):
        s.source = source
        calls = []
        summary_ops.NATURALNESS_PT_summary.draw(type("Panel", (), {"layout": _Recorder(calls)})(), bpy.context)
        assert ("operator", ("naturalness.render_summary",), {"icon": "RENDER_STILL"}) in calls
    s.source = "ACTION"
    assert bpy.ops.naturalness.render_summary() == {"FINISHED"}
    name = imported.actions[0].name
    assert {p.name for p in tmp_path.iterdir()} == {f"summary_{name}_{v}.png" for v in si.VIEWS}
    # the action's poses (the clip every 5th frame at 24 fps) give the NumPy rasteriser's image
    source = action_source(imported.armature)
    ours, _ = sr.render_summary([source], size=128)
    skeleton, motion = clip
    reference = si.SummaryAccumulator(si.Frame(size=128))
    reference.add(skeleton, motion, 5)
    assert ours.frames == reference.frames
    for view in si.VIEWS:
        assert iou(ours.counts[view], reference.counts[view]) > 0.98


def test_exr_reader_matches_blenders_loader(blank, tmp_path):
    rng = np.random.default_rng(5)
    h, w = 37, 53
    values = rng.random((h, w, 4)).astype(np.float32)
    image = bpy.data.images.new("exr_check", w, h, alpha=True, float_buffer=True)
    image.pixels.foreach_set(values.ravel())  # rows from the bottom, as Blender stores them
    scene = bpy.context.scene
    settings = scene.render.image_settings
    settings.file_format, settings.color_mode, settings.color_depth, settings.exr_codec = "OPEN_EXR", "RGB", "16", "NONE"
    path = tmp_path / "check.exr"
    image.save_render(str(path), scene=scene)
    ours = sr.read_exr(path)
    loaded = bpy.data.images.load(str(path))
    theirs = np.empty(h * w * 4, np.float32)
    loaded.pixels.foreach_get(theirs)
    theirs = theirs.reshape(h, w, 4)[::-1, :, :3]
    assert ours.shape == (h, w, 3)
    np.testing.assert_allclose(ours, theirs, atol=1e-3)
    np.testing.assert_allclose(ours, values[::-1, :, :3], atol=1e-3)
    (tmp_path / "bad.exr").write_bytes(b"not an exr at all")
    with pytest.raises(sr.SummaryRenderError, match="OpenEXR"):
        sr.read_exr(tmp_path / "bad.exr")


def test_cli_summary_of_the_actions_in_a_blend_file(blank, tmp_path, cmu_dir, capsys):
    from naturalness_addon.blender import import_asf_amc, summary_ops

    import_asf_amc.load(bpy.context, asf_path=cmu_dir / "subjects/02/02.asf",
                        amc_paths=[cmu_dir / "subjects/02/02_02.amc.xz"])
    blend = tmp_path / "clip.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    capsys.readouterr()  # Blender's "Saved" line
    out = tmp_path / "out"
    assert summary_ops.main([str(blend), "summary", "--action", "--size", "64", "--step", "10",
                             "--out", str(out)]) == 0
    assert capsys.readouterr().out.split() == [str(out / f"summary_actions_{v}.png") for v in si.VIEWS]
    assert not [s for s in bpy.data.scenes if sr.TAG in s]


def test_stats_command_draws_the_summaries_with_eevee(blank, tmp_path, cmu_dir, capsys):
    """`-c naturalness stats --summary-engine eevee` (the hook blender -b calls): the summary PNGs and means,
    counted by Eevee's stacked layers, close to the NumPy rasteriser's."""
    out = tmp_path / "stats"
    assert cli_command.execute(["stats", "--data", str(cmu_dir), "--trials", "02_01", "--out", str(out),
                                "--no-comparisons", "--summary-step", "8", "--summary-size", "80",
                                "--summary-engine", "eevee"]) == 0
    assert "rendered by eevee every 8 frames" in capsys.readouterr().err
    for view in si.VIEWS:
        assert (out / f"summary_all_{view}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    reference = si.SummaryAccumulator(si.Frame(size=80))
    skeleton, motion = next((c.skeleton, c.motion) for c in corpus.iter_clips(cmu_dir, ["02_01"]))
    reference.add(skeleton, motion, 8)
    with np.load(out / "summary_means.npz", allow_pickle=False) as means:
        for view in si.VIEWS:
            ours, theirs = means[f"all_{view}"], reference.mean(view)
            assert np.abs(ours - theirs).sum() < 0.02 * theirs.sum() and iou(ours, theirs) > 0.97
    assert not [s for s in bpy.data.scenes if sr.TAG in s]
