"""Fixtures for the bpy tests: a blank Blender with the add-on registered, and counts of its data."""
from __future__ import annotations

import bpy  # noqa: F401  (the bpy module: Blender headless)
import pytest

import naturalness_addon
from naturalness_addon.blender import registration


@pytest.fixture
def blank():
    """A factory-fresh empty scene with the add-on registered; reset again afterwards."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not registration._done:
        naturalness_addon.register()
    yield bpy.context
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.fixture
def state():
    """``state()``: a snapshot of everything an import could leave behind, to compare before and after."""
    return data_state


def data_state() -> dict:
    """Everything an import could leave behind, by name."""
    return {kind: sorted(getattr(bpy.data, kind).keys())
            for kind in ("objects", "armatures", "actions", "meshes", "collections", "materials")} | {
        "fps": (bpy.context.scene.render.fps, bpy.context.scene.render.fps_base),
        "range": (bpy.context.scene.frame_start, bpy.context.scene.frame_end),
        "active": getattr(bpy.context.view_layer.objects.active, "name", None),
    }
