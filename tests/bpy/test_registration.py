"""Register, unregister and register again leaves nothing behind."""

from __future__ import annotations

import bpy
import pytest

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


def test_doctor_operator_reports_all_dependencies(registered, capfd) -> None:
    import numpy
    import scipy

    from urushi.core.util.environment import DEPENDENCIES

    capfd.readouterr()
    assert bpy.ops.urushi.doctor() == {'FINISHED'}
    # Background Blender prints operator reports as "Info: …": one line per dependency with
    # the version that is actually imported, then the verdict.
    lines = [line for line in capfd.readouterr().out.splitlines() if line.startswith("Info: ")]
    names = [line.split()[1] for line in lines[:-1]]
    assert names == [name for name, _ in DEPENDENCIES]
    assert f"Info: numpy {numpy.__version__}" in lines and f"Info: scipy {scipy.__version__}" in lines
    assert not any(line.endswith(" missing") for line in lines)
    assert lines[-1] == "Info: All dependencies importable"


def test_cli_command_is_registered_with_blender(registered) -> None:
    from urushi import registration

    assert registration._cli_handle is not None


def test_memory_limit_preference_sets_the_limit(empty_scene, monkeypatch) -> None:
    """The preference is read: changing it changes what core.util.limits enforces in Blender."""
    import addon_utils

    from urushi.core.util import limits

    monkeypatch.delenv(limits.ENV_VAR, raising=False)
    assert addon_utils.enable("urushi", default_set=True, handle_error=None) is not None
    try:
        prefs = bpy.context.preferences.addons["urushi"].preferences
        prefs.memory_limit_gib = 0.5
        assert limits.max_memory_bytes() == 1 << 29
        with pytest.raises(limits.UrushiInputError, match=r"limit of 0\.50 GiB"):
            limits.check_memory(1 << 30, "a test step")
        prefs.memory_limit_gib = 4.0
        assert limits.max_memory_bytes() == 4 << 30
        monkeypatch.setenv(limits.ENV_VAR, "1")  # the variable, when set, wins
        assert limits.max_memory_bytes() == 1 << 30
    finally:
        prefs.memory_limit_gib = 2.0  # the stored preference outlives this test otherwise
        addon_utils.disable("urushi", default_set=True)
    monkeypatch.delenv(limits.ENV_VAR)
    assert limits.max_memory_bytes() == 2 << 30  # unregistering clears the session limit


def test_no_setting_or_result_is_animatable(registered) -> None:
    from urushi.addon import properties

    for cls in properties.classes:
        for prop in cls.bl_rna.properties:
            if prop.identifier != "rna_type":
                assert not prop.is_animatable, f"{cls.__name__}.{prop.identifier} is animatable"


def test_flat_fit_choices_are_the_cores(registered) -> None:
    """The panel offers exactly the fit's models, amplitude modes, methods and channels."""
    from urushi.core.fit import flat, model

    rna = bpy.context.scene.urushi.fit_flat.bl_rna.properties
    items = {name: [item.identifier for item in rna[name].enum_items] for name in ("model", "amplitude", "method",
                                                                                   "channel")}
    assert items["model"] == list(model.MODELS) and "GGX" in [i.name for i in rna["model"].enum_items]
    assert items["amplitude"] == list(flat.AMPLITUDE_MODES) and items["method"] == list(flat.METHODS)
    assert items["channel"] == list(flat.CHANNELS)
