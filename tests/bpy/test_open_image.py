"""Plots and previews: "Open in Image Editor" and the width-filling preview scale (headless parts;
a new window is only possible in the real-Blender GUI session)."""

from __future__ import annotations

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)


def test_open_image_shows_the_plot_in_an_open_image_editor(registered):
    image = bpy.data.images.new("Urushi Plot", 64, 32)
    area = bpy.context.screen.areas[0]
    area.type = 'IMAGE_EDITOR'
    assert bpy.ops.urushi.open_image(image_name=image.name) == {'FINISHED'}
    assert area.spaces.active.image == image


def test_open_image_reports_what_it_cannot_do(registered):
    with pytest.raises(RuntimeError, match="No image named 'gone'"):
        bpy.ops.urushi.open_image(image_name="gone")
    bpy.data.images.new("Urushi Plot", 8, 8)
    assert not any(a.type == 'IMAGE_EDITOR' for a in bpy.context.screen.areas)
    with pytest.raises(RuntimeError, match="could not open a new window"):   # background mode
        bpy.ops.urushi.open_image(image_name="Urushi Plot")


def test_previews_fill_the_region_but_never_shrink_below_the_minimum(registered):
    from urushi.panels import _widgets

    assert bpy.context.region is None                       # headless: no region to fill
    assert _widgets.fill_scale() == _widgets.PLOT_SCALE
    assert _widgets.fill_scale(3.0) == 3.0
