"""Operator "Merge HDR Bracket" in real Blender: files in, float image and panel numbers out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.core import hdr  # noqa: E402
from urushi.core.synthetic import raw_bracket as rb  # noqa: E402

TIMES = [4e-4 * 8.0 ** k for k in range(5)]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[list[Path], list[Path]]:
    folder = tmp_path_factory.mktemp("blender_hdr")
    scene = rb.highlight_radiance((48, 40), peak=1.0e5, width_px=3.0)   # the peak clips in every frame
    bracket = rb.write_bracket(scene, folder, TIMES, gain_dn_per_unit=1000.0, seed=9)
    white = rb.write_white_bracket(folder, [0.125, 0.5], shape=(48, 40), gain_dn_per_unit=1000.0)
    return bracket, white


def add(role: str, paths: list[Path]) -> None:
    result = bpy.ops.urushi.hdr_add_files(role=role, directory=str(paths[0].parent),
                                          files=[{"name": p.name} for p in paths])
    assert result == {'FINISHED'}


def test_merge_loads_a_float_image_and_fills_the_panel_numbers(registered, files, tmp_path) -> None:
    bracket, white = files
    add('BRACKET', list(reversed(bracket)))
    add('WHITE', white)
    props = bpy.context.scene.urushi.hdr
    assert [f.name for f in props.frames] == [p.name for p in reversed(bracket)]
    props.output_path = str(tmp_path / "sample.exr")
    assert bpy.ops.urushi.merge_hdr() == {'FINISHED'}

    expected = hdr.merge(bracket, white=white)
    image = props.image
    assert image is not None and image.is_float and tuple(image.size) == (20, 24)
    pixels = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    # Blender's pixel rows run bottom-up; EXR rows top-down.
    rgba = pixels.reshape(24, 20, 4)[::-1]
    assert np.allclose(rgba[..., :3], expected.rgb, rtol=1e-6)
    assert np.array_equal(rgba[..., 3] > 0.5, expected.valid)
    assert props.clipped_pixels == int((~expected.valid).sum()) > 0
    assert props.clipped_percent == pytest.approx(100 * expected.clipped_fraction, rel=1e-5)
    assert list(props.white_factor) == pytest.approx(expected.meta["white"]["factor"], rel=1e-6)
    times = {f.name: f.exposure_s for f in props.frames}
    assert [times[p.name] for p in bracket] == pytest.approx(TIMES, rel=1e-6)
    assert [f.exposure_s for f in props.white_frames] == pytest.approx([0.125, 0.5], rel=1e-6)
    assert (tmp_path / "sample.exr").is_file()


def test_bad_file_is_reported_not_raised_inside(registered, files, tmp_path) -> None:
    bracket, _ = files
    fake = tmp_path / "notes.dng"
    fake.write_text("not a photograph")
    add('BRACKET', bracket[:2])
    add('BRACKET', [fake])
    bpy.context.scene.urushi.hdr.output_path = str(tmp_path / "bad.exr")
    with pytest.raises(RuntimeError, match="notes.dng: not a RAW file"):
        bpy.ops.urushi.merge_hdr()
    assert not (tmp_path / "bad.exr").exists()
    assert not bpy.context.scene.urushi.hdr.has_result


def test_empty_bracket_is_an_error_and_clear_empties_the_list(registered, files) -> None:
    with pytest.raises(RuntimeError, match="No bracket"):
        bpy.ops.urushi.merge_hdr()
    add('WHITE', files[1])
    assert bpy.ops.urushi.hdr_clear_files(role='WHITE') == {'FINISHED'}
    assert len(bpy.context.scene.urushi.hdr.white_frames) == 0
    assert hasattr(bpy.types, "URUSHI_PT_hdr")
