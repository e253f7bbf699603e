"""Settings, progress and last result of the capture scene and curved-object fit (paper §6)."""

import math

import bpy

from ..core.capture.description import PAPER_DEG_PER_PX

_PRESETS = (("flat", "Flat (Fig. 9)", "Co-located camera and light at 1160 mm"),
            ("sake-cup", "Sake Cup (§6.1)", "Camera 500 mm tilted 15°, light 1300 mm tilted 15° the other way"),
            ("towel-holder", "Towel Holder (§6.2)", "Camera 300 mm, light 1160 mm"),
            ("CUSTOM", "Custom", "The distances and angles below"))
_METHODS = (("auto", "Auto", "Interreflection where the simulation plan finds glossy interreflection in the "
                              "fit region, else Analytic"),
            ("analytic", "Analytic", "One geometry render, numpy model, one verification render"),
            ("interreflection", "Interreflection", "Analytic plus an all-paths render correction (concave "
                                                   "objects, 3-5 renders)"),
            ("render", "Render", "One Cycles render per search step (the paper's method)"))


class UrushiCaptureProperties(bpy.types.PropertyGroup):
    """``scene.urushi.capture``: the capture description, fit options, progress and result."""

    preset: bpy.props.EnumProperty(name="Preset", items=_PRESETS, default="sake-cup")
    # Lengths in Blender units (m at unit scale 1) and angles in radians, shown in the scene's units;
    # capture_of converts them to the description's mm and degrees.
    camera_distance: bpy.props.FloatProperty(name="Camera Distance", subtype='DISTANCE', unit='LENGTH',
                                             default=0.5, min=1e-3, soft_max=5.0, precision=3)
    camera_tilt: bpy.props.FloatProperty(name="Camera Tilt", subtype='ANGLE', unit='ROTATION',
                                         default=math.radians(15.0), min=math.radians(-89.9),
                                         max=math.radians(89.9), description="From +Z towards +X")
    light_distance: bpy.props.FloatProperty(name="Light Distance", subtype='DISTANCE', unit='LENGTH',
                                            default=1.3, min=1e-3, soft_max=5.0, precision=3)
    light_tilt: bpy.props.FloatProperty(name="Light Tilt", subtype='ANGLE', unit='ROTATION',
                                        default=math.radians(15.0), min=math.radians(-89.9),
                                        max=math.radians(89.9), description="From +Z towards -X")
    light_radius: bpy.props.FloatProperty(name="Light Radius", subtype='DISTANCE', unit='LENGTH', default=0.0,
                                          min=0.0, soft_max=0.05, precision=4, description="0 = point light")
    deg_per_px: bpy.props.FloatProperty(name="Degrees per Pixel", default=PAPER_DEG_PER_PX, min=1e-5, max=5.0, precision=5)
    width: bpy.props.IntProperty(name="Width (px)", default=512, min=1)
    height: bpy.props.IntProperty(name="Height (px)", default=512, min=1)
    mesh_path: bpy.props.StringProperty(name="Mesh", description="OBJ or PLY of the object")
    mesh_units: bpy.props.EnumProperty(name="Mesh Units", items=[(u, u, "") for u in ("mm", "cm", "m", "um")],
                                       default="mm")
    object: bpy.props.PointerProperty(name="Object", type=bpy.types.Object,
                                      description="An existing object instead of a mesh file (linked into the "
                                                  "capture scene, not moved or copied)")
    hdr_path: bpy.props.StringProperty(name="HDR Photo", description="Linear HDR EXR")
    method: bpy.props.EnumProperty(name="Method", items=_METHODS, default="auto")
    amplitude: bpy.props.EnumProperty(name="Amplitude", items=(("free", "Free", ""), ("absolute", "Absolute",
                                      "Photo normalized by a white reference")), default="free")
    profile: bpy.props.EnumProperty(name="Profile", items=(("line", "Across Line", "Fig. 19"),
                                    ("mask", "Mask", "Every pixel of the region")), default="line")
    ior: bpy.props.FloatProperty(name="IOR", default=1.5, min=1.01, max=3.0)
    noise_target: bpy.props.FloatProperty(name="Noise Target", default=0.01, min=1e-4, max=0.5, precision=4,
                                          description="Per-pixel noise relative to the peak")
    # progress and result (written by the operators only)
    running: bpy.props.BoolProperty(name="Running", default=False)
    progress: bpy.props.FloatProperty(name="Progress", default=0.0, min=0.0, max=1.0, subtype='FACTOR')
    status: bpy.props.StringProperty(name="Status", default="")
    plan_json: bpy.props.StringProperty(name="Plan", default="")
    has_result: bpy.props.BoolProperty(default=False)
    m: bpy.props.FloatProperty(name="m", precision=5)
    m_stderr: bpy.props.FloatProperty(name="σ(m)", precision=6)
    R: bpy.props.FloatProperty(name="R", precision=4)
    renders: bpy.props.IntProperty(name="Renders")
    seconds: bpy.props.FloatProperty(name="Time (s)", precision=2)
    plot_image: bpy.props.PointerProperty(name="Profile Plot", type=bpy.types.Image)


classes: tuple[type, ...] = (UrushiCaptureProperties,)


def capture_of(props):
    """The :class:`urushi.core.capture.description.Capture` of the panel settings."""
    from ..core.capture import description as capture

    if props.preset != "CUSTOM":
        return capture.preset(props.preset, width=props.width, height=props.height, deg_per_px=props.deg_per_px,
                              light_radius_mm=1e3 * props.light_radius)
    return capture.Capture(1e3 * props.camera_distance, math.degrees(props.camera_tilt), 1e3 * props.light_distance,
                           math.degrees(props.light_tilt), 1e3 * props.light_radius, props.width, props.height,
                           props.deg_per_px)


def copy_settings(src, dst) -> None:
    """Copy every property of one ``UrushiCaptureProperties`` to another (the user's scene's panel
    settings onto the capture scene's, so its panel shows the capture it was built with)."""
    for prop in src.bl_rna.properties:
        if prop.identifier != "rna_type" and not prop.is_readonly:
            setattr(dst, prop.identifier, getattr(src, prop.identifier))
