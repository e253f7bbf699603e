"""fit_flat against an independent brute-force renderer (tests/truth/render.py, issue 23).

The images here are *not* drawn by the fit's own forward model (core/synthetic uses the same
tables and Gauss rules as the fit, so agreement with it is self-consistency). They come from
dense sub-pixel supersampling and a direct midpoint integration over the light disc, with
their own camera, Beckmann, Fresnel and Smith code. Tolerances are twice the accuracy that
docs/fit.md states, so each test fails when the pixel-footprint model is removed or mis-sized
or the light disc is mis-sized (docs/testing.md records which test caught which mutation).
"""

from __future__ import annotations

import functools
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from urushi.core import fit

_spec = importlib.util.spec_from_file_location("urushi_truth_render", Path(__file__).parents[1] / "truth" / "render.py")
truth = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(truth)

DEG = 0.0246
PAPER_M = [0.0015, 0.002222, 0.00287, 0.011236, 0.03]
LIGHT = 0.004  # 4 mm LED at 1160 mm
#: Light rings per m: enough that the renderer's own error is < 0.015 % (render.py's docstring).
RINGS = {0.0015: 16, 0.00287: 12, 0.011236: 6}


@functools.lru_cache(maxsize=None)
def image(m: float, light_radius_m: float = 0.0, physical: bool = False):
    rings = RINGS.get(m, 8)
    return truth.render_flat(m, deg_per_px=DEG, light_radius_m=light_radius_m, light_rings=rings, physical=physical)


def rel(a: float, b: float) -> float:
    return abs(a / b - 1.0)


@pytest.mark.parametrize("m", PAPER_M)
def test_point_light_fit_within_twice_the_documented_accuracy(m):
    # docs/fit.md: point light, no noise, error ≤ 0.04 % → tolerance 0.08 %
    res = fit.fit_flat(image(m), DEG, compare=False)
    assert rel(res.m, m) < 8e-4, res.m / m - 1


@pytest.mark.parametrize("m", sorted(RINGS))
def test_light_disc_fit_within_twice_the_documented_accuracy(m):
    # docs/fit.md: 4 mm disc, light model on: ≤ 0.07 % (profile), ≤ 0.03 % (2-D)
    img = image(m, LIGHT)
    prof = fit.fit_flat(img, DEG, light_radius_m=LIGHT, compare=False)
    assert prof.to_dict()["light_model"] and rel(prof.m, m) < 1.4e-3, prof.m / m - 1
    flat2d = fit.fit_flat(img, DEG, light_radius_m=LIGHT, method="2d", compare=False)
    assert rel(flat2d.m, m) < 6e-4, flat2d.m / m - 1


def test_light_model_off_bias_is_what_the_docs_state():
    # docs/fit.md: light model off at m = 0.0015 gives +34 %; the warning's estimate says so too
    off = fit.fit_flat(image(0.0015, LIGHT), DEG, light_radius_m=LIGHT, light_model=False, compare=False)
    assert 0.30 < off.m / 0.0015 - 1 < 0.38, off.m / 0.0015 - 1


def test_light_off_bias_estimate_is_the_actual_bias():
    # The estimate inverts the Gaussian-⊗-disc width the fit sees (core/fit/light_bias.py); the
    # old one, from the observed half width, said +14 % for +33 %.
    off = fit.fit_flat(image(0.0015, LIGHT), DEG, light_radius_m=LIGHT, light_model=False, compare=False)
    assert off.light_bias_estimate == pytest.approx(off.m / 0.0015 - 1, rel=0.25)


def test_footprint_off_is_biased_by_the_box_variance():
    # Without the footprint the fit attributes the pixel's box blur (variance 1/12 px²) to the
    # lobe: m high by ≈ 1/(24 σ²) = +0.68 % at m = 0.0015 (σ = 2.47 px).
    m = 0.0015
    off = fit.fit_flat(image(m), DEG, footprint=False, compare=False)
    sigma_px = m / math.sqrt(2.0) / math.radians(DEG)
    assert off.m / m - 1 == pytest.approx(1 / (24 * sigma_px ** 2), rel=0.15)


@pytest.mark.parametrize("m", [0.011236, 0.03])
def test_physical_amplitude_gives_f0_and_ior(m):
    # Fresnel (exact, unpolarized), height-correlated Smith G2 and 1/(4 cos cos) from the
    # renderer's own code; ior 1.5 → F0 = 0.04.
    res = fit.fit_flat(image(m, physical=True), DEG, amplitude="physical", compare=False)
    assert rel(res.m, m) < 8e-4, res.m / m - 1
    assert res.to_dict()["implied_f0"] == pytest.approx(0.04, rel=1e-3)
    assert res.to_dict()["implied_ior"] == pytest.approx(1.5, rel=5e-4)


@pytest.mark.parametrize("m", [0.00287, 0.011236])
def test_phong_and_gaussian_fits_match_beckmann_near_the_peak(m):
    # θ = 2φ: Phong cos^n θ and Gaussian exp(−p θ²) equal eq. 10 to O(m²) near the peak when
    # n = 1/(2m²), p = 1/(4m²); so on a Beckmann image their parameters follow from m and their
    # relative standard errors are twice m's (the same width, parameter ∝ m⁻²).
    img = image(m)
    noisy = img + np.random.default_rng(3).normal(0.0, 0.003 * img.max(), img.shape)
    beck = fit.fit_flat(noisy, DEG, compare=False)
    for model, scale in (("phong", 2.0), ("gaussian", 4.0)):
        res = fit.fit_flat(noisy, DEG, model=model, compare=False)
        assert res.m * scale * m * m == pytest.approx(1.0, abs=3e-3), model
        assert (res.m_stderr / res.m) / (beck.m_stderr / beck.m) == pytest.approx(2.0, rel=0.02), model
