"""Summary images (thesis §4.5) rendered by Blender's engines, headless: Workbench, Eevee or Cycles.

Every pose, without global translation and yaw, becomes a figure of one flat stadium per bone (a capsule's
exact orthographic silhouette; ``summary_geometry``, pure FK on NumPy, no armature evaluated per frame).
Two ways to turn renders into per-pixel counts of the poses covering each pixel:

- "layers" (Eevee, its default; many poses per render): every cell of the render *is* the summary frame,
  and the poses of one view are stacked in it, one per object. Eevee draws blended materials object by
  object, back to front, each after a depth prepass of its own when transparency overlap is off, so a
  transparent + emission 1 material adds exactly 1 per object and pixel however the figure's own bones
  overlap (each bone at its own depth: only the front one passes the depth test). An object holds one
  figure in each cell; a 4096-pixel render holds up to 49 cells of 512 (less the figures' overhang) times
  1024 layers, about 50,000 figures (a 4096-pixel Eevee render costs about 6 s here before any figure;
  beyond that the time goes with the figures' pixels). The cells read back are integer counts (half
  floats are exact to 2048; a non-integer would be counted in ``RenderStats.ambiguous_pixels``, 0 in every
  run so far).
- "atlas" (Workbench and Cycles): figures go into cells of an atlas, shifted by whole pixels, one
  orthographic render with flat shading draws hundreds of binary silhouettes at once. Workbench draws three
  figures per cell, 50% transparent in pure red, green and blue; its order-independent transparency makes
  a channel non-zero exactly where its own figure is. Cycles draws one opaque white emission figure per
  cell. Every cell channel is added back at its pose's place.

Renders are saved as uncompressed half-float OpenEXR (linear, no colour management; reading one back is a
header and a reshape). The summary is counts / poses, log intensity through the colour map
(``stats.summary_images``), as for the NumPy rasteriser, the reference these are tested against.

Workbench samples pixel centres (as the reference does). Eevee and Cycles take one sample per pixel; Eevee's
agrees with the centre (its counts equal Workbench's but for a rare boundary pixel), Cycles' may sit off it.
Against the NumPy capsules, the 16-edge outlines differ in boundary pixels: below 1% of the count mass.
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
#: "atlas": one binary silhouette per cell and colour channel, cells added back (every engine);
#: "layers": many poses stacked on one summary frame, counted by additive blending (Eevee only)
METHODS = ("atlas", "layers")
DEFAULT_CANVAS = 4096  # render width and height for "layers" (cells of the summary frame side by side)
DEFAULT_LAYERS = 1024  # poses stacked per cell and render for "layers" (half floats count exactly to 2048)
LAYER_SPACING = 1.0  # depth between layers (objects), pixel units
OUTLINE_ARC = 8  # edges per half circle of a bone's outline (summary_geometry.stadium_vertices)
BONE_SPACING = 0.01  # depth between a figure's bones within a layer (30 bones: 0.3 < LAYER_SPACING)


class SummaryRenderError(NaturalnessError, ValueError):
    """A summary render that cannot be made as asked (engine, sizes, no frames)."""


@dataclass
class RenderStats:
    renders: int = 0
    figures: int = 0
    render_seconds: float = 0.0  # inside bpy.ops.render.render (drawing and saving the atlas)
    seconds: float = 0.0  # everything: FK, geometry, rendering, reading back and adding cells
    mesh_seconds: float = 0.0  # making the meshes of the figures ("layers")
    ambiguous_pixels: int = 0  # channel values neither clearly lit nor clearly dark (0 in every run so far)


@dataclass
class _Stack:
    """Figures waiting for a "layers" render: chunks of (view, starts, ends (F, B, 3) pixels, radii (B,))."""

    chunks: list = field(default_factory=list)
    figures: int = 0
    overhang: float = 0.0  # pixels by which the farthest waiting figure leaves the summary frame
    bones: int | None = None


def default_method(engine: str) -> str:
    """"layers" for Eevee (the fast one: it blends each object once per pixel), "atlas" for the others."""
    return "layers" if engine == "eevee" else "atlas"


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
                 atlas: int | None = None, figure: str = "stadium", workdir=None, method: str | None = None,
                 layers: int = DEFAULT_LAYERS):
        if engine not in ENGINES:
            raise SummaryRenderError(f"expected an engine among {', '.join(ENGINES)}, found {engine!r}")
        method = method or default_method(engine)
        if method not in METHODS:
            raise SummaryRenderError(f"expected a method among {', '.join(METHODS)}, found {method!r}")
        if method == "layers" and (engine != "eevee" or figure != "stadium"):
            raise SummaryRenderError(f"expected engine 'eevee' and figure 'stadium' for method 'layers' (only Eevee "
                                     f"blends each object once per pixel), found {engine!r} and {figure!r}")
        if not 1 <= layers <= 2048:
            raise SummaryRenderError(f"expected 1 to 2048 layers per render, found {layers}")
        self.method, self.layers = method, int(layers)
        atlas = atlas or (DEFAULT_CANVAS if method == "layers" else DEFAULT_ATLAS)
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
        self._stack = _Stack()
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
        self._material = _additive_material() if self.method == "layers" else _emission_material()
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
        if self.method == "layers":
            self._stack_add(starts, ends, radii_px)
            return int(starts.shape[0])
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
        if self.method == "layers":
            self._stack_flush(everything=True)
            return self.accumulator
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
            pixels = self._render_exr(scene, width, height, "atlas.exr")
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


    # ------------------------------------------------------------------------- "layers" (Eevee)
    # Every cell of the render is the summary frame itself; the poses of one view are stacked in a cell, one
    # per object ("layer"), each object holding one figure per cell. Eevee draws blended materials object by
    # object from back to front, each after a depth prepass of its own when transparency overlap is off, so
    # an object's colour is added once per pixel however its bones overlap (each bone at its own depth, only
    # the front one passes the test). Transparent + emission 1 adds exactly 1: a cell reads back as the count
    # of its poses covering each pixel, an integer (non-integers are counted as ambiguous_pixels).
    def _stack_add(self, starts, ends, radii_px):
        stack = self._stack
        if stack.bones is not None and stack.bones != starts.shape[1]:
            self._stack_flush(everything=True)  # another number of bones: one array per view and batch
        stack.bones = starts.shape[1]
        frame = self.accumulator.frame
        r = float(np.max(radii_px)) * 1.1 + 2
        for view in self.accumulator.views:
            a, b = sg.view_points(starts, view, frame), sg.view_points(ends, view, frame)
            lo = min(a[..., :2].min(), b[..., :2].min()) - r
            hi = max(a[..., :2].max(), b[..., :2].max()) + r
            stack.overhang = max(stack.overhang, -lo, hi - frame.size)
            stack.chunks.append((view, a.astype(np.float32), b.astype(np.float32), radii_px))
            stack.figures += len(a)
        self.accumulator.frames += starts.shape[0]
        while self._stack.figures >= self._layer_grid()[0] * self.layers:
            self._stack_flush(everything=False)

    def _layer_grid(self):
        """(cells per render, cells per row, cell size, margin) for the waiting figures' overhang."""
        size = self.accumulator.frame.size
        margin = int(np.ceil(max(self._stack.overhang, 0.0)))
        per_row = self.atlas // (size + 2 * margin)
        if per_row <= 1:
            return 1, 1, size, 0  # one cell: whatever leaves the frame leaves the render too
        return per_row * per_row, per_row, size + 2 * margin, margin

    def _stack_flush(self, everything: bool):
        stack = self._stack
        if not stack.chunks:
            return
        n_cells, per_row, cell, margin = self._layer_grid()
        views = list(self.accumulator.views)
        by_view = {v: [(a, b, r) for view, a, b, r in stack.chunks if view == v] for v in views}
        arrays = {v: (np.concatenate([a for a, _, _ in c]), np.concatenate([b for _, b, _ in c]),
                      np.concatenate([np.broadcast_to(r, a.shape[:2]) for a, _, r in c]))
                  for v, c in by_view.items() if c}
        cells = [(v, i, min(i + self.layers, len(arrays[v][0])))  # (view, first, end) figures per cell
                 for v in arrays for i in range(0, len(arrays[v][0]), self.layers)]
        full = [c for c in cells if c[2] - c[1] == self.layers]
        batch = cells if everything else (full[:n_cells] or cells[:n_cells])
        done = set((v, i) for v, i, _ in batch)
        while batch:
            self._render_layers(batch[:n_cells], arrays, per_row, cell, margin)
            batch = batch[n_cells:]
        rest = [(v, i, e) for v, i, e in cells if (v, i) not in done]
        self._stack = _Stack(bones=stack.bones)
        for v, i, e in rest:
            a, b, r = arrays[v]
            self._stack.chunks.append((v, a[i:e], b[i:e], r[i:e]))
            self._stack.figures += e - i
        if rest:
            self._stack.overhang = stack.overhang

    def _render_layers(self, cells, arrays, per_row, cell, margin):
        """One Eevee render of ``cells`` ((view, first, end) figure ranges of ``arrays``), added to the counts."""
        size = self.accumulator.frame.size
        rows = -(-len(cells) // per_row)
        width, height = (min(len(cells), per_row) * cell, rows * cell)
        depth = (np.arange(next(iter(arrays.values()))[0].shape[1]) * -BONE_SPACING)[:, None]  # (B, 1)
        n_layers = max(e - i for _, i, e in cells)
        scene = self._scene
        objects = []
        t_mesh = time.perf_counter()
        try:
            # every figure of the render, layer-major: (layer, cell) pairs, each figure's outlines in place
            pairs = [(layer, k) for layer in range(n_layers) for k, (_, first, end) in enumerate(cells)
                     if first + layer < end]
            index = {v: [] for v in arrays}
            for layer, k in pairs:
                view, first, _ = cells[k]
                index[view].append(first + layer)
            verts = np.empty((len(pairs),) + (arrays[cells[0][0]][0].shape[1], 2 * OUTLINE_ARC + 2, 3), np.float32)
            slot = {v: np.array([i for i, (_, k) in enumerate(pairs) if cells[k][0] == v], int) for v in arrays}
            for view, members in index.items():
                if members:
                    a, b, r = arrays[view]
                    verts[slot[view]] = sg.stadium_vertices(a[members], b[members], r[members], arc=OUTLINE_ARC)
            k_of = np.array([k for _, k in pairs])
            x0 = (k_of % per_row) * cell + margin
            y0 = (k_of // per_row) * cell + margin
            world = np.empty_like(verts)
            world[..., 0] = verts[..., 0] + x0[:, None, None]
            world[..., 1] = depth
            world[..., 2] = -(verts[..., 1] + y0[:, None, None])
            layer_of = np.array([layer for layer, _ in pairs])
            bounds = np.searchsorted(layer_of, np.arange(n_layers + 1))
            per_polygon = verts.shape[2]
            for layer in range(n_layers):
                pts = world[bounds[layer]:bounds[layer + 1]].reshape(-1, 3)
                faces = np.arange(len(pts)).reshape(-1, per_polygon)
                obj = _replace_mesh(scene, pts, faces, self._material)
                obj.location = (0.0, -layer * LAYER_SPACING, 0.0)  # later layers nearer: drawn later
                objects.append(obj)
            self.stats.mesh_seconds += time.perf_counter() - t_mesh
            cam = scene.camera
            cam.data.ortho_scale = float(width)
            near = n_layers * LAYER_SPACING + 10.0
            cam.location = (width / 2, -near, -height / 2)
            cam.data.clip_start, cam.data.clip_end = 1.0, near + 10.0
            pixels = self._render_exr(scene, width, height, "layers.exr")[..., 0].astype(np.float32)
        finally:
            for obj in objects:
                mesh = obj.data
                bpy.data.objects.remove(obj)
                bpy.data.meshes.remove(mesh)
        if pixels.shape != (height, width):
            raise SummaryRenderError(f"expected a {width}x{height} render, found {pixels.shape[1]}x{pixels.shape[0]}")
        counts = np.rint(pixels)
        self.stats.ambiguous_pixels += int((np.abs(pixels - counts) > 0.05).sum())
        for k, (view, first, end) in enumerate(cells):
            r0, c0 = (k // per_row) * cell + margin, (k % per_row) * cell + margin
            self.accumulator.counts[view] += counts[r0:r0 + size, c0:c0 + size].astype(np.int64)
            self.stats.figures += end - first

    def _render_exr(self, scene, width: int, height: int, name: str) -> np.ndarray:
        """Render the scene at width x height into a temporary EXR and read it back."""
        scene.render.resolution_x, scene.render.resolution_y = int(width), int(height)
        path = Path(self._tmp.name) / name
        scene.render.filepath = str(path)
        t0 = time.perf_counter()
        with _quiet():
            bpy.ops.render.render(write_still=True, scene=scene.name)
        self.stats.render_seconds += time.perf_counter() - t0
        self.stats.renders += 1
        return read_exr(path)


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


def _additive_material():
    """Transparent + emission 1, blended, no transparency overlap: Eevee adds 1 per object and pixel."""
    mat = _emission_material()
    tree = mat.node_tree
    out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
    emission = next(n for n in tree.nodes if n.type == "EMISSION")
    transparent = tree.nodes.new("ShaderNodeBsdfTransparent")
    add = tree.nodes.new("ShaderNodeAddShader")
    tree.links.new(emission.outputs["Emission"], add.inputs[0])
    tree.links.new(transparent.outputs["BSDF"], add.inputs[1])
    tree.links.new(add.outputs["Shader"], out.inputs["Surface"])
    mat.surface_render_method = "BLENDED"
    mat.use_transparency_overlap = False  # a depth prepass per object: its front surface only
    return mat


def _replace_mesh(scene, verts: np.ndarray, polygons: np.ndarray, material):
    """A new object in ``scene`` of ``verts`` (V, 3) and ``polygons`` (P, k) vertex indices, k per polygon."""
    mesh = bpy.data.meshes.new("Naturalness Summary figures")
    mesh[TAG] = True
    mesh.vertices.add(len(verts))
    # the generic attributes take a buffer at once (vertices' "co" and loops' "vertex_index" go item by item)
    mesh.attributes["position"].data.foreach_set("vector", np.ascontiguousarray(verts, np.float32).ravel())
    mesh.loops.add(polygons.size)
    mesh.attributes[".corner_vert"].data.foreach_set("value", np.ascontiguousarray(polygons, np.int32).ravel())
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
                   views=tuple(si.VIEWS), atlas: int | None = None, method: str | None = None,
                   layers: int = DEFAULT_LAYERS,
                   log: Callable[[str], None] | None = None) -> tuple[si.SummaryAccumulator, RenderStats]:
    """Summary counts of ``clips`` ((skeleton, motion) pairs or objects with .skeleton/.motion), every
    ``step``-th frame, rendered by ``engine`` (``method``: "atlas" or "layers", default
    :func:`default_method`; ``atlas``: the render size, default 2048 for atlases, 4096 for layers)."""
    frame = si.Frame(size=size)
    t0 = time.perf_counter()
    with SummaryRenderer(engine, frame, views, atlas=atlas, method=method, layers=layers) as renderer:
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
