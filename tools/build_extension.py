"""Build the installable Blender extension zip(s): `bash tools/dev.sh build [--platform P ...] [--output-dir DIR]`.

1. Wheels of scikit-learn, hmmlearn, scipy, joblib and threadpoolctl (the versions pinned in
   requirements-dev.txt; not NumPy, which Blender ships) for CPython 3.11 (Blender 4.4-5.0) and 3.13
   (Blender 5.1+) are fetched with ``pip download`` into ``wheels/`` (git-ignored, reused: a build with
   ``wheels/`` already filled needs no network).
2. The extension is staged in a fresh folder under ``build/``: the root ``__init__.py``, ``blender_manifest.toml``
   with its ``platforms`` and ``wheels`` filled in for this build, ``naturalness_addon/``, ``models/``
   (a placeholder README.md if it is empty) and the wheels.
3. Blender's own packager (``bl_pkg/cli/blender_ext.py build``, found beside the ``bpy`` module) writes
   the zip into ``dist/``; with several platforms, one zip per platform (``--split-platforms``), each
   carrying only its own wheels (about 95 MB apiece, mostly SciPy).

By default every platform is built and the repository's manifest gets the full ``wheels`` list; with
``--platform`` only those are (the repository's manifest is left alone).
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MANIFEST = "blender_manifest.toml"
PACKAGES = ("scikit-learn", "hmmlearn", "scipy", "joblib", "threadpoolctl")
PYTHONS = ("3.11", "3.13")
#: Blender platform -> pip platform tags to ask for (pip also takes older compatible ones, e.g. universal2).
PLATFORMS = {
    "linux-x64": ("manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"),
    "windows-x64": ("win_amd64",),
    "macos-arm64": ("macosx_14_0_arm64",),  # pip expands a macOS tag to every older version and universal2
    "macos-x64": ("macosx_14_0_x86_64",),
}
WHEEL = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)(-\d[^-]*)?-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>[^-]+)\.whl$")


class BuildError(Exception):
    pass


def pins(requirements: Path = REPO / "requirements-dev.txt") -> dict[str, str]:
    """{package: version} for PACKAGES from the requirements file the tests run against."""
    found = {}
    for line in requirements.read_text().splitlines():
        name, sep, version = line.split("#")[0].strip().partition("==")
        if sep and _norm(name) in {_norm(p) for p in PACKAGES}:
            found[_norm(name)] = version.strip()
    missing = [p for p in PACKAGES if _norm(p) not in found]
    if missing:
        raise BuildError(f"expected pins (name==version) for {', '.join(missing)} in {requirements}, found none")
    return found


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


def wheel_fits(filename: str, package: str, version: str, platform: str, python: str) -> bool:
    m = WHEEL.match(filename)
    if not m or _norm(m["name"]) != _norm(package) or m["version"] != version:
        return False
    cp = "cp" + python.replace(".", "")
    pys = m["py"].split(".")
    if not (cp in pys or "py3" in pys or any(p.startswith("cp3") and m["abi"] == "abi3" and int(p[3:]) <= int(cp[3:])
                                             for p in pys)):
        return False
    return any(platform_fits(tag, platform) for tag in m["plat"].split("."))


def platform_fits(tag: str, platform: str) -> bool:
    """Whether a wheel's platform tag runs on a Blender platform (by architecture, any OS version)."""
    if tag == "any":
        return True
    if platform == "linux-x64":
        return "linux" in tag and tag.endswith("x86_64")
    if platform == "windows-x64":
        return tag == "win_amd64"
    if platform == "macos-arm64":
        return tag.startswith("macosx_") and tag.endswith(("_arm64", "_universal2"))
    if platform == "macos-x64":
        return tag.startswith("macosx_") and tag.endswith(("_x86_64", "_universal2", "_intel"))
    return False


def find_wheel(folder: Path, package: str, version: str, platform: str, python: str) -> Path | None:
    fits = sorted(p for p in folder.glob("*.whl") if wheel_fits(p.name, package, version, platform, python))
    return fits[-1] if fits else None


def fetch_wheels(folder: Path, platforms, *, offline: bool = False) -> list[Path]:
    """Every wheel the extension needs for ``platforms`` x PYTHONS, downloading only what is missing."""
    folder.mkdir(exist_ok=True)
    versions = pins()
    chosen: list[Path] = []
    for platform in platforms:
        for python in PYTHONS:
            need = [p for p in PACKAGES if find_wheel(folder, p, versions[_norm(p)], platform, python) is None]
            if need and offline:
                raise BuildError(f"expected wheels of {', '.join(need)} for {platform} / Python {python} in {folder} "
                                 "(--offline), found none")
            if need:
                cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check", "--no-deps",
                       "--only-binary=:all:", "--implementation", "cp", "--python-version", python,
                       "--dest", str(folder)]
                for tag in PLATFORMS[platform]:
                    cmd += ["--platform", tag]
                cmd += [f"{p}=={versions[_norm(p)]}" for p in need]
                print(f"fetching {', '.join(need)} for {platform} / Python {python}", flush=True)
                done = subprocess.run(cmd, capture_output=True, text=True)
                if done.returncode:
                    raise BuildError(f"pip download failed for {platform} / Python {python}:\n{done.stderr.strip()}")
            for p in PACKAGES:
                wheel = find_wheel(folder, p, versions[_norm(p)], platform, python)
                if wheel is None:
                    raise BuildError(f"expected a {p} wheel for {platform} / Python {python} after downloading, found none")
                if wheel not in chosen:
                    chosen.append(wheel)
    return sorted(chosen)


def current_platform() -> str:
    """The Blender platform name of this machine (what a locally installed zip must be built for)."""
    import platform as _platform

    machine = _platform.machine().lower()
    arm = machine in ("arm64", "aarch64")
    if sys.platform.startswith("linux") and not arm:
        return "linux-x64"
    if sys.platform == "win32" and not arm:
        return "windows-x64"
    if sys.platform == "darwin":
        return "macos-arm64" if arm else "macos-x64"
    raise BuildError(f"expected a machine among {', '.join(PLATFORMS)}, found {sys.platform} on {machine}")


def manifest_with(text: str, platforms, wheels) -> str:
    """The manifest text with its ``platforms`` and ``wheels`` lists replaced (everything else as written)."""
    def toml_list(key, items):
        body = "".join(f'  "{item}",\n' for item in items)
        return f"{key} = [\n{body}]\n"

    for key, items in (("platforms", platforms), ("wheels", [f"./wheels/{w.name}" for w in wheels])):
        pattern = re.compile(rf"^{key} = \[.*?^\]\n|^{key} = \[[^\n]*\]\n", re.S | re.M)
        if not pattern.search(text):
            raise BuildError(f"expected a '{key} = [...]' list in {MANIFEST}, found none")
        text = pattern.sub(lambda _: toml_list(key, items), text, count=1)
    tomllib.loads(text)  # still valid TOML
    return text


def blender_ext() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("expected the bpy module (pip install bpy) to find Blender's extension builder, found none")
    base = Path(list(spec.submodule_search_locations)[0])
    found = sorted(base.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise BuildError(f"expected bl_pkg/cli/blender_ext.py under {base}, found none")
    return found[-1]


def stage(folder: Path, manifest_text: str, wheels) -> None:
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    (folder / MANIFEST).write_text(manifest_text)
    shutil.copy2(REPO / "__init__.py", folder / "__init__.py")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")
    shutil.copytree(REPO / "naturalness_addon", folder / "naturalness_addon", ignore=ignore)
    models = REPO / "models"
    if models.is_dir():
        shutil.copytree(models, folder / "models", ignore=ignore)
    else:
        (folder / "models").mkdir()
    if not any((folder / "models").iterdir()):
        (folder / "models" / "README.md").write_text("Trained model files shipped with the add-on go here.\n")
    (folder / "wheels").mkdir()
    for wheel in wheels:
        try:
            (folder / "wheels" / wheel.name).hardlink_to(wheel)
        except OSError:
            shutil.copy2(wheel, folder / "wheels" / wheel.name)


def build(platforms=None, *, output_dir: Path = REPO / "dist", wheels_dir: Path = REPO / "wheels",
          offline: bool = False) -> list[Path]:
    """Build the zip(s); returns their paths."""
    every = platforms is None
    platforms = list(PLATFORMS) if every else list(platforms)
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown:
        raise BuildError(f"expected platforms among {', '.join(PLATFORMS)}, found {', '.join(unknown)}")
    wheels = fetch_wheels(wheels_dir, platforms, offline=offline)
    manifest_text = manifest_with((REPO / MANIFEST).read_text(), platforms, wheels)
    if every and manifest_text != (REPO / MANIFEST).read_text():
        (REPO / MANIFEST).write_text(manifest_text)  # the repository's manifest lists what a full build ships
    output_dir = Path(output_dir)
    (REPO / "build").mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="extension-", dir=REPO / "build") as tmp:  # one per build: runs can overlap
        staging = Path(tmp) / "naturalness"
        stage(staging, manifest_text, wheels)
        return _package(staging, manifest_text, platforms, output_dir)


def _package(staging: Path, manifest_text: str, platforms, output_dir: Path) -> list[Path]:
    output_dir.mkdir(parents=True, exist_ok=True)
    version = tomllib.loads(manifest_text)["version"]
    ident = tomllib.loads(manifest_text)["id"]
    cmd = [sys.executable, str(blender_ext()), "build", "--source-dir", str(staging), "--output-dir", str(output_dir)]
    if len(platforms) > 1:
        cmd.append("--split-platforms")
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        raise BuildError(f"blender_ext.py build failed:\n{done.stdout.strip()}\n{done.stderr.strip()}")
    if len(platforms) > 1:
        zips = [output_dir / f"{ident}-{version}-{p.replace('-', '_')}.zip" for p in platforms]
    else:
        zips = [output_dir / f"{ident}-{version}.zip"]
    missing = [z for z in zips if not z.is_file()]
    if missing:
        raise BuildError(f"expected {', '.join(map(str, missing))} from blender_ext.py, found none:\n{done.stdout}")
    return zips


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--platform", action="append", choices=list(PLATFORMS) + ["current"],
                        help="build only for this platform (repeatable; 'current': this machine's); "
                             "default: all, one zip each")
    parser.add_argument("--output-dir", type=Path, default=REPO / "dist")
    parser.add_argument("--wheels-dir", type=Path, default=REPO / "wheels")
    parser.add_argument("--offline", action="store_true", help="use wheels/ as it is, never download")
    args = parser.parse_args(argv)
    try:
        platforms = None if args.platform is None else [current_platform() if p == "current" else p
                                                        for p in args.platform]
        zips = build(platforms, output_dir=args.output_dir, wheels_dir=args.wheels_dir, offline=args.offline)
    except BuildError as exc:
        print(f"build failed: {exc}", file=sys.stderr)
        return 1
    for z in zips:
        print(f"{z}  {z.stat().st_size / 2**20:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
