"""Menus and drag-and-drop: every operator in a menu, so F3 (menu search) finds it (issue 18).

- Object ▸ Urushi and the 3D viewport's right-click menu ▸ Urushi: the whole workflow.
- Material tab ▸ (v) specials ▸ Urushi: the material operators.
- File ▸ Import: a height map (Measure Roughness) and RAW brackets (Add RAW Files).
- Drag and drop onto the 3D viewport (``bpy.types.FileHandler``, Blender 4.1+): height maps,
  RAW files and EXR images start the matching operator with the file filled in.
"""

from __future__ import annotations

import bpy

from ..addon import file_types

#: Operators of the Object ▸ Urushi menu, in workflow order; None draws a separator.
WORKFLOW: tuple[str | None, ...] = (
    "urushi.measure_roughness", None,
    "urushi.hdr_add_files", "urushi.hdr_clear_files", "urushi.merge_hdr", None,
    "urushi.fit_flat", None,
    "urushi.library_add", "urushi.library_remove", "urushi.library_duplicate", "urushi.library_import",
    "urushi.library_export", "urushi.library_load_presets", "urushi.calibrate", None,
    "urushi.library_publish", "urushi.register_asset_library", None,
    "urushi.create_material", "urushi.material_from_maps", "urushi.library_apply", "urushi.material_preview",
    "urushi.rebuild_material", None,
    "urushi.build_capture_scene", "urushi.fit_curved", None,
    "urushi.campaign_open", "urushi.campaign_run", None,
    "urushi.doctor",
)
#: Operators of the Material specials menu ▸ Urushi.
MATERIAL: tuple[str, ...] = ("urushi.create_material", "urushi.material_from_maps", "urushi.library_apply",
                             "urushi.rebuild_material", "urushi.material_preview")


def _draw_ops(layout: bpy.types.UILayout, idnames: tuple[str | None, ...]) -> None:
    for idname in idnames:
        if idname is None:
            layout.separator()
        else:
            layout.operator(idname)


class URUSHI_MT_object(bpy.types.Menu):
    """Measured gloss: roughness, HDR, fits, calibration, materials"""

    bl_idname = "URUSHI_MT_object"
    bl_label = "Urushi"

    def draw(self, context: bpy.types.Context) -> None:
        self.layout.operator_context = 'INVOKE_DEFAULT'  # file browsers, modal jobs with Esc
        _draw_ops(self.layout, WORKFLOW)


class URUSHI_MT_material(bpy.types.Menu):
    """Measured materials"""

    bl_idname = "URUSHI_MT_material"
    bl_label = "Urushi"

    def draw(self, context: bpy.types.Context) -> None:
        self.layout.operator_context = 'INVOKE_DEFAULT'
        _draw_ops(self.layout, MATERIAL)


def _submenu(menu: type[bpy.types.Menu]):
    def draw(self, context: bpy.types.Context) -> None:
        self.layout.separator()
        self.layout.menu(menu.bl_idname, icon='MATERIAL')
    return draw


def _draw_import(self, context: bpy.types.Context) -> None:
    self.layout.operator("urushi.measure_roughness", text="Height Map (Urushi Roughness)")
    self.layout.operator("urushi.hdr_add_files", text="RAW Bracket (Urushi HDR)").role = 'BRACKET'


class _ViewportDrop:
    """Drops onto the 3D viewport only (other editors keep their own handlers)."""

    @classmethod
    def poll_drop(cls, context: bpy.types.Context) -> bool:
        return context.area is not None and context.area.type == 'VIEW_3D'


class URUSHI_FH_height_map(_ViewportDrop, bpy.types.FileHandler):
    """Drop a laser height map on the viewport: Measure Roughness"""

    bl_idname, bl_label = "URUSHI_FH_height_map", "Measure Roughness (Urushi)"
    bl_import_operator = "urushi.measure_roughness"
    bl_file_extensions = file_types.extensions(file_types.HEIGHT_MAP)


class URUSHI_FH_raw(_ViewportDrop, bpy.types.FileHandler):
    """Drop RAW photos on the viewport: add them to the HDR bracket"""

    bl_idname, bl_label = "URUSHI_FH_raw", "Add to HDR Bracket (Urushi)"
    bl_import_operator = "urushi.hdr_add_files"
    bl_file_extensions = file_types.extensions(file_types.RAW)


class URUSHI_FH_hdr_image(_ViewportDrop, bpy.types.FileHandler):
    """Drop an HDR EXR of a flat sample on the viewport: Fit Beckmann Roughness"""

    bl_idname, bl_label = "URUSHI_FH_hdr_image", "Fit Beckmann Roughness (Urushi)"
    bl_import_operator = "urushi.fit_flat"
    bl_file_extensions = file_types.extensions(file_types.HDR_IMAGE)


classes: tuple[type, ...] = (URUSHI_MT_object, URUSHI_MT_material,
                             URUSHI_FH_height_map, URUSHI_FH_raw, URUSHI_FH_hdr_image)

#: (menu type name, draw function) pairs appended on register, removed in reverse.
MENUS: tuple[tuple[str, object], ...] = (
    ("VIEW3D_MT_object", _submenu(URUSHI_MT_object)),
    ("VIEW3D_MT_object_context_menu", _submenu(URUSHI_MT_object)),
    ("MATERIAL_MT_context_menu", _submenu(URUSHI_MT_material)),
    ("TOPBAR_MT_file_import", _draw_import),
)


def register_menus() -> None:
    for menu, draw in MENUS:
        getattr(bpy.types, menu).append(draw)


def unregister_menus() -> None:
    for menu, draw in reversed(MENUS):
        getattr(bpy.types, menu).remove(draw)
