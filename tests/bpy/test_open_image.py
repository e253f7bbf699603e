"""Plots and previews: "Open in Image Editor" and the width-filling preview scale (headless parts;
a new window is only possible in the real-Blender GUI session)."""

from __future__ import annotations

import numpy as np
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


def test_plots_for_panels_are_drawn_in_the_panel_style_and_previewed_at_their_own_size(registered):
    """addon/images: the plot callback runs with PANEL_PLOT_STYLE (matplotlib's default again after),
    and the calibration plot's preview has the image's own pixels, not Blender's 256 px preview."""
    import matplotlib

    from urushi.addon import images

    seen = {}

    def draw(folder):
        seen["size"] = matplotlib.rcParams["font.size"]
        return {}

    drawn = images.draw_plots(draw)
    assert seen["size"] == images.PANEL_PLOT_STYLE["font.size"] != matplotlib.rcParams["font.size"]
    assert drawn.error is None

    assert bpy.ops.urushi.library_load_presets() == {'FINISHED'}
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}
    image = bpy.context.scene.urushi.calibration.plot
    w, h = image.size
    assert max(w, h) > 256 and tuple(image.preview.image_size) == (w, h)
    px, pv = np.empty(w * h * 4, np.float32), np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    image.preview.image_pixels_float.foreach_get(pv)
    assert np.array_equal(px, pv)
