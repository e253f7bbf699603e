"""The flat fit's light-model shortcuts (issue 17) give the m of the full computation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core import fit
from urushi.core.fit import flat_lsq
from urushi.core.fit import model as fm
from urushi.core.synthetic.highlight import flat_highlight

DEG = 0.0246
LIGHT = 0.004  # 4 mm LED at 1160 mm

#: m of these images by fit_flat before issue 17 (commit d2e1116: 7 rings × 16 angles, every E(i) by exp).
BEFORE = {0.0015: 0.0015010370035509022, 0.00287: 0.002871314627978897}


@pytest.mark.parametrize("m", sorted(BEFORE))
def test_light_model_fit_gives_the_m_of_before(m):
    img = flat_highlight(m, deg_per_px=DEG, light_radius_m=LIGHT, noise_rel=1e-3, seed=11)
    res = fit.fit_flat(img, DEG, light_radius_m=LIGHT, compare=False)
    assert res.m == pytest.approx(BEFORE[m], rel=1e-6)
    q = res.setup.quadrature
    assert q["light_angles"] % 4 == 2   # the rule's angles never repeat the profile's four diagonals


def _profile_tables(m: float, quad: fm.Quadrature, light: float = LIGHT):
    """Tables on four diagonals of radii 0 … 5 HWHM around a peak near the image centre."""
    cap = fm.FlatGeometry(512, 512, DEG, 1.16, light)
    rho = np.linspace(0.0, 5.0 * m / cap.rad_per_px, 40)
    ang = np.radians([45.0, 135.0, 225.0, 315.0])
    px, py = 257.3 + rho[:, None] * np.cos(ang), 254.8 + rho[:, None] * np.sin(ang)
    return fm.build_tables(cap, px, py, (2e-4, -1e-4, 1.0), quad), cap


@pytest.mark.parametrize("model,tol", [("beckmann", 1e-6), ("ggx", 1e-5)])
@pytest.mark.parametrize("m,light", [(0.0015, 0.004), (0.00287, 0.004), (0.0015, 0.008), (0.011, 0.004)])
def test_light_rule_is_converged(model, tol, m, light):
    """The fit's light rule finds the m of a converged rule (10 rings × 42 angles): Beckmann to 1e-6
    (measured ≤ 1.7e-7); GGX, whose long tail needs more of the light, to 1e-5 (measured ≤ 7e-6;
    the rule before issue 17 was at 3.3e-6 here)."""
    cap = fm.FlatGeometry(512, 512, DEG, 1.16, light)
    quad = fm.quadrature_orders(m / math.sqrt(2) / cap.rad_per_px, cap.light_blur_px(), True, True)
    fine, _ = _profile_tables(m, fm.Quadrature(quad.footprint, 10, 42), light)
    used, _ = _profile_tables(m, quad, light)
    assert used.weights.size < fine.weights.size / 2
    p = float(fm.width_to_param(model, m))
    data = 3.0 * fm.evaluate(model, fine, p)[0]
    prob = flat_lsq.Problem(data, np.ones_like(data), used, model, "free", False, 1.0)
    m_fit = flat_lsq.minimize_width(flat_lsq.WidthProblem(prob), m / 1.1, m * 1.1)
    assert m_fit == pytest.approx(m, rel=tol)


def test_grid_recurrence_equals_direct_evaluation():
    """E(i) of eq. 12 by the two-multiply recurrence equals one exp per i, underflowing entries included."""
    tables, _ = _profile_tables(0.0015, fm.Quadrature(3, 5, 14))
    far = fm.Tables(tan2_h=np.vstack([tables.tan2_h, np.full((1, tables.weights.size), 2e-3)]),
                    weights=tables.weights)   # t i² ≈ 900 at i = 666: every entry underflows
    rng = np.random.default_rng(3)
    data = fm.evaluate("beckmann", far, 1 / 660)[0] * (1 + 1e-3 * rng.standard_normal(far.tan2_h.shape[0]))
    prob = flat_lsq.Problem(data, np.ones_like(data), far, "beckmann", "free", True, 1.0)
    ii = np.arange(640, 690)
    direct = np.array([prob.solve(1.0 / i)[2] for i in ii])
    np.testing.assert_allclose(prob.grid_energies(ii), direct, rtol=1e-11)
    shapes = fm.beckmann_integer_grid(far, ii, prob.m_free)
    assert np.all(shapes[:, -1] == 0.0) and np.all(shapes[:, 0] > 0)
    with pytest.raises(ValueError):
        fm.beckmann_integer_grid(far, np.array([3, 5]), prob.m_free)
