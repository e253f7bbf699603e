"""The sample library on the scene: storage API, .blend round trip, operators, calibration."""

from __future__ import annotations

import json

import bpy
import pytest

from urushi.core.calibration import library as core_library
from urushi.core.calibration import regression


def _lib(scene):
    return scene.urushi.library


def test_add_or_update_sample_keeps_fields_given_by_other_workflows(registered, empty_scene) -> None:
    from urushi.addon import library

    item = library.add_or_update_sample(empty_scene, "cup", R=0.256, R_settings={"detrend": "plane", "k": 6},
                                        R_input_sha256="ab" * 32, kind="lacquer")
    assert item.has_R and not item.has_m and json.loads(item.R_settings)["k"] == 6
    item = library.add_or_update_sample(empty_scene, "cup", m=0.0193, m_stderr=4e-4,
                                        fit_settings={"model": "beckmann"}, color=(0.5, 0.1, 0.05), ior=1.52)
    assert len(_lib(empty_scene)) == 1
    rec = library.sample_to_record(item)
    assert rec["R"] == pytest.approx(0.256) and rec["m"] == pytest.approx(0.0193)
    assert rec["m_settings"] == {"model": "beckmann"} and rec["R_settings"]["detrend"] == "plane"
    assert rec["color"]["rgb"] == pytest.approx([0.5, 0.1, 0.05]) and rec["ior"] == pytest.approx(1.52)
    assert rec["F0"] is None and rec["R_stderr"] is None and rec["created"]
    with pytest.raises(ValueError, match="m"):  # UrushiInputError is a ValueError
        library.add_or_update_sample(empty_scene, "cup", m=-1.0)
    assert library.sample_to_record(item)["m"] == pytest.approx(0.0193)  # unchanged by the failed update


def test_records_round_trip_through_the_scene(registered, empty_scene) -> None:
    from urushi.addon import library

    spec = {"wavelength_nm": [400.0, 700.0], "reflectance": [0.1, 0.5]}
    sample = core_library.make_sample("plate", kind="paint", R=0.05, R_stderr=0.001, m=0.003,
                                      color={"spectrum": spec}, notes="n", use_in_calibration=False)
    item = library.record_to_sample(empty_scene, sample.to_dict())
    back = core_library.sample_from_dict(library.sample_to_record(item))
    assert (back.name, back.kind, back.notes, back.m_settings) == ("plate", "paint", "n", {})
    assert back.R == pytest.approx(0.05, rel=1e-7) and back.m == pytest.approx(0.003, rel=1e-7)  # float32 on the scene
    assert back.color == {"spectrum": spec} and back.use_in_calibration is False
    assert back.R_stderr == pytest.approx(0.001) and back.created == sample.created


def test_library_and_calibration_survive_save_and_reload(registered, empty_scene, tmp_path) -> None:
    assert bpy.ops.urushi.library_load_presets() == {'FINISHED'}
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}
    scene = bpy.context.scene
    scene.urushi.library_index = 2
    c1 = scene.urushi.calibration.c1
    path = tmp_path / "lib.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert len(bpy.context.scene.urushi.library) == 0
    bpy.ops.wm.open_mainfile(filepath=str(path))
    scene = bpy.context.scene
    names = [item.name for item in _lib(scene)]
    assert names == core_library.presets().names() and scene.urushi.library_index == 2
    assert all(item.source == "from the paper" for item in _lib(scene))
    assert _lib(scene)["lacquer C"].m == pytest.approx(0.00287) and not _lib(scene)["sake cup"].has_m
    cal = scene.urushi.calibration
    assert cal.valid and cal.n == 4 and cal.c1 == pytest.approx(c1)
    assert cal.plot is not None and cal.plot.packed_file is not None and tuple(cal.plot.size) == (720, 600)
    from urushi.addon import library

    restored = library.calibration_from_scene(scene)
    ref = core_library.calibrate(core_library.presets())
    # Blender stores R and m as float32 (relative 6e-8); the calibration JSON itself is float64.
    assert restored.c1 == pytest.approx(ref.c1, rel=1e-6) and restored.labels == ref.labels
    assert restored.c1 == c1 or restored.c1 == pytest.approx(c1, rel=1e-7)


def test_add_duplicate_remove_operators(registered, empty_scene) -> None:
    ops = bpy.ops.urushi
    assert ops.library_remove.poll() is False  # nothing to remove in an empty library
    assert ops.library_add() == {'FINISHED'} and ops.library_add() == {'FINISHED'}
    assert [i.name for i in _lib(empty_scene)] == ["Sample", "Sample (2)"]
    _lib(empty_scene)[1].has_m, _lib(empty_scene)[1].m = True, 0.02
    assert ops.library_duplicate() == {'FINISHED'}
    dup = _lib(empty_scene)[2]
    assert dup.name == "Sample (2) copy" and dup.has_m and dup.m == pytest.approx(0.02)
    assert empty_scene.urushi.library_index == 2
    empty_scene.urushi.library_index = 0
    assert ops.library_remove() == {'FINISHED'}
    assert [i.name for i in _lib(empty_scene)] == ["Sample (2)", "Sample (2) copy"]
    assert empty_scene.urushi.library_index == 0


def test_data_changing_operators_push_undo_and_export_does_not() -> None:
    from urushi.operators import calibrate, library_add, library_apply, library_duplicate, library_export, library_import, library_load_presets, library_remove

    for cls in (library_add.URUSHI_OT_library_add, library_remove.URUSHI_OT_library_remove,
                library_duplicate.URUSHI_OT_library_duplicate, library_import.URUSHI_OT_library_import,
                library_load_presets.URUSHI_OT_library_load_presets, library_apply.URUSHI_OT_library_apply,
                calibrate.URUSHI_OT_calibrate):
        assert {'REGISTER', 'UNDO'} <= cls.bl_options, cls
    assert 'UNDO' not in library_export.URUSHI_OT_library_export.bl_options


def test_export_then_import_merges_without_losing_entries(registered, empty_scene, tmp_path) -> None:
    from urushi.addon import library

    bpy.ops.urushi.library_load_presets()
    for ext in ("json", "csv"):
        out = tmp_path / f"lib.{ext}"
        assert bpy.ops.urushi.library_export(filepath=str(out)) == {'FINISHED'}
        assert core_library.read_any(out).names() == core_library.presets().names()
    library.add_or_update_sample(empty_scene, "PVC", m=0.0030)  # now conflicts with the file's PVC
    assert bpy.ops.urushi.library_import(filepath=str(tmp_path / "lib.json")) == {'FINISHED'}
    names = [i.name for i in _lib(empty_scene)]
    assert len(names) == 9 and "PVC (2)" in names
    assert _lib(empty_scene)["PVC (2)"].m == pytest.approx(0.002222) and _lib(empty_scene)["PVC"].m == pytest.approx(0.003)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(RuntimeError, match="not valid JSON"):  # bpy.ops raises on an ERROR report
        bpy.ops.urushi.library_import(filepath=str(tmp_path / "bad.json"))
    assert len(_lib(empty_scene)) == 9


def test_loading_the_presets_twice_adds_no_copies(registered, empty_scene) -> None:
    """The scene keeps R, m and colours in float32: the second load finds every preset identical."""
    from urushi.addon import library

    assert bpy.ops.urushi.library_load_presets() == {'FINISHED'}
    again = library.merge_into_scene(empty_scene, core_library.presets())
    assert set(again.identical) == set(core_library.presets().names()) and not again.renamed
    assert [i.name for i in _lib(empty_scene)] == core_library.presets().names()


def test_calibrate_operator_reports_errors_and_stores_result(registered, empty_scene) -> None:
    from urushi.addon import library

    with pytest.raises(RuntimeError, match="at least 2"):  # empty library: an ERROR report
        bpy.ops.urushi.calibrate()
    assert not empty_scene.urushi.calibration.valid
    assert library.calibration_from_scene(empty_scene) is regression.PAPER
    for i, R in enumerate((0.05, 0.1, 0.2, 0.3)):
        library.add_or_update_sample(empty_scene, f"s{i}", R=R, m=-0.0023 + 0.0831 * R + (-1) ** i * 2e-4,
                                     m_stderr=2e-4)
    empty_scene.urushi.calibration.method = "weighted"
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}
    cal = empty_scene.urushi.calibration
    ref = regression.fit([0.05, 0.1, 0.2, 0.3], [-0.0023 + 0.0831 * R + (-1) ** i * 2e-4
                                                  for i, R in enumerate((0.05, 0.1, 0.2, 0.3))])
    assert cal.valid and cal.n == 4 and cal.c1 == pytest.approx(ref.c1, rel=1e-6)  # equal weights: = OLS
    assert (cal.R_min, cal.R_max) == pytest.approx((0.05, 0.3)) and cal.intervals_available
    assert library.calibration_from_scene(empty_scene).method == "weighted"
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}  # again: the plot image is replaced, not duplicated
    assert len([im for im in bpy.data.images if im.name.startswith("Urushi R")]) == 1


def test_apply_sample_to_selected_objects(registered, empty_scene) -> None:
    from urushi.addon import library, materials

    mesh = bpy.data.meshes.new("m")
    obj = bpy.data.objects.new("obj", mesh)
    empty_scene.collection.objects.link(obj)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    library.add_or_update_sample(empty_scene, "cup", R=0.2560)  # R only: m through the paper's eq. 13
    empty_scene.urushi.library_index = 0
    assert bpy.ops.urushi.library_apply() == {'FINISHED'}
    mat = obj.material_slots[0].material
    prov = materials.material_provenance(mat)
    assert prov["m"] == pytest.approx(-0.0023 + 0.0831 * 0.2560) and prov["sample"] == "cup"


def test_panel_is_the_fourth_step_and_has_a_plot_preview(registered, empty_scene) -> None:
    # draw() needs a window (not available headless); check its placement and the preview it shows.
    from urushi.panels.library import URUSHI_PT_library

    bpy.ops.urushi.library_load_presets()
    bpy.ops.urushi.calibrate()
    props = empty_scene.urushi
    assert URUSHI_PT_library.bl_parent_id == "URUSHI_PT_main" and URUSHI_PT_library.bl_order == 4
    assert props.calibration.plot.preview is not None


def test_sidebar_material_and_apply_sample_take_the_scenes_calibration_and_library(registered, empty_scene) -> None:
    """One path (core.calibration.resolve): the sidebar's Measured Material and Apply Sample to Selected
    give the same m for a sample of the scene's library, through the calibration of this scene."""
    from urushi.addon import library, materials

    for i, R in enumerate((0.05, 0.1, 0.2, 0.3)):
        library.add_or_update_sample(empty_scene, f"s{i}", R=R, m=0.001 + 0.05 * R + (-1) ** i * 1e-4, m_stderr=1e-4)
    library.add_or_update_sample(empty_scene, "scan only", R=0.25)
    assert bpy.ops.urushi.calibrate() == {'FINISHED'}
    cal = library.calibration_from_scene(empty_scene)
    expected = cal.predict_m(0.25).m
    assert expected != pytest.approx(regression.PAPER.predict_m(0.25).m, rel=0.05)

    mesh = bpy.data.meshes.new("plate")
    obj = bpy.data.objects.new("plate", mesh)
    empty_scene.collection.objects.link(obj)
    obj.select_set(True)
    props = empty_scene.urushi.material
    props.source, props.sample = 'SAMPLE', "scan only"   # not a paper preset: found in the scene's library
    assert bpy.ops.urushi.create_material() == {'FINISHED'}
    sidebar = materials.material_provenance(obj.active_material)
    empty_scene.urushi.library_index = next(i for i, s in enumerate(empty_scene.urushi.library) if s.name == "scan only")
    assert bpy.ops.urushi.library_apply() == {'FINISHED'}
    applied = materials.material_provenance(obj.active_material)
    assert sidebar["m"] == pytest.approx(expected, rel=1e-6) and applied["m"] == pytest.approx(expected, rel=1e-6)
    assert sidebar["calibration"].startswith("scene calibration") and applied["calibration"] == sidebar["calibration"]
