"""The forward model's parts against their integrals (issue 23): pixel footprint and light disc.

``footprint_offsets(n)`` is an n-point Gauss–Legendre product rule on the pixel's box and
``disk_rule(rings, angles)`` a Gauss rule in ρ² times equally spaced angles on the unit disc.
Their moments are compared with the closed-form integrals, exact up to the degree each rule
claims and *not* beyond it (so a rule of the wrong order or size fails), and the light's
points are checked to span a disc of the stated radius.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from urushi.core.capture.geometry import disk_rule, footprint_offsets, light_samples


def box_moment(p: int) -> float:
    """∫_{-½}^{½} x^p dx: 0 for odd p, (½)^p / (p + 1) for even p."""
    return 0.0 if p % 2 else float(Fraction(1, 2 ** p) / (p + 1))


def disc_moment(p: int, q: int) -> float:
    """(1/π) ∬_{ρ≤1} a^p b^q da db = 2/(p + q + 2) · (1/2π) ∫ cos^p sin^q dα (0 unless p, q even)."""
    if p % 2 or q % 2:
        return 0.0
    angular = math.gamma((p + 1) / 2) * math.gamma((q + 1) / 2) / (math.pi * math.gamma((p + q + 2) / 2))
    return 2.0 / (p + q + 2) * angular


@pytest.mark.parametrize("order", [1, 2, 3, 5, 8])
def test_footprint_moments_exact_to_degree_2n_minus_1(order):
    dx, dy, w = footprint_offsets(order)
    assert dx.size == order * order and w.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.abs(dx) < 0.5) and np.all(np.abs(dy) < 0.5)
    for p in range(2 * order):
        for q in range(2 * order):
            got = float(np.sum(w * dx ** p * dy ** q))
            assert got == pytest.approx(box_moment(p) * box_moment(q), abs=1e-14), (p, q)
    # degree 2n is not integrated exactly: the rule really has order n (the variance is 1/12 px²)
    got = float(np.sum(w * dx ** (2 * order)))
    assert abs(got - box_moment(2 * order)) > 1e-12 * box_moment(2 * order)
    # the box's variance 1/12 px² (the blur the footprint adds) from 2 points per axis on
    expected = 0.0 if order == 1 else 1.0 / 12.0
    assert float(np.sum(w * dx * dx)) == pytest.approx(expected, rel=1e-13, abs=1e-17)


@pytest.mark.parametrize("rings,angles", [(1, 4), (2, 6), (3, 8), (5, 12), (10, 22)])
def test_disk_rule_moments_against_the_disc_integrals(rings, angles):
    a, b, w = disk_rule(rings, angles)
    assert w.sum() == pytest.approx(1.0, abs=1e-14) and np.all(np.hypot(a, b) < 1.0)
    for p in range(12):
        for q in range(12):
            # exact when the angular degree p + q < angles and the radial degree (p + q)/2 ≤ 2 rings − 1
            if p + q < angles and (p + q) // 2 <= 2 * rings - 1:
                got = float(np.sum(w * a ** p * b ** q))
                assert got == pytest.approx(disc_moment(p, q), abs=1e-13), (p, q)
    # the variance of a uniform disc of unit radius is ¼ per axis (what the light's blur needs)
    assert float(np.sum(w * a * a)) == pytest.approx(0.25, rel=1e-13)
    # and ρ^(4 rings) is beyond the radial Gauss rule
    s2r = float(np.sum(w * (a * a + b * b) ** (2 * rings)))
    assert abs(s2r * (2 * rings + 1) - 1.0) > 1e-12


@pytest.mark.parametrize("shape", ["disk", "sphere"])
def test_light_samples_span_a_disc_of_the_stated_radius(shape):
    d, r = 1.16, 0.004
    center = np.array([0.0, 0.0, d])
    pts, w = light_samples(center, r, 6, 14, shape)
    off = pts - center
    assert np.allclose(off[:, 2], 0.0, atol=1e-15)  # in the plane facing the sample
    radius = r / math.sqrt(1 - (r / d) ** 2) if shape == "sphere" else r  # same cone of directions
    assert np.sum(w[:, None] * off, axis=0) == pytest.approx(np.zeros(3), abs=1e-15)
    # uniform disc of radius R: ⟨x²⟩ = ⟨y²⟩ = R²/4, ⟨ρ⁴⟩ = R⁴/3
    assert float(np.sum(w * off[:, 0] ** 2)) == pytest.approx(radius ** 2 / 4, rel=1e-12)
    assert float(np.sum(w * off[:, 1] ** 2)) == pytest.approx(radius ** 2 / 4, rel=1e-12)
    assert float(np.sum(w * np.sum(off ** 2, axis=1) ** 2)) == pytest.approx(radius ** 4 / 3, rel=1e-12)
    assert np.max(np.linalg.norm(off, axis=1)) < radius


def test_point_light_is_one_point_at_the_centre():
    pts, w = light_samples((0.1, 0.0, 1.0), 0.0, 4, 8)
    assert pts.tolist() == [[0.1, 0.0, 1.0]] and w.tolist() == [1.0]


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (0.02, 0.0, 1.0), (0.0, 0.02, 1.0), (-0.01, 0.015, 1.0)])
def test_flat_tan2_about_a_tilted_normal_from_an_independent_pinhole(normal):
    from urushi.core.capture.geometry import flat_tan2

    w, h, deg, d = 9, 7, 0.5, 1.16
    f = 1.0 / math.tan(math.radians(deg))
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    p = np.stack([(xs - (w - 1) / 2) * d / f, ((h - 1) / 2 - ys) * d / f, np.zeros_like(xs)], axis=-1)
    half = np.array([0.0, 0.0, d]) - p  # co-located light: h ∝ v
    n = np.asarray(normal) / np.linalg.norm(normal)
    cos = half @ n
    sin2 = np.sum(np.cross(half, n) ** 2, axis=-1)
    assert flat_tan2(w, h, deg, d, normal=normal) == pytest.approx(sin2 / cos ** 2, rel=1e-10, abs=1e-20)


def test_light_defaults_and_shape_names():
    from urushi.core.capture.geometry import light_position

    assert light_position(1.3).tolist() == [0.0, 0.0, 1.3]  # untilted: straight above
    for bad in ("box", "torus", "Disk"):
        with pytest.raises(ValueError, match="light shape"):
            light_samples((0.0, 0.0, 1.0), 0.004, 2, 6, bad)
