"""Blender conventions (issue 18 item 4): every operator in a menu (F3 finds it), drop handlers that
start the matching operator with the file filled in, and polls that say why an operator is greyed."""

from __future__ import annotations

import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

import urushi.operators  # noqa: E402
from urushi.panels import menus  # noqa: E402


def test_every_operator_is_in_a_menu() -> None:
    """Every operator but the panels' internal helpers (file browsers of a field, a plot's open button)."""
    listed = {idname for idname in menus.WORKFLOW + menus.MATERIAL if idname is not None}
    commands = {cls.bl_idname for cls in urushi.operators.classes if 'INTERNAL' not in cls.bl_options}
    assert commands == listed
    assert {cls.bl_idname for cls in urushi.operators.classes} - commands == {"urushi.choose_file", "urushi.open_image"}


def test_menus_are_appended_and_removed(registered) -> None:
    for menu, draw in menus.MENUS:
        assert draw in getattr(bpy.types, menu)._dyn_ui_initialize(), menu
    assert bpy.types.URUSHI_MT_object.bl_label == "Urushi"


def test_menus_are_gone_after_unregister(empty_scene) -> None:
    import urushi

    urushi.register()
    urushi.unregister()
    for menu, draw in menus.MENUS:
        assert draw not in getattr(bpy.types, menu)._dyn_ui_initialize(), menu


def test_file_handlers_are_registered_for_height_maps_raw_and_exr(registered) -> None:
    handlers = {cls.bl_idname: cls for cls in menus.classes if issubclass(cls, bpy.types.FileHandler)}
    assert set(handlers) == {"URUSHI_FH_height_map", "URUSHI_FH_raw", "URUSHI_FH_hdr_image"}
    assert ".x3p" in handlers["URUSHI_FH_height_map"].bl_file_extensions.split(";")
    assert ".dng" in handlers["URUSHI_FH_raw"].bl_file_extensions.split(";")
    assert handlers["URUSHI_FH_hdr_image"].bl_file_extensions == ".exr"
    for cls in handlers.values():
        assert hasattr(bpy.types, cls.bl_idname)
        assert getattr(bpy.ops.urushi, cls.bl_import_operator.split(".")[1]).poll() is not None


def test_a_dropped_height_map_is_measured_without_a_file_browser(registered, tmp_path) -> None:
    """A drop invokes the operator with ``filepath`` set: it measures at once (no browser)."""
    from urushi.core.heightmap import x3p
    from urushi.core.synthetic import surfaces as S

    surf = S.paper_like("lacquer C", shape=(41, 41), correlation_length=30e-6)
    path = x3p.write(tmp_path / "c.x3p", surf.z, surf.pitch)
    props = bpy.context.scene.urushi.roughness
    assert bpy.ops.urushi.measure_roughness('INVOKE_DEFAULT', filepath=str(path)) == {'FINISHED'}
    assert props.has_result and props.R > 0 and props.filepath == str(path)


def test_dropped_raw_files_join_the_bracket(registered, tmp_path) -> None:
    for name in ("a.dng", "b.dng"):
        (tmp_path / name).write_bytes(b"")
    files = [{"name": "a.dng"}, {"name": "b.dng"}]
    assert bpy.ops.urushi.hdr_add_files('INVOKE_DEFAULT', directory=str(tmp_path), files=files) == {'FINISHED'}
    assert [f.name for f in bpy.context.scene.urushi.hdr.frames] == ["a.dng", "b.dng"]


def test_a_greyed_operator_says_why(registered) -> None:
    with pytest.raises(RuntimeError, match="Select the objects that get the material"):
        bpy.ops.urushi.library_apply()
    with pytest.raises(RuntimeError, match="No active sample"):
        bpy.ops.urushi.library_remove()
    with pytest.raises(RuntimeError, match="no material to preview"):
        bpy.ops.urushi.material_preview()


def test_choose_file_filters_by_the_fields_file_types_and_sets_the_field(registered, tmp_path) -> None:
    from urushi.addon import file_types
    from urushi.operators import choose_file

    assert set(choose_file.FIELDS) >= {"roughness.filepath", "fit_flat.filepath", "capture.mesh_path",
                                       "material.spectrum_path", "material.calibration_path", "material.library_path"}
    assert file_types.glob(choose_file.FIELDS["capture.mesh_path"]) == "*.obj;*.ply"
    assert "*.x3p" in file_types.glob(choose_file.FIELDS["roughness.filepath"]).split(";")
    path = str(tmp_path / "cup.obj")
    assert bpy.ops.urushi.choose_file(field="capture.mesh_path", filepath=path) == {'FINISHED'}
    assert bpy.context.scene.urushi.capture.mesh_path == path
