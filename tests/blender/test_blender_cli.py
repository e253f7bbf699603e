"""``blender -q -b -c urushi COMMAND --json`` in the real Blender gives the results of
``python -m urushi COMMAND --json`` (the bpy-module environment), to a tolerance.

One row of :data:`CASES` per command. ``{name}`` in an argument is a sample from the
``samples`` fixture (a list expands to several arguments); ``{out}`` is a folder of its own
for each of the two runs. ``keys`` are the JSON keys compared (docs/design.md's contract keys);
numbers must agree to ``rtol`` (the two runs use different numpy/scipy builds: Debian's
numpy 2.4/scipy 1.17 against the venv's numpy 2.5/scipy 1.18; fit-curved also renders with
two Cycles builds, Debian's 5.2.2 against bpy 5.2.3). Commands that can plot do (``--plot``),
so the plots' matplotlib is exercised in the real Blender too (Debian's python3-matplotlib).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from urushi.cli import COMMANDS

from .conftest import CURVED_M, CURVED_PRESET, ROOT, RealBlender, bad_log_lines, parse_json_stdout


#: fit-curved renders the sphere's geometry with Cycles in both runs: the two Cycles builds gave m
#: 1.5e-8 apart (relative) here; 1e-5 leaves room for other CPUs' kernels.
RTOL_CYCLES = 1e-5


@dataclasses.dataclass(frozen=True)
class Case:
    command: str
    args: tuple[str, ...]
    keys: tuple[str, ...]
    rtol: float = 1e-6

    def argv(self, samples: dict, out: Path) -> list[str]:
        argv = [self.command]
        for arg in self.args:
            name = arg[1:-1] if arg.startswith("{") and arg.endswith("}") else None
            if name in samples and isinstance(samples[name], list):
                argv += [str(p) for p in samples[name]]
            else:
                argv.append(arg.format(out=out, **{k: v for k, v in samples.items() if not isinstance(v, list)}))
        return [*argv, "--json"]


CASES: tuple[Case, ...] = (
    Case("version", (), ("urushi",)),
    Case("doctor", (), ("urushi", "ok", "missing")),
    Case("roughness", ("{heightmap}", "--pitch-um", "2", "--height-unit", "um", "--plot", "{out}"),
         ("R", "Sdq", "n_valid")),
    Case("merge", ("{bracket}", "--white", "{white}", "-o", "{out}/merged.exr"),
         ("frames", "clipped_fraction", "exposure_times_s")),
    Case("fit-flat", ("{flat_exr}", "--deg-per-px", "0.1", "--plot", "{out}"), ("m", "m_stderr", "rmse"),
         rtol=1e-4),
    Case("calibrate", ("{pairs}", "-o", "{out}/calibration.json", "--plot", "{out}"), ("c0", "c1", "r", "r2", "n")),
    Case("predict", ("--R", "0.1"), ("m", "interval")),
    Case("material", ("--m", "0.01", "-o", "{out}/material.blend"), ("materials",)),
    Case("maps", ("{heightmap}", "--pitch-um", "2", "--height-unit", "um", "--window-um", "20", "-o", "{out}/maps"),
         ("separation.R_total", "separation.R_micro", "statistics.m.mean", "size_m")),
    Case("library", ("publish", "--presets", "--no-previews", "-o", "{out}/Measured.blend"), ("assets", "skipped")),
    Case("scene", ("--preset", "flat", "--deg-per-px", "0.1", "--width", "64", "--height", "64", "--mesh", "{mesh}",
                   "--device", "auto", "-o", "{out}/scene.blend"), ("mesh.faces", "plan.glossy_bounces", "device.device")),
    Case("fit-curved", ("--hdr", "{curved_hdr}", "--mesh", "{mesh}", "--preset", CURVED_PRESET, "--plot", "{out}"),
         ("m", "m_stderr", "R", "rmse", "renders", "method", "profile"), rtol=RTOL_CYCLES),
    # Each step is `blender -q -b -c urushi …` in Blender and `python -m urushi …` in the venv.
    Case("batch", ("{campaign}", "-o", "{out}/campaign", "--jobs", "1"), ("n_steps", "done", "failed", "reused")),
)
#: Commands without a row, and why.
NOT_COVERED = {"demo": "runs the whole pipeline for minutes; `make demo` covers it"}
PRESENT = [c for c in CASES if c.command in COMMANDS]


def python_cli(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "urushi", *argv], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)


def _get(payload: dict, key: str):
    value = payload
    for part in key.split("."):
        assert isinstance(value, dict) and part in value, f"no key {key!r} in {sorted(payload)}"
        value = value[part]
    return value


def assert_close(a, b, rtol: float, where: str) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_close(a[k], b[k], rtol, f"{where}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, rtol, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=rtol, abs_tol=1e-12), f"{where}: {a} (Blender) vs {b} (bpy module)"
    else:
        assert a == b, f"{where}: {a!r} (Blender) vs {b!r} (bpy module)"


def test_every_command_has_a_row() -> None:
    missing = [c for c in COMMANDS if c not in {case.command for case in CASES} and c not in NOT_COVERED]
    assert not missing, f"add a Case row to tests/blender/test_blender_cli.py for: {missing}"


@pytest.mark.parametrize("case", PRESENT, ids=[c.command for c in PRESENT])
def test_real_blender_matches_the_bpy_module(case: Case, blender: RealBlender, samples: dict,
                                             tmp_path: Path) -> None:
    out_b, out_p = tmp_path / "blender", tmp_path / "python"
    out_b.mkdir()
    out_p.mkdir()
    real = blender.cli(*case.argv(samples, out_b))
    assert real.returncode == 0, real.stdout[-3000:] + real.stderr[-3000:]
    assert not bad_log_lines(real.stderr), real.stderr[-3000:]
    payload = parse_json_stdout(real.stdout)  # `-q` before `-b`: nothing but the JSON on stdout
    ref = python_cli(case.argv(samples, out_p))
    assert ref.returncode == 0, ref.stderr[-3000:]
    expected = parse_json_stdout(ref.stdout)
    for key in case.keys:
        assert_close(_get(payload, key), _get(expected, key), case.rtol, key)
    # Files the command wrote exist in both runs, under the same names, and no temporary is left.
    written = sorted(p.name for p in out_b.iterdir())
    assert not [n for n in written if n.startswith(".")], f"temporary files left behind: {written}"
    assert written == sorted(p.name for p in out_p.iterdir())


def test_doctor_finds_every_dependency_in_debians_blender(blender: RealBlender) -> None:
    payload = parse_json_stdout(blender.cli("doctor", "--json").stdout)
    assert payload["ok"] and payload["missing"] == [], payload["missing"]
    assert payload["blender"]["available"] and not payload["blender"]["as_module"]
    assert payload["blender"]["version"].startswith(blender.version)
    assert payload["python"]["version"].startswith("3.14")
    deps = payload["dependencies"]
    # The plots' matplotlib is Debian's (python3-matplotlib in the tree), as for a Debian user.
    assert deps["matplotlib"]["importable"] and deps["matplotlib"]["path"].startswith("/usr/lib/python3/"), \
        deps["matplotlib"]


def test_doctor_says_debians_openimageio_is_the_system_one(blender: RealBlender) -> None:
    oiio = parse_json_stdout(blender.cli("doctor", "--json").stdout)["dependencies"]["OpenImageIO"]
    assert oiio["path"].startswith("/usr/lib/python3/dist-packages/"), oiio
    assert oiio["source"] == "system", oiio


def test_blender_prints_its_version_line_unless_quiet_comes_first(blender: RealBlender) -> None:
    """Blender prints "Blender X.Y.Z LTS" on stdout while it handles ``-b`` (at start; C stdio,
    flushed by the runner before the command, so before the JSON); ``-q`` before
    ``-b`` suppresses it, ``-q`` after ``-b`` does not (docs/testing.md, README)."""
    expected = parse_json_stdout(blender.cli("version", "--json").stdout)
    for flags in (("-b",), ("-b", "-q")):
        loud = blender.blender(*flags, "-c", "urushi", "version", "--json")
        start = loud.stdout.index("{")
        payload, end = json.JSONDecoder().raw_decode(loud.stdout, start)
        assert payload == expected
        assert (loud.stdout[:start] + loud.stdout[end:]).strip() == f"Blender {blender.version} LTS", flags


def test_roughness_is_the_exact_R_of_the_synthetic_surface(blender: RealBlender, samples: dict) -> None:
    proc = blender.cli("roughness", samples["heightmap"], "--pitch-um", "2", "--height-unit", "um", "--json")
    payload = parse_json_stdout(proc.stdout)
    assert payload["R"] == pytest.approx(samples["R_exact"], rel=0.01)


def test_fit_curved_recovers_the_m_of_the_synthetic_photo(blender: RealBlender, samples: dict) -> None:
    proc = blender.cli("fit-curved", "--hdr", samples["curved_hdr"], "--mesh", samples["mesh"],
                       "--preset", CURVED_PRESET, "--json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    payload = parse_json_stdout(proc.stdout)
    # 64 × 64 px and a 64 × 128 mesh against the exact sphere: within 3 % (tests/bpy: 96 px, 3 %).
    assert payload["m"] == pytest.approx(CURVED_M, rel=0.03)
    assert payload["renders"] == 2 and payload["method"] == "analytic"


def test_bad_input_is_exit_2_with_one_error_line(blender: RealBlender, tmp_path: Path) -> None:
    proc = blender.cli("roughness", tmp_path / "missing.npy", "--pitch-um", "2", "--height-unit", "um")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("urushi: error: ")]
    assert len(errors) == 1 and "missing.npy" in errors[0], proc.stderr
