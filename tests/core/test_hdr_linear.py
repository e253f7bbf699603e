"""HDR merge of linear DNGs (demosaiced, 3 samples per pixel) and of frames without image data (issue 14)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from urushi.core import hdr
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import raw_bracket as rb

GAIN = 1000.0
TIMES = [4e-5 * 8.0 ** k for k in range(7)]         # 1/25000 s … 10.5 s, 3 stops apart
SHAPE = (48, 64)


@pytest.fixture(scope="module")
def scene() -> np.ndarray:
    return rb.highlight_radiance(SHAPE, peak=2.0e5, background=1.0, width_px=4.0)


@pytest.fixture(scope="module")
def linear(scene, tmp_path_factory) -> list[Path]:
    return rb.write_bracket(scene, tmp_path_factory.mktemp("linear"), TIMES, gain_dn_per_unit=GAIN, seed=5,
                            layout="linear")


@pytest.fixture(scope="module")
def merged(linear) -> hdr.HDRImage:
    return hdr.merge(linear)


def test_linear_dng_merges_at_full_resolution_within_one_percent(scene, merged) -> None:
    truth = scene * GAIN
    assert merged.rgb.shape == (*SHAPE, 3) and merged.valid.all()
    error = np.abs(merged.rgb / truth - 1.0)
    assert np.median(error) < 0.01
    assert np.median(error[truth[..., 1] > 1e4 * GAIN]) < 0.01   # the highlight, not only the background
    assert merged.meta["layout"] == "linear" and merged.meta["pattern"] == "RGB"
    assert merged.meta["raw_size"] == list(SHAPE)


def test_linear_dng_variance_matches_the_actual_scatter(scene, merged) -> None:
    z = (merged.rgb - scene * GAIN) / np.sqrt(merged.variance)
    assert 0.8 < np.std(z) < 1.25
    assert merged.meta["noise"]["dn_per_electron"] == pytest.approx(0.25, rel=0.25)


def test_linear_dng_clipping_and_white_reference(scene, linear, tmp_path) -> None:
    # Without the two shortest frames the peak is clipped everywhere: flagged, with the lower bound.
    clipped = hdr.merge(linear[2:])
    assert 0 < clipped.meta["clipped_pixels"] < clipped.valid.size
    bound = 0.98 * (rb.WHITE_DN - rb.BLACK_DN) / TIMES[2]
    assert np.allclose(clipped.rgb[~clipped.valid].max(axis=-1), bound, rtol=1e-6)
    white_rgb = (2.0, 1.8, 1.6)
    white = rb.write_white_bracket(tmp_path, [0.125, 0.5], shape=(32, 32), white_rgb=white_rgb,
                                   gain_dn_per_unit=GAIN, layout="linear")
    image = hdr.merge(linear, white=white)
    assert np.median(np.abs(image.rgb / (scene / np.asarray(white_rgb)) - 1.0)) < 0.01
    assert image.meta["white"]["region"] == [8, 8, 24, 24]    # central 50 % of the full-resolution white


def test_bracket_mixing_linear_and_mosaic_frames_is_refused(scene, linear, tmp_path) -> None:
    mosaic = rb.write_bracket(scene, tmp_path, TIMES[:2], gain_dn_per_unit=GAIN, prefix="cfa")
    with pytest.raises(UrushiInputError, match="cannot mix linear and mosaic frames"):
        hdr.merge([*linear[2:4], mosaic[1]])
    with pytest.raises(UrushiInputError, match="cannot mix linear and mosaic frames"):
        hdr.merge(linear, white=mosaic)


@pytest.mark.parametrize("samples", [1, 3], ids=["mosaic", "linear"])
def test_frame_with_every_sample_at_black_is_refused_by_name(scene, linear, tmp_path, samples) -> None:
    shape = (*SHAPE, 3) if samples == 3 else SHAPE
    dark = rb.write_dng(np.full(shape, rb.BLACK_DN, np.uint16), tmp_path / "lens_cap.dng", exposure_s=0.01)
    bracket = linear[:2] if samples == 3 else rb.write_bracket(scene, tmp_path / "b", TIMES[:2])
    with pytest.raises(UrushiInputError, match=r"lens_cap\.dng: no image data: every sample is at or below"):
        hdr.merge([*bracket, dark])
