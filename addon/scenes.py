"""Cycles scenes that reproduce the capture geometry (docs/design.md, "Capture geometry convention").

:func:`build_flat_capture` builds the flat capture of the paper's Fig. 9: a camera and a point
light co-located at +Z above a flat sample at the origin, rendered with direct light only
so that a pixel's value is exactly the single-scattering BRDF times the irradiance
(``docs/materials.md`` gives the analytic image). :func:`build_capture_scene` builds a general
capture (paper §6).

The Blender workflow builds the capture in a scene of its own (:func:`capture_scene`), never in
the user's: the simulation plan rewrites the render settings of the scene it is applied to, and
every other object of a scene (the default Cube around the camera) would be in the measurement
renders. The capture scene is marked with the custom property ``MARK``; the object built or
linked into it is recorded there (``OBJECT_KEY``, :func:`capture_object`), so the fit always
renders the same object.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import bpy

from ..core.capture.description import PAPER_DEG_PER_PX

#: Power (W) given to the capture's point light. A Cycles point light of power P has radiant
#: intensity I = P / (4π) W/sr (checked against a white Lambertian plane in
#: ``tests/bpy/test_materials.py``), so this gives I = 1 W/sr and the irradiance at a point
#: of the plane seen at angle φ is cos³φ / d² W/m².
LIGHT_POWER_W = 4.0 * math.pi

#: Name prefix of everything the capture builders create (objects, data, world) and the
#: default name of the capture scene.
PREFIX = "Urushi Capture"
#: Scene custom properties: the mark of a capture scene Urushi made (its value is the name it
#: was asked for), the object the capture was built with, and the scene it was built from.
MARK, OBJECT_KEY, SOURCE_KEY = "urushi_capture", "urushi_capture_object", "urushi_capture_source"
#: Object custom property: the object was created by a capture builder (so a rebuild may delete it).
CREATED_KEY = "urushi_capture_created"
#: Object type → the bpy.data collection of the data the capture builders create for it.
_DATA = {'MESH': "meshes", 'CAMERA': "cameras", 'LIGHT': "lights"}


@dataclass(frozen=True)
class CaptureObjects:
    """The objects of a capture scene."""

    camera: bpy.types.Object
    light: bpy.types.Object
    plane: bpy.types.Object


def wait_for_preview_renders(timeout_s: float = 60.0) -> None:
    """Let running material-preview renders end before the render engine changes.

    Changing the engine while Blender renders a material preview in its job thread deadlocks
    Blender 5.2 in a window: the main thread waits for the job while it holds Python's GIL, and
    the job's Cycles render waits for the GIL (seen in the real-Blender GUI suite under load:
    main thread in the engine update, the preview thread in Cycles' ``render``). ``time.sleep``
    releases the GIL, so the preview can finish meanwhile. The operators that make a new scene
    are greyed while a preview renders (:func:`preview_rendering`), so this rarely waits.
    """
    is_running = getattr(bpy.app, "is_job_running", None)
    if bpy.app.background or is_running is None:  # no previews are rendered without a window
        return
    end = time.monotonic() + timeout_s
    while is_running('RENDER_PREVIEW') and time.monotonic() < end:
        time.sleep(0.02)


def use_cycles(scene: bpy.types.Scene) -> None:
    """Make Cycles the scene's engine, touching the setting only when it is another engine:
    setting it (even to its value) runs the engine-change update that can deadlock
    (:func:`wait_for_preview_renders`)."""
    if scene.render.engine != 'CYCLES':
        wait_for_preview_renders()
        scene.render.engine = 'CYCLES'


def preview_rendering() -> str | None:
    """Why a new Cycles scene should not be made now (a material preview renders), or None."""
    if not bpy.app.background and bpy.app.is_job_running('RENDER_PREVIEW'):
        return "A material preview is rendering; this is available again when it has finished"
    return None


def configure_direct_light_cycles(scene: bpy.types.Scene, *, samples: int = 16) -> None:
    """Cycles (on the CPU unless ``--device`` chose a GPU) with direct light only and nothing that alters a pixel's value.

    No bounces (a pixel sees one BSDF evaluation per light), a 1-pixel box filter (a pixel
    is the mean over its own footprint), no denoiser, no adaptive sampling, no glossy
    filter (``blur_glossy`` would widen narrow lobes), no clamping, Standard view transform.
    """
    from .render import current_device

    use_cycles(scene)
    cycles = scene.cycles
    cycles.device = current_device()  # the CPU unless a command chose --device auto/gpu
    cycles.samples = int(samples)
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                 "volume_bounces", "transparent_max_bounces"):
        setattr(cycles, name, 0)
    cycles.pixel_filter_type = 'BOX'
    cycles.filter_width = 1.0
    cycles.blur_glossy = 0.0
    cycles.sample_clamp_direct = 0.0
    cycles.sample_clamp_indirect = 0.0
    cycles.seed = 0
    scene.render.film_transparent = False
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0


def _black_world(scene: bpy.types.Scene) -> None:
    """A world that emits nothing, so the point light is the only source."""
    world = bpy.data.worlds.get(f"{PREFIX} World") or bpy.data.worlds.new(f"{PREFIX} World")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        for node in world.node_tree.nodes:
            if node.type == 'BACKGROUND':
                node.inputs["Strength"].default_value = 0.0
    scene.world = world


def _plane_mesh(name: str, half_size_m: float) -> bpy.types.Mesh:
    mesh = bpy.data.meshes.new(name)
    h = half_size_m
    mesh.from_pydata([(-h, -h, 0.0), (h, -h, 0.0), (h, h, 0.0), (-h, h, 0.0)], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")  # u along +X, v along +Y: texture maps (docs/maps.md) lie as scanned,
    # and an anisotropic material's tangent (the UV u, addon/material_nodes.py) is the sample's +x
    for loop, corner in zip(uv.data, ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))):
        loop.uv = corner
    mesh.update()
    return mesh


def _link(scene: bpy.types.Scene, obj: bpy.types.Object) -> bpy.types.Object:
    """Link an object a builder created (marked, so a rebuild of the capture scene may delete it)."""
    scene.collection.objects.link(obj)
    obj[CREATED_KEY] = True
    return obj


def build_flat_capture(scene: bpy.types.Scene, *, distance_m: float = 1.16,
                       deg_per_px: float = PAPER_DEG_PER_PX, width: int = 128, height: int = 128,
                       light_radius_m: float = 0.0,
                       material: bpy.types.Material | None = None,
                       samples: int = 16) -> CaptureObjects:
    """Build the flat capture (paper Fig. 9) into ``scene``.

    Camera and point light at (0, 0, d) looking down −Z (image right = +X, up = +Y), a
    plane at the origin with normal +Z that fills the view, a black world and Cycles set
    up by :func:`configure_direct_light_cycles`.

    Parameters
    ----------
    scene
        Scene to build into (its render settings and world are replaced).
    distance_m
        Camera and light distance d from the sample, m (paper: 1.16 m).
    deg_per_px
        Angle of one pixel at the image centre, degrees: f_px = 1 / tan(deg_per_px).
    width, height
        Image size in pixels.
    light_radius_m
        Sphere-light radius, m; 0 gives a point light.
    material
        Material of the sample plane (none: Blender's default grey).
    samples
        Cycles samples per pixel (only anti-aliasing noise remains with a point light).

    Returns
    -------
    CaptureObjects
        The camera, light and plane objects, linked to the scene's master collection.
    """
    if distance_m <= 0 or deg_per_px <= 0 or width < 1 or height < 1 or light_radius_m < 0:
        raise ValueError("distance_m, deg_per_px, width and height must be positive, light_radius_m >= 0")
    configure_direct_light_cycles(scene, samples=samples)
    scene.render.resolution_x = int(width)
    scene.render.resolution_y = int(height)
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    _black_world(scene)

    tan_px = math.tan(math.radians(deg_per_px))
    cam_data = bpy.data.cameras.new(f"{PREFIX} Camera")
    cam_data.type = 'PERSP'
    cam_data.sensor_fit = 'HORIZONTAL' if width >= height else 'VERTICAL'
    # The fitted axis spans (N/2)/f_px on each side of the centre.
    cam_data.angle = 2.0 * math.atan(0.5 * max(width, height) * tan_px)
    cam_data.shift_x = cam_data.shift_y = 0.0
    cam_data.clip_start = 1e-3 * distance_m
    cam_data.clip_end = 10.0 * distance_m
    camera = _link(scene, bpy.data.objects.new(f"{PREFIX} Camera", cam_data))
    camera.location = (0.0, 0.0, distance_m)
    camera.rotation_euler = (0.0, 0.0, 0.0)  # looks down −Z with +Y up
    scene.camera = camera

    light_data = bpy.data.lights.new(f"{PREFIX} Light", 'POINT')
    light_data.energy = LIGHT_POWER_W
    light_data.color = (1.0, 1.0, 1.0)
    light_data.shadow_soft_size = light_radius_m
    light_data.use_soft_falloff = False  # a sphere light of radius r, not Blender's soft point
    light = _link(scene, bpy.data.objects.new(f"{PREFIX} Light", light_data))
    light.location = camera.location
    light.visible_camera = False  # the camera sits inside a sphere light of radius > 0

    # 20 % margin so the plane's edge never shows, even at the corners.
    half = 1.2 * distance_m * math.hypot(width, height) * 0.5 * tan_px
    plane = _link(scene, bpy.data.objects.new(f"{PREFIX} Sample", _plane_mesh(f"{PREFIX} Sample", half)))
    if material is not None:
        plane.data.materials.append(material)
    return CaptureObjects(camera, light, plane)


# --------------------------------------------------------------------------- general capture scenes

@dataclass(frozen=True)
class CaptureScene:
    """The objects of a general capture scene (:func:`build_capture_scene`)."""

    camera: bpy.types.Object
    light: bpy.types.Object
    object: bpy.types.Object


def look_at_matrix(position, target=(0.0, 0.0, 0.0)):
    """World matrix of a Blender camera at ``position`` looking at ``target`` with image up =
    world +Y projected (docs/design.md): local X = right, Y = up, −Z = forward."""
    from mathutils import Matrix

    from ..core.capture.geometry import camera_basis

    right, up, fwd = camera_basis(position, target)
    m = Matrix.Identity(4)
    for i in range(3):
        m[i][0], m[i][1], m[i][2], m[i][3] = right[i], up[i], -fwd[i], float(position[i])
    return m


def mesh_object(name: str, mesh) -> bpy.types.Object:
    """A smooth-shaded Blender object from a :class:`urushi.core.capture.mesh_io.Mesh` (metres)."""
    from .meshes import fill_mesh_data

    data = bpy.data.meshes.new(name)
    fill_mesh_data(data, mesh)
    return bpy.data.objects.new(name, data)


def configure_camera(scene: bpy.types.Scene, camera: bpy.types.Object, capture) -> None:
    """Place the camera and set the intrinsics of ``capture`` (a :class:`urushi.core.capture.description.Capture`).

    Square pixels, principal point at the centre, ``lens / sensor_width = f_px / width``
    with the sensor fitted horizontally (so ``f_px`` holds for any aspect ratio).
    """
    render = scene.render
    render.resolution_x, render.resolution_y = int(capture.width), int(capture.height)
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    data = camera.data
    data.type = 'PERSP'
    data.sensor_fit = 'HORIZONTAL'
    data.sensor_width = 36.0
    data.lens_unit = 'MILLIMETERS'
    data.lens = capture.focal_px() * data.sensor_width / capture.width
    data.shift_x = data.shift_y = 0.0
    d = capture.camera_distance_mm * 1e-3
    data.clip_start = 1e-3 * d
    data.clip_end = 10.0 * max(d, capture.light_distance_mm * 1e-3)
    camera.matrix_world = look_at_matrix(capture.camera_position_m())


def build_capture_scene(scene: bpy.types.Scene, capture, *, mesh=None, obj: bpy.types.Object | None = None,
                        material: bpy.types.Material | None = None, samples: int = 16) -> CaptureScene:
    """Build the capture described by ``capture`` into ``scene``.

    The object is recorded on the scene (``OBJECT_KEY``, :func:`capture_object`).

    Parameters
    ----------
    scene
        Scene to build into (render settings and world are replaced; metric units, mm shown):
        a dedicated one from :func:`capture_scene`, never the user's, since every object of
        the scene renders.
    capture
        :class:`urushi.core.capture.description.Capture`: camera and light placement, intrinsics.
    mesh
        :class:`urushi.core.capture.mesh_io.Mesh` of the object (metres), or None.
    obj
        An existing object to use instead: linked into ``scene``, not copied (it keeps its
        transform and data: put it at the origin).
        With neither, a flat sample plane filling the view is created (the flat capture).
    material
        Material for the object (e.g. from ``addon.materials.build_material``); it replaces
        the object's materials.
    samples
        Cycles samples (a simulation plan, ``addon.render.apply_plan``, overrides them).

    Returns
    -------
    CaptureScene
        Camera, light (power 4π W: radiant intensity 1 W/sr) and object, linked to the scene.
    """
    configure_direct_light_cycles(scene, samples=samples)
    scene.unit_settings.system = 'METRIC'
    scene.unit_settings.scale_length = 1.0
    scene.unit_settings.length_unit = 'MILLIMETERS'
    _black_world(scene)

    camera = _link(scene, bpy.data.objects.new(f"{PREFIX} Camera", bpy.data.cameras.new(f"{PREFIX} Camera")))
    configure_camera(scene, camera, capture)
    scene.camera = camera

    light_data = bpy.data.lights.new(f"{PREFIX} Light", 'POINT')
    light_data.energy = LIGHT_POWER_W
    light_data.color = (1.0, 1.0, 1.0)
    light_data.shadow_soft_size = capture.light_radius_m
    light_data.use_soft_falloff = False
    light = _link(scene, bpy.data.objects.new(f"{PREFIX} Light", light_data))
    light.location = tuple(capture.light_position_m())
    light.visible_camera = False  # a sphere light in front of the camera must not show

    if obj is None:
        if mesh is not None:
            obj = _link(scene, mesh_object(f"{PREFIX} {mesh.name}", mesh))
        else:
            half = 1.2 * capture.camera_distance_mm * 1e-3 * math.hypot(capture.width, capture.height) \
                * 0.5 / capture.focal_px()
            obj = _link(scene, bpy.data.objects.new(f"{PREFIX} Sample", _plane_mesh(f"{PREFIX} Sample", half)))
    elif obj.name not in scene.objects:
        scene.collection.objects.link(obj)  # shared, not copied: its transform and data stay the user's
    if material is not None:
        obj.data.materials.clear()
        obj.data.materials.append(material)
    scene[OBJECT_KEY] = obj
    return CaptureScene(camera, light, obj)


# --------------------------------------------------------------------------- the dedicated capture scene

def is_capture_scene(scene: bpy.types.Scene) -> bool:
    """True for a scene made by :func:`capture_scene` (Urushi's mark is on it)."""
    return bool(scene.get(MARK))


def capture_scene(name: str = PREFIX, *, source: bpy.types.Scene | None = None,
                  keep: tuple[bpy.types.Object, ...] = ()) -> bpy.types.Scene:
    """The dedicated capture scene: a new, empty scene, or Urushi's earlier one, emptied.

    A scene is reused only when Urushi made it (it carries ``MARK`` = ``name``); a user's scene
    that happens to be called ``name`` is never touched (the new one gets Blender's unique name,
    e.g. "Urushi Capture.001"). Emptying unlinks every object; the ones a capture builder created
    (``CREATED_KEY``) and nothing else uses are deleted with their data, except those in ``keep``.
    Objects shared with other scenes (the user's object) are only unlinked.

    Parameters
    ----------
    name
        Name of the capture scene (and of its mark).
    source
        The scene the capture is built from (recorded as ``SOURCE_KEY``, for the panel's way back).
    keep
        Objects not to delete even when Urushi created them (e.g. the object about to be linked).

    Returns
    -------
    bpy.types.Scene
        The capture scene, with no objects; its render settings are set by the builder.
    """
    scene = next((s for s in bpy.data.scenes if s.get(MARK) == name), None)
    if scene is None:
        scene = bpy.data.scenes.new(name)
        scene[MARK] = name
    else:
        for obj in list(scene.collection.all_objects):
            for coll in [scene.collection, *scene.collection.children_recursive]:
                if obj.name in coll.objects:
                    coll.objects.unlink(obj)
            if obj.get(CREATED_KEY) and obj not in keep and not obj.users_scene:
                data, kind = obj.data, _DATA.get(obj.type)
                bpy.data.objects.remove(obj)
                if kind is not None and data.users == 0:
                    getattr(bpy.data, kind).remove(data)
        if OBJECT_KEY in scene:
            del scene[OBJECT_KEY]
    if source is not None and source != scene:
        scene[SOURCE_KEY] = source
    return scene


def find_capture_scene(scene: bpy.types.Scene | None = None, name: str = PREFIX) -> bpy.types.Scene | None:
    """``scene`` itself when it is a capture scene, else Urushi's capture scene called ``name``, else None."""
    if scene is not None and is_capture_scene(scene):
        return scene
    return next((s for s in bpy.data.scenes if s.get(MARK) == name), None)


def capture_object(scene: bpy.types.Scene) -> bpy.types.Object | None:
    """The object the capture scene was built with (None if it was deleted or unlinked since)."""
    obj = scene.get(OBJECT_KEY)
    return obj if isinstance(obj, bpy.types.Object) and obj.name in scene.objects else None


def source_scene(scene: bpy.types.Scene) -> bpy.types.Scene | None:
    """The scene a capture scene was built from (None if unknown or deleted)."""
    src = scene.get(SOURCE_KEY)
    return src if isinstance(src, bpy.types.Scene) else None


def fresh_capture_file(name: str = PREFIX) -> bpy.types.Scene:
    """Start a new empty file whose only scene is the capture scene (for the command line).

    Blender's factory file is loaded without its startup objects (no Cube, Light or Camera
    can reach a render), the capture scene becomes the window's scene and the empty factory
    scene is removed, so a saved .blend opens on the capture.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    factory = bpy.context.scene
    scene = capture_scene(name)
    for window in bpy.context.window_manager.windows:
        window.scene = scene
    bpy.data.scenes.remove(factory)
    return scene
