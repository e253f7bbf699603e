"""HDR merge of synthetic DNG brackets against the radiance map they were made from (issue 4)."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from urushi.core import hdr
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import raw_bracket as rb

GAIN = 1000.0                                       # DN per second per unit radiance (ISO 100, f/8)
TIMES = [4e-5 * 8.0 ** k for k in range(7)]         # 1/25000 s … 10.5 s, 3 stops apart
SHAPE = (96, 96)
CLIP_DN = 0.98 * (rb.WHITE_DN - rb.BLACK_DN)


@pytest.fixture(scope="module")
def scene() -> np.ndarray:
    """Background 1, highlight peak 2e5 (dynamic range 2e5), warm colour."""
    return rb.highlight_radiance(SHAPE, peak=2.0e5, background=1.0, width_px=5.0)


@pytest.fixture(scope="module")
def bracket(scene, tmp_path_factory) -> list[Path]:
    return rb.write_bracket(scene, tmp_path_factory.mktemp("bracket"), TIMES, gain_dn_per_unit=GAIN, seed=3)


@pytest.fixture(scope="module")
def merged(bracket) -> hdr.HDRImage:
    return hdr.merge(bracket)


def relative_error(image: hdr.HDRImage, truth: np.ndarray) -> np.ndarray:
    return np.abs(image.rgb.astype(np.float64) / truth - 1.0)


def test_bracket_spans_the_required_range(scene, bracket) -> None:
    assert scene.max() / scene.min() >= 1e5 and len(bracket) >= 5


def test_merged_radiance_within_one_percent(scene, merged) -> None:
    truth = rb.half_res_truth(scene) * GAIN
    assert merged.rgb.shape == (SHAPE[0] // 2, SHAPE[1] // 2, 3) and merged.rgb.dtype == np.float32
    assert merged.valid.all()  # the shortest frame holds the peak
    error = relative_error(merged, truth)
    assert np.median(error) < 0.01
    # ... in the highlight as well as the background, not only on average
    assert np.median(error[truth[..., 1] > 1e4 * GAIN]) < 0.01
    assert np.median(error[truth[..., 1] < 2 * GAIN]) < 0.01


@pytest.mark.parametrize("estimator", ["debevec", "inverse-variance"])
def test_other_estimators_agree(scene, bracket, estimator) -> None:
    image = hdr.merge(bracket, estimator=estimator)
    assert np.median(relative_error(image, rb.half_res_truth(scene) * GAIN)) < 0.01
    assert image.meta["estimator"] == estimator


def test_variance_matches_the_actual_scatter(scene, merged) -> None:
    truth = rb.half_res_truth(scene) * GAIN
    z = (merged.rgb - truth) / np.sqrt(merged.variance)
    assert 0.8 < np.std(z) < 1.25
    noise = merged.meta["noise"]
    assert noise["source"] == "estimated"
    assert noise["dn_per_electron"] == pytest.approx(1 / 4.0, rel=0.25)   # generator: 4 e-/DN
    assert noise["read_noise_dn"] == pytest.approx(2.0, rel=0.25)


def test_given_noise_model_is_used(bracket) -> None:
    image = hdr.merge(bracket, read_noise_dn=2.0, dn_per_electron=0.25)
    assert image.meta["noise"] == {"dn_per_electron": 0.25, "read_noise_dn": 2.0, "source": "given"}


def test_shuffled_order_is_bit_identical(bracket, merged) -> None:
    shuffled = list(bracket)
    random.Random(7).shuffle(shuffled)
    assert shuffled != list(bracket)
    again = hdr.merge([str(p) for p in shuffled])
    assert np.array_equal(again.rgb, merged.rgb) and np.array_equal(again.valid, merged.valid)
    assert np.array_equal(again.variance, merged.variance, equal_nan=True)
    assert again.meta == merged.meta


def test_metadata_lists_frames_in_exposure_order(bracket, merged) -> None:
    assert merged.meta["exposure_times_s"] == pytest.approx(TIMES, rel=1e-9)
    assert [f["exposure_source"] for f in merged.meta["frames"]] == ["exif"] * len(TIMES)
    assert [f["iso"] for f in merged.meta["frames"]] == [100.0] * len(TIMES)  # rawpy says 0: EXIF fallback
    assert merged.meta["clip_points_dn"][0] == pytest.approx([CLIP_DN] * 4)
    assert merged.meta["software"].startswith("Urushi ")
    assert merged.meta["pattern"] == "RGGB" and merged.meta["camera"] == "Urushi Synthetic"


def test_pixels_clipped_everywhere_are_flagged_with_a_lower_bound(scene, tmp_path) -> None:
    times = TIMES[2:]                           # shortest 2.56 ms: the peak saturates every frame
    paths = rb.write_bracket(scene, tmp_path, times, gain_dn_per_unit=GAIN, seed=5)
    image = hdr.merge(paths)
    cfa = rb.mosaic_rggb(scene) * GAIN * times[0]
    quads = np.stack([cfa[r::2, c::2] for r, c in ((0, 0), (0, 1), (1, 0), (1, 1))])
    surely_clipped = quads.max(axis=0) > 1.05 * CLIP_DN
    surely_fine = quads.max(axis=0) < 0.95 * CLIP_DN
    assert surely_clipped.sum() > 10
    assert not image.valid[surely_clipped].any() and image.valid[surely_fine].all()
    truth = rb.half_res_truth(scene) * GAIN
    bad = ~image.valid
    # A lower bound, never a plausible fill (channels of the quad that were measured keep their noisy value).
    assert np.all(image.rgb[bad] <= 1.03 * truth[bad])
    all_four = quads.min(axis=0) > 1.05 * CLIP_DN
    assert all_four.sum() > 4
    assert np.allclose(image.rgb[all_four], CLIP_DN / times[0], rtol=1e-5)
    assert image.meta["clipped_pixels"] == int(bad.sum())
    assert image.meta["clipped_fraction"] == pytest.approx(bad.mean())
    assert image.clipped_fraction == pytest.approx(bad.mean())
    assert np.median(relative_error(image, truth)[image.valid]) < 0.01


def test_camera_clipping_below_white_is_found_in_the_histogram(scene, tmp_path) -> None:
    # Some bodies clip below their stated white level (e.g. Sony compressed ARW at 16372 or lower).
    paths = rb.write_bracket(scene, tmp_path, TIMES, gain_dn_per_unit=GAIN, seed=6, clip_dn=15000)
    warnings: list[str] = []
    image = hdr.merge(paths, warn=warnings.append)
    assert any("below its nominal white" in w for w in warnings)
    assert image.meta["clip_points_dn"][-1] == pytest.approx([0.98 * (15000 - rb.BLACK_DN)] * 4, rel=1e-3)
    assert np.median(relative_error(image, rb.half_res_truth(scene) * GAIN)) < 0.01


def test_exposure_ratio_off_by_five_percent_is_warned_and_can_be_corrected(scene, tmp_path) -> None:
    actual = list(TIMES)
    actual[4] *= 1.05                      # the "0.164 s" frame really got 5 % more light
    paths = rb.write_bracket(scene, tmp_path, TIMES, gain_dn_per_unit=GAIN, seed=8, actual_exposures_s=actual)
    warnings: list[str] = []
    nominal = hdr.merge(paths, warn=warnings.append)
    assert any("exposure ratio" in w and "+5.0 %" in w for w in warnings)
    deviations = [r["deviation"] for r in nominal.meta["exposure_ratios"]]
    assert deviations[3] == pytest.approx(0.05, abs=0.005)
    corrected = hdr.merge(paths, use_estimated_ratios=True)
    truth = rb.half_res_truth(scene) * GAIN
    # The frame of 0.164 s is the longest unsaturated one for radiances ~ 1e4 / 0.164 / 1000 … 8×.
    band = (truth[..., 1] > 0.125 * CLIP_DN / actual[4]) & (truth[..., 1] < CLIP_DN / actual[4])
    assert np.median(relative_error(nominal, truth)[band]) > 0.02
    assert np.median(relative_error(corrected, truth)[band]) < 0.01
    assert corrected.meta["used_estimated_ratios"]


def test_white_reference_normalises_per_channel(scene, bracket, tmp_path) -> None:
    white_rgb = (2.0, 1.8, 1.6)
    white = rb.write_white_bracket(tmp_path, [0.125, 0.5], shape=(64, 64), white_rgb=white_rgb,
                                   gain_dn_per_unit=GAIN)
    image = hdr.merge(bracket, white=white)
    truth = rb.half_res_truth(scene) / np.asarray(white_rgb)
    assert np.median(relative_error(image, truth)) < 0.01
    meta = image.meta["white"]
    assert meta["factor"] == pytest.approx([GAIN * v for v in white_rgb], rel=0.002)
    assert meta["region"] == [8, 8, 24, 24]            # central 50 % of the 32 x 32 white image
    assert image.meta["unit"].startswith("relative to the white")
    single = hdr.merge(bracket, white=white[1:], white_region=(0, 0, 32, 32))
    assert single.meta["white"]["region"] == [0, 0, 32, 32]
    assert single.meta["white"]["factor"] == pytest.approx(meta["factor"], rel=0.002)


def test_clipped_white_reference_is_refused(bracket, tmp_path) -> None:
    white = rb.write_white_bracket(tmp_path, [20.0], shape=(64, 64), gain_dn_per_unit=GAIN)
    with pytest.raises(UrushiInputError, match="white reference.*clipped in every frame"):
        hdr.merge(bracket, white=white)
