"""Build the extension zip, install it into a throw-away Blender user folder, import a real clip with the
installed operator, disable it. bpy can be imported once per process and reads its user folder at import,
so Blender runs in a subprocess of this Python."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from tests.conftest import CMU

REPO = Path(__file__).resolve().parents[2]
MODULE = "bl_ext.user_default.naturalness"

INSTALL_AND_USE = r'''
import json, os, sys
import bpy

zip_path, asf, amc = sys.argv[1:4]
out = {}
out["install"] = sorted(bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True))
out["enabled"] = MODULE in bpy.context.preferences.addons
op = bpy.types.NATURALNESS_OT_import_asf_amc
out["operator_module"] = op.__module__
site = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local", "lib",
                    "python%d.%d" % sys.version_info[:2], "site-packages")
out["wheels_installed"] = sorted(n for n in ("sklearn", "scipy", "hmmlearn", "joblib", "threadpoolctl")
                                 if os.path.isdir(os.path.join(site, n)) or os.path.isfile(os.path.join(site, n + ".py")))
out["import"] = sorted(bpy.ops.naturalness.import_asf_amc(
    filepath=asf, directory=os.path.dirname(asf),
    files=[{"name": os.path.basename(asf)}, {"name": os.path.basename(amc)}]))
arm = [o for o in bpy.data.objects if o.type == "ARMATURE"]
out["armatures"] = len(arm)
out["bones"] = len(arm[0].data.bones) if arm else 0
out["actions"] = sorted(a.name for a in bpy.data.actions)
out["menu_entries"] = sum(f.__module__.startswith(MODULE) for f in
                          getattr(bpy.types.TOPBAR_MT_file_import.draw, "_draw_funcs", []))
bpy.ops.preferences.addon_disable(module=MODULE)
out["enabled_after_disable"] = MODULE in bpy.context.preferences.addons
out["types_after_disable"] = sorted(n for n in dir(bpy.types) if n.startswith("NATURALNESS_"))
out["menu_entries_after_disable"] = sum(f.__module__.startswith(MODULE) for f in
                                        getattr(bpy.types.TOPBAR_MT_file_import.draw, "_draw_funcs", []))
print("RESULT:" + json.dumps(out))
'''.replace("MODULE", repr(MODULE))


def test_build_install_enable_import_disable(tmp_path):
    dist = tmp_path / "dist"
    build = subprocess.run([sys.executable, str(REPO / "tools" / "build_extension.py"), "--platform", "current",
                            "--output-dir", str(dist)], cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert build.returncode == 0, build.stderr
    (zip_path,) = dist.glob("naturalness-*.zip")

    script = tmp_path / "install_and_use.py"
    script.write_text(INSTALL_AND_USE)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    env.pop("PYTHONPATH", None)
    asf, amc = CMU / "subjects" / "02" / "02.asf", CMU / "subjects" / "02" / "02_01.amc.xz"
    run = subprocess.run([sys.executable, str(script), str(zip_path), str(asf), str(amc)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)  # cwd: not the repo
    lines = [x for x in run.stdout.splitlines() if x.startswith("RESULT:")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT:"):])
    assert out["install"] == ["FINISHED"] and out["enabled"]
    assert out["operator_module"].startswith(MODULE + ".naturalness_addon.")  # the installed copy, not the repo
    assert out["wheels_installed"] == ["hmmlearn", "joblib", "scipy", "sklearn", "threadpoolctl"]
    assert out["import"] == ["FINISHED"]
    assert (out["armatures"], out["bones"], out["actions"]) == (1, 31, ["02_01"])
    assert out["menu_entries"] == 1
    assert not out["enabled_after_disable"]
    assert out["types_after_disable"] == [] and out["menu_entries_after_disable"] == 0
    assert (tmp_path / "user" / "extensions" / "user_default" / "naturalness" / "blender_manifest.toml").is_file()
