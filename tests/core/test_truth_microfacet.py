"""Cook–Torrance BRDF of core/optics/microfacet.py against the renderer for tests (issue 23).

``tests/truth/render.py`` has its own Beckmann (eq. 10), exact Fresnel and Smith Λ; the BRDF
is D F G2 / (4 cos θ_l cos θ_v) with D = eq. 10 / π. Also the horizon: a light or a viewer
below the surface reflects nothing (a surviving mutant of `make mutate` let a viewer below
the horizon through).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from urushi.core.optics.microfacet import cook_torrance_specular

_spec = importlib.util.spec_from_file_location("urushi_truth_render", Path(__file__).parents[1] / "truth" / "render.py")
truth = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(truth)


def direction(theta_deg: float, phi_deg: float) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


@pytest.mark.parametrize("m", [0.003, 0.02, 0.3])
@pytest.mark.parametrize("theta_l,theta_v,phi", [(0.0, 0.1, 0.0), (15.0, 15.2, 180.0), (40.0, 35.0, 170.0),
                                                 (70.0, 60.0, 200.0)])
def test_cook_torrance_equals_the_independent_formula(m, theta_l, theta_v, phi):
    n = np.array([0.0, 0.0, 1.0])
    l, v = direction(theta_l, 0.0), direction(theta_v, phi)
    h = l + v
    tan2 = lambda d: (d[0] ** 2 + d[1] ** 2) / d[2] ** 2  # noqa: E731
    d = truth.beckmann_eq10(np.array(tan2(h)), m) / math.pi
    f = truth.fresnel_unpolarized(np.array(l @ h / np.linalg.norm(h)), 1.5)
    g2 = 1.0 / (1.0 + truth.smith_lambda_beckmann(np.array(tan2(l)), m) + truth.smith_lambda_beckmann(np.array(tan2(v)), m))
    want = float(d * f * g2 / (4.0 * l[2] * v[2]))
    got = float(cook_torrance_specular(n, l, v, m, ior=1.5))
    assert got == pytest.approx(want, rel=1e-10, abs=1e-300)


@pytest.mark.parametrize("below", ["light", "viewer", "both"])
def test_nothing_is_reflected_from_below_the_horizon(below):
    n = np.array([0.0, 0.0, 1.0])
    up, down = direction(20.0, 0.0), direction(100.0, 180.0)  # 10° below the horizon
    l = down if below in ("light", "both") else up
    v = down if below in ("viewer", "both") else direction(25.0, 180.0)
    assert float(cook_torrance_specular(n, l, v, 0.3, ior=1.5)) == 0.0


def test_schlick_and_fresnel_against_their_formulas():
    from urushi.core.optics.microfacet import fresnel_dielectric, fresnel_schlick

    c = np.array([1.0, 0.9, 0.5, 0.2, 0.05])
    # Schlick (1994): F0 + (1 − F0)(1 − cos)^5
    assert fresnel_schlick(c, 0.04) == pytest.approx(0.04 + 0.96 * (1 - c) ** 5, rel=1e-14)
    # exact unpolarized dielectric, the renderer's own Cook–Torrance form
    assert fresnel_dielectric(c, 1.5) == pytest.approx(truth.fresnel_unpolarized(c, 1.5), rel=1e-12)


def test_log_cos_is_minus_infinity_from_90_degrees_on():
    from urushi.core.optics.microfacet import log_cos

    theta = np.array([0.0, 1e-8, 0.3, 1.5, 0.5 * math.pi, 1.6, 2.5, -1.6])
    got = log_cos(theta)
    assert got[[0, 2, 3]] == pytest.approx(np.log(np.cos(theta[[0, 2, 3]])), rel=1e-12, abs=1e-30)
    assert got[1] == pytest.approx(-0.5e-16, rel=1e-9)  # −θ²/2: where cos θ rounds to 1
    assert np.all(got[4:] == -np.inf)


@pytest.mark.parametrize("eta", [1.1, 1.5, 0.8])
def test_fresnel_for_any_relative_index_and_total_internal_reflection(eta):
    from urushi.core.optics.microfacet import fresnel_dielectric

    c = np.linspace(0.02, 1.0, 25)
    g2 = eta * eta - 1.0 + c * c
    inside = g2 > 0
    assert fresnel_dielectric(c[inside], eta) == pytest.approx(truth.fresnel_unpolarized(c[inside], eta), rel=1e-12)
    assert np.all(fresnel_dielectric(c[~inside], eta) == 1.0)  # total internal reflection (η < 1, grazing)


def test_smith_g1_and_the_lobe_derivative_in_the_far_tail():
    from urushi.core.optics.microfacet import get_lobe, smith_g1_beckmann

    t2 = np.array([1e-4, 0.01, 0.3, 2.0])
    want = 1.0 / (1.0 + truth.smith_lambda_beckmann(t2, 0.2))
    assert smith_g1_beckmann(t2, 0.2) == pytest.approx(want, rel=1e-12)
    # where the lobe is 0 (far tail, φ = 90° with tan² = ∞) its derivative is 0, not 0·∞ = NaN
    d = get_lobe("beckmann").d_paper_dp(np.array([0.0, 1.0, np.inf]), 0.001)
    assert np.all(np.isfinite(d)) and d[1] == 0.0 and d[2] == 0.0
