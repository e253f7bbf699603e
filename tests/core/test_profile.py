"""Peak finding and profiles against synthetic highlights with known centres."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core.fit import profile
from urushi.core.util.errors import UrushiInputError


def gaussian_spot(w, h, cx, cy, sigma, amp=100.0, floor=0.0):
    y, x = np.mgrid[0:h, 0:w].astype(float)
    return floor + amp * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma**2))


@pytest.mark.parametrize("cx,cy,sigma", [(40.3, 21.7, 3.0), (32.0, 32.5, 1.2), (50.77, 44.1, 8.0)])
def test_subpixel_peak_exact_without_noise(cx, cy, sigma):
    img = gaussian_spot(96, 80, cx, cy, sigma)
    pk = profile.find_peak(img)
    assert pk.x == pytest.approx(cx, abs=2e-4) and pk.y == pytest.approx(cy, abs=2e-4)
    assert pk.hwhm_px == pytest.approx(1.1774 * sigma, rel=0.25)  # an estimate from a pixel count
    assert pk.source == "auto"


def test_peak_robust_to_noise_floor_and_hot_pixel():
    rng = np.random.default_rng(3)
    img = gaussian_spot(128, 128, 70.4, 55.6, 3.0, amp=100.0, floor=20.0)
    img += rng.normal(0, 2.0, img.shape)
    img[10, 10] = 1000.0  # a hot pixel brighter than the peak
    pk = profile.find_peak(img)
    assert abs(pk.x - 70.4) < 0.1 and abs(pk.y - 55.6) < 0.1
    assert pk.floor == pytest.approx(20.0, abs=0.5)
    assert pk.noise == pytest.approx(2.0, rel=0.1)
    assert pk.snr > 30


def test_manual_override_and_outside():
    img = gaussian_spot(64, 64, 30.0, 30.0, 2.0)
    pk = profile.find_peak(img, peak=(31.5, 29.25))
    assert (pk.x, pk.y, pk.source) == (31.5, 29.25, "manual")
    with pytest.raises(UrushiInputError, match="outside"):
        profile.find_peak(img, peak=(70.0, 3.0))


def test_invalid_pixels_do_not_break_peak_and_are_excluded_from_profile():
    img = gaussian_spot(64, 64, 31.3, 32.2, 4.0)
    valid = np.ones(img.shape, bool)
    valid[30:35, 29:34] = False  # clipped core, value is a lower bound
    img_clipped = np.minimum(img, img[32, 31] * 0.9)
    pk = profile.find_peak(img_clipped, valid)
    assert abs(pk.x - 31.3) < 0.15 and abs(pk.y - 32.2) < 0.15
    prof = profile.radial_profile(img_clipped, (31.3, 32.2), valid, r_max=10)
    assert prof.count.sum() == np.count_nonzero(valid & (np.hypot(*np.mgrid[0:64, 0:64][::-1] - np.array([31.3, 32.2])[:, None, None]) <= 10))


def test_radial_profile_counts_means_and_variance():
    img = gaussian_spot(101, 101, 50.0, 50.0, 5.0)
    prof = profile.radial_profile(img, (50.0, 50.0), r_max=20, bin_px=0.5)
    y, x = np.mgrid[0:101, 0:101]
    r = np.hypot(x - 50, y - 50)
    assert prof.count.sum() == np.count_nonzero(r <= 20)
    # each bin mean equals the mean of its pixels
    k = 7
    sel = (r <= 20) & ((r / 0.5).astype(int) == int(prof.r_px[k] / 0.5))
    assert prof.mean[k] == pytest.approx(img[sel].mean())
    assert prof.variance[k] == pytest.approx(img[sel].var(ddof=1), rel=1e-9, abs=1e-12)
    assert prof.r2_mean[k] == pytest.approx((r[sel] ** 2).mean())
    np.testing.assert_allclose(prof.sem, np.sqrt(prof.variance / prof.count), equal_nan=True)


def test_radial_profile_weights_from_variance():
    img = np.full((21, 21), 5.0)
    var = np.full((21, 21), 4.0)
    var[10, 11] = 0.0  # unusable: dropped
    prof = profile.radial_profile(img, (10.0, 10.0), variance=var, r_max=3)
    assert prof.weight[0] == pytest.approx(0.25)  # the centre pixel, 1/4
    np.testing.assert_allclose(prof.sem, np.sqrt(1 / prof.weight))
    assert prof.count.sum() == np.count_nonzero(np.hypot(*(np.mgrid[0:21, 0:21] - 10)) <= 3) - 1


def test_line_profiles_through_subpixel_peak():
    img = gaussian_spot(64, 48, 30.25, 20.5, 3.0)
    lx, ly = profile.line_profiles(img, (30.25, 20.5), half_length=10)
    assert lx.axis == "x" and ly.axis == "y"
    i0 = int(np.flatnonzero(lx.offset_px == 0)[0])
    assert lx.values[i0] == pytest.approx(img.max(), rel=0.02)
    # symmetric about the peak up to bilinear interpolation error
    np.testing.assert_allclose(lx.values[i0 - 5:i0], lx.values[i0 + 5:i0:-1], rtol=0.05)
    assert lx.valid.all() and ly.valid.all()
    lx_full, _ = profile.line_profiles(img, (30.25, 20.5))
    assert lx_full.offset_px.min() >= -30.25 and lx_full.offset_px.max() <= 63 - 30.25
