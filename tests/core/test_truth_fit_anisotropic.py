"""``fit_flat(..., anisotropic=True)`` against independent truth: tests/truth/render.py's brute-force renderer
(its own camera and stretched eq. 10, dense sub-pixel and light-disc integration; no code shared with core/fit)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from urushi.core import fit

_spec = importlib.util.spec_from_file_location("urushi_truth_render", Path(__file__).parents[1] / "truth" / "render.py")
truth = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(truth)


def _angle_diff(a: float, b: float) -> float:
    return (a - b + 90.0) % 180.0 - 90.0


@pytest.mark.parametrize("m_u,m_v,angle,deg", [(0.011, 0.005, 25.0, 0.05), (0.03, 0.012, -60.0, 0.1)])
def test_point_light_within_twice_the_measured_error(m_u, m_v, angle, deg):
    """Measured: m_u −0.0008 %, m_v −0.004 / −0.005 %, angle < 2e-5° (256², point light); asserted 0.01 %, 1e-3°."""
    img = truth.render_flat(m_u, m_v=m_v, angle_deg=angle, width=256, height=256, deg_per_px=deg)
    res = fit.fit_flat(img, deg, anisotropic=True).anisotropic
    assert res.m_u == pytest.approx(m_u, rel=1e-4) and res.m_v == pytest.approx(m_v, rel=1e-4)
    assert abs(_angle_diff(res.angle_deg, angle)) < 1e-3


def test_light_disc_within_twice_the_measured_error():
    """4 mm disc, a coarse render (4 rings × 8 angles, 4² sub-pixels, 128²) to keep the test short: measured
    m_u −0.0013 %, m_v −0.011 % (the renderer's own coarseness: −0.0024 % at 8 rings and 8² sub-pixels),
    angle 5e-6°; asserted 0.03 %, 1e-3°."""
    img = truth.render_flat(0.03, m_v=0.012, angle_deg=-60.0, width=128, height=128, deg_per_px=0.1,
                            light_radius_m=0.004, light_rings=4, light_angles=8, supersample=4)
    res = fit.fit_flat(img, 0.1, light_radius_m=0.004, anisotropic=True).anisotropic
    assert res.m_u == pytest.approx(0.03, rel=3e-4) and res.m_v == pytest.approx(0.012, rel=3e-4)
    assert abs(_angle_diff(res.angle_deg, -60.0)) < 1e-3


def test_equal_axes_reproduce_the_isotropic_reference():
    """m_v = m: the renderer's anisotropic path is its eq. 10 image (so the two paths agree)."""
    import numpy as np

    iso = truth.render_flat(0.011, width=64, height=64, deg_per_px=0.1)
    an = truth.render_flat(0.011, m_v=0.011, angle_deg=40.0, width=64, height=64, deg_per_px=0.1)
    np.testing.assert_allclose(an, iso, rtol=1e-12, atol=1e-300)
