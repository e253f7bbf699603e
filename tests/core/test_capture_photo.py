"""The inputs of a photographed-object fit, read the same way by the CLI and the operator (core/capture/photo.py)."""

from __future__ import annotations

import numpy as np
import pytest

from urushi.core import hdr
from urushi.core.capture import description
from urushi.core.capture.photo import read_photo_inputs
from urushi.core.util.errors import UrushiInputError


def _photo(path, w=24, h=16):
    rgb = np.full((h, w, 3), 0.5, np.float32)
    hdr.HDRImage(rgb=rgb, valid=np.ones((h, w), bool), variance=np.full(rgb.shape, np.nan, np.float32),
                 meta={}).write(path, variance=False)
    return path


def _sized(size):
    return description.preset("sake-cup", width=size[0], height=size[1])


def test_capture_takes_the_photos_size_and_the_mesh_is_in_metres(tmp_path) -> None:
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n", encoding="utf-8")
    inputs = read_photo_inputs(_photo(tmp_path / "p.exr"), _sized, obj, "mm")
    assert (inputs.capture.width, inputs.capture.height) == (24, 16)
    assert inputs.photo.rgb.shape == (16, 24, 3)
    assert inputs.mesh is not None and np.max(np.abs(inputs.mesh.vertices)) == pytest.approx(0.01)


def test_no_mesh_means_the_callers_object(tmp_path) -> None:
    assert read_photo_inputs(_photo(tmp_path / "p.exr"), _sized).mesh is None


def test_a_text_file_named_exr_is_one_clear_error(tmp_path) -> None:
    (tmp_path / "p.exr").write_text("text", encoding="utf-8")
    with pytest.raises(UrushiInputError, match="not an image OpenImageIO can read"):
        read_photo_inputs(tmp_path / "p.exr", _sized)
