"""R from height maps against analytic truth (paper §3, eqs. 1–7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core import heightmap
from urushi.core.util.errors import UrushiInputError
from urushi.core.heightmap import normals as N
from urushi.core.heightmap import statistics as St
from urushi.core.synthetic import surfaces as S

ESTIMATORS = ("pca", "gradient", "plane3x3")


@pytest.mark.parametrize("estimator", ESTIMATORS)
@pytest.mark.parametrize("make", [
    lambda: S.sinusoids((201, 201)),
    lambda: S.sinusoids((161, 241), pitch=(2e-6, 3e-6)),                 # anisotropic pitch
    lambda: S.spherical_cap((201, 201), radius=3e-3),
    lambda: S.random_surface((200, 200), target_R=0.06, correlation_length=40e-6, seed=3),
], ids=["sinusoids", "sinusoids-anisotropic", "cap", "random"])
def test_R_matches_exact_normals_within_half_percent(make, estimator: str) -> None:
    surf = make()
    res = heightmap.roughness(surf.z, surf.pitch, detrend="none", normals=estimator)
    assert res.n_valid == surf.z.size
    assert res.R == pytest.approx(surf.R_exact, rel=5e-3)


@pytest.mark.parametrize("estimator", ESTIMATORS)
@pytest.mark.parametrize("tilt", [0.5, 20.0, 60.0, 85.0])
def test_plane_at_any_tilt_gives_zero_after_plane_detrend(tilt: float, estimator: str) -> None:
    plane = S.tilted_plane((64, 80), tilt_deg=tilt, azimuth_deg=33.0, offset=1e-3)
    res = heightmap.roughness(plane.z, plane.pitch, detrend="plane", normals=estimator)
    assert res.R < 1e-12
    raw = heightmap.roughness(plane.z, plane.pitch, detrend="none", normals=estimator)
    assert raw.R < 1e-12
    assert raw.mean_tilt_deg == pytest.approx(tilt, abs=1e-9)
    assert raw.mean_tilt_azimuth_deg == pytest.approx(33.0, abs=1e-7)


@pytest.mark.parametrize("theta", [1e-9, 1e-4, 0.03, 0.5, 1.2])
def test_normals_on_a_cone_give_R_equal_sin_theta(theta: float) -> None:
    sp = St.spread(S.normals_on_cone(theta, 720, axis=(0.2, -0.1, 1.0)))
    assert sp.R == pytest.approx(math.sin(theta), rel=1e-12)
    # 1 − n0ᵀTn0 (eq. 5) loses the small angles to cancellation; our J does not.
    n = S.normals_on_cone(theta, 720)
    naive = 1 - np.mean((n @ np.array([0, 0, 1.0])) ** 2)
    if theta < 1e-7:
        assert abs(math.sqrt(max(naive, 0)) - math.sin(theta)) > 0.1 * math.sin(theta)


def test_float32_offset_input_gives_the_float64_result() -> None:
    surf = S.sinusoids((151, 151), components=((10e-9, 120e-6, 20.0, 0.3), (4e-9, 100e-6, 110.0, 0.0)))
    z32_um = (1000.0 + surf.z * 1e6).astype(np.float32)      # 1000 µm offset, 10 nm relief, float32
    ref = heightmap.roughness(surf.z, surf.pitch, detrend="plane")
    got = heightmap.roughness(z32_um, (2.0, 2.0), height_unit="um", pitch_unit="um", detrend="plane")
    same_values = heightmap.roughness((z32_um.astype(np.float64) - 1000.0), (2.0, 2.0), height_unit="um",
                                      pitch_unit="um", detrend="plane")
    assert got.R == pytest.approx(same_values.R, rel=1e-9)
    assert got.R == pytest.approx(ref.R, rel=5e-3)            # float32 quantization (0.06 nm) only


def test_pca_and_gradient_agree_on_smooth_and_differ_on_noisy() -> None:
    smooth = S.random_surface((200, 200), target_R=0.04, correlation_length=40e-6, seed=1)
    r = {e: heightmap.roughness(smooth.z, smooth.pitch, detrend="none", normals=e).R for e in ("pca", "gradient")}
    assert r["pca"] == pytest.approx(r["gradient"], rel=5e-3)
    noisy = S.with_laser(smooth, noise_sigma=50e-9)
    rn = {e: heightmap.roughness(noisy.z, noisy.pitch, detrend="none", normals=e) for e in ("pca", "gradient")}
    # Noise inflates R by about √(G)·σz/h: G = 0.773/h² for pca k=6, 1/h² for central differences.
    for e, gain in (("pca", 0.7727), ("gradient", 1.0)):
        expect = math.sqrt(r[e] ** 2 + gain * (50e-9 / 2e-6) ** 2)
        assert rn[e].R == pytest.approx(expect, rel=0.03)
    assert rn["gradient"].R > rn["pca"].R * 1.01


def test_noise_floor_estimate_and_correction() -> None:
    clean = S.random_surface((200, 200), target_R=0.03, correlation_length=40e-6, seed=2)
    noisy = S.with_laser(clean, noise_sigma=50e-9, seed=5)
    res = heightmap.roughness(noisy.z, noisy.pitch, detrend="none")
    assert res.noise_source == "local-quadratic-residuals"
    assert res.noise_sigma_m == pytest.approx(50e-9, rel=0.05)
    assert res.R_noise_floor == pytest.approx(0.879 * 50e-9 / 2e-6, rel=0.05)
    truth = heightmap.roughness(clean.z, clean.pitch, detrend="none").R
    assert res.R > 1.15 * truth
    assert res.R_noise_corrected == pytest.approx(truth, rel=0.03)
    given = heightmap.roughness(noisy.z, noisy.pitch, detrend="none", noise_sigma=50e-9)
    assert given.noise_source == "given" and given.R_noise_corrected == pytest.approx(truth, rel=0.03)
    flat = S.with_laser(S.tilted_plane((200, 200), tilt_deg=0.0), noise_sigma=50e-9, seed=9)
    ref = heightmap.make_heightmap(flat.z, flat.pitch)
    by_ref = heightmap.roughness(noisy.z, noisy.pitch, detrend="none", noise_reference=ref)
    assert by_ref.noise_source == "reference-scan"
    assert by_ref.R_noise_corrected == pytest.approx(truth, rel=0.05)


def test_dropouts_are_excluded_and_counted_not_interpolated() -> None:
    surf = S.with_laser(S.sinusoids((201, 201)), dropout_fraction=0.05, seed=4)
    res = heightmap.roughness(surf.z, surf.pitch, detrend="none")
    n_drop = int(np.count_nonzero(~surf.mask))
    assert res.n_invalid_heights == n_drop
    assert res.n_valid + res.n_without_normal == surf.z.size - n_drop
    assert np.all(np.isnan(res.normals[~surf.mask]))
    assert res.R == pytest.approx(surf.R_exact, rel=5e-3)


@pytest.mark.parametrize("spec", ["moving-average:31", "gaussian:60", "poly:3"])
def test_filters_remove_form_without_edge_bias(spec: str) -> None:
    # A steep tilted plane plus a bowl: the detrended plane must vanish to rounding.
    plane = S.tilted_plane((121, 121), tilt_deg=30.0, azimuth_deg=10.0)
    res = heightmap.roughness(plane.z, plane.pitch, detrend=spec, border="drop")
    assert res.R < 1e-9
    if spec != "poly:3":
        kept = heightmap.roughness(plane.z, plane.pitch, detrend=spec, border="keep")
        assert kept.R > 1e-3            # the truncated window lags the slope at the border
        assert kept.n_border_dropped == 0 and res.n_border_dropped > 0


def test_gaussian_filter_has_half_transmission_at_cutoff() -> None:
    lam = 80e-6
    surf = S.sinusoids((301, 301), components=((50e-9, lam, 0.0, 0.0),))
    res = heightmap.roughness(surf.z, surf.pitch, detrend=f"gaussian:{lam * 1e6:g}")
    assert res.Sq_m / (50e-9 / math.sqrt(2)) == pytest.approx(0.5, abs=0.01)


def test_crop_and_settings_are_recorded() -> None:
    surf = S.sinusoids((251, 251))
    res = heightmap.roughness(surf.z, surf.pitch, crop=(25, 75, 201, 101), detrend="moving-average:21")
    assert res.n_points == 201 * 101
    st = res.settings
    assert st["crop"] == [25, 75, 201, 101] and st["estimator"] == "pca" and st["k"] == 6
    assert st["stencil_offsets"] == [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]]
    assert st["window_points"] == [21, 21] and st["cutoff_m"][0] == pytest.approx(1.6574 * 21 * 2e-6, rel=1e-4)
    d = res.to_dict()
    for key in ("R", "Sdq", "n_valid", "asin_R_deg", "mean_tilt_deg", "Sq_m", "Sa_m", "R_noise_corrected"):
        assert key in d
    assert "normals" not in d and "deviation" not in d


def test_neighbour_choice_is_deterministic_and_physical() -> None:
    assert N.neighbour_offsets((1.0, 1.0), 6).tolist() == [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]]
    # dy = 1.5 dx: the x neighbours (1.0) come before the y neighbours (1.5), +x before −x.
    assert N.neighbour_offsets((1.0, 1.5), 5).tolist() == [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
    with pytest.raises(UrushiInputError, match="lie on one line.*use --k 9 or more"):
        N.pca_normals(np.zeros((20, 20)), np.ones((20, 20), bool), (1.0, 4.0), k=6)


def test_sdq_and_unit_warning() -> None:
    surf = S.random_surface((128, 128), target_R=0.05, correlation_length=40e-6)
    res = heightmap.roughness(surf.z * 1e6, (2.0, 2.0), height_unit="mm", pitch_unit="um")
    assert res.Sdq > 10 and any("in um Sdq would be" in w for w in res.warnings)
    ok = heightmap.roughness(surf.z * 1e6, (2.0, 2.0), height_unit="um", pitch_unit="um", detrend="none")
    exact_sdq = math.sqrt(np.mean(np.sum((surf.normals[..., :2] / surf.normals[..., 2:]) ** 2, axis=-1)))
    assert ok.Sdq == pytest.approx(exact_sdq, rel=5e-3) and not ok.warnings
    assert ok.asin_R_deg == pytest.approx(math.degrees(math.asin(ok.R)))


@pytest.mark.parametrize("z, message", [
    (np.zeros((0, 0)), "0 x 0 grid"),
    (np.zeros((1, 1)), "1 x 1 grid"),
    (np.zeros((1, 50)), "1 x 50 grid"),
    (np.full((10, 10), np.nan), "no valid height"),
    (np.zeros(10), "need a 2-D grid"),
])
def test_bad_arrays_have_messages(z: np.ndarray, message: str) -> None:
    with pytest.raises(UrushiInputError, match=message):
        heightmap.roughness(z, (1e-6, 1e-6))


def test_constant_map_gives_zero_with_a_warning_and_bad_options_fail() -> None:
    res = heightmap.roughness(np.full((20, 20), 3.0), 1e-6)
    assert res.R == 0.0 and any("all valid heights are equal" in w for w in res.warnings)
    z = S.sinusoids((20, 20)).z
    for kwargs, message in [({"detrend": "wavelet"}, "unknown specification"),
                            ({"detrend": "moving-average:4"}, "odd number"),
                            ({"normals": "magic"}, "--normals .magic. unknown"), ({"k": 2}, "use --k 3 or more"),
                            ({"crop": (0, 0, 50, 5)}, "does not fit"), ({"height_unit": "inch"}, "unknown unit"),
                            ({"detrend": "moving-average:31"}, "needs a border")]:
        with pytest.raises(UrushiInputError, match=message):
            heightmap.roughness(z, 2e-6, **kwargs)
    with pytest.raises(UrushiInputError, match="needs pitch"):
        heightmap.roughness(z)
