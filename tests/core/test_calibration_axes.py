"""Per-axis calibration (core/calibration/anisotropic.py): eq. 13 per axis, or the isotropic line per axis."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from urushi.core.calibration import anisotropic as an
from urushi.core.calibration import regression
from urushi.core.util.errors import UrushiInputError


def _urushi(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "urushi", *args], capture_output=True, text=True, timeout=120, cwd="/")


def test_isotropic_line_gives_an_isotropic_sample_its_isotropic_m():
    cal = an.isotropic_per_axis(regression.PAPER)
    R = 0.0554
    pred = cal.predict_m(R / math.sqrt(2), R / math.sqrt(2))
    want = regression.PAPER.predict_m(R).m
    assert pred.u.m == pytest.approx(want, rel=1e-12) and pred.v.m == pytest.approx(want, rel=1e-12)
    assert abs(pred.isotropic_consistency) < 1e-12
    assert pred.source == "isotropic line per axis"


def test_isotropic_line_error_is_the_intercepts_and_vanishes_through_the_origin():
    # The paper's line: the closed form of √((m_u² + m_v²)/2) / m(R) − 1.
    c0, c1 = regression.PAPER.c0, regression.PAPER.c1
    R_u, R_v = 0.06, 0.03
    m_u, m_v = c0 + c1 * math.sqrt(2) * R_u, c0 + c1 * math.sqrt(2) * R_v
    want = math.sqrt((m_u**2 + m_v**2) / 2) / (c0 + c1 * math.hypot(R_u, R_v)) - 1
    got = an.isotropic_per_axis(regression.PAPER).predict_m(R_u, R_v)
    assert got.isotropic_consistency == pytest.approx(want, rel=1e-12) and got.isotropic_consistency > 0.05
    # A line through the origin conserves the total spread: no error from the per-axis use.
    R = np.array([0.02, 0.04, 0.07, 0.1])
    origin = regression.fit(R, 0.08 * R + np.array([1e-5, -1e-5, 1e-5, -1e-5]) * 1e-3)
    assert abs(an.isotropic_per_axis(origin).predict_m(R_u, R_v).isotropic_consistency) < 1e-5


def test_per_axis_lines_are_fitted_and_inverted():
    R_u = np.array([0.02, 0.04, 0.05, 0.08, 0.1])
    R_v = R_u / 1.7
    noise = np.array([1, -1, 0.5, -0.5, 0]) * 1e-5
    cal = an.fit_per_axis(R_u, 0.001 + 0.09 * R_u + noise, R_v, 0.0005 + 0.11 * R_v - noise)
    assert cal.source == "per-axis"
    assert cal.u.c1 == pytest.approx(0.09, rel=2e-3) and cal.v.c1 == pytest.approx(0.11, rel=2e-3)
    fwd = cal.predict_m(0.06, 0.035)
    assert fwd.u.m == pytest.approx(0.001 + 0.09 * 0.06, rel=1e-3)
    assert fwd.v.m == pytest.approx(0.0005 + 0.11 * 0.035, rel=1e-3)
    assert fwd.u.interval[0] < fwd.u.m < fwd.u.interval[1] and fwd.isotropic_consistency is None
    back = cal.predict_R(fwd.u.m, fwd.v.m)
    assert back.u.R == pytest.approx(0.06, rel=1e-9) and back.v.R == pytest.approx(0.035, rel=1e-9)


def test_isotropic_line_inverse_round_trips():
    cal = an.isotropic_per_axis(regression.PAPER)
    fwd = cal.predict_m(0.07, 0.05)
    back = cal.predict_R(fwd.u.m, fwd.v.m)
    assert back.u.R == pytest.approx(0.07, rel=1e-9) and back.v.R == pytest.approx(0.05, rel=1e-9)


def test_refusals_name_the_remedy(tmp_path):
    cal = an.isotropic_per_axis(regression.PAPER)
    with pytest.raises(UrushiInputError, match="rougher axis"):
        cal.predict_m(0.02, 0.05)
    bad = tmp_path / "p.csv"
    bad.write_text("name,R,m,R_u,m_u,R_v,m_v\na,0.03,0.002,0.025,,0.0166,0.0015\n")
    with pytest.raises(UrushiInputError, match="column m_u"):
        an.axis_pairs_from_csv(bad)
    plain = tmp_path / "q.csv"
    plain.write_text("name,R,m\na,0.03,0.002\n")
    assert an.axis_pairs_from_csv(plain) is None
    assert an.load_axis_calibration(plain, regression.PAPER).source == "isotropic line per axis"


def test_cli_calibrate_and_predict_report_the_axes(tmp_path):
    rows = ["name,R,m,R_u,m_u,R_v,m_v"]
    for k, R_u in enumerate((0.02, 0.04, 0.06, 0.09)):
        R_v = R_u / 2
        rows.append(f"s{k},{math.hypot(R_u, R_v)},{0.08 * math.hypot(R_u, R_v) + 1e-5 * (-1) ** k},"
                    f"{R_u},{0.1 * R_u + 2e-5 * (-1) ** k},{R_v},{0.07 * R_v - 1e-5 * (-1) ** k}")
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("\n".join(rows) + "\n")
    done = _urushi("calibrate", str(pairs), "--json")
    assert done.returncode == 0, done.stderr
    axes = json.loads(done.stdout)["axes"]
    assert axes["source"] == "per-axis" and axes["u"]["c1"] == pytest.approx(0.1, rel=0.01)
    pred = json.loads(_urushi("predict", "--R-axes", "0.05", "0.025", "--calibration", str(pairs), "--json").stdout)
    assert pred["source"] == "per-axis" and pred["u"]["m"] == pytest.approx(0.005, rel=0.01)
    # The -o file keeps the per-axis lines (under "axes") beside the isotropic one, and predict reads them back.
    cal_file = tmp_path / "cal.json"
    assert _urushi("calibrate", str(pairs), "-o", str(cal_file)).returncode == 0
    again = json.loads(_urushi("predict", "--R-axes", "0.05", "0.025", "--calibration", str(cal_file), "--json").stdout)
    assert again["source"] == "per-axis" and again["u"]["m"] == pred["u"]["m"] and again["v"]["m"] == pred["v"]["m"]
    iso_again = json.loads(_urushi("predict", "--R", "0.05", "--calibration", str(cal_file), "--json").stdout)
    assert iso_again["m"] == pytest.approx(0.08 * 0.05, rel=0.02)
    iso = json.loads(_urushi("predict", "--m-axes", "0.005", "0.002", "--json").stdout)
    assert iso["source"] == "isotropic line per axis" and iso["isotropic_consistency"] is not None
    plain = tmp_path / "plain.csv"
    plain.write_text("name,R,m\na,0.03,0.0020\nb,0.05,0.004\nc,0.07,0.0055\n")
    assert "axes" not in json.loads(_urushi("calibrate", str(plain), "--json").stdout)
