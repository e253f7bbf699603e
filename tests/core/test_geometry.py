"""Capture geometry: docs/design.md conventions and half-vector tan² of the flat capture."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core.capture import geometry as geo


def test_focal_px_and_fov():
    f = geo.focal_px_from_deg_per_px(0.0246)
    assert f == pytest.approx(1 / math.tan(math.radians(0.0246)))
    assert f == pytest.approx(2329.1, abs=0.1)
    with pytest.raises(ValueError):
        geo.focal_px_from_deg_per_px(0.0)


def test_positions_follow_design():
    np.testing.assert_allclose(geo.camera_position(2.0, math.radians(30)), [1.0, 0, 2 * math.cos(math.radians(30))])
    np.testing.assert_allclose(geo.light_position(2.0, math.radians(30)), [-1.0, 0, 2 * math.cos(math.radians(30))])


def test_camera_basis_straight_above_sees_x_right_y_up():
    right, up, fwd = geo.camera_basis(geo.camera_position(1.0))
    np.testing.assert_allclose(right, [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(up, [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(fwd, [0, 0, -1], atol=1e-15)
    right, up, fwd = geo.camera_basis(geo.camera_position(1.0, math.radians(40)))
    np.testing.assert_allclose(np.cross(fwd, up), right)
    assert abs(right @ up) < 1e-15 and up[1] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        geo.camera_basis((0, 1, 0))


def test_pixel_rays_row0_top():
    rays = geo.pixel_rays(4, 3, 100.0)
    assert rays.shape == (3, 4, 3)
    assert rays[0, 0, 1] > 0 and rays[2, 0, 1] < 0  # row 0 looks up (+v)
    assert rays[0, 0, 0] < 0 and rays[0, 3, 0] > 0
    np.testing.assert_allclose(rays[1, :, 1], 0.0)  # odd height: middle row on the axis
    assert rays[0, 0, 2] == 100.0


def test_flat_points_top_left_pixel_is_minus_x_plus_y():
    pts = geo.flat_points(5, 5, 0.1, 1.0)
    assert pts[0, 0, 0] < 0 and pts[0, 0, 1] > 0
    np.testing.assert_allclose(pts[..., 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(pts[2, 2], [0, 0, 0], atol=1e-15)


def test_colocated_tan2_is_viewing_angle():
    w = h = 64
    deg = 0.0246
    t = geo.flat_tan2(w, h, deg, 1.16)
    f = geo.focal_px_from_deg_per_px(deg)
    y, x = np.mgrid[0:h, 0:w]
    u, v = x - (w - 1) / 2, (h - 1) / 2 - y
    np.testing.assert_allclose(t, (u * u + v * v) / f**2, rtol=1e-12)
    # distance does not matter for the co-located camera
    np.testing.assert_allclose(geo.flat_tan2(w, h, deg, 0.3), t, rtol=1e-12)


def test_offset_light_half_vector_against_hand_computation():
    light = np.array([0.05, -0.02, 1.1])
    x, y = np.array([3.0, 40.0]), np.array([7.0, 60.0])
    t = geo.flat_tan2(64, 64, 0.05, 1.0, light=light, x=x, y=y)
    pts = geo.flat_points(64, 64, 0.05, 1.0, x=x, y=y)
    cam = np.array([0, 0, 1.0])
    for k in range(2):
        v = (cam - pts[k]) / np.linalg.norm(cam - pts[k])
        l_ = (light - pts[k]) / np.linalg.norm(light - pts[k])
        hh = (v + l_) / np.linalg.norm(v + l_)
        assert t[k] == pytest.approx(np.tan(np.arccos(hh[2])) ** 2, rel=1e-8)


def test_tilted_normal_moves_the_minimum_to_the_peak():
    w = h = 101
    n = geo.normal_from_peak(w, h, 0.05, 1.0, (62.3, 41.7))
    t = geo.flat_tan2(w, h, 0.05, 1.0, normal=n, x=np.array([62.3]), y=np.array([41.7]))
    assert t[0] < 1e-24
    tt = geo.flat_tan2(w, h, 0.05, 1.0, normal=n)
    assert np.unravel_index(np.argmin(tt), tt.shape) == (42, 62)
