"""Drawing blocks shared by the Urushi panels: property columns, sub-sections, result rows, plots.

Every function only reads data and adds widgets to a layout (panels never write data). The
open/closed state of a sub-section is UI state that Blender keeps with the panel.
"""

from __future__ import annotations

import textwrap
from typing import Iterable, Optional, Sequence

import bpy

#: Share of a row taken by its label, as in Blender's property split (the value gets the rest).
LABEL_FACTOR = 0.4
#: The same for read-only result rows, whose values are longer (a number and its unit or note).
RESULT_FACTOR = 0.32
#: Size of a plot or preview image, in units of the icon size (about 20 px each).
PLOT_SCALE = 8.0
#: Characters per line of wrapped text (warnings) at the sidebar's default width.
WRAP_CHARS = 40


class SidebarSection:
    """Mixin of the sub-panels of the Urushi tab in the 3D viewport's sidebar (set ``bl_order``)."""

    bl_parent_id = "URUSHI_PT_main"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Urushi"


def prop_column(layout: bpy.types.UILayout, align: bool = True) -> bpy.types.UILayout:
    """A column in Blender's property-split style (label left, field right, no decorators)."""
    col = layout.column(align=align)
    col.use_property_split = True
    col.use_property_decorate = False
    return col


def section(layout: bpy.types.UILayout, idname: str, title: str,
            default_closed: bool = True) -> Optional[bpy.types.UILayout]:
    """A collapsible sub-section; its body layout (property-split) or None while it is closed."""
    header, body = layout.panel(idname, default_closed=default_closed)
    header.label(text=title)
    if body is None:
        return None
    body.use_property_split = True
    body.use_property_decorate = False
    return body


def value_rows(layout: bpy.types.UILayout, rows: Iterable[tuple[str, str]], factor: float = RESULT_FACTOR) -> None:
    """Read-only ``label | value`` rows (right-aligned labels, as in Blender's property split)."""
    col = layout.column(align=True)
    for label, value in rows:
        split = col.split(factor=factor, align=True)
        left = split.row()
        left.alignment = 'RIGHT'
        left.label(text=label)
        split.label(text=value)


def result_box(layout: bpy.types.UILayout, title: str, rows: Sequence[tuple[str, str]],
               warnings: str = "") -> bpy.types.UILayout:
    """A box with a title, ``label | value`` rows and the ``" | "``-separated warnings."""
    box = layout.box()
    box.label(text=title, icon='CHECKMARK')
    value_rows(box, rows)
    warning_lines(box, warnings)
    return box


def warning_lines(layout: bpy.types.UILayout, warnings: str, width: int = WRAP_CHARS) -> None:
    """Each warning of a ``" | "``-separated string, wrapped, the first line with an error icon."""
    col = layout.column(align=True)
    for warning in (w for w in warnings.split(" | ") if w):
        for i, line in enumerate(textwrap.wrap(warning, width)):
            col.label(text=line, icon='ERROR' if i == 0 else 'BLANK1')


def fill_scale(minimum: float = PLOT_SCALE, margin_px: int = 40) -> float:
    """Icon scale that fills the width of the region being drawn (never below ``minimum``).

    Why: a fixed scale draws plots at about 160 px whatever the sidebar's width; their axes are
    unreadable. One icon unit is 20 px at UI scale 1.
    """
    region = bpy.context.region
    if region is None:
        return minimum
    unit = 20.0 * bpy.context.preferences.system.ui_scale
    return max(minimum, (region.width - margin_px) / unit)


def open_button(layout: bpy.types.UILayout, image: bpy.types.Image, text: str = "") -> None:
    """The "Open in Image Editor" button of one image."""
    layout.operator("urushi.open_image", text=text, icon='WINDOW').image_name = image.name


def plot_preview(layout: bpy.types.UILayout, image: Optional[bpy.types.Image], title: str = "",
                 scale: Optional[float] = None) -> None:
    """An image (plot or preview) under its title with an "Open in Image Editor" button; nothing
    without an image. ``scale=None``: as wide as the region (:func:`fill_scale`)."""
    if image is None:
        return
    row = layout.row(align=True)
    row.label(text=title or image.name, icon='IMAGE_DATA')
    open_button(row, image)
    layout.template_icon(icon_value=layout.icon(image), scale=fill_scale() if scale is None else scale)


def preview_strip(layout: bpy.types.UILayout, items: Sequence[tuple[Optional[bpy.types.Image], str]],
                  scale: Optional[float] = None) -> None:
    """Previews side by side, each under its (short) title with an open button; the absent ones are
    left out. ``scale=None``: the region's width shared among them."""
    present = [(image, title) for image, title in items if image is not None]
    if not present:
        return
    if scale is None:
        scale = max(PLOT_SCALE / 1.8, fill_scale(0.0) / len(present))
    grid = layout.grid_flow(row_major=True, columns=len(present), even_columns=True, align=True)
    for image, title in present:
        col = grid.column(align=True)
        col.alignment = 'CENTER'
        row = col.row(align=True)
        row.label(text=title)
        open_button(row, image)
        col.template_icon(icon_value=layout.icon(image), scale=scale)


def path_field(layout: bpy.types.UILayout, props: bpy.types.bpy_struct, group: str, attr: str,
               text: str | None = None) -> None:
    """A path property as text plus a browse button that shows only the files it takes
    (``urushi.choose_file``; ``group`` is its ``scene.urushi`` property group, e.g. "capture")."""
    row = layout.row(align=True)
    row.prop(props, attr, **({} if text is None else {"text": text}))
    row.operator("urushi.choose_file", text="", icon='FILEBROWSER').field = f"{group}.{attr}"
