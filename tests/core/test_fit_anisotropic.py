"""``fit-flat --anisotropic``: synthetic truths for m_u, m_v and the angle (core/fit/flat_aniso.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from urushi.core.fit import fit_flat
from urushi.core.synthetic.highlight_aniso import flat_highlight_anisotropic
from urushi.core.util.errors import UrushiInputError


def _angle_diff(a: float, b: float) -> float:
    """Difference of two axis angles (degrees, modulo 180)."""
    return (a - b + 90.0) % 180.0 - 90.0


@pytest.mark.parametrize("m_u,m_v,angle,light", [(0.03, 0.015, 30.0, 0.0), (0.025, 0.01, -65.0, 0.004),
                                                 (0.012, 0.02, 10.0, 0.0)])
def test_recovers_m_u_m_v_within_1pct_and_angle_within_1deg(m_u, m_v, angle, light):
    """Noise-free truth from the boosted forward model (footprint and light on); the last case is given with
    m_u < m_v and comes back canonical (u the rougher axis, angle + 90°)."""
    img = flat_highlight_anisotropic(m_u, m_v, angle, light_radius_m=light)
    res = fit_flat(img, 0.1, light_radius_m=light, anisotropic=True).anisotropic
    big, small = max(m_u, m_v), min(m_u, m_v)
    want_angle = angle if m_u >= m_v else angle + 90.0
    assert res.m_u == pytest.approx(big, rel=0.01)
    assert res.m_v == pytest.approx(small, rel=0.01)
    assert abs(_angle_diff(res.angle_deg, want_angle)) < 1.0
    assert -90.0 < res.angle_deg <= 90.0
    assert res.supported and res.delta_aic > 100


def test_noisy_truth_errors_are_within_their_standard_errors():
    img = flat_highlight_anisotropic(0.03, 0.018, 50.0, noise_rel=0.003, seed=4)
    res = fit_flat(img, 0.1, anisotropic=True).anisotropic
    assert res.m_u == pytest.approx(0.03, rel=0.01) and res.m_v == pytest.approx(0.018, rel=0.01)
    assert abs(_angle_diff(res.angle_deg, 50.0)) < 1.0
    for got, want, err in ((res.m_u, 0.03, res.m_u_stderr), (res.m_v, 0.018, res.m_v_stderr),
                           (res.angle_deg, 50.0, res.angle_stderr_deg)):
        assert 0 < err and abs(got - want) < 4 * err
    assert res.anisotropy == pytest.approx(0.03 / 0.018, rel=0.02) and res.anisotropy_stderr > 0


def test_isotropic_highlight_is_not_called_anisotropic():
    img = flat_highlight_anisotropic(0.02, 0.02, 0.0, noise_rel=0.003, seed=1)
    res = fit_flat(img, 0.1, anisotropic=True)
    an = res.anisotropic
    assert not an.supported and an.delta_aic < 10
    assert abs(an.anisotropy - 1.0) < 4 * an.anisotropy_stderr
    assert an.m_isotropic == pytest.approx(0.02, rel=0.01)


def test_isotropic_result_is_unchanged_by_the_flag():
    img = flat_highlight_anisotropic(0.03, 0.015, 30.0)
    plain, both = fit_flat(img, 0.1), fit_flat(img, 0.1, anisotropic=True)
    assert plain.anisotropic is None and "anisotropic" not in plain.to_dict()
    d_plain, d_both = plain.to_dict(), both.to_dict()
    assert d_both.pop("anisotropic")["m_u"] == both.anisotropic.m_u
    assert d_plain == d_both


@pytest.mark.parametrize("opts", [{"model": "ggx"}, {"amplitude": "physical"}])
def test_refuses_what_it_cannot_fit(opts):
    img = flat_highlight_anisotropic(0.03, 0.015, 30.0, width=96, height=96)
    with pytest.raises(UrushiInputError, match="--anisotropic"):
        fit_flat(img, 0.1, anisotropic=True, **opts)


def test_cli_flag_writes_the_anisotropic_object(tmp_path):
    path = flat_highlight_anisotropic(0.03, 0.015, -20.0).write(tmp_path / "a.exr")
    done = subprocess.run([sys.executable, "-m", "urushi", "fit-flat", str(path), "--deg-per-px", "0.1",
                           "--anisotropic", "--no-compare", "--json"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["anisotropic"]["m_u"] == pytest.approx(0.03, rel=0.01)
    assert abs(_angle_diff(payload["anisotropic"]["angle_deg"], -20.0)) < 1.0
    assert payload["anisotropic"]["supported"] is True


def test_prepared_lobe_equals_the_optics_formula_and_its_derivatives():
    """AnisotropicLobe's one-pass form (slope products once) against core/optics/anisotropic.py directly."""
    import math

    import numpy as np

    from urushi.core.fit import model as fm
    from urushi.core.fit.flat_aniso import AnisotropicLobe
    from urushi.core.optics import anisotropic as an

    rng = np.random.default_rng(5)
    sx, sy = rng.normal(0, 0.03, (50, 6)), rng.normal(0, 0.03, (50, 6))
    w = rng.uniform(0.5, 1.5, 6)
    w /= w.sum()
    tables = fm.Tables(tan2_h=sx * sx + sy * sy, weights=w, slope_x=sx, slope_y=sy)
    p = (0.04, 0.017, 0.7)
    val, d = AnisotropicLobe(tables).average(*p, derivative=True)
    f = np.exp(an.log_beckmann_aniso_paper(sx, sy, *p))
    np.testing.assert_allclose(val, f @ w, rtol=1e-12)
    for k, dk in enumerate(an.d_log_beckmann_aniso(sx, sy, *p)):
        np.testing.assert_allclose(d[:, k], (f * dk) @ w, rtol=1e-9, atol=1e-9 * np.abs((f * dk) @ w).max())
    assert math.isclose(float(AnisotropicLobe(tables).average(0.02, 0.02, 1.0)[0][0]),
                        float(np.exp(an.log_beckmann_aniso_paper(sx[0], sy[0], 0.02, 0.02, 0.0)) @ w), rel_tol=1e-12)
