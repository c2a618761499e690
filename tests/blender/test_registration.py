"""Registering the add-on adds its operators, panels and menu entries; unregistering removes every one."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import bpy

import naturalness_addon
from naturalness_addon.blender import operators_io, registration

OURS = ("NATURALNESS_OT_import_asf_amc", "NATURALNESS_OT_export_amc", "NATURALNESS_PT_main", "NATURALNESS_PT_files")
MENUS = (("TOPBAR_MT_file_import", operators_io.menu_import), ("TOPBAR_MT_file_export", operators_io.menu_export))


def _menu_count(menu_name, draw) -> int:
    return getattr(getattr(bpy.types, menu_name).draw, "_draw_funcs", []).count(draw)


def _type_names() -> set:
    return {n for n in dir(bpy.types) if "naturalness" in n.lower()}


def test_register_unregister_register_leaves_nothing_behind(blank):
    assert set(OURS) <= _type_names()
    assert all(_menu_count(*m) == 1 for m in MENUS)

    naturalness_addon.unregister()
    assert _type_names() == set() and registration._done == []
    assert all(_menu_count(*m) == 0 for m in MENUS)
    assert "import_asf_amc" not in dir(bpy.ops.naturalness)

    naturalness_addon.register()
    naturalness_addon.register()  # a second register (a reload) must not double anything
    assert set(OURS) <= _type_names()
    assert all(_menu_count(*m) == 1 for m in MENUS)
    assert bpy.ops.naturalness.import_asf_amc.poll()


def test_a_failed_register_undoes_itself(blank, monkeypatch):
    naturalness_addon.unregister()

    class Broken(bpy.types.Operator):
        bl_idname = "naturalness.broken"
        bl_label = "Broken"
        bl_options = {"BOGUS_OPTION"}  # refused by register_class

    monkeypatch.setattr(operators_io, "CLASSES", operators_io.CLASSES + (Broken,))
    try:
        naturalness_addon.register()
    except (TypeError, ValueError, RuntimeError):
        pass
    else:
        raise AssertionError("expected register_class to refuse the broken operator")
    assert _type_names() == set() and all(_menu_count(*m) == 0 for m in MENUS)
    monkeypatch.undo()
    naturalness_addon.register()


def test_enabling_imports_nothing_heavy():
    code = ("import sys, bpy, naturalness_addon; naturalness_addon.register(); "
            "print('LOADED:', ' '.join(m for m in ('sklearn', 'scipy', 'hmmlearn', 'naturalness_addon.core.amc', "
            "'naturalness_addon.blender.import_asf_amc') if m in sys.modules))")
    repo = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    (line,) = [x for x in out.stdout.splitlines() if x.startswith("LOADED:")]
    assert line.split() == ["LOADED:"], line
