"""Texture maps from a scan (core/maps, docs/maps.md) against synthetic truths with exact normals."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid  # numpy 1.26 (Blender 4.2's) has no np.trapezoid

from urushi.core.heightmap import make_heightmap
from urushi.core.maps import encode, files, make_maps, separation, tiling
from urushi.core.synthetic import surfaces, textured
from urushi.core.util.errors import UrushiInputError

PITCH = (2e-6, 2e-6)
COLS = np.arange(40, 216, 16)  # columns at least half a window from the border


def _column_R(R_map: np.ndarray) -> np.ndarray:
    return np.sqrt((R_map[:, COLS] ** 2).mean(axis=0))


def test_R_map_follows_roughness_that_changes_across_the_scan() -> None:
    s = textured.graded(R_left=0.02, R_right=0.08)
    truth = textured.graded_truth(s, COLS)[0]
    sep = separation.separate(s.normals, s.mask, s.pitch, separation.DEFAULT_WINDOW_M)
    # exact normals: the window's spread is a(x) within 3 % (the random texture's own scatter)
    assert np.max(np.abs(_column_R(sep.R_map) / truth - 1.0)) < 0.03
    # from the heights through pca normals: the same shape (the estimator's smoothing bias is one factor)
    got = _column_R(make_maps(make_heightmap(s.z, s.pitch), tileable="none", m_from="geometric").R)
    ratio = got / truth
    assert np.max(np.abs(ratio / ratio.mean() - 1.0)) < 0.05
    assert np.polyfit(COLS, got, 1)[0] > 0.8 * np.polyfit(COLS, truth, 1)[0]


def test_normal_map_holds_the_mesoscale_wave_attenuated_by_the_box() -> None:
    s = textured.graded(R_left=0.01, R_right=0.01, meso_slope=0.05, meso_wavelength=256e-6)
    sep = separation.separate(s.normals, s.mask, s.pitch, separation.DEFAULT_WINDOW_M)
    wx = sep.window_points[0]
    kh = 2 * math.pi * PITCH[0] / 256e-6
    dirichlet = math.sin(wx * kh / 2) / (wx * math.sin(kh / 2))  # box mean of cos over wx points
    slope_x = -sep.meso_normals[..., 0] / sep.meso_normals[..., 2]
    truth = dirichlet * textured.graded_truth(s, COLS)[1]
    got = slope_x[:, COLS].mean(axis=0)
    assert np.max(np.abs(got - truth)) < 0.002  # 4 % of the wave's slope; the fine texture's box mean
    # what the box passes is in the normal map (D² of the wave's slope variance S²/2), the rest within W
    # is microscale: R_micro² = R_fine² + (1 − D²)·S²/2 (interior columns)
    inner = sep.R_map[:, 30:-30] ** 2
    expected = 0.01 ** 2 + (1.0 - dirichlet ** 2) * 0.05 ** 2 / 2
    assert float(inner.mean()) == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("tileable, bound", [("periodic", 1e-3), ("mirror", 1e-3), ("none", 0.01)])
def test_spread_is_conserved_between_normal_and_R_maps(tileable: str, bound: float) -> None:
    r = surfaces.random_surface((128, 128), PITCH, 0.05, 8e-6)
    for window in (11, 51, 101):
        sep = make_maps(make_heightmap(r.z, r.pitch), window_m=window * 2e-6, tileable=tileable,
                        m_from="geometric").separation
        assert abs(sep["R_meso"] ** 2 + sep["R_micro"] ** 2 - sep["R_total"] ** 2) <= bound * sep["R_total"] ** 2


def test_brushed_surface_spreads_across_its_grooves() -> None:
    for angle in (0.0, 30.0, 125.0):
        s = textured.brushed(angle_deg=angle)
        sep = separation.separate(s.normals, s.mask, s.pitch, separation.DEFAULT_WINDOW_M)
        inner = (slice(30, -30), slice(30, -30))
        spread_dir = sep.angle_map_deg[inner]
        off = (spread_dir - s.description["spread_angle_deg"] + 90.0) % 180.0 - 90.0
        assert abs(np.median(off)) < 2.0
        assert np.median(sep.R_u_map[inner] / sep.R_v_map[inner]) > 2.5
        assert abs(sep.R_total / 0.06 - 1.0) < 1e-9


def test_periodic_tile_has_no_seam_and_keeps_the_fine_relief() -> None:
    s = textured.graded((64, 96), R_left=0.03, R_right=0.06)  # not periodic: a ramp of roughness
    z = s.z - s.z.mean()
    p = tiling.periodic_component(z)
    jump_before = np.abs(z[:, 0] - z[:, -1]).mean()
    jump_after = np.abs(p[:, 0] - p[:, -1]).mean()
    inner_step = np.abs(np.diff(p, axis=1)).mean()
    assert jump_after < 0.5 * jump_before and jump_after < 2.0 * inner_step
    # the fine relief (wavelengths under 20 points) is what the smooth part s leaves alone
    assert np.std(_high_pass(p)[8:-8, 8:-8] - _high_pass(z)[8:-8, 8:-8]) < 0.05 * np.std(_high_pass(z))


def _high_pass(a: np.ndarray) -> np.ndarray:
    fy, fx = np.meshgrid(np.fft.fftfreq(a.shape[0]), np.fft.fftfreq(a.shape[1]), indexing="ij")
    return a - np.real(np.fft.ifft2(np.fft.fft2(a) * (np.hypot(fx, fy) < 0.05)))


def test_mirror_tile_is_twice_the_size_and_symmetric() -> None:
    r = surfaces.random_surface((40, 50), PITCH, 0.04, 6e-6)
    ms = make_maps(make_heightmap(r.z, r.pitch), window_m=20e-6, tileable="mirror", m_from="geometric")
    assert ms.shape == (80, 100) and ms.size_m == pytest.approx((200e-6, 160e-6))
    assert np.allclose(ms.height, ms.height[:, ::-1]) and np.allclose(ms.height, ms.height[::-1])


def test_geometric_m_inverts_the_beckmann_spread() -> None:
    m = np.geomspace(1e-4, 0.5, 50)
    assert np.allclose(encode.m_geometric(np.sqrt(encode.beckmann_sin2(m))), m, rtol=1e-9, atol=0)
    # independent truth: E[sin²θ] by quadrature of the exponential distribution of t = tan²θ
    for mi in (0.01, 0.2, 0.6):
        t = np.linspace(0.0, 60.0 * mi * mi, 400001)
        f = np.exp(-t / mi ** 2) / mi ** 2 * t / (1.0 + t)
        assert float(encode.beckmann_sin2(np.array(mi))) == pytest.approx(trapezoid(f, t), rel=1e-6)


def test_m_and_roughness_maps_follow_the_calibration_and_builder() -> None:
    R = np.array([[0.01, 0.05, 0.2]])
    m, floored = encode.m_map(R, "calibration", _paper())
    assert floored == 1 and m[0, 0] == encode.M_FLOOR
    assert m[0, 1] == pytest.approx(-0.0023 + 0.0831 * 0.05)
    assert np.allclose(encode.roughness_map(m, "cook-torrance"), np.sqrt(m))
    from urushi.core.optics.ggx_match import ggx_alpha_for_beckmann

    alpha = ggx_alpha_for_beckmann(float(m[0, 2]))[0]
    assert encode.roughness_map(m, "principled")[0, 2] == pytest.approx(math.sqrt(alpha), rel=1e-4)


def _paper():
    from urushi.core.calibration.load import load_calibration

    return load_calibration(None)


def test_normals_encode_in_opengl_tangent_space() -> None:
    n = np.array([[0.3, -0.2, math.sqrt(1 - 0.13)]])
    rgb = encode.encode_normals(n)
    assert rgb[0, 1] < 0.5  # a normal towards −y has green below ½ (+Y up: OpenGL)
    assert np.allclose(encode.decode_normals(rgb), n)


def test_files_write_every_map_at_the_scan_pitch(tmp_path) -> None:
    from urushi.core.util.oiio import openimageio

    s = textured.graded((48, 64), R_left=0.03, R_right=0.05)
    ms = make_maps(make_heightmap(s.z, s.pitch), window_m=20e-6, tileable="periodic")
    written = files.write(ms, tmp_path)
    desc = files.read_description(tmp_path)
    assert desc["size_m"] == pytest.approx([128e-6, 96e-6]) and desc["pitch_m"] == [2e-6, 2e-6]
    assert desc["separation"]["window_points"] == [11, 11]
    assert desc["settings"]["calibration"]["c1"] == pytest.approx(0.0831)
    oiio = openimageio()
    inp = oiio.ImageInput.open(str(written["height"]))
    spec = inp.spec()
    pixels = inp.read_image("float")
    inp.close()
    assert (spec.width, spec.height) == (64, 48) and spec.format == oiio.FLOAT
    assert json.loads(spec.getattribute("urushi:maps"))["unit"] == "m"
    # the file's top row is the scan's last row: Blender's v = y / size
    assert np.allclose(np.asarray(pixels)[0, :, 0], ms.height[-1], atol=1e-12)


def test_bad_settings_are_one_line_errors() -> None:
    r = surfaces.random_surface((32, 32), PITCH, 0.04, 6e-6)
    hm = make_heightmap(r.z, r.pitch)
    for kwargs, flag in [({"window_m": 1e-3}, "--window-um"), ({"tileable": "twist"}, "--tileable"),
                         ({"m_from": "guess"}, "--m-from"), ({"detrend": "moving-average:11"}, "--detrend"),
                         ({"builder": "phong"}, "--builder")]:
        with pytest.raises(UrushiInputError, match=flag):
            make_maps(hm, **kwargs)
