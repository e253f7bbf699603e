"""Anisotropic Beckmann NDF and Smith Λ against analytic truths (core/optics/anisotropic.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from urushi.core.optics import anisotropic as an
from urushi.core.optics import microfacet as mf


def _slopes(theta, phi):
    """Slopes (x/z, y/z) of the direction at polar θ, azimuth φ, from components."""
    return np.sin(theta) * np.cos(phi) / np.cos(theta), np.sin(theta) * np.sin(phi) / np.cos(theta)


@pytest.mark.parametrize("m_u,m_v,angle", [(0.05, 0.05, 0.0), (0.2, 0.05, 0.3), (0.02, 0.3, -1.1), (0.5, 0.8, 2.0)])
def test_ndf_is_normalized_over_the_hemisphere(m_u, m_v, angle):
    # ∫ D cos θ dω = 1, integrated in (θ, φ) on the hemisphere (not in the slope plane the
    # formula is written in, so the 1/cos⁴ Jacobian is checked too).
    def integrand(theta, phi):
        sx, sy = _slopes(theta, phi)
        return float(an.beckmann_aniso_ndf(sx, sy, m_u, m_v, angle)) * math.cos(theta) * math.sin(theta)

    # Split θ where the lobe lives so the quadrature resolves narrow lobes.
    edge = min(math.atan(6 * max(m_u, m_v)), math.pi / 2 - 1e-9)
    total = sum(integrate.dblquad(integrand, 0.0, 2 * math.pi, a, b, epsabs=1e-11, epsrel=1e-9)[0]
                for a, b in ((0.0, edge), (edge, math.pi / 2 - 1e-12)))
    assert total == pytest.approx(1.0, abs=2e-6)


def test_reduces_to_the_isotropic_eq10_for_equal_axes():
    rng = np.random.default_rng(3)
    sx, sy = rng.normal(0, 0.2, 200), rng.normal(0, 0.2, 200)
    for m in (1e-4, 0.03, 0.7):
        for angle in (0.0, 0.7, -2.5):
            iso = mf.log_beckmann_paper(sx * sx + sy * sy, m)
            np.testing.assert_allclose(an.log_beckmann_aniso_paper(sx, sy, m, m, angle), iso, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(an.smith_lambda_beckmann_aniso(sx, sy, m, m, angle),
                                       mf.smith_lambda_beckmann(sx * sx + sy * sy, m), rtol=1e-10, atol=1e-300)


def test_axes_and_angle_mean_what_they_say():
    # Along u (at the angle from +x) the lobe falls with m_u, along v with m_v.
    m_u, m_v, a = 0.2, 0.05, math.radians(30)
    t = 0.01
    along_u = an.log_beckmann_aniso_paper(t * math.cos(a), t * math.sin(a), m_u, m_v, a)
    along_v = an.log_beckmann_aniso_paper(-t * math.sin(a), t * math.cos(a), m_u, m_v, a)
    peak = -math.log(m_u * m_v)
    assert float(along_u) == pytest.approx(peak + 2 * math.log1p(t * t) - t * t / m_u**2, rel=1e-12)
    assert float(along_v) == pytest.approx(peak + 2 * math.log1p(t * t) - t * t / m_v**2, rel=1e-12)
    # Swapping the axes and turning by 90° is the same distribution.
    sx, sy = np.array([0.03, -0.1, 0.2]), np.array([0.01, 0.05, -0.07])
    np.testing.assert_allclose(an.log_beckmann_aniso_paper(sx, sy, m_u, m_v, a),
                               an.log_beckmann_aniso_paper(sx, sy, m_v, m_u, a + math.pi / 2), rtol=1e-12)


def test_derivatives_match_finite_differences():
    sx, sy = np.array([0.01, -0.2, 0.05]), np.array([0.08, 0.03, -0.15])
    p = np.array([0.12, 0.04, 0.4])
    analytic = an.d_log_beckmann_aniso(sx, sy, *p)
    for k in range(3):
        h = np.zeros(3)
        h[k] = 1e-6 * max(abs(p[k]), 1.0) if k == 2 else 1e-7 * p[k]
        numeric = (an.log_beckmann_aniso_paper(sx, sy, *(p + h)) - an.log_beckmann_aniso_paper(sx, sy, *(p - h))) / (2 * h[k])
        np.testing.assert_allclose(analytic[k], numeric, rtol=1e-6, atol=1e-6)


def test_smith_lambda_uses_the_projected_roughness():
    # Heitz 2014: Λ(θ, φ) = Λ_iso(tan θ; m_φ), m_φ² = cos²φ' m_u² + sin²φ' m_v² (φ' from u).
    m_u, m_v, a = 0.3, 0.1, 0.5
    theta, phi = 1.2, 1.0
    sx, sy = _slopes(theta, phi)
    m_phi = math.sqrt(math.cos(phi - a) ** 2 * m_u**2 + math.sin(phi - a) ** 2 * m_v**2)
    assert float(an.smith_lambda_beckmann_aniso(sx, sy, m_u, m_v, a)) == pytest.approx(
        float(mf.smith_lambda_beckmann(math.tan(theta) ** 2, m_phi)), rel=1e-12)


@pytest.mark.parametrize("a_u,a_v", [(0.03, 0.015), (0.2, 0.0021), (0.01, 0.01)])
def test_cycles_inputs_give_back_the_axes(a_u, a_v):
    # Cycles' formulas (docs/materials.md): Glossy α_x = r²/(1 + A), α_y = r²(1 + A); Principled with √(1 − 0.9A).
    r, A = an.glossy_anisotropy(a_u, a_v)
    assert r * r / (1 + A) == pytest.approx(a_u, rel=1e-12) and r * r * (1 + A) == pytest.approx(a_v, rel=1e-12)
    r, A = an.principled_anisotropy(a_u, a_v)
    aspect = math.sqrt(1 - 0.9 * A)
    assert r * r * r * r == pytest.approx(a_u * a_v, rel=1e-12)
    if a_u <= an.PRINCIPLED_RATIO_LIMIT * a_v:
        assert r * r / aspect == pytest.approx(a_u, rel=1e-12) and r * r * aspect == pytest.approx(a_v, rel=1e-12)
    else:
        assert A == 1.0
    assert an.cycles_rotation(390.0) == pytest.approx(30 / 360) and an.cycles_rotation(-90.0) == pytest.approx(0.75)
    with pytest.raises(ValueError):
        an.glossy_anisotropy(a_v * 0.5, a_v)
