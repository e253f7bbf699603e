"""Operator "Measure roughness from height map": R, settings, previews and the sample library."""

from __future__ import annotations

import json

import bpy
import pytest

from urushi.core import heightmap
from urushi.core.heightmap import readers, x3p
from urushi.core.synthetic import surfaces as S


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scan")
    surf = S.paper_like("lacquer C", shape=(81, 81), correlation_length=30e-6)
    return readers.save_grid(folder / "lacquer_C.csv", surf.z, "um"), x3p.write(folder / "c.x3p", surf.z, surf.pitch)


def test_operator_measures_R_stores_it_and_loads_previews(registered, scan) -> None:
    csv, _ = scan
    props = bpy.context.scene.urushi.roughness
    props.height_unit, props.pitch_x_um, props.pitch_y_um = "um", 2.0, 2.0
    props.detrend, props.window_points = "moving-average", 21
    assert bpy.ops.urushi.measure_roughness(filepath=str(csv)) == {'FINISHED'}
    expect = heightmap.roughness(heightmap.load(csv, height_unit="um", pitch=2, pitch_unit="um"),
                                 detrend="moving-average:21")
    assert props.has_result and props.R == pytest.approx(expect.R, rel=1e-6)
    assert props.n_valid == expect.n_valid and props.Sq_nm == pytest.approx(expect.Sq_m * 1e9, rel=1e-5)
    settings = json.loads(props.settings_json)
    assert settings["detrend"] == "moving-average:21" and settings["k"] == 6
    for key in ("deviation", "normals", "shaded"):
        image = getattr(props, f"preview_{key}")
        assert image is not None and image.packed_file is not None and image.size[0] > 100
    sample = bpy.context.scene.urushi.library.get("lacquer_C")
    assert sample is not None and sample.has_R and sample.R == pytest.approx(expect.R, rel=1e-6)
    assert json.loads(sample.R_settings)["estimator"] == "pca" and len(sample.R_input_sha256) == 64
    # Again: the previews are replaced, not piled up.
    n_images = len(bpy.data.images)
    assert bpy.ops.urushi.measure_roughness(filepath=str(csv)) == {'FINISHED'}
    assert len(bpy.data.images) == n_images


def test_operator_reads_x3p_and_reports_bad_input(registered, scan, tmp_path) -> None:
    _, x3p_path = scan
    props = bpy.context.scene.urushi.roughness
    props.sample_name = "C from x3p"
    assert bpy.ops.urushi.measure_roughness(filepath=str(x3p_path)) == {'FINISHED'}
    assert bpy.context.scene.urushi.library.get("C from x3p").has_R
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n3,4\n")
    with pytest.raises(RuntimeError, match="2 x 2 grid"):
        bpy.ops.urushi.measure_roughness(filepath=str(bad))


def test_operator_takes_an_analysis_region_and_shows_anisotropy_and_tie_range(registered, scan) -> None:
    csv, _ = scan
    props = bpy.context.scene.urushi.roughness
    props.height_unit, props.pitch_x_um, props.pitch_y_um = "um", 2.0, 2.0
    props.detrend, props.window_points, props.use_crop = "moving-average", 21, False
    props.use_region, props.region_x, props.region_y, props.region_w, props.region_h = True, 12, 14, 50, 40
    props.sample_name = "C region"
    try:
        assert bpy.ops.urushi.measure_roughness(filepath=str(csv)) == {'FINISHED'}
    finally:
        props.use_region = False
    expect = heightmap.roughness(heightmap.load(csv, height_unit="um", pitch=2, pitch_unit="um"),
                                 detrend="moving-average:21", region=(12, 14, 50, 40), keep_arrays=False)
    assert props.R == pytest.approx(expect.R, rel=1e-6) and props.n_valid == expect.n_valid == 50 * 40
    assert props.R_u == pytest.approx(expect.R_u, rel=1e-6) and props.R_v == pytest.approx(expect.R_v, rel=1e-6)
    assert props.anisotropy_angle_deg == pytest.approx(expect.anisotropy_angle_deg, abs=1e-4)
    assert (props.R_tie_low, props.R_tie_high) == pytest.approx(tuple(expect.R_tie_range), rel=1e-6)
    assert props.R_tie_choice == "(+1,+1)"
    stored = json.loads(bpy.context.scene.urushi.library.get("C region").R_settings)
    assert stored["region"] == [12, 14, 50, 40] and stored["R_u"] == pytest.approx(expect.R_u, rel=1e-9)
