"""Which wheels Urushi's extension zips bundle, fetched once and checked offline (tools/build_extension.py).

For every Blender platform and every Python its Blender releases use (:data:`PYTHONS`),
:func:`choose_wheels` takes the pinned (tested) version of each bundled distribution
(:data:`BUNDLE`; pins from requirements/pins.txt, then requirements/extension.txt) through
:class:`WheelCache` (``pip download --only-binary=:all: --no-deps`` into
``${URUSHI_CACHE:-~/.cache/urushi}/ext-wheels``, with an index, so a second run downloads
nothing). :func:`check_one_version` and :func:`check_closure` then check the choice offline:
one version of each pure-Python wheel, and every ``Requires-Dist`` bundled, shipped by Blender
or listed in :data:`NOT_NEEDED`. docs/packaging.md explains the choices.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.tags import mac_platforms
from packaging.utils import canonicalize_name, parse_wheel_filename
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
PINS = ROOT / "requirements" / "pins.txt"
#: Pins of bundled distributions that are not pinned in pins.txt (editing it rebuilds no venv).
EXTENSION_PINS = ROOT / "requirements" / "extension.txt"

# Python of each Blender series: 3.11 for 4.2-5.0, 3.13 from 5.1 (VFX Reference Platform CY2025
# and CY2026). 3.14 only where a Blender is built on it today: Linux distributions' packages
# (Debian's 5.2); every bundled distribution has cp314 wheels (checked on PyPI, 2026-12), and the
# real-Blender suite installs the linux-x64 zip into Debian's Blender. Official macOS and Windows
# builds use 3.13, so their zips skip 3.14 (about 55 MiB each). No macos-x64: see the manifest.
PYTHONS: dict[str, tuple[str, ...]] = {
    "linux-x64": ("3.11", "3.13", "3.14"),
    "macos-arm64": ("3.11", "3.13"),
    "windows-x64": ("3.11", "3.13"),
}

# Wheel platform tags each Blender platform accepts, best first. Blender 4.2+ on Linux needs
# glibc 2.28, so manylinux up to 2_28. macOS 12 is the oldest release scipy's arm64 wheels
# support; Blender's wheel installer ignores the macOS version, so it is fixed here.
_MANYLINUX = [f"manylinux_2_{minor}_x86_64" for minor in range(28, 16, -1)] + [
    "manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"]
PLATFORM_TAGS: dict[str, list[str]] = {
    "linux-x64": _MANYLINUX,
    "macos-arm64": list(mac_platforms((12, 0), "arm64")),
    "windows-x64": ["win_amd64"],
}

# PEP 508 marker variables per platform, to evaluate the wheels' own Requires-Dist lines.
MARKER_ENV: dict[str, dict[str, str]] = {
    "linux-x64": {"sys_platform": "linux", "platform_system": "Linux", "platform_machine": "x86_64",
                  "os_name": "posix"},
    "macos-arm64": {"sys_platform": "darwin", "platform_system": "Darwin", "platform_machine": "arm64",
                    "os_name": "posix"},
    "windows-x64": {"sys_platform": "win32", "platform_system": "Windows", "platform_machine": "AMD64",
                    "os_name": "nt"},
}

# What the zips bundle. Versions come from requirements/pins.txt and extension.txt for the
# target Python. matplotlib draws Urushi's plots (roughness previews, calibration, fits); the
# names after it are its runtime requirements (check_closure() fails if one is missing).
BUNDLE = ("scipy", "rawpy", "h5py", "exifread", "filelock", "colour-science", "typing-extensions",
          "matplotlib", "contourpy", "cycler", "fonttools", "kiwisolver", "packaging", "pillow",
          "pyparsing", "python-dateutil", "tzdata")
# Pure-Python wheels: Blender installs one version of a distribution into the extensions'
# shared site-packages, whatever the Python, so colour-science takes the pin of the oldest
# Blender's Python (0.4.6 runs on numpy 1.26 and 2.x; 0.4.7 needs numpy >= 2).
# check_one_version() enforces this for every pure wheel.
ONE_VERSION_FROM_PYTHON = {"colour-science": "3.11"}
# Bundled as their pure-Python wheel although compiled ones exist: one wheel serves every target.
PURE_ONLY = {"fonttools": "its compiled modules only speed up font compilation; matplotlib's font "
                          "loading and PNG output run on the pure-Python code (1.2 MiB once instead of "
                          "6.5 MiB per Python)"}

# numpy of each Blender Python: 1.26 for 4.2-5.0 (VFX Reference Platform 2024), 2.x from 5.1
# (bpy 5.2.3 itself requires numpy>=2.2). Bundled wheels' numpy requirements are checked against it.
# A 3.14 Blender ships numpy 2.x too (Debian's: 2.4); 2.2 is the floor assumed for it.
BLENDER_SHIPS = {"numpy": {"3.11": "1.26.4", "3.13": "2.2.0", "3.14": "2.2.0"}}
NOT_NEEDED = {
    "imageio": "colour-science uses it only in colour.io's imageio reader and writer; Urushi reads "
               "and writes images with OpenImageIO, and `import colour` works without it",
}


@dataclass(frozen=True)
class Target:
    """One Blender platform and the Python of one Blender series."""

    platform: str
    python: str

    @property
    def label(self) -> str:
        return f"{self.platform}/cp{self.python.replace('.', '')}"


@dataclass
class Chosen:
    """The wheel bundled for one distribution and target, and the spec it was fetched by."""

    target: Target
    dist: str
    spec: str
    file: Path


def cache_dir() -> Path:
    return Path(os.environ.get("URUSHI_CACHE") or Path.home() / ".cache" / "urushi") / "ext-wheels"


def read_pins(python: str) -> dict[str, str]:
    """``{canonical name: version}`` of requirements/pins.txt and extension.txt, markers evaluated
    for ``python``."""
    env = {"python_version": python, "python_full_version": python + ".0"}
    pins: dict[str, str] = {}
    text = PINS.read_text(encoding="utf-8") + "\n" + EXTENSION_PINS.read_text(encoding="utf-8")
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        req = Requirement(line)
        if req.marker is not None and not req.marker.evaluate(env):
            continue
        (spec,) = req.specifier
        pins[canonicalize_name(req.name)] = spec.version
    return pins


def pinned_version(dist: str, python: str) -> str:
    name = canonicalize_name(dist)
    pins = read_pins(ONE_VERSION_FROM_PYTHON.get(name, python))
    if name not in pins:
        raise SystemExit(f"build_extension: error: {dist} has no pin for Python {python} in {PINS} "
                         f"or {EXTENSION_PINS}")
    return pins[name]


class WheelCache:
    """Wheels fetched by pip into the cache folder, with an index from request to file."""

    def __init__(self, folder: Path, offline: bool) -> None:
        self.folder = folder
        self.offline = offline
        self.index_path = folder / "index.json"
        self.index: dict[str, str] = {}
        if self.index_path.exists():
            self.index = json.loads(self.index_path.read_text(encoding="utf-8"))
        self.downloads = 0

    def _save(self) -> None:
        tmp = self.index_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.index, indent=1, sort_keys=True), encoding="utf-8")
        os.replace(tmp, self.index_path)

    def _pure_cached(self, dist: str, version: str) -> Path | None:
        """A cached ``py3-none-any`` wheel of exactly this version serves every target."""
        for path in self.folder.glob("*.whl"):
            name, ver, _build, tags = parse_wheel_filename(path.name)
            if (name == canonicalize_name(dist) and ver == Version(version)
                    and all(t.abi == "none" and t.platform == "any" for t in tags)):
                return path
        return None

    def get(self, dist: str, spec: str, target: Target, pure_only: bool = False) -> Path | None:
        """The wheel for ``dist`` + ``spec`` (e.g. ``==1.17.1``) on ``target``; None if PyPI has none.
        ``pure_only``: only a ``py3-none-any`` wheel."""
        key = f"{canonicalize_name(dist)}{spec} {target.label}" + (" pure" if pure_only else "")
        if key in self.index and (self.folder / self.index[key]).exists():
            return self.folder / self.index[key]
        if spec.startswith("==") and (pure := self._pure_cached(dist, spec[2:])) is not None:
            self.index[key] = pure.name
            self._save()
            return pure
        if self.offline:
            raise SystemExit(f"build_extension: error: {dist}{spec} for {target.label} is not in "
                             f"{self.folder} and --offline forbids downloading")
        self.folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=self.folder, prefix=".pip-") as tmp:
            cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
                   "--no-deps", "--only-binary=:all:", "--implementation", "cp",
                   "--python-version", target.python, "--dest", tmp]
            for tag in ["any"] if pure_only else PLATFORM_TAGS[target.platform]:
                cmd += ["--platform", tag]
            proc = subprocess.run(cmd + [f"{dist}{spec}"], capture_output=True, text=True)
            if proc.returncode != 0:
                if "No matching distribution" in proc.stderr or "Could not find a version" in proc.stderr:
                    return None
                raise SystemExit(f"build_extension: error: pip download {dist}{spec} for "
                                 f"{target.label} failed:\n{proc.stderr.strip()}")
            (fetched,) = Path(tmp).glob("*.whl")
            dest = self.folder / fetched.name
            if not dest.exists():
                os.replace(fetched, dest)
        self.downloads += 1
        self.index[key] = dest.name
        self._save()
        return dest


def choose_wheels(targets: list[Target], cache: WheelCache) -> list[Chosen]:
    """The pinned wheel of every bundled distribution for every target.

    Only the pinned (tested) version is ever bundled: where PyPI has no wheel of it for a target,
    the build stops and says so (drop the platform or pin a version that has one) rather than
    shipping an older, untested release.
    """
    chosen: list[Chosen] = []
    for target in targets:
        for dist in BUNDLE:
            version = pinned_version(dist, target.python)
            spec = f"=={version}"
            pure = canonicalize_name(dist) in PURE_ONLY
            wheel = cache.get(dist, spec, target, pure)
            if wheel is None:
                raise SystemExit(f"build_extension: error: PyPI has no wheel of the tested {dist} {version} "
                                 f"for {target.label}: drop that platform or Python from PYTHONS, or pin a "
                                 "version that has one and test it")
            chosen.append(Chosen(target, dist, spec, wheel))
    return chosen


def wheel_requirements(wheel: Path) -> list[Requirement]:
    """The Requires-Dist lines of a wheel's METADATA."""
    with zipfile.ZipFile(wheel) as zf:
        (meta,) = [n for n in zf.namelist() if n.count("/") == 1 and n.endswith(".dist-info/METADATA")]
        text = zf.read(meta).decode("utf-8")
    return [Requirement(line.split(":", 1)[1].strip()) for line in text.splitlines()
            if line.startswith("Requires-Dist:")]


def pins_out_of_date() -> list[str]:
    """Bundled distributions whose pin differs from what this interpreter's environment has installed.

    The pins of requirements/extension.txt were read from the venvs; this says when the venvs
    moved on (run with .venv and .venv-42 to check both Pythons).
    """
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    stale = []
    for dist in BUNDLE:
        if canonicalize_name(dist) in ONE_VERSION_FROM_PYTHON:
            continue
        try:
            installed = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
        pinned = read_pins(python).get(canonicalize_name(dist))
        if pinned is not None and Version(installed) != Version(pinned):
            stale.append(f"{dist}: pinned {pinned}, this Python {python} environment has {installed}")
    return stale


def check_one_version(chosen: list[Chosen]) -> None:
    """Fail when a pure-Python distribution would be bundled in two versions.

    Blender extracts one wheel per distribution name (the newest) for every Python, so the
    other version would silently never be installed.
    """
    versions: dict[str, set[str]] = {}
    for c in chosen:
        _name, version, _build, tags = parse_wheel_filename(c.file.name)
        if all(t.abi == "none" and t.platform == "any" for t in tags):
            versions.setdefault(canonicalize_name(c.dist), set()).add(str(version))
    mixed = {dist: sorted(v) for dist, v in versions.items() if len(v) > 1}
    if mixed:
        raise SystemExit(f"build_extension: error: pure-Python wheels in several versions {mixed}: Blender "
                         f"installs only the newest; pin one version for every Python")


def check_closure(chosen: list[Chosen]) -> None:
    """Fail unless every runtime requirement of every bundled wheel is met on its target."""
    problems: list[str] = []
    by_target: dict[Target, dict[str, Version]] = {}
    for c in chosen:
        by_target.setdefault(c.target, {})[canonicalize_name(c.dist)] = parse_wheel_filename(c.file.name)[1]
    for c in chosen:
        env = {**MARKER_ENV[c.target.platform], "python_version": c.target.python,
               "python_full_version": c.target.python + ".0", "implementation_name": "cpython",
               "platform_python_implementation": "CPython", "extra": ""}
        for req in wheel_requirements(c.file):
            if req.marker is not None and not Marker(str(req.marker)).evaluate(env):
                continue
            name = canonicalize_name(req.name)
            if name in BLENDER_SHIPS:
                have = Version(BLENDER_SHIPS[name][c.target.python])
                where = "Blender's"
            elif name in by_target[c.target]:
                have = by_target[c.target][name]
                where = "bundled"
            elif name in NOT_NEEDED:
                continue
            else:
                problems.append(f"{c.target.label}: {c.file.name} needs {req}, which is neither bundled, "
                                f"shipped by Blender nor listed in NOT_NEEDED")
                continue
            if not req.specifier.contains(have, prereleases=True):
                problems.append(f"{c.target.label}: {c.file.name} needs {req}; {where} is {have}")
    if problems:
        raise SystemExit("build_extension: error: dependency closure broken:\n  " + "\n  ".join(problems))
