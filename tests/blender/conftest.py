"""Fixtures of the real-Blender suite (``make test-blender``, docs/testing.md).

The Blender is Debian's package (sid: Blender 5.2 LTS on Debian's Python 3.14) in a chroot that
``tools/blender_tree.sh`` provisions once into ``~/.cache/urushi/blender-sid`` and
``tools/blender_run.sh`` enters. Once per session that Blender

1. builds the extension from this checkout (``blender --command extension build``), validates
   the source and the zip, and installs the zip into a fresh, isolated user folder
   (``HOME`` in pytest's temporary folder, so the real home is never touched);
2. gets the dependencies Debian does not package (rawpy, colour-science, exifread) the way a
   user of Debian's Blender does: ``pip install --target <user scripts>/modules --no-deps``
   from wheels cached in ``${URUSHI_CACHE:-~/.cache/urushi}/debian-wheels`` (numpy, scipy and
   OpenImageIO come from Debian). The release zips carry cp311/cp313 wheels only, which
   Blender refuses on Python 3.14, so the suite installs the zip without wheels.

If the tree cannot be provisioned every test fails with the provisioner's message: a
skipped suite would read as a passed one.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Sequence

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
MANIFEST_ID = "urushi"
#: Distributions Debian does not package for the extension, pinned like the numpy-2 environment.
PIP_DEPS = ("rawpy", "exifread", "colour-science")
#: Lines in Blender's output that mean something went wrong in Python.
BAD_LOG = re.compile(r"Traceback \(most recent call last\)|^Error:|^\S*Error: |Exception ignored", re.M)


def load_build_tool() -> ModuleType:
    """tools/build_extension.py as a module (for its pins reader)."""
    spec = importlib.util.spec_from_file_location("_urushi_build_extension", TOOLS / "build_extension.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def bad_log_lines(text: str) -> list[str]:
    """Lines of a Blender log that report a Python exception or an error."""
    return [line for line in text.splitlines() if BAD_LOG.search(line)]


@dataclasses.dataclass
class RealBlender:
    """Debian's Blender in the chroot, with an isolated user folder ``home``."""

    tree: Path
    home: Path
    version: str  # e.g. "5.2.2"
    binds: tuple[Path, ...] = ()

    @property
    def series(self) -> str:
        return ".".join(self.version.split(".")[:2])

    @property
    def user_dir(self) -> Path:
        return self.home / ".config" / "blender" / self.series

    def run(self, cmd: Sequence[str], *, env: Sequence[str] = (), binds: Sequence[Path] = (),
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
        """Run ``cmd`` inside the tree with HOME = the isolated user folder (cwd: the repository)."""
        argv = ["bash", str(TOOLS / "blender_run.sh"), str(self.tree), "--env", f"HOME={self.home}"]
        for path in (*self.binds, *binds):
            argv += ["--bind", str(path)]
        for item in env:
            argv += ["--env", item]
        return run_process_group([*argv, "--", *map(str, cmd)], timeout=timeout)

    def blender(self, *args: object, **kw) -> subprocess.CompletedProcess[str]:
        return self.run(["blender", *map(str, args)], **kw)

    def cli(self, *argv: object, **kw) -> subprocess.CompletedProcess[str]:
        """``blender -q -b -c urushi ARGV``: the installed extension's command line.

        ``-q`` must come before ``-b``: Blender prints its version line while it handles
        ``-b`` unless it is already quiet (test_blender_cli.py shows it).
        """
        return self.blender("-q", "-b", "-c", "urushi", *argv, **kw)


def run_process_group(argv: Sequence[str], timeout: float) -> subprocess.CompletedProcess[str]:
    """Run ``argv`` in its own process group and end the whole group whatever happens.

    blender_run.sh starts unshare → xvfb-run → blender; killing only the first of them (what
    subprocess.run does on a timeout) left the GUI Blender running for hours. On a timeout the
    test fails with the tail of what the command printed, so a hang says where it hung.
    """
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        pytest.fail(f"timed out after {timeout:g} s (process group killed): {' '.join(map(str, argv))[-300:]}\n"
                    f"--- stdout (tail) ---\n{stdout[-3000:]}\n--- stderr (tail) ---\n{stderr[-3000:]}",
                    pytrace=False)
    finally:
        try:  # anything the command left behind in its group (a daemonised Xvfb, a stray Blender)
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _ok(proc: subprocess.CompletedProcess[str], what: str) -> subprocess.CompletedProcess[str]:
    if proc.returncode != 0:
        pytest.fail(f"{what} failed (exit {proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}",
                    pytrace=False)
    return proc


@pytest.fixture(scope="session")
def tree() -> Path:
    """The provisioned chroot (built on first use, ~3 minutes; then reused)."""
    t0 = time.perf_counter()
    proc = subprocess.run(["bash", str(TOOLS / "blender_tree.sh")], capture_output=True, text=True,
                          timeout=1800, cwd=ROOT)
    if proc.returncode != 0 or not proc.stdout.strip():
        pytest.fail("the real-Blender suite needs Debian's Blender, and tools/blender_tree.sh could not "
                    f"provision it (exit {proc.returncode}; needs root and the Debian mirror):\n"
                    f"{proc.stderr[-4000:]}", pytrace=False)
    path = Path(proc.stdout.strip().splitlines()[-1])
    print(f"\nblender tree {path} ready in {time.perf_counter() - t0:.1f} s")
    return path


def _pip_wheels(blender: RealBlender) -> list[Path]:
    """The cached Debian-Python wheels of PIP_DEPS (downloaded once with the tree's pip)."""
    cache = Path(os.environ.get("URUSHI_CACHE") or Path.home() / ".cache" / "urushi") / "debian-wheels"
    cache.mkdir(parents=True, exist_ok=True)
    pins = load_build_tool().read_pins("3.13")  # Debian's numpy is 2.x: the numpy-2 pins apply
    specs = [f"{dist}=={pins[dist]}" for dist in PIP_DEPS]

    def cached() -> list[Path]:
        found = []
        for dist in PIP_DEPS:
            stem = f"{dist.replace('-', '_')}-{pins[dist]}-"
            found += [w for w in cache.glob("*.whl") if w.name.lower().startswith(stem)]
        return found

    if len(cached()) < len(PIP_DEPS):
        _ok(blender.run(["python3", "-m", "pip", "download", "--disable-pip-version-check", "--no-deps",
                         "--only-binary=:all:", "--dest", cache, *specs], binds=[cache], timeout=600),
            f"pip download {' '.join(specs)} (inside the tree)")
    wheels = cached()
    assert len(wheels) == len(PIP_DEPS), (wheels, specs)
    return wheels


@pytest.fixture(scope="session")
def install(tree: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Build, validate and install the extension with the real Blender; return what each step printed."""
    stamp = (tree / ".urushi-ready").read_text(encoding="utf-8")
    match = re.search(r"Blender (\d+\.\d+\.\d+)", stamp)
    assert match, stamp
    work = tmp_path_factory.mktemp("real-blender")
    home = work / "home"
    home.mkdir()
    blender = RealBlender(tree=tree, home=home, version=match.group(1))
    dist = work / "dist"
    dist.mkdir()
    steps: dict[str, subprocess.CompletedProcess[str]] = {}
    t0 = time.perf_counter()
    steps["validate-source"] = _ok(blender.blender("--command", "extension", "validate", ROOT),
                                   "blender --command extension validate <repo>")
    steps["build"] = _ok(blender.blender("--command", "extension", "build", "--source-dir", ROOT,
                                         "--output-dir", dist), "blender --command extension build")
    zips = sorted(dist.glob(f"{MANIFEST_ID}-*.zip"))
    assert len(zips) == 1, (zips, steps["build"].stdout)
    steps["validate-zip"] = _ok(blender.blender("--command", "extension", "validate", zips[0]),
                                "blender --command extension validate <zip>")
    steps["install"] = _ok(blender.blender("--command", "extension", "install-file", "-r", "user_default",
                                           "-e", zips[0]), "blender --command extension install-file")
    wheels = _pip_wheels(blender)
    modules = blender.user_dir / "scripts" / "modules"
    steps["pip"] = _ok(blender.run(["python3", "-m", "pip", "install", "--disable-pip-version-check",
                                    "--root-user-action=ignore", "--no-deps", "--no-index",
                                    "--target", modules, *wheels], binds=[wheels[0].parent]),
                       "pip install --target <user scripts>/modules")
    print(f"extension built, validated and installed in {time.perf_counter() - t0:.1f} s")
    return {"blender": blender, "zip": zips[0], "steps": steps, "modules": modules}


@pytest.fixture(scope="session")
def blender(install: dict) -> RealBlender:
    return install["blender"]


# ---------------------------------------------------------------------------------------- sample data
#: Bracket of the CLI and GUI runs: five exposures, 3 stops apart.
BRACKET_TIMES_S = [4e-4 * 8.0 ** k for k in range(5)]


@pytest.fixture(scope="session")
def samples(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Small inputs with known truth from ``urushi.core.synthetic`` (paths under /tmp, which the
    tree sees at the same place)."""
    from urushi.core.heightmap import x3p
    from urushi.core.synthetic import highlight, raw_bracket, shapes, surfaces

    folder = tmp_path_factory.mktemp("samples")
    surface = surfaces.sinusoids(shape=(101, 101))
    heightmap = folder / "sinusoids_um.npy"
    np.save(heightmap, surface.z * 1e6)  # heights in µm, 2 µm pitch
    scan = x3p.write(folder / "sinusoids.x3p", surface.z, surface.pitch)  # the same surface; units in the file
    radiance = raw_bracket.highlight_radiance((48, 48), peak=1.0e4, width_px=3.0)
    bracket = raw_bracket.write_bracket(radiance, folder / "bracket", BRACKET_TIMES_S, gain_dn_per_unit=1000.0,
                                        seed=2)
    white = raw_bracket.write_white_bracket(folder / "white", BRACKET_TIMES_S[1:3], shape=(48, 48))
    # Ten (R, m) pairs near the paper's line m = -0.0023 + 0.0831 R, deterministic scatter.
    R = np.linspace(0.03, 0.26, 10)
    m = -0.0023 + 0.0831 * R + 4e-4 * np.sin(7.0 * R * 10)
    pairs = folder / "pairs.csv"
    pairs.write_text("name,R,m\n" + "".join(f"s{i},{r:.6f},{v:.6f}\n" for i, (r, v) in enumerate(zip(R, m))),
                     encoding="utf-8")
    mesh = shapes.write(shapes.sphere(radius=CURVED_RADIUS_M, n_lat=64, n_lon=128), folder / "sphere.obj",
                        units="mm")
    curved_hdr = _curved_photo(folder / "sphere_m0.02.exr")
    flat = highlight.flat_highlight(0.01, width=96, height=96, deg_per_px=0.1).write(folder / "flat_m0.01.exr")
    campaign = folder / "campaign.toml"  # one sample: its scan and its bracket (urushi batch)
    campaign.write_text(
        '[defaults.roughness]\npitch_um = 2.0\nheight_unit = "um"\n[defaults.fit_flat]\ndeg_per_px = 0.1\n'
        f'[[sample]]\nname = "sinusoids"\nscans = ["{heightmap.name}"]\n'
        f'bracket = {json.dumps([str(p.relative_to(folder)) for p in bracket])}\n'
        f'white = {json.dumps([str(p.relative_to(folder)) for p in white])}\n', encoding="utf-8")
    return {"heightmap": heightmap, "x3p": scan, "R_exact": surface.R_exact, "bracket": bracket, "white": white,
            "pairs": pairs, "mesh": mesh, "flat_exr": flat, "curved_hdr": curved_hdr, "folder": folder,
            "campaign": campaign}


#: The curved "photo": a sphere of this radius with Beckmann m, in the sake-cup capture, small.
CURVED_RADIUS_M, CURVED_M, CURVED_PRESET, CURVED_SIZE_PX = 0.02, 0.02, "sake-cup", 64


def _curved_photo(path: Path) -> Path:
    """An HDR photo of a glossy sphere with Beckmann m = CURVED_M (the highlight of the exact
    sphere geometry, 4× supersampled; no render needed), for ``fit-curved``."""
    from urushi.core.capture import description as capture
    from urushi.core import hdr
    from urushi.core.synthetic import shapes

    cap = capture.preset(CURVED_PRESET, width=CURVED_SIZE_PX, height=CURVED_SIZE_PX)
    specular = 2.0 * shapes.exact_geometry(cap, "sphere", CURVED_RADIUS_M, 4).specular(CURVED_M)
    rgb = np.repeat(specular[..., None], 3, axis=2).astype(np.float32)
    hdr.HDRImage(rgb=rgb, valid=np.ones(specular.shape, bool), variance=np.full(rgb.shape, np.nan, np.float32),
                 meta={}).write(path, variance=False)
    return path


def parse_json_stdout(stdout: str) -> dict:
    """stdout as the one JSON object it must be (``--json``: nothing else may be on stdout)."""
    try:
        return json.loads(stdout)
    except json.JSONDecodeError as exc:
        raise AssertionError(f"stdout is not exactly one JSON object ({exc}):\n{stdout[-2000:]}") from None
