"""Operator "Open in Image Editor": a plot or preview at full size, where it can be zoomed and saved."""

from __future__ import annotations

import bpy

from ._base import UrushiOperator


def _largest_area(screen: bpy.types.Screen) -> bpy.types.Area:
    return max(screen.areas, key=lambda area: area.width * area.height)


class URUSHI_OT_open_image(UrushiOperator, bpy.types.Operator):
    """Show this plot or preview in an Image Editor at full size (an open one, else a new window)"""

    bl_idname = "urushi.open_image"
    bl_label = "Open in Image Editor"
    bl_options = {'REGISTER', 'INTERNAL'}  # a panel's button for one image; changes what an editor shows

    image_name: bpy.props.StringProperty(name="Image", options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def unavailable(cls, context: bpy.types.Context) -> str | None:
        return "Needs a Blender window" if context.window is None or context.screen is None else None

    def run(self, context: bpy.types.Context) -> None:
        from ..core.util.errors import UrushiInputError

        image = bpy.data.images.get(self.image_name)
        if image is None:
            raise UrushiInputError(f"No image named {self.image_name!r}; draw the plot again")
        area = next((a for a in context.screen.areas if a.type == 'IMAGE_EDITOR'), None)
        window = context.window
        if area is None:
            # A new window (a copy of this one) with its largest area turned into an Image Editor,
            # so the user's own layout is left as it was.
            before = set(context.window_manager.windows)
            try:
                bpy.ops.wm.window_new()
            except RuntimeError:
                pass  # background mode has no window system: reported below
            window = next(iter(set(context.window_manager.windows) - before), None)
            if window is None:
                raise UrushiInputError("Blender could not open a new window; open an Image Editor and try again")
            area = _largest_area(window.screen)
            area.type = 'IMAGE_EDITOR'
        area.spaces.active.image = image
        region = next((r for r in area.regions if r.type == 'WINDOW'), None)
        if region is not None:
            with context.temp_override(window=window, area=area, region=region):
                bpy.ops.image.view_all(fit_view=True)
        self.report({'INFO'}, f"{image.name} ({image.size[0]} × {image.size[1]} px) in the Image Editor")
