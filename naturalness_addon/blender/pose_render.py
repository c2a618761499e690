"""Poses given as 42-D pose vectors rendered by Blender headless: the mean pose (thesis Fig. 4.8) and the
eigenposes (Fig. 4.10) as PNG contact sheets.

One armature of the reference skeleton (by default ``synth.demo_skeleton``, so no CMU file is needed)
with the capsule puppet of :mod:`.render` lives in a private scene. A batch of poses becomes one action,
one frame per pose, keyed in bulk; each frame is rendered by ``render.render_still`` from a camera that
frames every pose of the batch (so all tiles of a sheet share one scale) and read back as pixels. Right
limbs are tinted warm and left limbs cool, so the asymmetric eigenposes read at a glance.
"""
from __future__ import annotations

import contextlib
import math
import tempfile
from pathlib import Path

import bpy
import numpy as np
from bpy_extras import anim_utils
from mathutils import Vector

from .. import synth
from ..core import armature as arm
from ..core.asf import Skeleton, format_asf
from ..core.errors import NaturalnessError
from ..pose_vector import pose_vector_to_motion
from ..stats import figures
from ..stats.png import write_png
from . import render
from .import_asf_amc import load
from .stdout import stdout_to_stderr

TAG = "naturalness_pose_render"  # custom property on every data-block this module makes
#: camera yaw from the front (degrees, towards the figure's right) and elevation (degrees)
VIEWS = {"front": (0.0, 0.0), "three_quarter": (35.0, 12.0), "side": (90.0, 0.0)}
RIGHT_TINT, LEFT_TINT = (0.86, 0.50, 0.40, 1.0), (0.42, 0.56, 0.86, 1.0)
GAP = 4  # pixels between the tiles of a sheet
STAGE = "Naturalness Poses camera"  # setup_stage reuses objects by name: one of our own
LINEAR = 1  # Keyframe.interpolation enum value of 'LINEAR'


class PoseRenderError(NaturalnessError, ValueError):
    """Poses that cannot be rendered as asked (engine, size, view, no window to render from)."""


def side_colours(bone_names) -> dict:
    """Per-bone RGBA: right bones warm, left bones cool (CMU names: r..., l...), the rest neutral."""
    out = {}
    for name in bone_names:
        if name.startswith("r") and name != "root":
            out[name] = RIGHT_TINT
        elif name.startswith("l") and not name.startswith("lower"):
            out[name] = LEFT_TINT
    return out


def contact_sheet(tiles: np.ndarray, gap: int = GAP) -> np.ndarray:
    """(rows, columns, h, w, 3) uint8 tiles as one image: row r, column c at (gap + r (h + gap), gap + c (w + gap))."""
    t = np.asarray(tiles)
    if t.ndim != 5 or t.shape[-1] != 3 or t.dtype != np.uint8:
        raise PoseRenderError(f"expected uint8 tiles of shape (rows, columns, h, w, 3), found {t.dtype} {t.shape}")
    rows, columns = t.shape[:2]
    return figures.tile([t[r, c] for r in range(rows) for c in range(columns)], columns=columns, gap=gap)


def _window():
    window = bpy.context.window
    if window is None and bpy.context.window_manager is not None and bpy.context.window_manager.windows:
        window = bpy.context.window_manager.windows[0]
    if window is None:
        raise PoseRenderError("expected a Blender window (even headless) to switch to a private scene, found none")
    return window


class PoseRenderer:
    """Render 42-D pose vectors (Table 4.1 order, radians) on one puppet; a context manager (or call
    :meth:`close`): the private scene and everything in it are removed at the end, whatever happens."""

    def __init__(self, skeleton: Skeleton | None = None, *, engine: str = "workbench", size: int = 128,
                 samples: int = 8, workdir=None):
        if engine not in render.ENGINES:
            raise PoseRenderError(f"expected an engine among {', '.join(render.ENGINES)}, found {engine!r}")
        if not 16 <= int(size) <= 4096:
            raise PoseRenderError(f"expected a tile size of 16 to 4096 pixels, found {size}")
        self.skeleton = skeleton or synth.demo_skeleton()
        self.engine, self.size, self.samples = engine, int(size), int(samples)
        self.rest = arm.rest_pose(self.skeleton)
        self.renders = 0
        self._tmp = tempfile.TemporaryDirectory(prefix="naturalness-poses-", dir=workdir)
        self._window = _window()
        self._had_render_result = "Render Result" in bpy.data.images
        self._scene = self._armature = self._puppet = self._action = None
        self._made: list = []  # every data-block made here, removed in close()
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------ the stage
    @contextlib.contextmanager
    def _active(self):
        """The private scene as the window's (the render operator and depsgraph use the context's)."""
        previous = self._window.scene
        self._window.scene = self._scene
        try:
            yield
        finally:
            self._window.scene = previous

    def _build(self):
        asf = Path(self._tmp.name) / "reference.asf"
        text = format_asf(self.skeleton)
        asf.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
        self._scene = bpy.data.scenes.new("Naturalness Poses")
        self._scene[TAG] = True
        with self._active():
            result = load(bpy.context, asf_path=asf, amc_paths=(), name="Naturalness Poses",
                          update_scene_duration=False)
            self._armature = result.armature
            self._made += [self._armature, self._armature.data]
            self._puppet = render.build_puppet(self._armature, name="Naturalness Poses")
            render.colour_puppet(self._puppet, side_colours(b.name for b in self._armature.data.bones))
            self._camera = render.setup_stage(self._scene, [self._puppet], name=STAGE)
        sun = bpy.data.objects.get(STAGE + "_sun")
        self._made += [self._puppet, self._camera, self._camera.data, sun, sun.data]
        self._made.append(self._scene.world)  # a new scene has none: setup_stage made it
        self._scene.view_settings.view_transform = "Standard"  # the white world stays white...
        for node in self._scene.world.node_tree.nodes if self._scene.world.node_tree else ():
            if node.type == "BACKGROUND":
                node.inputs["Strength"].default_value = 1.0  # ...in Eevee and Cycles too (setup_stage: 0.8)
        sun.data.energy = 1.0  # the white sky lights the figure too: a weaker sun keeps its shading readable
        eevee = self._scene.eevee  # headless Eevee: shadows and ray tracing cost ~4x per tile (measured), unseen
        for attr in ("use_shadows", "use_raytracing"):
            if hasattr(eevee, attr):
                setattr(eevee, attr, False)
        for block in self._made:
            block[TAG] = True

    def close(self):
        scene, self._scene = self._scene, None
        blocks = list(self._made)
        if self._puppet is not None:
            blocks += [self._puppet.data] + list(self._puppet.data.materials)
        if self._action is not None:
            blocks.append(self._action)
        for block in [b for b in blocks if isinstance(b, bpy.types.Object)]:
            _remove(block)
        if scene is not None:
            bpy.data.scenes.remove(scene)
        for block in [b for b in blocks if b is not None and not isinstance(b, bpy.types.Object)]:
            _remove(block)
        if not self._had_render_result and "Render Result" in bpy.data.images:
            bpy.data.images.remove(bpy.data.images["Render Result"])
        self._made, self._puppet, self._action = [], None, None
        self._tmp.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------------------------- posing
    def _key_poses(self, vectors: np.ndarray) -> int:
        """One frame per pose (frames 1..n) in a fresh action on the armature; returns n."""
        from bpy.utils import escape_identifier

        motion = pose_vector_to_motion(self.skeleton, vectors)
        pose = arm.motion_to_pose(self.skeleton, motion, self.rest)
        obj = self._armature
        action = bpy.data.actions.new("Naturalness Poses")
        action[TAG] = True
        slot = action.slots.new(id_type="OBJECT", name=obj.name)
        bag = anim_utils.action_ensure_channelbag_for_slot(action, slot)
        n = motion.n_frames
        times = np.arange(1, n + 1, dtype=np.float64)
        for name, bone in self.rest.bones.items():
            path = f'pose.bones["{escape_identifier(name)}"]'
            if name in pose.eulers:
                for axis in arm.euler_mapping(bone).axes:
                    _add_curve(bag, path + ".rotation_euler", axis, name, times, pose.eulers[name][:, axis])
            elif name in pose.rotations:
                for i in range(4):
                    _add_curve(bag, path + ".rotation_quaternion", i, name, times, pose.rotations[name][:, i])
        adt = obj.animation_data_create()
        adt.action, adt.action_slot = action, slot
        old, self._action = self._action, action
        if old is not None:
            bpy.data.actions.remove(old)
        return n

    def _aim(self, frames, view: str, margin: float):
        """Point the camera along ``view`` and fit every pose of ``frames`` in the square image."""
        yaw, elevation = (math.radians(a) for a in VIEWS[view])
        # the figure faces -Y (Blender), its right is -X: a positive yaw swings the camera to its right
        direction = Vector((-math.sin(yaw) * math.cos(elevation), -math.cos(yaw) * math.cos(elevation),
                            math.sin(elevation)))
        rotation = (-direction).to_track_quat("-Z", "Y")
        right, up = rotation @ Vector((1, 0, 0)), rotation @ Vector((0, 1, 0))
        axes = np.array([right, up, direction], dtype=np.float64)
        scene, points = self._scene, []
        for f in frames:
            scene.frame_set(int(f))
            points.append(render.world_points(self._puppet, bpy.context.evaluated_depsgraph_get()) @ axes.T)
        p = np.concatenate(points)
        lo, hi = p.min(axis=0), p.max(axis=0)
        mid = (lo + hi) / 2
        centre = Vector((axes.T @ mid).tolist())
        cam = self._camera
        cam.data.type = "ORTHO"
        cam.data.ortho_scale = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.5) * margin)
        cam.location = centre + direction * 10.0
        cam.rotation_mode = "QUATERNION"
        cam.rotation_quaternion = rotation
        scene.camera = cam

    def render(self, vectors, *, view: str = "three_quarter", size: int | None = None,
               margin: float = 1.08) -> np.ndarray:
        """(n, size, size, 3) uint8 images (rows from the top) of the n pose vectors ((42,) or (n, 42)),
        all from one camera framing every pose."""
        if view not in VIEWS:
            raise PoseRenderError(f"expected a view among {', '.join(VIEWS)}, found {view!r}")
        size = self.size if size is None else int(size)
        if not 16 <= size <= 4096:
            raise PoseRenderError(f"expected a tile size of 16 to 4096 pixels, found {size}")
        with self._active():
            n = self._key_poses(np.asarray(vectors, dtype=np.float64))
            frames = range(1, n + 1)
            self._aim(frames, view, margin)
            out = np.empty((n, size, size, 3), np.uint8)
            path = Path(self._tmp.name) / "pose.png"
            for i, f in enumerate(frames):
                self._scene.frame_set(f)
                with stdout_to_stderr():
                    render.render_still(self._scene, path, engine=self.engine, resolution=(size, size),
                                        samples=self.samples)
                out[i] = read_rgb(path)
                self.renders += 1
        return out


def _remove(block):
    """Remove a data-block this module made, if nothing else uses it."""
    with contextlib.suppress(ReferenceError):  # already gone with its owner
        if isinstance(block, bpy.types.Object):
            bpy.data.objects.remove(block)
            return
        for kind, collection in _DATA:
            if isinstance(block, kind):
                if block.users == 0:
                    getattr(bpy.data, collection).remove(block)
                return


_DATA = ((bpy.types.Mesh, "meshes"), (bpy.types.Material, "materials"), (bpy.types.Armature, "armatures"),
         (bpy.types.Camera, "cameras"), (bpy.types.Light, "lights"), (bpy.types.World, "worlds"),
         (bpy.types.Action, "actions"))


def _add_curve(bag, data_path: str, index: int, group: str, times: np.ndarray, values: np.ndarray):
    curve = bag.fcurves.new(data_path, index=index, group_name=group)
    keys = curve.keyframe_points
    keys.add(times.shape[0])
    keys.foreach_set("co", np.column_stack([times, values]).astype(np.float32).ravel())
    keys.foreach_set("interpolation", np.full(times.shape[0], LINEAR, dtype=np.int8))
    curve.update()


def read_rgb(path) -> np.ndarray:
    """(height, width, 3) uint8 of an image file Blender can read, rows from the top."""
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = image.size
        px = np.empty(w * h * image.channels, np.float32)
        image.pixels.foreach_get(px)
        px = px.reshape(h, w, image.channels)[::-1, :, :3]
        return np.clip(np.round(px * 255.0), 0, 255).astype(np.uint8)
    finally:
        bpy.data.images.remove(image)


# ------------------------------------------------------------------------------------- whole jobs
def render_pca_poses(model, out_dir, *, engine: str = "workbench", size: int = 128, count: int = 6,
                     sigmas=(-2, -1, 0, 1, 2), skeleton: Skeleton | None = None, log=None) -> dict[str, Path]:
    """``eigenposes.png`` (Fig. 4.10: a row per component, a column per sigma, three-quarter view) and
    ``mean_pose.png`` (Fig. 4.8: the mean pose from the front and the side, twice the tile size) of a
    :class:`stats.pca.PCA` into ``out_dir``; returns {"eigenposes": path, "mean_pose": path}."""
    poses = model.eigenposes(count, sigmas)  # (count, len(sigmas), 42)
    rows, columns = poses.shape[:2]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with PoseRenderer(skeleton, engine=engine, size=size) as renderer:
        tiles = renderer.render(poses.reshape(-1, poses.shape[2])).reshape(rows, columns, size, size, 3)
        mean = np.stack([renderer.render(model.mean, view=v, size=2 * size)[0] for v in ("front", "side")])
        renders = renderer.renders
    paths = {"eigenposes": out / "eigenposes.png", "mean_pose": out / "mean_pose.png"}
    write_png(paths["eigenposes"], contact_sheet(tiles))
    write_png(paths["mean_pose"], contact_sheet(mean[None]))
    if log:
        log(f"rendered {renders} poses with {engine} at {size} px: {', '.join(p.name for p in paths.values())}")
    return paths
