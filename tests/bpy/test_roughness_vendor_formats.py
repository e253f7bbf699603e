"""Measure Roughness on instrument files: units and pitch from the file, the panel's unit fields ignored,
and the file browser filter generated from the format registry."""

from __future__ import annotations

from pathlib import Path

import bpy
import pytest

from urushi.core import heightmap
from urushi.core.heightmap import formats

REAL = Path(__file__).resolve().parents[1] / "data" / "realdata" / "heightmaps"


def test_file_browser_filter_is_the_registry_glob(registered) -> None:
    op = bpy.ops.urushi.measure_roughness.get_rna_type()
    assert op.properties["filter_glob"].default == formats.FILTER_GLOB
    assert "*.plu" in formats.FILTER_GLOB and "*.gwy" in formats.FILTER_GLOB


@pytest.mark.parametrize("name", ["surfalize_test_1.tmd", "surfalize_test_1.opd"])
def test_vendor_file_uses_its_own_units_whatever_the_panel_says(registered, name: str) -> None:
    props = bpy.context.scene.urushi.roughness
    props.height_unit, props.pitch_x_um, props.pitch_y_um = "mm", 50.0, 70.0  # would be wrong for this file
    props.detrend, props.normals = "plane", "gradient"
    assert bpy.ops.urushi.measure_roughness(filepath=str(REAL / name)) == {'FINISHED'}
    expect = heightmap.roughness(heightmap.load(REAL / name), detrend="plane", normals="gradient")
    assert props.R == pytest.approx(expect.R, rel=1e-6) and props.n_valid == expect.n_valid


def test_damaged_vendor_file_is_reported_not_raised(registered, tmp_path: Path) -> None:
    bad = tmp_path / "cut.plu"
    bad.write_bytes((REAL / "surfalize_test_1.plu").read_bytes()[:1000])
    with pytest.raises(RuntimeError, match=r"cut\.plu: the PLU calibration block declares 768 x 576 points .* "
                                           r"the file is truncated"):
        bpy.ops.urushi.measure_roughness(filepath=str(bad))
