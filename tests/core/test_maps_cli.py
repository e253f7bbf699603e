"""``urushi maps SCAN -o DIR`` (cli/maps.py): the maps, maps.json and the JSON result."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from urushi.cli import main
from urushi.core.heightmap import load, x3p
from urushi.core.maps import files, make_maps
from urushi.core.synthetic import textured


@pytest.fixture(scope="module")
def scan(tmp_path_factory) -> Path:
    s = textured.graded((64, 128), R_left=0.03, R_right=0.09)
    path = tmp_path_factory.mktemp("scan") / "graded.x3p"
    x3p.write(path, s.z, s.pitch)
    return path


def test_maps_writes_every_map_and_the_json_matches_core(scan: Path, tmp_path: Path, capfd) -> None:
    out = tmp_path / "maps"
    code = main(["maps", str(scan), "-o", str(out), "--window-um", "40", "--builder", "principled", "--json"])
    stdout, stderr = capfd.readouterr()
    assert code == 0, stderr
    result = json.loads(stdout)
    assert sorted(p.name for p in out.iterdir()) == sorted(files.NAMES)
    assert result == {**json.loads((out / "maps.json").read_text()), "urushi_version": result["urushi_version"],
                      "command": "maps", "warnings": result["warnings"], "out": str(out), "paths": result["paths"]}
    core = make_maps(load(scan), window_m=40e-6, tileable="periodic", builder="principled")
    assert result["separation"]["R_micro"] == pytest.approx(core.separation["R_micro"], rel=1e-12)
    assert result["size_m"] == pytest.approx([256e-6, 128e-6]) and result["separation"]["window_points"] == [21, 21]
    assert result["statistics"]["R"]["max"] > 2.0 * result["statistics"]["R"]["min"]  # the graded roughness
    assert result["settings"]["builder"] == "principled"


def test_the_paper_calibration_floors_smooth_points_with_a_warning(scan: Path, tmp_path: Path, capfd) -> None:
    code = main(["maps", str(scan), "-o", str(tmp_path / "m"), "--window-um", "20", "--json"])
    stdout, stderr = capfd.readouterr()
    result = json.loads(stdout)
    assert code == 0 and result["statistics"]["m_floored_points"] > 0
    assert any("below eq. 13's zero" in w for w in result["warnings"]) and "urushi: warning:" in stderr
    geometric = tmp_path / "g"
    assert main(["maps", str(scan), "-o", str(geometric), "--m-from", "geometric", "--window-um", "20",
                 "--coat-m", "0.01"]) == 0
    stats = json.loads((geometric / "maps.json").read_text())["statistics"]
    assert stats["m_floored_points"] == 0 and stats["m"]["min"] >= 0.01


def test_a_failed_run_writes_nothing(scan: Path, tmp_path: Path, capfd) -> None:
    out = tmp_path / "maps"
    code = main(["maps", str(scan), "-o", str(out), "--window-um", "5000"])
    _, stderr = capfd.readouterr()
    assert code == 2 and stderr.count("urushi: error:") == 1
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == []


def test_real_process(scan: Path, tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "urushi", "maps", str(scan), "-o", str(tmp_path / "o"), "--json",
                           "--tileable", "mirror", "--window-um", "30"],
                          capture_output=True, text=True, timeout=120, cwd="/")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["shape"] == [128, 256] and result["tileable"] == "mirror"
    rgb = _read(tmp_path / "o" / "normal.exr")
    assert rgb.shape == (128, 256, 3) and np.all((rgb > 0.0) & (rgb <= 1.0))


def _read(path: Path) -> np.ndarray:
    from urushi.core.util.oiio import openimageio

    inp = openimageio().ImageInput.open(str(path))
    try:
        return np.asarray(inp.read_image("float"))
    finally:
        inp.close()
