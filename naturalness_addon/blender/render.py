"""Skin an armature with a capsule figure and render stills headless (Workbench, Eevee or Cycles).

Armatures never appear in final renders, so a single mesh with one capsule per bone (one vertex group
each, an Armature modifier, one material slot per bone so it can be coloured) stands in for the body.
"""
from __future__ import annotations

import math
from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

from .. import puppet

ENGINES = {"workbench": "BLENDER_WORKBENCH", "eevee": "BLENDER_EEVEE", "cycles": "CYCLES"}
PUPPET_TAG = "naturalness_puppet"  # custom property marking objects this module made
NEUTRAL = (0.62, 0.64, 0.68, 1.0)


def _stature(armature_obj) -> float:
    heads = [armature_obj.data.bones[b].head_local for b in armature_obj.data.bones.keys()]
    tails = [armature_obj.data.bones[b].tail_local for b in armature_obj.data.bones.keys()]
    zs = [v.z for v in heads + tails]
    return max(max(zs) - min(zs), 0.5)


def build_puppet(armature_obj, *, segments: int = 12, rings: int = 3, name: str | None = None):
    """A mesh object skinned to ``armature_obj``: one capsule per bone (skipping zero-length bones)."""
    stature = _stature(armature_obj)
    verts_all, faces_all, owners = [], [], []
    offset = 0
    bones = [b for b in armature_obj.data.bones if b.length > 1e-6]
    for b in bones:
        r = puppet.figure_radius(b.name, stature)
        v, f = puppet.capsule(b.length, r, r * 0.85, segments=segments, rings=rings)
        m = np.array(b.matrix_local, dtype=np.float64)
        v = v @ m[:3, :3].T + m[:3, 3]
        verts_all.append(v)
        faces_all.extend(tuple(i + offset for i in face) for face in f)
        owners.append((b.name, offset, len(v), len(f)))
        offset += len(v)
    mesh = bpy.data.meshes.new((name or armature_obj.name) + "_body")
    mesh.from_pydata(np.concatenate(verts_all).tolist(), [], faces_all)
    mesh.update()
    obj = bpy.data.objects.new(mesh.name, mesh)
    obj[PUPPET_TAG] = armature_obj.name
    for coll in armature_obj.users_collection:
        coll.objects.link(obj)
    obj.parent = armature_obj
    mod = obj.modifiers.new("Armature", "ARMATURE")
    mod.object = armature_obj
    material_index = np.empty(len(faces_all), dtype=np.int32)
    face_at = 0
    for slot, (bone, start, count, n_faces) in enumerate(owners):
        group = obj.vertex_groups.new(name=bone)
        group.add(list(range(start, start + count)), 1.0, "REPLACE")
        mat = bpy.data.materials.new(f"{obj.name}.{bone}")
        mat[PUPPET_TAG] = bone
        mat.diffuse_color = NEUTRAL
        if mat.node_tree is None:  # Blender < 5: node trees are opt-in (5.0 deprecates use_nodes)
            mat.use_nodes = True
        _set_principled_colour(mat, NEUTRAL)
        mesh.materials.append(mat)
        material_index[face_at:face_at + n_faces] = slot
        face_at += n_faces
    mesh.polygons.foreach_set("material_index", material_index)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(faces_all), dtype=bool))
    return obj


def _set_principled_colour(mat, rgba):
    mat.diffuse_color = rgba  # Workbench (material colour mode) and the viewport
    tree = mat.node_tree
    if tree is None:
        return
    for node in tree.nodes:
        if node.type == "BSDF_PRINCIPLED":
            node.inputs["Base Color"].default_value = rgba
            node.inputs["Roughness"].default_value = 0.6


def colour_puppet(puppet_obj, colours: dict):
    """Per-bone RGBA colours; bones not named go back to neutral."""
    for mat in puppet_obj.data.materials:
        bone = mat.get(PUPPET_TAG)
        _set_principled_colour(mat, tuple(colours.get(bone, NEUTRAL)))


def remove_puppets(armature_obj=None):
    for obj in list(bpy.data.objects):
        if PUPPET_TAG in obj and (armature_obj is None or obj[PUPPET_TAG] == armature_obj.name):
            mesh = obj.data
            mats = list(mesh.materials)
            bpy.data.objects.remove(obj)
            if mesh.users == 0:
                bpy.data.meshes.remove(mesh)
            for m in mats:
                if m is not None and m.users == 0:
                    bpy.data.materials.remove(m)


def world_points(obj, depsgraph) -> np.ndarray:
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        m = np.array(ev.matrix_world)
        return co @ m[:3, :3].T + m[:3, 3]
    finally:
        ev.to_mesh_clear()


def setup_stage(scene, targets, *, view: str = "front", margin: float = 1.15, lens: float = 60.0,
                frames=None, name: str = "Naturalness"):
    """Camera (orthographic-like long lens), sun and floor-less white world framing ``targets`` over
    ``frames`` (default: the current frame). ``view`` is "front" (looking along +Y of Blender, i.e. at the
    figure's face when it walks towards -Y) or "side". Returns the camera object."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    current = scene.frame_current
    points = []
    for f in (frames if frames is not None else [current]):
        scene.frame_set(int(f))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for t in targets:
            points.append(world_points(t, depsgraph))
    scene.frame_set(current)
    pts = np.concatenate(points)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = Vector(((lo + hi) / 2).tolist())
    extent = float(max(hi[2] - lo[2], (hi[0] - lo[0]) if view == "front" else (hi[1] - lo[1]), 0.5)) * margin
    cam_data = bpy.data.cameras.get(name) or bpy.data.cameras.new(name)
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = extent
    cam = bpy.data.objects.get(name) or bpy.data.objects.new(name, cam_data)
    if cam.name not in scene.collection.objects:
        scene.collection.objects.link(cam)
    distance = 10.0
    direction = Vector((0, -1, 0)) if view == "front" else Vector((1, 0, 0))
    cam.location = centre + direction * distance
    cam.rotation_euler = (direction * -1).to_track_quat("-Z", "Y").to_euler()
    cam_data.clip_end = 100.0
    scene.camera = cam
    sun_name = name + "_sun"
    sun_data = bpy.data.lights.get(sun_name) or bpy.data.lights.new(sun_name, "SUN")
    sun_data.energy = 3.0
    sun = bpy.data.objects.get(sun_name) or bpy.data.objects.new(sun_name, sun_data)
    if sun.name not in scene.collection.objects:
        scene.collection.objects.link(sun)
    sun.rotation_euler = (math.radians(50), math.radians(10), math.radians(-30))
    if scene.world is None:
        scene.world = bpy.data.worlds.new(name)
    world = scene.world
    world.color = (1.0, 1.0, 1.0)  # Workbench
    if world.node_tree is None:
        world.use_nodes = True
    background = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
    if background is not None:  # Eevee and Cycles: a white, softly lighting sky
        background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        background.inputs["Strength"].default_value = 0.8
    return cam


def render_still(scene, filepath, *, engine: str = "workbench", resolution=(640, 640), samples: int = 16):
    """Render the current frame to ``filepath`` (PNG) with ``engine`` in {workbench, eevee, cycles}."""
    if engine not in ENGINES:
        raise ValueError(f"expected an engine among {sorted(ENGINES)}, found {engine!r}")
    scene.render.engine = ENGINES[engine]
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.compression = 90
    scene.render.film_transparent = False
    if engine == "workbench":
        shading = scene.display.shading
        shading.light = "STUDIO"
        shading.color_type = "MATERIAL"
        shading.show_shadows = False
        shading.show_cavity = False
    elif engine == "cycles":
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
    else:
        scene.eevee.taa_render_samples = samples
    path = Path(filepath)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return path
