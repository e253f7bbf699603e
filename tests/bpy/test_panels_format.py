"""The panels' shared number formatting (panels/_format.py) and the order of the sidebar sections."""

from __future__ import annotations

import math

import pytest

from urushi.panels import _format as fmt


@pytest.mark.parametrize("value, sig, text", [
    (0.0554012, 4, "0.05540"), (0.010003, 5, "0.010003"), (1990.2, 4, "1990"), (10201.0, 4, "10201"),
    (12.34, 3, "12.3"), (0.0, 4, "0"), (1.2e-6, 2, "1.2e-06"), (None, 4, "—"), (math.nan, 4, "—"),
])
def test_num_significant_digits(value, sig, text) -> None:
    assert fmt.num(value, sig) == text


def test_units_and_uncertainties() -> None:
    assert fmt.with_unit(12.34, "nm", 3) == "12.3 nm"
    assert fmt.with_unit(3.1764, "°") == "3.176°"
    assert fmt.with_unit(None, "nm") == "—"  # an absent value carries no unit
    assert fmt.plus_minus(0.010003, 4.6e-7, 5) == "0.010003 ± 4.6e-07"
    assert fmt.plus_minus(0.0554, 0.0, 3) == "0.0554"  # 0 = unknown: no "± 0"
    assert fmt.plus_minus(None, 0.1) == "—"
    assert fmt.triple((1990.0, 1785.0, 1574.0), 4, "DN/s") == "1990, 1785, 1574 DN/s"
    assert fmt.seconds(0.0004) == "0.0004 s" and fmt.seconds(1.6384) == "1.638 s" and fmt.seconds(0.0) == "—"
    assert fmt.model_name("beckmann") == "Beckmann" and fmt.model_name("ggx") == "GGX"
    assert fmt.ESTIMATOR_NAMES["sum"] == "Poisson (Σy/Σt)"


def test_sidebar_sections_follow_the_workflow(registered) -> None:
    from urushi import operators, panels

    sections = [c for c in panels.classes if getattr(c, "bl_parent_id", "") == "URUSHI_PT_main"]
    assert [c.bl_order for c in sections] == sorted(c.bl_order for c in sections) == [1, 2, 3, 4, 5, 6, 7]
    labels = [c.bl_label for c in operators.classes if hasattr(c, "bl_idname")]
    # Blender's Title Case on every operator label: words of 4+ letters capitalised, short
    # prepositions as Blender writes them ("Set Origin to Geometry", "Copy Attributes from Active").
    small = {"from", "with", "into", "onto", "over"}
    lower = [label for label in labels if any(w[0].islower() for w in label.split() if len(w) > 3 and w not in small)]
    assert not lower, lower


@pytest.mark.parametrize("path, fields", [
    ("scan.x3p", ()), ("scan.PLU", ()), ("scan.vk4", ()), ("scan.gwy", ()),          # units in the file
    ("scan.npy", ("height_unit", "pitch_x_um", "pitch_y_um")), ("grid.csv", ("height_unit", "pitch_x_um", "pitch_y_um")),
    ("points.xyz", ("height_unit", "xy_unit")),                                      # pitch from the coordinates
    ("", ("height_unit", "pitch_x_um", "pitch_y_um")),                               # no file yet: a bare grid
])
def test_roughness_panel_shows_unit_fields_only_where_the_format_has_no_units(path, fields) -> None:
    """panels/roughness draws ``unit_fields(filepath)``; Measure Roughness passes exactly those to the reader."""
    from urushi.addon.roughness_props import unit_fields
    from urushi.core.heightmap import formats

    assert unit_fields(path) == fields
    assert all(unit_fields(f"a{ext}") == () for ext, name in formats.EXTENSIONS.items()
               if formats.FORMATS[name].units == formats.UNITS_FROM_FILE)
