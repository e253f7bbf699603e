"""Build Urushi's Blender extension zips with Blender's own builder (``make extension``).

    python tools/build_extension.py                      # one zip per platform, wheels bundled, into dist/
    python tools/build_extension.py --platform linux-x64 # only that platform's zip
    python tools/build_extension.py --no-wheels          # one zip, no wheels, no downloads (tests)

Steps (docs/packaging.md explains the choices):

1. Pick the wheels: scipy, rawpy, exifread, colour-science, typing-extensions, matplotlib and
   matplotlib's runtime requirements, for every platform in the manifest and every Python its
   Blender releases use (3.11: Blender 4.2-5.0, 3.13: 5.1+, 3.14: Blender built on it, such as
   Debian's 5.2). Versions are the ones the test
   environments run (requirements/pins.txt, then requirements/extension.txt for what the venvs
   get only as dependencies, for that Python); a pure-Python wheel must have one version for
   every Blender. numpy is never bundled: Blender ships it, and a second copy would shadow
   Blender's for every add-on.
2. Fetch each wheel once with ``pip download --only-binary=:all: --platform ... --python-version
   ... --implementation cp --no-deps`` into ``${URUSHI_CACHE:-~/.cache/urushi}/ext-wheels``;
   an index there maps each request to its file, so a second run downloads nothing.
3. Check the dependency closure offline: every ``Requires-Dist`` of every bundled wheel, for the
   platform and Python it serves, must be bundled, shipped by Blender or listed in NOT_NEEDED.
4. Stage the extension (the manifest's ``paths_exclude_pattern`` applied by Blender's own
   matcher) in build/extension/ with wheels/ and a manifest listing them, then run
   ``blender_ext.py build --split-platforms`` and ``blender_ext.py validate`` on each zip.

Steps 1-3 are tools/extension_wheels.py; this script stages, builds and validates (step 4).
The builder and validator are the ones inside the running interpreter's ``bpy`` package, so
``.venv-42/bin/python`` builds and validates with Blender 4.2's rules.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from types import ModuleType

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/ is a folder of scripts, not a package
# Steps 1-3 live in extension_wheels; the tests reach them through this module too.
from extension_wheels import (BUNDLE, PYTHONS, Chosen, Target, WheelCache, cache_dir,  # noqa: E402, F401
                              check_closure, check_one_version, choose_wheels, pinned_version,
                              pins_out_of_date, read_pins)

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "blender_manifest.toml"

#: Largest zip allowed per platform, MiB (docs/packaging.md, "Size"); measured sizes plus ~10 %
#: for Urushi's own growth. Nearly all of it is wheels: scipy ~30 MiB and matplotlib + pillow
#: ~18 MiB per Python. The source zip (no wheels) is code, docs and the licence only.
SIZE_BUDGET_MIB = {"linux-x64": 204.0, "macos-arm64": 107.0, "windows-x64": 127.0, "source": 4.0}


def blender_ext_path() -> Path:
    """blender_ext.py inside this interpreter's bpy package (bpy/<version>/scripts/addons_core/...)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or spec.origin is None:
        raise SystemExit("build_extension: error: no bpy module in this Python; run it with .venv/bin/python "
                         "(`make extension` does)")
    found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SystemExit(f"build_extension: error: blender_ext.py not found under {Path(spec.origin).parent}")
    return found[-1]


def blender_tags_path(blender_ext: Path) -> Path:
    """The extension platform's tag list that ships with this bpy (``_bpy_internal/extensions/tags.py``).

    Blender's ``blender --command extension`` passes it to the validator; ``blender_ext.py``
    called directly validates no tags unless given ``--valid-tags``, so we always pass it.
    """
    scripts = blender_ext.parents[3]  # .../scripts/addons_core/bl_pkg/cli/blender_ext.py
    tags = scripts / "modules" / "_bpy_internal" / "extensions" / "tags.py"
    if not tags.is_file():
        raise SystemExit(f"build_extension: error: Blender's tag list {tags} is missing")
    return tags


def check_size(zip_path: Path, budget_mib: float) -> None:
    """Stop the build when a zip is over its size budget (docs/packaging.md, "Size")."""
    size = zip_path.stat().st_size / 2**20
    if size > budget_mib:
        raise SystemExit(f"build_extension: error: {zip_path.name} is {size:.1f} MiB, over its budget of "
                         f"{budget_mib:g} MiB (docs/packaging.md): drop a bundled distribution or raise the "
                         "budget there with a reason")


def check_zip(zip_path: Path, blender_ext: Path, tags: list[str], budget_mib: float) -> None:
    """Blender's validator (with its tag list) and the size budget on one built zip; print it."""
    if not zip_path.exists():
        raise SystemExit(f"build_extension: error: Blender's builder did not write {zip_path}")
    run_blender_ext(blender_ext, "validate", *tags, str(zip_path))
    check_size(zip_path, budget_mib)
    with zipfile.ZipFile(zip_path) as zf:
        bundled = sorted(Path(n).name for n in zf.namelist() if n.startswith("wheels/"))
    shown = zip_path.relative_to(ROOT) if ROOT in zip_path.parents else zip_path
    print(f"build_extension: {shown}  {zip_path.stat().st_size / 2**20:.1f} MiB  valid  ({len(bundled)} wheels"
          + (": " + ", ".join(bundled) if bundled else "") + ")")


def load_blender_ext(path: Path) -> ModuleType:
    """Blender's builder as a module, for its gitignore-style PathPatternMatch."""
    sys.dont_write_bytecode = True  # leave no __pycache__ inside the bpy package
    spec = importlib.util.spec_from_file_location("_urushi_blender_ext", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def stage_source(stage: Path, blender_ext: ModuleType) -> int:
    """Copy the files the manifest's paths_exclude_pattern keeps into ``stage``; return their count."""
    patterns = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))["build"]["paths_exclude_pattern"]
    # wheels/ is always the staged one: never copy a stray top-level wheels/ from the source.
    matcher = blender_ext.PathPatternMatch([*patterns, "/wheels/"])
    if stage.exists():
        shutil.rmtree(stage)
    count = 0
    for dirpath, dirnames, filenames in os.walk(ROOT):
        rel_dir = Path(dirpath).relative_to(ROOT).as_posix()
        prefix = "" if rel_dir == "." else rel_dir + "/"
        dirnames[:] = sorted(d for d in dirnames if not matcher.test_path(prefix + d + "/"))
        for name in sorted(filenames):
            rel = prefix + name
            if matcher.test_path(rel):
                continue
            (stage / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, stage / rel)
            count += 1
    return count


def staged_manifest(platforms: list[str], wheels: list[str]) -> str:
    """The committed manifest with ``platforms`` narrowed and ``wheels = [...]`` added."""
    text = MANIFEST.read_text(encoding="utf-8")
    text, n = re.subn(r"(?m)^platforms\s*=\s*\[.*\]$", "platforms = " + json.dumps(platforms), text)
    if n != 1:
        raise SystemExit("build_extension: error: blender_manifest.toml needs one top-level `platforms = [...]` line")
    if wheels:
        lines = "wheels = [\n" + "".join(f'  "{w}",\n' for w in wheels) + "]\n\n"
        first_table = re.search(r"(?m)^\[", text)
        assert first_table is not None
        text = text[:first_table.start()] + lines + text[first_table.start():]
    parsed = tomllib.loads(text)
    assert parsed["platforms"] == platforms and parsed.get("wheels", []) == wheels
    return text


def run_blender_ext(blender_ext: Path, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(blender_ext), *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"build_extension: error: blender_ext.py {' '.join(args)} failed:\n"
                         f"{proc.stdout}{proc.stderr}")
    return proc.stdout


def main(argv: list[str] | None = None) -> int:
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--platform", action="append", choices=manifest["platforms"],
                        help="build only this platform's zip (repeatable; default: every manifest platform)")
    parser.add_argument("--no-wheels", action="store_true",
                        help="one zip without wheels, for every platform; downloads nothing (tests)")
    parser.add_argument("--offline", action="store_true", help="fail instead of downloading a missing wheel")
    parser.add_argument("--output-dir", type=Path, default=ROOT / "dist", help="where the zips go (default dist/)")
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build" / "extension",
                        help="staging folder, replaced on every run (default build/extension/)")
    args = parser.parse_args(argv)
    platforms = args.platform or list(manifest["platforms"])
    blender_ext = blender_ext_path()

    wheels: list[str] = []
    if not args.no_wheels:
        cache = WheelCache(cache_dir(), offline=args.offline)
        targets = [Target(p, py) for p in platforms for py in PYTHONS[p]]
        chosen = choose_wheels(targets, cache)
        check_one_version(chosen)
        check_closure(chosen)
        files = sorted({c.file for c in chosen}, key=lambda f: f.name)
        wheels = [f"./wheels/{f.name}" for f in files]
        print(f"build_extension: {len(files)} wheels for {len(targets)} platform/Python targets "
              f"({cache.downloads} downloaded, the rest from {cache.folder})")
        for warning in [f"pin differs from the environment: {line}" for line in pins_out_of_date()]:
            print(f"build_extension: warning: {warning}")

    stage = args.build_dir.resolve()
    count = stage_source(stage, load_blender_ext(blender_ext))
    (stage / "blender_manifest.toml").write_text(staged_manifest(platforms, wheels), encoding="utf-8")
    if wheels:
        (stage / "wheels").mkdir()
        for f in files:
            shutil.copy2(f, stage / "wheels" / f.name)
    print(f"build_extension: staged {count} files in {stage}")

    out = args.output_dir.resolve()
    out.mkdir(parents=True, exist_ok=True)
    version = manifest["version"]
    expected = ([out / f"{manifest['id']}-{version}.zip"] if args.no_wheels else
                [out / f"{manifest['id']}-{version}-{p.replace('-', '_')}.zip" for p in platforms])
    for zip_path in expected:
        zip_path.unlink(missing_ok=True)
    build_args = ["build", "--source-dir", str(stage), "--output-dir", str(out)]
    tags = ["--valid-tags", str(blender_tags_path(blender_ext))]
    try:
        run_blender_ext(blender_ext, *build_args, *tags, *([] if args.no_wheels else ["--split-platforms"]))
        for zip_path, platform in zip(expected, ["source"] if args.no_wheels else platforms):
            check_zip(zip_path, blender_ext, tags, SIZE_BUDGET_MIB[platform])
    except BaseException:  # an invalid or oversized zip is never left in dist/
        for zip_path in expected:
            zip_path.unlink(missing_ok=True)
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
