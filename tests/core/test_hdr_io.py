"""EXR files of HDR images: round trip with metadata, and files written by other software."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core import hdr
from urushi.core.util.errors import UrushiInputError
from urushi.core.util.oiio import openimageio
from urushi.core.synthetic import raw_bracket as rb


@pytest.fixture(scope="module")
def image(tmp_path_factory) -> hdr.HDRImage:
    scene = rb.highlight_radiance((64, 48), peak=3.0e4, width_px=3.0)
    folder = tmp_path_factory.mktemp("io")
    # The shortest frame saturates at the peak: the file must carry A = 0 pixels.
    paths = rb.write_bracket(scene, folder, [0.002, 0.016, 0.128], gain_dn_per_unit=1000.0, seed=4)
    white = rb.write_white_bracket(folder, [0.5], shape=(48, 48), gain_dn_per_unit=1000.0)
    return hdr.merge(paths, white=white)


def test_round_trip_keeps_pixels_mask_variance_and_metadata(image, tmp_path) -> None:
    assert 0 < image.clipped_fraction < 0.1
    path = image.write(tmp_path / "sample.exr")
    back = hdr.read(path)
    assert back.rgb.shape == (32, 24, 3)
    assert np.array_equal(back.rgb, image.rgb)          # float32 stored losslessly (zip)
    assert np.array_equal(back.valid, image.valid)
    assert np.array_equal(back.variance, image.variance, equal_nan=True)
    assert back.meta["white"]["factor"] == pytest.approx(image.meta["white"]["factor"])
    assert back.meta["exposure_times_s"] == pytest.approx([0.002, 0.016, 0.128])
    assert back.meta["clip_points_dn"] == image.meta["clip_points_dn"]
    assert back.meta["clipped_fraction"] == pytest.approx(image.clipped_fraction)


def test_exr_header_is_readable_by_other_tools(image, tmp_path) -> None:
    path = image.write(tmp_path / "plain.exr")
    oiio = openimageio()
    spec = oiio.ImageInput.open(str(path)).spec()
    assert list(spec.channelnames) == ["R", "G", "B", "A"] and spec.format == oiio.FLOAT
    assert spec.getattribute("Software").startswith("Urushi ")
    assert spec.getattribute("urushi:clipped_fraction") == pytest.approx(image.clipped_fraction)
    assert [float(v) for v in spec.getattribute("urushi:white_factor").split()] == pytest.approx(
        image.meta["white"]["factor"])


def test_write_without_variance_removes_a_stale_side_file(image, tmp_path) -> None:
    path = tmp_path / "v.exr"
    image.write(path)
    assert hdr.variance_path(path).is_file()
    image.write(path, variance=False)
    assert not hdr.variance_path(path).exists()
    assert np.isnan(hdr.read(path).variance).all()


def test_reads_an_exr_written_by_anyone(tmp_path) -> None:
    oiio = openimageio()
    rgba = np.random.default_rng(0).uniform(0, 50, (8, 10, 4)).astype(np.float32)
    rgba[..., 3] = 1.0
    rgba[2, 3, 3] = 0.0
    path = tmp_path / "foreign.exr"
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(10, 8, 4, "float")
    assert out.open(str(path), spec)
    out.write_image(rgba)
    out.close()
    image = hdr.read(path)
    assert np.array_equal(image.rgb, rgba[..., :3])
    assert image.valid.sum() == 79 and not image.valid[2, 3]
    assert image.meta["source_file"] == "foreign.exr"
    rgb_only = tmp_path / "rgb.exr"
    out = oiio.ImageOutput.create(str(rgb_only))
    assert out.open(str(rgb_only), oiio.ImageSpec(10, 8, 3, "half"))
    out.write_image(rgba[..., :3])
    out.close()
    assert hdr.read(rgb_only).valid.all()


def test_non_exr_output_name_is_refused(image, tmp_path) -> None:
    with pytest.raises(UrushiInputError, match="ending in .exr"):
        image.write(tmp_path / "x.tif")
    assert not list(tmp_path.iterdir())
