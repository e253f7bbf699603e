"""`urushi demo --quick` without Blender: recovered values against the generator's truth, the report."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest



@pytest.fixture(scope="module")
def demo_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("demo")
    done = subprocess.run([sys.executable, "-m", "urushi", "demo", "--out", str(out), "--quick", "--no-blender",
                           "--json", "--progress"], capture_output=True, text=True, cwd=str(out), timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    return out, done


@pytest.fixture(scope="module")
def demo_out(demo_run) -> tuple[Path, dict]:
    out, done = demo_run
    return out, json.loads(done.stdout)


def test_progress_names_every_step_with_times(demo_out, demo_run) -> None:
    out, result = demo_out
    stderr = demo_run[1].stderr
    assert set(result["step_seconds"]) == {"laser height maps → R", "RAW brackets → HDR → m", "R–m calibration",
                                           "Blender: materials, sake cup fit-curved, renders", "report"}
    # The durations are the ones the progress lines reported ("step k/5 NAME: done in X s"),
    # in order, and together no longer than the elapsed time of the last progress line.
    done = re.findall(r"step (\d)/5 (.+?): done in ([\d.]+) s .*\(([\d.]+) s\)$", stderr, flags=re.M)
    assert [int(k) for k, *_ in done] == [1, 2, 3, 4, 5]
    assert [name for _, name, *_ in done] == list(result["step_seconds"])
    for _, name, shown, _ in done:
        assert float(shown) == pytest.approx(result["step_seconds"][name], abs=0.051), name
    assert sum(result["step_seconds"].values()) <= float(done[-1][3]) + 0.05


def test_recovered_values_match_the_truth(demo_out) -> None:
    out, result = demo_out
    assert result["synthetic"] is True
    assert len(result["samples"]) == 4
    for s in result["samples"]:
        # R: PCA k=6 smooths the normals, more so for rough, short-correlated surfaces (≤ 2.5 % here).
        assert abs(s["R"] / s["R_true"] - 1) < 0.025, s
        assert s["R"] < s["R_true"] * 1.005, s    # the bias is a smoothing: R is not over-estimated
        # m: exact forward model, photon noise only.
        assert abs(s["m"] / s["m_true"] - 1) < 0.005, s
    # The true m follow the paper's line within the stated scatter (≤ 4 %), so the recovered
    # calibration is near the paper's (its slope a little steeper: R is under-estimated at high R).
    cal = result["calibration"]
    assert 0.080 < cal["c1"] < 0.095 and -0.0045 < cal["c0"] < -0.0010 and cal["r"] > 0.99


def test_results_json_has_truth_next_to_recovered(demo_out) -> None:
    out, _ = demo_out
    data = json.loads((out / "results.json").read_text())
    assert data["synthetic"] is True and data["blender"] == {}
    for s in data["samples"]:
        assert s["truth"]["R"] > 0 and s["truth"]["m"] > 0
        assert s["recovered"]["roughness"]["R"] > 0 and s["recovered"]["fit"]["m"] > 0
        assert (out / s["files"]["scan"]).suffix == ".x3p" and (out / s["files"]["scan"]).is_file()
        assert (out / s["files"]["hdr"]).is_file()
        assert len(s["files"]["raw"]) >= 3 and all((out / p).is_file() for p in s["files"]["raw"])
    paper = data["calibration"]["paper"]
    assert (paper["c0"], paper["c1"]) == (-0.0023, 0.0831)


def test_report_is_labelled_synthetic_and_links_existing_files(demo_out) -> None:
    out, _ = demo_out
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "SYNTHETIC" in html and "R true" in html and "m recovered" in html
    # The PCA tie range (issue 14) is a number pair beside each recovered R.
    assert "PCA tie range" in html and re.search(r"0\.\d{5} … 0\.\d{5}", html)
    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) >= 7
    for src in images:
        assert not src.startswith("/") and (out / src).is_file(), src
        assert (out / src).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "did not run" in html        # the skipped Blender step says so
    assert (out / "library.json").is_file() and (out / "calibration.json").is_file()


def test_out_must_be_a_folder(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    done = subprocess.run([sys.executable, "-m", "urushi", "demo", "--out", str(f), "--no-blender"],
                          capture_output=True, text=True, cwd=str(tmp_path), timeout=60)
    assert done.returncode == 2 and "give --out a folder" in done.stderr


def test_anisotropic_sample_is_recovered_and_reported(demo_out) -> None:
    out, _ = demo_out
    a = json.loads((out / "results.json").read_text())["anisotropic_sample"]
    rows = {r["quantity"].split(" (")[0]: r for r in a["rows"]}
    for key in ("m_u", "m_v"):
        assert rows[key]["recovered"] == pytest.approx(rows[key]["true"], rel=0.01), rows[key]
    assert abs(rows["angle of m_u"]["recovered"] - rows["angle of m_u"]["true"]) < 1.0
    # PCA k = 6 smooths the rougher axis most (as for the isotropic samples, ≤ 2.5 %).
    assert rows["R_u"]["recovered"] == pytest.approx(rows["R_u"]["true"], rel=0.025)
    assert rows["R_v"]["true"] < rows["R_u"]["true"] / 2 and a["supported"] is True
    assert (out / a["scan"]).is_file() and (out / a["hdr"]).is_file()
    assert "Anisotropic sample" in (out / "report.html").read_text()
