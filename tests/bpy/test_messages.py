"""Errors in Blender name the panel fields, not the command-line flags (issue 14, item 6)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

from urushi.addon.messages import field_labels, in_blender_words
from urushi.core.heightmap import readers


def test_flags_become_the_labels_of_the_registered_fields(registered) -> None:
    labels = field_labels()
    assert labels["height_unit"] == "Height Unit" and "detrend" in labels
    text = in_blender_words("give --height-unit; check --deg-per-px, --detrend and --crop; --scheduler stays")
    assert text == (f"give {labels['height_unit']}; check {labels['deg_per_px']}, {labels['detrend']} and "
                    f"{labels['use_crop']}; --scheduler stays")


def test_an_operator_error_names_the_fields_the_user_sees(registered, tmp_path) -> None:
    # A crop that holds only invalid heights: the core message names --crop and --region.
    z = np.full((40, 40), np.nan)
    z[30:, 30:] = 1.0
    csv = readers.save_grid(tmp_path / "holes.csv", z, "um")
    props = bpy.context.scene.urushi.roughness
    props.height_unit, props.pitch_x_um, props.pitch_y_um = "um", 2.0, 2.0
    props.use_crop, props.crop_x, props.crop_y, props.crop_w, props.crop_h = True, 0, 0, 10, 10
    try:
        with pytest.raises(RuntimeError) as info:
            bpy.ops.urushi.measure_roughness(filepath=str(csv))
    finally:
        props.use_crop = False
    message = str(info.value)
    assert "--" not in message and "Crop" in message, message
