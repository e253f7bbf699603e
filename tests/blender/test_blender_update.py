"""Installing a new release over an older one, as a user does (issue 22).

In its own isolated user folder, Debian's Blender (Python 3.14) installs an older Urushi (a
source zip of this tree with version 0.0.1), the user sets a preference and saves a .blend with
a sample library, then Blender installs the new linux-x64 *release* zip over it — the zip of
``make extension``, with the cp314 wheels — and nothing the user had is lost: the preference,
the library in the .blend, and the extension now runs on the bundled wheels alone (rawpy and
colour-science are not Debian packages, and this user folder never got them from pip).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from .conftest import ROOT, RealBlender, _ok, parse_json_stdout

OLD_VERSION = "0.0.1"
PKG = "bl_ext.user_default.urushi"

SET_UP = f"""
import bpy, json, sys
prefs = bpy.context.preferences.addons["{PKG}"].preferences
prefs.memory_limit_gib = 3.5
bpy.ops.wm.save_userpref()
bpy.ops.urushi.library_load_presets()
names = [s.name for s in bpy.context.scene.urushi.library]
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
print("SETUP" + json.dumps(names))
"""

CHECK = f"""
import bpy, json, sys, importlib
mod = importlib.import_module("{PKG}")
out = {{"version": mod.__version__,
        "memory_limit_gib": bpy.context.preferences.addons["{PKG}"].preferences.memory_limit_gib,
        "samples": [s.name for s in bpy.context.scene.urushi.library]}}
for name in ("rawpy", "colour", "scipy", "matplotlib"):
    m = importlib.import_module(name)
    out[name] = m.__file__
print("CHECK" + json.dumps(out))
"""


def _tagged(stdout: str, tag: str):
    (line,) = [ln for ln in stdout.splitlines() if ln.startswith(tag)]
    return json.loads(line[len(tag):])


def _old_zip(tmp_path: Path, blender: RealBlender) -> Path:
    """This tree as an older release: staged by build_extension, version lowered, built by Blender."""
    stage, dist = tmp_path / "old-stage", tmp_path / "old-dist"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "build_extension.py"), "--no-wheels",
                           "--build-dir", str(stage), "--output-dir", str(tmp_path / "unused")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    manifest = stage / "blender_manifest.toml"
    manifest.write_text(re.sub(r'(?m)^version = "[^"]+"', f'version = "{OLD_VERSION}"', manifest.read_text()))
    (stage / "core" / "version.py").write_text(f'__version__ = "{OLD_VERSION}"\n')
    dist.mkdir()
    _ok(blender.blender("--command", "extension", "build", "--source-dir", stage, "--output-dir", dist),
        "blender --command extension build (old)")
    (zip_path,) = dist.glob("*.zip")
    return zip_path


def _release_zip(tmp_path: Path) -> Path:
    """The linux-x64 zip of `make extension` (wheels cached in ~/.cache/urushi after the first run)."""
    out = tmp_path / "release"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "build_extension.py"), "--platform", "linux-x64",
                           "--build-dir", str(tmp_path / "release-stage"), "--output-dir", str(out)],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = out.glob("*linux_x64.zip")
    return zip_path


def test_new_release_installs_over_the_old_one_and_keeps_the_users_things(tree: Path, install: dict,
                                                                          tmp_path: Path) -> None:
    session: RealBlender = install["blender"]
    home = tmp_path / "home"
    home.mkdir()
    blender = RealBlender(tree=tree, home=home, version=session.version, binds=session.binds)
    old = _old_zip(tmp_path, blender)
    new = _release_zip(tmp_path)
    saved = tmp_path / "library.blend"

    _ok(blender.blender("--command", "extension", "install-file", "-r", "user_default", "-e", old), "install old")
    setup = _ok(blender.blender("-b", "--python-exit-code", "1", "--python-expr", SET_UP, "--", saved), "set up")
    names = _tagged(setup.stdout, "SETUP")
    assert names and saved.exists()

    upgrade = _ok(blender.blender("--command", "extension", "install-file", "-r", "user_default", "-e", new),
                  "install the release over the old one")
    assert "Python version" not in upgrade.stdout + upgrade.stderr  # cp314 wheels are accepted
    check = _ok(blender.blender("-b", saved, "--python-exit-code", "1", "--python-expr", CHECK), "check")
    found = _tagged(check.stdout, "CHECK")
    expected_version = tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]
    assert found["version"] == expected_version != OLD_VERSION
    assert found["memory_limit_gib"] == pytest.approx(3.5)
    assert found["samples"] == names
    # rawpy and colour-science come only from the release zip's wheels (not Debian, not pip here).
    for name in ("rawpy", "colour"):
        assert "/extensions/.local/lib/python3.14/site-packages/" in found[name], found[name]
    doctor = parse_json_stdout(_ok(blender.cli("doctor", "--json"), "doctor after the update").stdout)
    assert doctor["ok"] is True, doctor
