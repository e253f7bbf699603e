"""Microfacet functions against closed forms, integrals, and extreme arguments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from urushi.core.optics import microfacet as mf

M_VALUES = st.floats(min_value=1e-5, max_value=1.0)
ANGLES = st.floats(min_value=0.0, max_value=math.pi / 2)


def tan2_of(phi):
    return mf.tan2_from_components(np.sin(phi), 0.0, np.cos(phi))


def test_tan2_from_components_tiny_angle_keeps_digits():
    phi = 1e-9
    t = mf.tan2_from_components(math.sin(phi), 0.0, math.cos(phi))
    assert t == pytest.approx(math.tan(phi) ** 2, rel=1e-12)
    # The 1 - cos² route loses everything here: show the function is not that.
    assert (1 - math.cos(phi) ** 2) / math.cos(phi) ** 2 == 0.0


def test_beckmann_paper_matches_eq10_directly():
    m, phi = 0.05, np.linspace(0, 0.3, 31)
    direct = np.exp(-(np.tan(phi) / m) ** 2) / (m**2 * np.cos(phi) ** 4)
    np.testing.assert_allclose(mf.beckmann_paper(np.tan(phi) ** 2, m), direct, rtol=1e-12)
    assert mf.beckmann_paper(0.0, m) == pytest.approx(1 / m**2)
    np.testing.assert_allclose(mf.beckmann_ndf(np.tan(phi) ** 2, m), direct / math.pi, rtol=1e-12)


@pytest.mark.parametrize("m", [1e-3, 0.05, 0.3, 1.0])
@pytest.mark.parametrize("ndf,arg", [(mf.beckmann_ndf, "m"), (mf.ggx_ndf, "alpha")])
def test_ndf_normalized(m, ndf, arg):
    # ∫ D cosθ dω = 2π ∫ D(θ) cosθ sinθ dθ = 1; integrate in u = tanθ/m for tiny m.
    def integrand(u):
        t = (u * m) ** 2
        cos2 = 1 / (1 + t)
        # dω cosθ = 2π sinθ cosθ dθ; sinθ cosθ dθ = tanθ cos⁴θ dtanθ... use θ directly
        return ndf(t, m) * 2 * math.pi * (u * m) * cos2**2 * m

    total, _ = integrate.quad(integrand, 0, np.inf, limit=200)
    assert total == pytest.approx(1.0, rel=1e-6)


def test_ggx_paper_eq11_and_limit():
    m, phi = 0.1, np.linspace(0, 1.2, 13)
    t = np.tan(phi) ** 2
    direct = m**2 / (np.cos(phi) ** 4 * (m**2 + t) ** 2)
    np.testing.assert_allclose(mf.ggx_paper(t, m), direct, rtol=1e-12)
    assert mf.ggx_paper(np.inf, m) == pytest.approx(m**2)


def test_phong_and_gaussian():
    theta = np.array([0.0, 1e-7, 0.1, 1.0, math.pi / 2, 2.0])
    p = mf.phong(theta, 50.0)
    np.testing.assert_allclose(p[:4], np.cos(theta[:4]) ** 50, rtol=1e-12)
    assert p[4] == 0.0 and p[5] == 0.0
    # tiny angle: cos^m with m huge, log cos from sin² keeps the digits
    assert mf.phong(1e-6, 1e10) == pytest.approx(math.exp(-1e10 * 0.5e-12), rel=1e-9)
    np.testing.assert_allclose(mf.gaussian_lobe(theta, 3.0), np.exp(-3 * theta**2))


def test_smith_lambda_beckmann_closed_form():
    m, theta = 0.3, np.array([0.8, 1.3])
    a = 1 / (m * np.tan(theta))
    from scipy.special import erf

    expect = (erf(a) - 1) / 2 + np.exp(-a * a) / (2 * a * math.sqrt(math.pi))
    np.testing.assert_allclose(mf.smith_lambda_beckmann(np.tan(theta) ** 2, m), expect, rtol=1e-8)
    # Large a, where the textbook form cancels: asymptotic series e^{-a²}/(4a³√π)(1 - 3/(2a²) + 15/(4a⁴))
    a = 20.0
    series = math.exp(-a * a) / (4 * a**3 * math.sqrt(math.pi)) * (1 - 3 / (2 * a * a) + 15 / (4 * a**4))
    assert mf.smith_lambda_beckmann((1 / (a * m)) ** 2, m) == pytest.approx(series, rel=1e-6)
    assert mf.smith_lambda_beckmann(0.0, m) == 0.0
    assert mf.smith_lambda_beckmann(np.inf, m) == np.inf
    assert mf.smith_g1_beckmann(np.inf, m) == 0.0


def test_smith_lambda_ggx_closed_form_and_g2():
    a, t = 0.4, np.array([1e-12, 0.5, 30.0])
    expect = (np.sqrt(1 + a * a * t) - 1) / 2
    np.testing.assert_allclose(mf.smith_lambda_ggx(t[1:], a), expect[1:], rtol=1e-12)
    assert mf.smith_lambda_ggx(t[0], a) == pytest.approx(a * a * t[0] / 4, rel=1e-9)
    assert mf.smith_g2_height_correlated(0.5, 0.25) == pytest.approx(1 / 1.75)
    assert mf.smith_g1_ggx(0.5, a) == pytest.approx(1 / (1 + expect[1]))


def test_fresnel():
    assert mf.fresnel_dielectric(1.0, 1.5) == pytest.approx(0.04)
    assert mf.fresnel_dielectric(0.0, 1.5) == pytest.approx(1.0)
    assert mf.fresnel_dielectric(0.5, 1 / 1.5) == 1.0  # total internal reflection
    # Brewster angle: Rp = 0 there, so F = Rs/2
    tb = math.atan(1.5)
    ci, st_ = math.cos(tb), math.sin(tb)
    ct = math.sqrt(1 - (st_ / 1.5) ** 2)
    rs = ((ci - 1.5 * ct) / (ci + 1.5 * ct)) ** 2
    assert mf.fresnel_dielectric(ci, 1.5) == pytest.approx(rs / 2, rel=1e-12)
    assert mf.fresnel_schlick(1.0, 0.04) == pytest.approx(0.04)
    assert mf.fresnel_schlick(0.0, 0.04) == pytest.approx(1.0)
    assert mf.f0_from_ior(1.5) == pytest.approx(0.04)
    assert mf.ior_from_f0(mf.f0_from_ior(1.53)) == pytest.approx(1.53)


@pytest.mark.parametrize("fn,dfn", [(mf.log_beckmann_paper, mf.d_log_beckmann_paper_dm),
                                    (mf.beckmann_paper, mf.LOBES["beckmann"].d_paper_dp),
                                    (mf.log_ggx_paper, mf.d_log_ggx_paper_dm),
                                    (mf.ggx_paper, mf.LOBES["ggx"].d_paper_dp),
                                    (mf.smith_lambda_beckmann, mf.d_smith_lambda_beckmann_dm),
                                    (mf.smith_lambda_ggx, mf.d_smith_lambda_ggx_dm)])
@pytest.mark.parametrize("m", [0.002, 0.05, 0.5])
def test_derivatives_match_finite_differences(fn, dfn, m):
    t = np.array([0.0, 0.3, 1.0, 2.5]) * m * m + np.array([0, 0, 0, 0.1])
    h = m * 1e-6
    numeric = (fn(t, m + h) - fn(t, m - h)) / (2 * h)
    np.testing.assert_allclose(dfn(t, m), numeric, rtol=1e-5, atol=1e-9 * np.abs(numeric).max())


def test_cook_torrance_specular_matches_hand_formula():
    n = np.array([0.0, 0.0, 1.0])
    l = np.array([math.sin(0.3), 0.0, math.cos(0.3)])
    v = np.array([-math.sin(0.2), 0.1, math.cos(0.2)])
    v = v / np.linalg.norm(v)
    m, ior = 0.2, 1.5
    h = (l + v) / np.linalg.norm(l + v)
    th = math.acos(h[2])
    d = math.exp(-(math.tan(th) / m) ** 2) / (math.pi * m * m * math.cos(th) ** 4)
    lam = lambda w: mf.smith_lambda_beckmann(math.tan(math.acos(w[2])) ** 2, m)  # noqa: E731
    g = 1 / (1 + lam(l) + lam(v))
    f = mf.fresnel_dielectric(float(l @ h), ior)
    expect = f * d * g / (4 * l[2] * v[2])
    assert mf.cook_torrance_specular(n, l, v, m, ior) == pytest.approx(expect, rel=1e-10)
    # below the horizon: 0; arrays broadcast
    below = np.array([0.0, 0.6, -0.8])
    out = mf.cook_torrance_specular(n, np.stack([l, below]), v, m, ior, distribution="ggx")
    assert out.shape == (2,) and out[0] > 0 and out[1] == 0.0
    with pytest.raises(ValueError):
        mf.cook_torrance_specular(n, l, v, m, ior, distribution="phong")


def test_cook_torrance_white_furnace_energy_bound():
    # Single scattering loses energy, never creates it: albedo ≤ 1 (with F = 1 via huge ior).
    m = 0.3
    v = np.array([0.0, 0.0, 1.0])
    th = np.linspace(0, math.pi / 2, 400, endpoint=False) + math.pi / 800
    ph = np.linspace(0, 2 * math.pi, 200, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    f = mf.cook_torrance_specular(np.array([0, 0, 1.0]), l, v, m, 1e6)
    albedo = np.sum(f * np.cos(T) * np.sin(T)) * (th[1] - th[0]) * (ph[1] - ph[0])
    assert 0.9 < albedo <= 1.0


@settings(max_examples=300, deadline=None)
@given(m=M_VALUES, phi=ANGLES)
def test_everything_finite_over_the_valid_range(m, phi):
    t = tan2_of(phi)
    for fn in (mf.beckmann_paper, mf.beckmann_ndf, mf.ggx_paper, mf.ggx_ndf,
               mf.smith_g1_beckmann, mf.smith_g1_ggx, mf.LOBES["beckmann"].d_paper_dp, mf.LOBES["ggx"].d_paper_dp):
        val = fn(t, m)
        assert np.isfinite(val) and val >= 0 or fn in (mf.LOBES["beckmann"].d_paper_dp, mf.LOBES["ggx"].d_paper_dp)
        assert np.isfinite(val)
    lb = mf.log_beckmann_paper(t, m)
    # (1+t)² e^{-t/m²} peaks at t = 0 for m ≤ 1/√2, at t = 2m² − 1 above
    t_peak = max(0.0, 2 * m * m - 1)
    assert not np.isnan(lb) and lb <= mf.log_beckmann_paper(t_peak, m) + 1e-12
    lam = mf.smith_lambda_beckmann(t, m)
    assert lam >= 0 and not np.isnan(lam)


@settings(max_examples=200, deadline=None)
@given(m=M_VALUES, u=st.floats(min_value=0.0, max_value=6.0))
def test_beckmann_log_domain_accuracy_near_peak(m, u):
    # tan φ = u·m: f·m² = (1+t)² exp(-u²) must be exact even when 1/m² = 1e10.
    t = (u * m) ** 2
    expect = (1 + t) ** 2 * math.exp(-u * u)
    assert mf.beckmann_paper(t, m) * m * m == pytest.approx(expect, rel=1e-12)


# --------------------------------------------------------------------------- the lobe registry

@pytest.mark.parametrize("name", list(mf.LOBES))
def test_registry_lobe_derivative_and_width(name) -> None:
    lobe = mf.LOBES[name]
    p = float(lobe.from_width(0.02))
    t = np.array([0.0, 1e-6, 1e-4, 4e-4, 1e-3])
    # ∂f/∂p against a central difference in p.
    h = 1e-6 * p
    fd = (lobe.paper(t, p + h) - lobe.paper(t, p - h)) / (2 * h)
    assert np.allclose(lobe.d_paper_dp(t, p), fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
    # from_width: the log lobe falls like Beckmann's (−tan²/m²) near the peak; GGX keeps the
    # paper's m (eq. 11), whose log falls twice as fast there (−2 tan²/m²).
    tiny = 1e-8
    slope = (lobe.log_paper(tiny, p) - lobe.log_paper(0.0, p)) / tiny
    assert slope == pytest.approx((2.0 if name == "ggx" else 1.0) * (-1.0 / 0.02 ** 2 + 2.0), rel=2e-3)


@pytest.mark.parametrize("name", ["beckmann", "ggx"])
def test_registry_split_and_smith_shortcut(name) -> None:
    lobe = mf.get_lobe(name, microfacet=True)
    t = np.geomspace(1e-8, 1e3, 40)
    for m in (1e-4, 0.02, 0.9):
        split = lobe.m_free(t) + lobe.log_ndf_m_part(t, m) - math.log(math.pi)
        assert np.allclose(split, lobe.log_ndf(t, m), rtol=1e-13, atol=1e-12)
        # Below the threshold the Smith term is 1 to double precision (fast paths skip it).
        edge = lobe.lambda_negligible / (m * m)
        assert float(lobe.smith_lambda(np.array([edge]), m)[0]) < 1e-17
    assert mf.LOBES["beckmann"].microfacet and not mf.LOBES["phong"].microfacet
    with pytest.raises(ValueError, match="use one of"):
        mf.get_lobe("cauchy")
