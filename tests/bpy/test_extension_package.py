"""The extension zip: Blender's validator accepts it, and it installs, enables, registers,
unregisters and registers again in an isolated Blender user folder.

The zip is built by tools/build_extension.py --no-wheels (no downloads) with the builder and
validator of the bpy in this environment, so on .venv-42 Blender 4.2's rules apply. Installing
runs in a fresh bpy subprocess whose HOME and Blender user folders all point into tmp_path,
so nothing is written to the real home.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from types import ModuleType

import bpy
import pytest

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))


def _load_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("_urushi_build_extension", ROOT / "tools" / "build_extension.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


tool = _load_tool()
BLENDER_EXT = tool.blender_ext_path()


def _blender_ext(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(BLENDER_EXT), *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("extension")
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "build_extension.py"), "--no-wheels",
                           "--build-dir", str(tmp / "stage"), "--output-dir", str(tmp / "dist")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = (tmp / "dist").glob("*.zip")
    assert zip_path.name == f"{MANIFEST['id']}-{MANIFEST['version']}.zip"
    return zip_path


def test_validator_accepts_the_source_manifest() -> None:
    proc = _blender_ext("validate", str(ROOT))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_built_zip_is_valid_and_holds_only_the_extension(built_zip: Path) -> None:
    proc = _blender_ext("validate", str(built_zip))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with zipfile.ZipFile(built_zip) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode("utf-8"))
    assert {"__init__.py", "blender_manifest.toml", "registration.py", "core/util/errors.py"} <= set(names)
    tops = {n.split("/", 1)[0] for n in names}
    assert not tops & {"tests", "benchmarks", "tools", "requirements", "dist", "build", "out",
                       "wheels", "Makefile", "pyproject.toml"}, tops
    # An installed user has the licence and the documentation (README's index of docs/).
    assert "LICENSE" in names and "GNU GENERAL PUBLIC LICENSE" in zf_text(built_zip, "LICENSE")
    assert {"README.md", "docs/design.md", "docs/packaging.md"} <= set(names)
    assert not [n for n in names if "__pycache__" in n or n.startswith(".") or "/." in n]
    assert manifest["platforms"] == MANIFEST["platforms"] and "wheels" not in manifest


def zf_text(zip_path: Path, name: str) -> str:
    with zipfile.ZipFile(zip_path) as zf:
        return zf.read(name).decode("utf-8")


def test_build_validates_tags_against_blenders_list(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """blender_ext.py alone validates no tags; the build passes the list that ships with bpy."""
    bad = tmp_path / "blender_manifest.toml"
    text = (ROOT / "blender_manifest.toml").read_text(encoding="utf-8")
    bad.write_text(text.replace('tags = ["Material"', 'tags = ["Materials"', 1), encoding="utf-8")
    monkeypatch.setattr(tool, "MANIFEST", bad)
    with pytest.raises(SystemExit, match="Materials"):
        tool.main(["--no-wheels", "--build-dir", str(tmp_path / "stage"), "--output-dir", str(tmp_path / "dist")])
    assert not list((tmp_path / "dist").glob("*.zip"))


def test_size_budget_stops_the_build(built_zip: Path) -> None:
    tool.check_size(built_zip, tool.SIZE_BUDGET_MIB["source"])  # the source zip is within its budget
    with pytest.raises(SystemExit, match="over its budget"):
        tool.check_size(built_zip, 0.01)


def test_every_bundled_pin_meets_the_packages_own_floor() -> None:
    """No zip may carry a version below what pyproject.toml requires (and the tests run)."""
    from packaging.requirements import Requirement

    floors = {Requirement(r).name: Requirement(r).specifier
              for r in tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["project"]["dependencies"]}
    assert set(tool.PYTHONS) == set(MANIFEST["platforms"])
    for platform, pythons in tool.PYTHONS.items():
        for py in pythons:
            for dist in tool.BUNDLE:
                version = tool.pinned_version(dist, py)
                if dist in floors:
                    assert floors[dist].contains(version), (platform, py, dist, version)


def test_staged_manifest_with_wheels_passes_blenders_validator(tmp_path: Path) -> None:
    wheels = ["./wheels/scipy-1.17.1-cp311-cp311-win_amd64.whl", "./wheels/exifread-3.5.1-py3-none-any.whl"]
    (tmp_path / "blender_manifest.toml").write_text(tool.staged_manifest(["windows-x64"], wheels), encoding="utf-8")
    (tmp_path / "__init__.py").write_text("", encoding="utf-8")
    proc = _blender_ext("validate", str(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    staged = tomllib.loads((tmp_path / "blender_manifest.toml").read_text(encoding="utf-8"))
    assert staged["wheels"] == wheels and staged["platforms"] == ["windows-x64"]
    assert staged["permissions"] == MANIFEST["permissions"] and staged["build"] == MANIFEST["build"]


def _fake_wheel(folder: Path, filename: str, requires: list[str]) -> Path:
    name, version = filename.split("-")[:2]
    path = folder / filename
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(f"{name}-{version}.dist-info/METADATA", "Metadata-Version: 2.1\nName: " + name + "\n"
                    + "".join(f"Requires-Dist: {r}\n" for r in requires))
    return path


def test_dependency_closure_check_finds_what_is_missing_or_too_new(tmp_path: Path) -> None:
    target = tool.Target("linux-x64", "3.11")
    ok = [tool.Chosen(target, "a", "==1.0", _fake_wheel(tmp_path, "a-1.0-py3-none-any.whl", [
              "numpy>=1.24", "b>=2", "imageio<3,>=2", 'pytest; extra == "test"', 'c; sys_platform == "win32"'])),
          tool.Chosen(target, "b", "==2.1", _fake_wheel(tmp_path, "b-2.1-py3-none-any.whl", []))]
    tool.check_closure(ok)  # numpy from Blender, b bundled, imageio not needed, extras and markers skipped
    windows = tool.Target("windows-x64", "3.11")
    with pytest.raises(SystemExit, match=r"needs c; .*neither bundled"):  # the marker holds on Windows
        tool.check_closure([dataclasses.replace(c, target=windows) for c in ok])
    too_new = [tool.Chosen(target, "d", "==1.0", _fake_wheel(tmp_path, "d-1.0-py3-none-any.whl", ["numpy>=2"]))]
    with pytest.raises(SystemExit, match=r"needs numpy>=2; Blender's is 1\.26"):
        tool.check_closure(too_new)


# Runs in a fresh bpy process: install the zip into a LOCAL repository in tmp, then enable,
# disable, enable, disable, reporting the state after each step as one JSON line.
_INSTALL_SCRIPT = r"""
import json, os, sys
zip_path, tmp = sys.argv[1], sys.argv[2]
import bpy, addon_utils

out = {"paths": [bpy.utils.resource_path('USER'), bpy.utils.user_resource('CONFIG'),
                 bpy.utils.user_resource('SCRIPTS'), bpy.utils.user_resource('EXTENSIONS')]}
before = set(dir(bpy.types))
bpy.ops.preferences.extension_repo_add(name="urushi_test", type='LOCAL', use_custom_directory=True,
                                       custom_directory=os.path.join(tmp, "repo"))
repo = bpy.context.preferences.extensions.repos[-1]
out["repo"] = {"module": repo.module, "directory": repo.directory}
bpy.ops.extensions.package_install_files(filepath=zip_path, repo=repo.module, enable_on_install=True,
                                         overwrite=True)
module = "bl_ext." + repo.module + ".urushi"

def state():
    reg = sys.modules.get(module + ".registration")
    classes = reg._classes() if reg is not None else ()
    return {"enabled": module in {a.module for a in bpy.context.preferences.addons},
            "file": getattr(sys.modules.get(module), "__file__", None),
            "classes": [c.__name__ for c in classes],
            "registered": [c.__name__ for c in classes if c.is_registered],
            "new_types": sorted(set(dir(bpy.types)) - before),
            "scene_property": hasattr(bpy.types.Scene, "urushi"),
            "cli_handle": reg is not None and reg._cli_handle is not None}

def cli(argv):
    # The callback handed to bpy.utils.register_cli_command, run from the installed copy.
    sys.stdout.write("CLI-BEGIN\n"); sys.stdout.flush()
    status = sys.modules[module + ".registration"]._cli_command(argv)
    sys.stdout.write("CLI-END\n"); sys.stdout.flush()
    return status

out["installed"] = state()
out["cli_status"] = cli(["version", "--json"])
addon_utils.disable(module, default_set=True)
out["disabled"] = state()
addon_utils.enable(module, default_set=True)
out["reenabled"] = state()
addon_utils.disable(module, default_set=True)
out["leftover_types"] = sorted(set(dir(bpy.types)) ^ before)
print("RESULT " + json.dumps(out))
"""


def _isolated_env(tmp: Path) -> dict[str, str]:
    """HOME and every Blender user folder inside ``tmp``."""
    env = dict(os.environ)
    for var, sub in (("HOME", "home"), ("XDG_CONFIG_HOME", "home/.config"), ("BLENDER_USER_RESOURCES", "user"),
                     ("BLENDER_USER_CONFIG", "user/config"), ("BLENDER_USER_SCRIPTS", "user/scripts"),
                     ("BLENDER_USER_DATAFILES", "user/datafiles"), ("BLENDER_USER_EXTENSIONS", "user/extensions")):
        env[var] = str(tmp / sub)
        (tmp / sub).mkdir(parents=True, exist_ok=True)
    return env


def run_install(zip_path: Path, tmp: Path) -> tuple[dict, str]:
    """Install ``zip_path`` in a fresh isolated bpy; return the script's state and the CLI's stdout."""
    proc = subprocess.run([sys.executable, "-c", _INSTALL_SCRIPT, str(zip_path), str(tmp)],
                          capture_output=True, text=True, env=_isolated_env(tmp), timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    (result,) = [line[len("RESULT "):] for line in lines if line.startswith("RESULT ")]
    cli_out = "\n".join(lines[lines.index("CLI-BEGIN") + 1:lines.index("CLI-END")])
    return json.loads(result), cli_out


def test_zip_installs_enables_and_registers_again_without_leftovers(built_zip: Path, tmp_path: Path) -> None:
    state, cli_out = run_install(built_zip, tmp_path)

    for path in state["paths"] + [state["repo"]["directory"]]:
        assert Path(path).resolve().is_relative_to(tmp_path.resolve()), path
    installed_dir = Path(state["repo"]["directory"]) / MANIFEST["id"]
    assert (installed_dir / "blender_manifest.toml").is_file()
    assert not (installed_dir / "tests").exists()

    for step in ("installed", "reenabled"):
        s = state[step]
        assert s["enabled"], step
        assert Path(s["file"]).resolve() == (installed_dir / "__init__.py").resolve(), step
        assert s["classes"] and s["registered"] == s["classes"], step
        assert [t for t in s["new_types"] if t.startswith("URUSHI_")], (step, s["new_types"])
        assert s["scene_property"] and s["cli_handle"], step
    assert state["installed"]["new_types"] == state["reenabled"]["new_types"]

    off = state["disabled"]
    assert not off["enabled"] and off["registered"] == [] and off["new_types"] == []
    assert not off["scene_property"] and not off["cli_handle"]
    assert state["leftover_types"] == []

    assert state["cli_status"] == 0
    version = json.loads(cli_out)
    assert version["urushi"] == MANIFEST["version"] and version["blender"] == bpy.app.version_string


def test_a_second_extension_with_another_scipy_decides_by_version() -> None:
    """Blender installs one copy of each distribution for all extensions: the newest wins
    (its own wheel_manager, the code that runs at install time). docs/packaging.md says what
    that means for Urushi: an older scipy elsewhere is shadowed by ours; a newer one replaces
    ours, and `urushi doctor` shows the version actually loaded."""
    from _bpy_internal.extensions import wheel_manager

    py = f"cp{sys.version_info.major}{sys.version_info.minor}"
    ours = tool.pinned_version("scipy", f"{sys.version_info.major}.{sys.version_info.minor}")
    major, minor, _ = (int(x) for x in ours.split("."))
    name = lambda v: f"scipy-{v}-{py}-{py}-manylinux_2_28_x86_64.whl"  # noqa: E731
    urushi = ("urushi", [f"/ext/urushi/wheels/{name(ours)}", "/ext/urushi/wheels/exifread-3.5.1-py3-none-any.whl"])
    older = ("other", [f"/ext/other/wheels/{name(f'{major}.{minor - 1}.0')}"])
    newer = ("other", [f"/ext/other/wheels/{name(f'{major}.{minor + 1}.0')}"])
    assert wheel_manager.wheel_list_deduplicate_as_skip_set([urushi, older]) == {older[1][0]}
    assert wheel_manager.wheel_list_deduplicate_as_skip_set([urushi, newer]) == {urushi[1][0]}
