"""Summary images (thesis §4.5) rendered by Blender's engines, headless: Workbench, Eevee or Cycles.

How, and why the counts are exact: every pose, without global translation and yaw, becomes a figure of
one flat stadium per bone (a capsule's exact orthographic silhouette; ``summary_geometry``, pure FK on
NumPy, no armature evaluated per frame). Figures go into cells of an atlas, shifted by whole pixels, the
atlas is one mesh per colour channel in a private scene, and one orthographic render with flat shading
and no anti-aliasing draws hundreds of binary silhouettes at once. A cell holds one figure per channel:
Workbench draws the figures 50% transparent in pure red, green and blue, and its order-independent
transparency makes a channel non-zero exactly where its own figure is, however the figures (and a
figure's own bones) overlap. Eevee and Cycles draw one opaque white emission figure per cell (three per
cell through Cycles' transparency, emission added per surface, was measured 1.5x slower: rays then cross
every outline). The render
is saved as uncompressed half-float OpenEXR (linear, no colour management; reading it back is a header
and a reshape), thresholded, and every cell channel is
added back at its pose's place: per-pixel counts of the poses covering each pixel, exact, since each
cell channel is exactly one pose's silhouette. The summary is counts / poses, log intensity through the
colour map (``stats.summary_images``), as for the NumPy rasteriser, the reference these are tested against.

Workbench samples pixel centres (as the reference does). Eevee and Cycles take one sample per pixel,
which may sit off the centre, so a boundary pixel can differ.
"""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import bpy
import numpy as np

from .. import summary_geometry as sg
from ..core.errors import NaturalnessError
from ..stats import summary_images as si
from ..stats.png import write_png

#: "stadium": each bone as its flat orthographic silhouette (fast); "capsule": as a tessellated 3-D capsule.
FIGURES = ("stadium", "capsule")
ENGINES = {"workbench": "BLENDER_WORKBENCH", "eevee": "BLENDER_EEVEE", "cycles": "CYCLES"}
TAG = "naturalness_summary"  # custom property on every data-block this module makes
DEFAULT_ATLAS = 2048
CHANNEL_THRESHOLD = 0.01  # see render_mask
DEPTH = 10000.0  # camera distance in pixel units (the figures' depth is within a few hundred)


class SummaryRenderError(NaturalnessError, ValueError):
    """A summary render that cannot be made as asked (engine, sizes, no frames)."""


@dataclass
class RenderStats:
    renders: int = 0
    figures: int = 0
    render_seconds: float = 0.0  # inside bpy.ops.render.render (drawing and saving the atlas)
    seconds: float = 0.0  # everything: FK, geometry, rendering, reading back and adding cells
    ambiguous_pixels: int = 0  # channel values neither clearly lit nor clearly dark (0 in every run so far)


@dataclass
class _Pending:
    starts: list = field(default_factory=list)  # (B, 3) pixels per figure
    ends: list = field(default_factory=list)
    views: list = field(default_factory=list)
    radii: list = field(default_factory=list)  # (B,) pixels per figure


class SummaryRenderer:
    """Summary counts of poses added clip by clip, drawn by ``engine`` in atlases of ``atlas`` pixels.

    Use as a context manager (or call :meth:`close`): the private scene and everything in it are
    removed at the end, whatever happens. ``result()`` gives a :class:`stats.summary_images.
    SummaryAccumulator` holding the counts, so ``mean(view)`` and ``image(view)`` work as for the
    NumPy rasteriser's."""

    def __init__(self, engine: str = "workbench", frame: si.Frame = si.Frame(), views=tuple(si.VIEWS), *,
                 atlas: int = DEFAULT_ATLAS, figure: str = "stadium", workdir=None):
        if engine not in ENGINES:
            raise SummaryRenderError(f"expected an engine among {', '.join(ENGINES)}, found {engine!r}")
        if not 64 <= atlas <= 16384:
            raise SummaryRenderError(f"expected an atlas of 64 to 16384 pixels, found {atlas}")
        if frame.size > atlas:
            raise SummaryRenderError(f"expected a summary size within the atlas ({atlas}), found {frame.size}")
        self.engine, self.atlas = engine, int(atlas)
        self.accumulator = si.SummaryAccumulator(frame, views)
        if figure not in FIGURES:
            raise SummaryRenderError(f"expected a figure among {', '.join(FIGURES)}, found {figure!r}")
        self.figure = figure
        self.template = sg.capsule_template(12, 3)
        self.stats = RenderStats()
        self._pending = _Pending()
        self._tmp = tempfile.TemporaryDirectory(prefix="naturalness-summary-", dir=workdir)
        self._scene = None
        self._make_scene()

    # ------------------------------------------------------------------------------------ the stage
    def _make_scene(self):
        scene = bpy.data.scenes.new("Naturalness Summary")
        scene[TAG] = True
        self._scene = scene
        cam_data = bpy.data.cameras.new("Naturalness Summary")
        cam_data[TAG] = True
        cam_data.type = "ORTHO"
        cam_data.sensor_fit = "HORIZONTAL"
        cam_data.clip_start, cam_data.clip_end = 1.0, 2 * DEPTH
        cam = bpy.data.objects.new("Naturalness Summary camera", cam_data)
        cam[TAG] = True
        cam.rotation_euler = (np.pi / 2, 0.0, 0.0)  # looking along +Y, image up = +Z
        scene.collection.objects.link(cam)
        scene.camera = cam
        world = bpy.data.worlds.new("Naturalness Summary")
        world[TAG] = True
        world.color = (0.0, 0.0, 0.0)
        if world.node_tree is None:  # Blender < 5: world node trees are opt-in
            world.use_nodes = True
        for node in world.node_tree.nodes:
            if node.type == "BACKGROUND":
                node.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
        scene.world = world
        self._material = _emission_material()
        render = scene.render
        render.engine = ENGINES[self.engine]
        render.resolution_percentage = 100
        render.dither_intensity = 0.0
        render.film_transparent = False
        render.use_compositing = False
        render.use_sequencer = False
        render.image_settings.file_format = "OPEN_EXR"  # linear half floats: no colour management on saving
        render.image_settings.color_mode = "RGB"
        render.image_settings.color_depth = "16"
        render.image_settings.exr_codec = "NONE"
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.view_settings.exposure = 0.0
        scene.view_settings.gamma = 1.0
        for layer in scene.view_layers:
            layer.use_pass_z = False
        if self.engine == "workbench":
            scene.display.render_aa = "OFF"
            shading = scene.display.shading
            shading.light = "FLAT"
            shading.color_type = "SINGLE"
            shading.single_color = (1.0, 1.0, 1.0)
            shading.show_shadows = shading.show_cavity = shading.show_object_outline = False
            shading.show_specular_highlight = False
        elif self.engine == "eevee":
            scene.eevee.taa_render_samples = 1
            render.filter_size = 0.0
            for attr in ("use_shadows", "use_raytracing"):  # nothing is lit: shadows and rays only cost time
                if hasattr(scene.eevee, attr):
                    setattr(scene.eevee, attr, False)
        else:
            scene.cycles.device = "CPU"
            scene.cycles.samples = 1
            scene.cycles.use_denoising = False
            scene.cycles.use_adaptive_sampling = False
            scene.cycles.max_bounces = 0
            scene.cycles.filter_width = 0.01
            scene.cycles.pixel_filter_type = "BOX"

    def close(self):
        scene, self._scene = self._scene, None
        if scene is not None:
            for obj in list(scene.collection.objects):
                data = obj.data
                bpy.data.objects.remove(obj)
                if data is not None and data.users == 0:
                    (bpy.data.meshes if isinstance(data, bpy.types.Mesh) else bpy.data.cameras).remove(data)
            if scene.world is not None and TAG in scene.world:
                world = scene.world
                scene.world = None
                bpy.data.worlds.remove(world)
            bpy.data.scenes.remove(scene)
            if self._material is not None and self._material.users == 0:
                bpy.data.materials.remove(self._material)
            self._material = None
        self._tmp.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------------------------- adding
    def add(self, skeleton, motion, step: int = 1) -> int:
        """Add every ``step``-th frame of ``motion``; returns the number of poses added."""
        if step < 1:
            raise SummaryRenderError(f"expected a frame step of at least 1, found {step}")
        starts, ends, radii, _ = si.posed_segments(skeleton, motion, step)
        frame = self.accumulator.frame
        radii_px = radii * frame.size / frame.span
        if self._pending.starts and self._pending.starts[0].shape != starts.shape[1:]:
            self._flush()  # another number of bones: one atlas holds figures of one shape
        for view in self.accumulator.views:
            a, b = sg.view_points(starts, view, frame), sg.view_points(ends, view, frame)
            self._pending.starts.extend(a)
            self._pending.ends.extend(b)
            self._pending.views.extend([view] * len(a))
            self._pending.radii.extend([radii_px] * len(a))
        self.accumulator.frames += starts.shape[0]
        self._render_full_atlases()
        return int(starts.shape[0])

    def result(self) -> si.SummaryAccumulator:
        """Counts of everything added so far (renders what is still pending)."""
        self._flush()
        return self.accumulator

    # ------------------------------------------------------------------------------------ rendering
    @property
    def channels(self) -> int:
        """Silhouettes per cell: 3 with Workbench's flat figures (one per colour channel: Workbench blends
        transparent surfaces order-independently, so a channel is lit exactly where its figure is), else 1."""
        return 3 if self.engine == "workbench" and self.figure == "stadium" else 1

    def _layout(self):
        """(boxes (N, 4), cell of each figure (N,), placements of the cells): figures in cells of
        ``channels`` consecutive figures (consecutive poses of a view: similar boxes), cells packed."""
        p = self._pending
        boxes = sg.cell_boxes(np.array(p.starts), np.array(p.ends), np.array(p.radii))
        sizes = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], axis=1)
        cell = np.arange(len(boxes)) // self.channels
        cell_sizes = np.zeros((cell[-1] + 1, 2), np.int64)
        np.maximum.at(cell_sizes, cell, sizes)
        return boxes, cell, sg.pack_boxes(cell_sizes, self.atlas, self.atlas)

    def _render_full_atlases(self):
        if not self._pending.starts:
            return
        boxes, cell, placements = self._layout()
        last = placements[-1].atlas
        if last == 0:
            return
        self._render_atlases(boxes, cell, placements, range(last))
        keep = [i for i, c in enumerate(cell) if placements[c].atlas == last]
        p = self._pending
        for name in ("starts", "ends", "views", "radii"):
            setattr(p, name, [getattr(p, name)[i] for i in keep])

    def _flush(self):
        if not self._pending.starts:
            return
        boxes, cell, placements = self._layout()
        self._render_atlases(boxes, cell, placements, range(placements[-1].atlas + 1))
        self._pending = _Pending()

    def _render_atlases(self, boxes, cell, placements, atlases):
        p = self._pending
        views = np.array(p.views)
        figure_places = [placements[c] for c in cell]
        atlas_of = np.array([pl.atlas for pl in figure_places])
        channel = np.arange(len(cell)) % self.channels
        for atlas in atlases:
            members = np.flatnonzero(atlas_of == atlas)
            shift = np.array([[figure_places[i].col - boxes[i, 0], figure_places[i].row - boxes[i, 1], 0]
                              for i in members], float)
            starts = np.array([p.starts[i] for i in members]) + shift[:, None, :]
            ends = np.array([p.ends[i] for i in members]) + shift[:, None, :]
            used_w = max(figure_places[i].col + boxes[i, 2] - boxes[i, 0] for i in members)
            used_h = max(figure_places[i].row + boxes[i, 3] - boxes[i, 1] for i in members)
            width, height = _even(used_w), _even(used_h)
            masks = self.render_mask(starts, ends, np.array([p.radii[i] for i in members]), width, height,
                                     channel[members] if self.channels > 1 else None)
            for view in self.accumulator.views:
                for ch in range(self.channels):
                    mine = members[(views[members] == view) & (channel[members] == ch)]
                    mask = masks[..., ch] if masks.ndim == 3 else masks
                    sg.add_cells(self.accumulator.counts[view], mask, boxes[mine], [figure_places[i] for i in mine],
                                 atlas)
            self.stats.figures += len(members)

    def render_mask(self, starts_px, ends_px, radii_px, width: int, height: int, channels=None) -> np.ndarray:
        """One render of figures given in atlas pixels (column, row, depth): (height, width) bool, or with
        ``channels`` (a colour channel 0-2 per figure, Workbench flat figures only) (height, width, 3)."""
        n, bones = starts_px.shape[:2]
        if self.figure == "stadium":
            verts = sg.stadium_vertices(starts_px, ends_px, radii_px)
            polygons = np.arange(bones * verts.shape[2]).reshape(bones, -1)  # one convex outline per bone
        else:
            verts = sg.capsule_vertices(starts_px, ends_px, radii_px, self.template)
            polygons = sg.figure_triangles(1, bones, self.template)
        verts = verts.reshape(n, -1, 3)
        world = np.stack([verts[..., 0], -verts[..., 2], -verts[..., 1]], axis=-1)  # col X, depth -Y, row -Z
        scene = self._scene
        groups = [np.arange(n)] if channels is None else [np.flatnonzero(channels == ch) for ch in range(3)]
        objects = []
        try:
            for ch, members in enumerate(groups):
                if members.size == 0:
                    continue
                pts = world[members]
                if channels is not None:
                    pts = pts.copy()
                    pts[..., 1] = 0.0  # one depth: the blend weighs every surface alike
                faces = (polygons[None] + (np.arange(members.size) * verts.shape[1])[:, None, None])
                obj = _replace_mesh(scene, pts.reshape(-1, 3), faces.reshape(-1, polygons.shape[1]), self._material)
                obj.color = (float(ch == 0), float(ch == 1), float(ch == 2), 0.5) if channels is not None else (1, 1, 1, 1)
                objects.append(obj)
            shading = scene.display.shading
            shading.color_type = "OBJECT" if channels is not None else "SINGLE"
            cam = scene.camera
            cam.data.ortho_scale = float(width)  # sensor fit horizontal: the width spans ortho_scale units
            cam.location = (width / 2, -DEPTH, -height / 2)
            scene.render.resolution_x, scene.render.resolution_y = int(width), int(height)
            path = Path(self._tmp.name) / "atlas.exr"
            scene.render.filepath = str(path)
            t0 = time.perf_counter()
            with _quiet():
                bpy.ops.render.render(write_still=True, scene=scene.name)
            self.stats.render_seconds += time.perf_counter() - t0
            self.stats.renders += 1
            pixels = read_exr(path)
        finally:
            for obj in objects:
                mesh = obj.data
                bpy.data.objects.remove(obj)
                bpy.data.meshes.remove(mesh)
        if pixels.shape[:2] != (height, width):
            raise SummaryRenderError(f"expected a {width}x{height} render, found {pixels.shape[1]}x{pixels.shape[0]}")
        if channels is None:
            return pixels[..., 0] > 0.5
        # a channel is about 0.05 or more where its figure is (its share of the overlapping fragments, times
        # at least half coverage) and below 0.001 elsewhere (cross-channel rounding of the blend); values in
        # between would make the threshold a guess, so they are counted (RenderStats.ambiguous_pixels)
        self.stats.ambiguous_pixels += int(((pixels > 0.001) & (pixels < 0.04)).sum())
        return pixels > CHANNEL_THRESHOLD


def _even(n) -> int:
    return int(n + (n % 2))


def _emission_material():
    """Flat white for Eevee and Cycles (Workbench draws its single colour instead)."""
    mat = bpy.data.materials.new("Naturalness Summary")
    mat[TAG] = True
    mat.diffuse_color = (1.0, 1.0, 1.0, 1.0)
    if mat.node_tree is None:  # Blender < 5: node trees are opt-in
        mat.use_nodes = True
    tree = mat.node_tree
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    emission.inputs["Strength"].default_value = 1.0
    tree.links.new(emission.outputs["Emission"], out.inputs["Surface"])
    return mat


def _replace_mesh(scene, verts: np.ndarray, polygons: np.ndarray, material):
    """A new object in ``scene`` of ``verts`` (V, 3) and ``polygons`` (P, k) vertex indices, k per polygon."""
    mesh = bpy.data.meshes.new("Naturalness Summary figures")
    mesh[TAG] = True
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(verts, np.float32).ravel())
    mesh.loops.add(polygons.size)
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(polygons, np.int32).ravel())
    mesh.polygons.add(len(polygons))
    mesh.polygons.foreach_set("loop_start", np.arange(0, polygons.size, polygons.shape[1], dtype=np.int32))
    mesh.update()
    mesh.materials.append(material)
    obj = bpy.data.objects.new("Naturalness Summary figures", mesh)
    obj[TAG] = True
    scene.collection.objects.link(obj)
    return obj


_EXR_MAGIC = b"\x76\x2f\x31\x01"
_EXR_BYTES = {1: 2, 2: 4}  # pixel type (HALF, FLOAT) -> bytes
_EXR_DTYPE = {1: "<f2", 2: "<f4"}


def read_exr(path) -> np.ndarray:
    """(height, width, 3) RGB (the file's float type) of an uncompressed scanline OpenEXR file (as Blender writes with
    codec NONE): header attributes, one offset per line, then lines of (y, size, channels in name order)."""
    data = Path(path).read_bytes()
    if data[:4] != _EXR_MAGIC:
        raise SummaryRenderError(f"{path}: expected an OpenEXR file, found {data[:4]!r}")
    pos, attrs = 8, {}
    while data[pos] != 0:
        name_end = data.index(b"\0", pos)
        type_end = data.index(b"\0", name_end + 1)
        size = int.from_bytes(data[type_end + 1:type_end + 5], "little")
        attrs[data[pos:name_end].decode()] = data[type_end + 5:type_end + 5 + size]
        pos = type_end + 5 + size
    pos += 1
    if attrs.get("compression", b"\xff")[0] != 0 or "tiles" in attrs:
        raise SummaryRenderError(f"{path}: expected an uncompressed scanline OpenEXR, found another kind")
    channels, c = [], 0
    raw = attrs["channels"]
    while raw[c] != 0:
        end = raw.index(b"\0", c)
        channels.append((raw[c:end].decode(), int.from_bytes(raw[end + 1:end + 5], "little")))
        c = end + 17
    x0, y0, x1, y1 = np.frombuffer(attrs["dataWindow"], "<i4")
    width, height = int(x1 - x0 + 1), int(y1 - y0 + 1)
    fields = [("y", "<i4"), ("size", "<i4")] + [(name, _EXR_DTYPE[kind], (width,)) for name, kind in channels]
    lines = np.frombuffer(data, np.dtype(fields), count=height, offset=pos + 8 * height)
    if not np.array_equal(lines["y"], np.arange(y0, y1 + 1)):
        raise SummaryRenderError(f"{path}: expected scanlines in increasing order, found another order")
    return np.stack([lines[ch] for ch in ("R", "G", "B")], axis=-1)


class _quiet:
    """Blender prints a line per render on stdout (from C): send fd 1 to fd 2 meanwhile."""

    def __enter__(self):
        import sys

        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(2, 1)

    def __exit__(self, *exc):
        import sys

        sys.stdout.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)


# ------------------------------------------------------------------------------------- whole jobs
def render_summary(clips: Iterable, *, engine: str = "workbench", size: int = 256, step: int = 1,
                   views=tuple(si.VIEWS), atlas: int = DEFAULT_ATLAS,
                   log: Callable[[str], None] | None = None) -> tuple[si.SummaryAccumulator, RenderStats]:
    """Summary counts of ``clips`` ((skeleton, motion) pairs or objects with .skeleton/.motion), every
    ``step``-th frame, rendered by ``engine``."""
    frame = si.Frame(size=size)
    t0 = time.perf_counter()
    with SummaryRenderer(engine, frame, views, atlas=atlas) as renderer:
        for n, clip in enumerate(clips, 1):
            skeleton, motion = (clip.skeleton, clip.motion) if hasattr(clip, "motion") else clip
            renderer.add(skeleton, motion, step)
            if log and n % 25 == 0:
                log(f"summary: {n} clips, {renderer.accumulator.frames} poses")
        result = renderer.result()
        stats = renderer.stats
    stats.seconds = time.perf_counter() - t0
    if result.frames == 0:
        raise SummaryRenderError("expected at least one frame to summarise, found none")
    return result, stats


def corpus_clips(data_dir, *, subset: str | None = None, trials=None):
    """Clips of the corpus at ``data_dir``: all, the named ``trials``, or a behaviour ``subset``."""
    from ..stats import behaviours, corpus

    if subset and trials:
        raise SummaryRenderError("expected a behaviour subset or a list of trials, found both")
    if subset:
        trials = behaviours.select(subset, behaviours.read_descriptions(data_dir), corpus.trial_files(data_dir))
        if not trials:
            raise SummaryRenderError(f"expected trials of behaviour {subset!r} in {data_dir}, found none")
    return corpus.iter_clips(data_dir, trials)


def write_summary_images(result: si.SummaryAccumulator, out_dir, name: str) -> list[Path]:
    """``summary_<name>_<view>.png`` for each view (written atomically); returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for view in result.views:
        path = out / f"summary_{name}_{view}.png"
        write_png(path, result.image(view))
        paths.append(path)
    return paths
