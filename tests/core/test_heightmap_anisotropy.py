"""Anisotropic R (issue 19): R_u, R_v, angle and anisotropy against synthetic truths with exact normals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.heightmap import statistics as St
from urushi.core.synthetic import surfaces as S


def _rotated(theta: float, slopes=(0.08, 0.03), shape=(241, 241)) -> S.Surface:
    """Sums of sinusoids with RMS slope slopes[0] along direction θ and slopes[1] across it."""
    comps = []
    for (lam, phase), s_along, s_across in (((60e-6, 0.3), slopes[0], slopes[1]), ((90e-6, 1.1), slopes[0], slopes[1])):
        # slope amplitude A·k = s per wave: RMS s/√2 each, two waves per direction give RMS s
        comps.append((s_along * lam / (2 * math.pi), lam, theta, phase))
        comps.append((s_across * 1.3 * lam / (2 * math.pi), lam * 1.3, theta + 90.0, phase + 0.7))
    return S.sinusoids(shape, components=comps)


def _axis_diff(a: float, b: float) -> float:
    """Difference of two axis directions in degrees (180° periodic)."""
    return abs((a - b + 90.0) % 180.0 - 90.0)


def _truth(surf: S.Surface) -> St.Spread:
    return St.spread(surf.normals, surf.mask)  # the definition applied to the exact normals


@pytest.mark.parametrize("theta", [0.0, 30.0, 120.0, 165.0])
@pytest.mark.parametrize("estimator", ["pca", "gradient", "plane3x3"])
def test_R_u_R_v_and_angle_follow_the_exact_normals(theta: float, estimator: str) -> None:
    surf = _rotated(theta)
    truth = _truth(surf)
    assert truth.R_u / truth.R_v == pytest.approx(0.08 / 0.03, rel=0.02)  # the construction's two slopes
    assert _axis_diff(truth.angle_deg, theta) < 0.5
    res = heightmap.roughness(surf.z, surf.pitch, detrend="none", normals=estimator, keep_arrays=False)
    assert res.R_u == pytest.approx(truth.R_u, rel=0.01) and res.R_v == pytest.approx(truth.R_v, rel=0.01)
    assert _axis_diff(res.anisotropy_angle_deg, truth.angle_deg) < 1.0
    assert res.anisotropy == pytest.approx(res.R_u / res.R_v)
    assert res.R_u ** 2 + res.R_v ** 2 == pytest.approx(res.R ** 2, rel=1e-15, abs=0)


def test_isotropic_surface_has_anisotropy_near_one_and_a_profile_is_infinite() -> None:
    iso = S.random_surface((301, 301), target_R=0.06, correlation_length=15e-6, seed=5)
    res = heightmap.roughness(iso.z, iso.pitch, detrend="none", keep_arrays=False)
    assert 1.0 <= res.anisotropy < 1.1 and res.isotropic and 0 < res.anisotropy_stderr < 0.1
    aniso = heightmap.roughness(_rotated(30.0).z, 2e-6, detrend="none", keep_arrays=False)
    assert aniso.isotropic is False and aniso.anisotropy - 1 > 10 * aniso.anisotropy_stderr
    x, _ = S.coordinates((50, 60), (2e-6, 2e-6))
    ridges = 1e-7 * np.sin(2 * math.pi * x / 40e-6)  # brushed: slopes along x only
    one_d = heightmap.roughness(ridges, 2e-6, detrend="none", normals="gradient", keep_arrays=False)
    assert one_d.R_v < 1e-12 * one_d.R_u and one_d.anisotropy > 1e12 and one_d.anisotropy_angle_deg == 0.0


def test_anisotropy_is_in_the_json_with_the_basis_named() -> None:
    res = heightmap.roughness(_rotated(45.0, shape=(81, 81)).z, 2e-6, detrend="plane", keep_arrays=False)
    out = res.to_dict()
    assert {"R_u", "R_v", "anisotropy_angle_deg", "anisotropy", "anisotropy_stderr", "isotropic", "R_tie_range",
            "R_tie_choice"} <= set(out)
    assert "projected" in out["settings"]["anisotropy_basis"]
