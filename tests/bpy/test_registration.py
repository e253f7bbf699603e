"""Register, unregister and register again leaves nothing behind."""

from __future__ import annotations

import bpy

import urushi
from urushi import operators, panels
from urushi.addon import preferences, properties


def _all_classes() -> tuple[type, ...]:
    return preferences.classes + properties.classes + operators.classes + panels.classes


def test_register_unregister_register_leaves_no_leftovers(empty_scene) -> None:
    before = set(dir(bpy.types))
    for round_ in range(2):
        urushi.register()
        for cls in _all_classes():
            assert cls.is_registered, (round_, cls)
        assert hasattr(bpy.types.Scene, "urushi")
        assert bpy.context.scene.urushi is not None
        urushi.unregister()
        for cls in _all_classes():
            assert not cls.is_registered, (round_, cls)
        assert not hasattr(bpy.types.Scene, "urushi")
    assert set(dir(bpy.types)) == before


def test_doctor_operator_reports_all_dependencies(registered) -> None:
    assert bpy.ops.urushi.doctor() == {'FINISHED'}


def test_cli_command_is_registered_with_blender(registered) -> None:
    from urushi import registration

    assert registration._cli_handle is not None


def test_no_setting_or_result_is_animatable(registered) -> None:
    from urushi.addon import properties

    for cls in properties.classes:
        for prop in cls.bl_rna.properties:
            if prop.identifier != "rna_type":
                assert not prop.is_animatable, f"{cls.__name__}.{prop.identifier} is animatable"
