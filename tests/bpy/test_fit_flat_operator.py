"""The "Fit Beckmann roughness" operator in real Blender: EXR file, Image datablock, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.core.synthetic.highlight import flat_highlight  # noqa: E402

M = 0.00287


@pytest.fixture(scope="module")
def exr(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "flat.exr"
    flat_highlight(M, width=128, height=128, noise_rel=1e-3, seed=2).write(path)
    return path


def test_fit_flat_from_file_stores_result_plot_and_library(registered, exr):
    props = bpy.context.scene.urushi.fit_flat
    props.source = 'FILE'
    props.filepath = str(exr)
    props.sample_name = "synthetic C"
    assert bpy.ops.urushi.fit_flat() == {'FINISHED'}
    assert props.has_result and abs(props.m / M - 1) < 0.005
    assert 0 < props.m_stderr < 0.01 * M and props.rmse > 0 and props.grid_i in (347, 348, 349)
    assert json.loads(props.result_json)["m"] == pytest.approx(props.m)
    assert props.plot_image is not None and props.plot_image.size[0] > 100
    lib = bpy.context.scene.urushi.library
    item = next(s for s in lib if s.name == "synthetic C")
    assert item.m == pytest.approx(props.m, rel=1e-6)


def test_fit_flat_from_image_datablock_matches_file(registered, exr):
    props = bpy.context.scene.urushi.fit_flat
    props.source = 'FILE'
    props.filepath = str(exr)
    bpy.ops.urushi.fit_flat()
    m_file = props.m
    props.source = 'IMAGE'
    props.image = bpy.data.images.load(str(exr))
    assert bpy.ops.urushi.fit_flat() == {'FINISHED'}
    # Same pixels, same fit: Blender's bottom-up rows are flipped back
    assert props.m == pytest.approx(m_file, rel=1e-6)


def test_fit_flat_reports_bad_input(registered, tmp_path):
    props = bpy.context.scene.urushi.fit_flat
    noise = np.random.default_rng(0).normal(1.0, 0.1, (64, 64, 3)).astype(np.float32)
    img = bpy.data.images.new("noise", 64, 64, float_buffer=True)
    rgba = np.concatenate([noise, np.ones((64, 64, 1), np.float32)], axis=-1)
    img.pixels.foreach_set(rgba.ravel())
    props.source = 'IMAGE'
    props.image = img
    with pytest.raises(RuntimeError, match="no highlight"):
        bpy.ops.urushi.fit_flat()
    props.source = 'FILE'
    props.filepath = str(tmp_path / "missing.exr")
    with pytest.raises(RuntimeError, match="no such file"):
        bpy.ops.urushi.fit_flat()
