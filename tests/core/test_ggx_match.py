"""Beckmann → GGX roughness matching for the Principled builder."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from urushi.core.optics import ggx_match
from urushi.core.optics.microfacet import beckmann_ndf, ggx_ndf


def test_shape_match_is_about_1_2_and_independent_of_small_m():
    ks = [ggx_match.ggx_k(m) for m in (1e-5, 1e-4, 1e-3, 1e-2)]
    assert ks[0] == pytest.approx(1.2009, abs=2e-4)
    assert max(ks) - min(ks) < 1e-3
    alpha, residual = ggx_match.ggx_alpha_for_beckmann(0.01)
    assert alpha == pytest.approx(0.012009, rel=2e-4)
    assert 0.035 < residual < 0.045


def test_the_chosen_k_is_the_least_squares_minimum():
    m = 0.01
    k = ggx_match.ggx_k(m)
    t2 = np.linspace(0.0, 3 * m, 601) ** 2
    b = beckmann_ndf(t2, m)

    def cost(kk):
        g = ggx_ndf(t2, kk * m)
        return np.mean((g / g[0] - b / b[0]) ** 2)

    assert cost(k) < cost(k * 1.01) and cost(k) < cost(k * 0.99)


def half_maximum_tan(ndf, m: float) -> float:
    """tan θ where ``ndf(tan²θ)`` falls to half its peak (brentq on the log, in [0, 10 m])."""
    peak = float(ndf(np.zeros(1))[0])
    return brentq(lambda t: math.log(float(ndf(np.array([t * t]))[0]) / peak) + math.log(2.0), 0.0, 10 * m,
                  xtol=1e-16, rtol=1e-14)


def test_other_criteria():
    m = 0.01
    assert ggx_match.ggx_k(m, "fwhm") == pytest.approx(math.sqrt(math.log(2) / (math.sqrt(2) - 1)))
    assert ggx_match.ggx_k(m, "curvature") == pytest.approx(math.sqrt(2))
    assert ggx_match.ggx_k(m, "absolute") == pytest.approx(0.961, abs=2e-3)
    assert ggx_match.ggx_k(m, "free-amplitude") == pytest.approx(1.1615, abs=2e-3)
    # Equal FWHM, checked on the NDFs themselves: solve D(t) = D(0)/2 for each.
    for m_small in (1e-4, 1e-3):
        k = ggx_match.ggx_k(m_small, "fwhm")
        t_b = half_maximum_tan(lambda t2: beckmann_ndf(t2, m_small), m_small)
        t_g = half_maximum_tan(lambda t2: ggx_ndf(t2, k * m_small), m_small)
        assert t_g == pytest.approx(t_b, rel=5 * m_small ** 2)  # small-angle limit: equal to O(m²)
        assert t_b == pytest.approx(m_small * math.sqrt(math.log(2)), rel=2 * m_small ** 2)
    # a wrong k gives a different half width (the check can fail)
    t_wrong = half_maximum_tan(lambda t2: ggx_ndf(t2, 1.2 * 1e-4), 1e-4)
    assert abs(t_wrong / half_maximum_tan(lambda t2: beckmann_ndf(t2, 1e-4), 1e-4) - 1) > 0.05
    # The default criterion has the smallest shape residual of all.
    residuals = {c: ggx_match.ggx_alpha_for_beckmann(m, c)[1] for c in ggx_match.CRITERIA}
    assert min(residuals, key=residuals.get) == "peak-normalised"


def test_bad_inputs():
    with pytest.raises(ValueError):
        ggx_match.ggx_k(0.01, "nonsense")
    with pytest.raises(ValueError):
        ggx_match.ggx_k(-1.0)
