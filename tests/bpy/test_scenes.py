"""addon.scenes / addon.render: the capture scene matches the geometry convention of docs/design.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bpy  # noqa: E402  (required: tests/bpy fail loudly without it)

from urushi.addon import render, scenes  # noqa: E402
from urushi.core.capture import description as capture, simulation_plan as sp  # noqa: E402
from urushi.core.synthetic import shapes  # noqa: E402


def test_camera_and_light_positions_follow_the_convention(empty_scene) -> None:
    cap = capture.preset("sake-cup", width=96, height=64)
    built = scenes.build_capture_scene(empty_scene, cap, mesh=shapes.sphere(0.02, 16, 32))
    t = math.radians(15)
    assert np.allclose(built.camera.matrix_world.translation, [0.5 * math.sin(t), 0, 0.5 * math.cos(t)], atol=1e-6)
    assert np.allclose(built.light.location, [-1.3 * math.sin(t), 0, 1.3 * math.cos(t)], atol=1e-6)
    # The camera looks at the origin: its -Z axis points from it to the origin.
    fwd = -np.array(built.camera.matrix_world.to_3x3().col[2])
    assert np.allclose(fwd, -np.array(built.camera.matrix_world.translation) / 0.5, atol=1e-6)
    assert built.light.data.energy == pytest.approx(4 * math.pi)
    assert (empty_scene.render.resolution_x, empty_scene.render.resolution_y) == (96, 64)
    # deg_per_px: lens/sensor = f_px / W
    data = built.camera.data
    assert data.lens / data.sensor_width * 96 == pytest.approx(cap.focal_px(), rel=1e-6)


def test_image_orientation_and_deg_per_px_by_rendering(empty_scene) -> None:
    """Camera straight above a plane: +X is image right, +Y image up, and pixels span deg_per_px."""
    cap = capture.Capture(camera_distance_mm=500, light_distance_mm=500, width=64, height=48, deg_per_px=0.1)
    scenes.build_capture_scene(empty_scene, cap)
    plan = sp.make_plan(cap, concave=False, geometry_passes=True).with_changes(samples=1)
    render.apply_plan(empty_scene, plan, filter_width_px=0.01)
    pos = render.render_passes(empty_scene, ("position",))["position"]
    assert pos.shape == (48, 64, 3)
    assert pos[24, 63, 0] > 0 > pos[24, 0, 0]           # +X to the right
    assert pos[0, 32, 1] > 0 > pos[47, 32, 1]           # +Y up (row 0 at the top)
    # Pixel centre x (integers, principal point (W-1)/2) maps to d * tan-offset on the plane.
    expect = 0.5 * (63 - 31.5) / cap.focal_px()
    assert pos[24, 63, 0] == pytest.approx(expect, rel=1e-3)


def test_render_border_is_cropped_to_the_plan(empty_scene) -> None:
    cap = capture.preset("sake-cup", width=128, height=128)
    scenes.build_capture_scene(empty_scene, cap, mesh=shapes.sphere(0.02, 16, 32))
    plan = sp.make_plan(cap, concave=False, border_px=(10, 20, 42, 36)).with_changes(samples=1)
    render.apply_plan(empty_scene, plan)
    img = render.render_passes(empty_scene)["combined"]
    assert img.shape == (16, 32, 4)
    cyc = empty_scene.cycles
    assert (cyc.max_bounces, cyc.glossy_bounces, cyc.pixel_filter_type) == (0, 0, 'BOX')
    assert not cyc.use_denoising and not cyc.caustics_reflective


def _photo_exr(path, size: int = 96, m: float = 0.02):
    """An HDR 'photo' of the sake-cup capture of a 20 mm sphere with Beckmann m (exact geometry)."""
    from urushi.core import hdr
    from urushi.core.synthetic import shapes as sh

    cap = capture.preset("sake-cup", width=size, height=size)
    img = 2.0 * sh.exact_geometry(cap, "sphere", 0.02, 4).specular(m)
    rgb = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    hdr.HDRImage(rgb=rgb, valid=np.ones(img.shape, bool), variance=np.full(rgb.shape, np.nan, np.float32),
                 meta={}).write(path, variance=False)
    return path


def _set_sphere_capture(props, tmp_path) -> None:
    props.preset, props.width, props.height = "sake-cup", 96, 96
    mesh_path = tmp_path / "sphere.ply"
    shapes.write(shapes.sphere(0.02, 64, 128), mesh_path)
    props.mesh_path = str(mesh_path)
    props.hdr_path = str(_photo_exr(tmp_path / "photo.exr"))


def _rna_values(struct) -> dict:
    """Every plain (non-pointer, non-collection) RNA property of ``struct``."""
    out = {}
    for prop in struct.bl_rna.properties:
        if prop.type in ('POINTER', 'COLLECTION') or prop.identifier == "rna_type":
            continue
        value = getattr(struct, prop.identifier)
        out[prop.identifier] = tuple(value) if hasattr(value, "__len__") and not isinstance(value, str) else value
    return out


def snapshot(scene) -> dict:
    """What a capture must leave as it was in the user's scene: render, Cycles, colour and unit
    settings, world, camera, view-layer passes, and every object with its transform and materials."""
    return {
        "render": _rna_values(scene.render), "image": _rna_values(scene.render.image_settings),
        "cycles": _rna_values(scene.cycles), "view": _rna_values(scene.view_settings),
        "units": _rna_values(scene.unit_settings),
        "layers": [_rna_values(layer) for layer in scene.view_layers],
        "world": scene.world.name if scene.world else None, "camera": scene.camera.name if scene.camera else None,
        "objects": sorted((o.name, tuple(map(tuple, o.matrix_basis)), o.hide_render,
                           tuple(s.material.name if s.material else "" for s in o.material_slots))
                          for o in scene.objects),
    }


@pytest.fixture()
def factory_registered():
    """Blender's factory startup file (Cube, Light, Camera in "Scene") with Urushi registered."""
    import urushi

    bpy.ops.wm.read_factory_settings(use_empty=False)
    urushi.register()
    try:
        yield bpy.context.scene
    finally:
        urushi.unregister()


def test_operators_build_the_scene_and_fit_a_photo(registered, tmp_path) -> None:
    """Background mode: both operators run synchronously and store plan and result on the scene."""
    scene = bpy.context.scene
    props = scene.urushi.capture
    _set_sphere_capture(props, tmp_path)
    assert bpy.ops.urushi.build_capture_scene() == {'FINISHED'}
    assert '"glossy_bounces": 0' in props.plan_json
    assert bpy.ops.urushi.fit_curved() == {'FINISHED'}
    assert props.has_result and props.m == pytest.approx(0.02, rel=0.03)
    assert props.plot_image is not None and props.renders == 2


def test_capture_lives_in_its_own_scene_and_the_user_scene_is_untouched(factory_registered, tmp_path) -> None:
    """The factory Cube (2 m, around the camera of the 500 mm capture) stays in the user's scene:
    the capture scene holds only its camera, light and object, so the fit still finds the highlight."""
    user = factory_registered
    props = user.urushi.capture
    _set_sphere_capture(props, tmp_path)
    user.render.engine = 'CYCLES'  # so the user's own Cycles settings exist and must survive
    user.cycles.samples, user.cycles.max_bounces = 77, 9
    before = snapshot(user)
    assert bpy.ops.urushi.build_capture_scene() == {'FINISHED'}
    capture_scene = scenes.find_capture_scene(user)
    assert capture_scene is not None and capture_scene != user and scenes.is_capture_scene(capture_scene)
    assert not scenes.is_capture_scene(user) and bpy.context.scene == user
    names = {o.name for o in capture_scene.objects}
    assert not names & {"Cube", "Light", "Camera"}
    sphere = scenes.capture_object(capture_scene).name
    assert names == {capture_scene.camera.name, sphere, "Urushi Capture Light"}
    assert (capture_scene.cycles.max_bounces, capture_scene.render.resolution_x) == (0, 96)
    assert capture_scene.urushi.capture.mesh_path == props.mesh_path  # the panel shows it there too
    assert bpy.ops.urushi.fit_curved() == {'FINISHED'}
    assert props.m == pytest.approx(0.02, rel=0.03)
    assert snapshot(user) == before
    assert user.cycles.samples == 77  # (the snapshot is not vacuous)
    # Rebuilding reuses Urushi's scene and deletes what it created there (no leftover samples).
    props.property_unset("mesh_path")
    assert bpy.ops.urushi.build_capture_scene() == {'FINISHED'}
    assert scenes.find_capture_scene(user) == capture_scene
    assert [s for s in bpy.data.scenes if scenes.is_capture_scene(s)] == [capture_scene]
    assert len(capture_scene.objects) == 3 and sphere not in bpy.data.objects
    assert scenes.capture_object(capture_scene).name == "Urushi Capture Sample"
    assert snapshot(user) == before


def test_a_user_object_is_linked_not_moved_or_copied(factory_registered) -> None:
    user = factory_registered
    cube = bpy.data.objects["Cube"]
    cube.location = (0.3, 0.0, 0.0)
    props = user.urushi.capture
    props.preset, props.width, props.height, props.object = "flat", 32, 32, cube
    before = snapshot(user)
    n_objects, n_meshes = len(bpy.data.objects), len(bpy.data.meshes)
    assert bpy.ops.urushi.build_capture_scene() == {'FINISHED'}
    capture_scene = scenes.find_capture_scene(user)
    assert scenes.capture_object(capture_scene) == cube and set(cube.users_scene) == {user, capture_scene}
    assert (len(bpy.data.objects), len(bpy.data.meshes)) == (n_objects + 2, n_meshes)  # camera, light only
    assert snapshot(user) == before
    # Rebuilding unlinks the user's object from the capture scene but never deletes it.
    props.object = None
    assert bpy.ops.urushi.build_capture_scene() == {'FINISHED'}
    assert bpy.data.objects.get("Cube") == cube and list(cube.users_scene) == [user]
    assert snapshot(user) == before


def test_a_user_scene_named_like_the_capture_scene_is_not_reused(empty_scene) -> None:
    empty_scene.name = scenes.PREFIX
    made = scenes.capture_scene()
    assert made != empty_scene and scenes.is_capture_scene(made) and not scenes.is_capture_scene(empty_scene)
    assert scenes.capture_scene() == made


def test_fit_without_a_capture_object_is_refused(empty_scene) -> None:
    from urushi.addon import curved as fit
    from urushi.core.util.errors import UrushiInputError

    cap = capture.preset("sake-cup", width=16, height=16)
    with pytest.raises(UrushiInputError, match="no capture object"):
        fit.fit_curved(empty_scene, cap, None, np.zeros((16, 16, 3)))


def test_cli_file_holds_only_the_capture_scene(tmp_path, capfd) -> None:
    """`urushi scene -o OUT.blend`: the saved file's only scene is the capture, without factory objects."""
    import json

    from urushi.cli import main

    out_blend = tmp_path / "c.blend"
    assert main(["scene", "--preset", "flat", "--width", "16", "--height", "16", "-o", str(out_blend), "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    bpy.ops.wm.open_mainfile(filepath=str(out_blend))
    assert [s.name for s in bpy.data.scenes] == [out["scene"]] and bpy.context.scene.name == out["scene"]
    scene = bpy.context.scene
    assert scenes.is_capture_scene(scene)
    assert sorted(o.name for o in scene.objects) == sorted(out["objects"].values())
    assert scenes.capture_object(scene).name == out["objects"]["object"]


def test_custom_capture_lengths_and_angles_are_in_scene_units(registered) -> None:
    """The panel's lengths are Blender distances (m) and its tilts angles (rad), shown in the scene's
    units; the capture description gets mm and degrees."""
    import math

    from urushi.addon.capture_props import capture_of

    props = bpy.context.scene.urushi.capture
    rna = props.bl_rna.properties
    assert (rna["camera_distance"].subtype, rna["camera_distance"].unit) == ('DISTANCE', 'LENGTH')
    assert (rna["light_tilt"].subtype, rna["light_tilt"].unit) == ('ANGLE', 'ROTATION')
    props.preset = "CUSTOM"
    props.camera_distance, props.camera_tilt = 0.4, math.radians(20.0)
    props.light_distance, props.light_tilt, props.light_radius = 1.2, math.radians(-10.0), 0.0025
    cap = capture_of(props)
    assert cap.camera_distance_mm == pytest.approx(400.0) and cap.camera_tilt_deg == pytest.approx(20.0)
    assert cap.light_distance_mm == pytest.approx(1200.0) and cap.light_tilt_deg == pytest.approx(-10.0)
    assert cap.light_radius_mm == pytest.approx(2.5)
