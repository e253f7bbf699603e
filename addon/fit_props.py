"""Settings and last result of the flat-sample fit ("Fit Beckmann Roughness", paper §4.2)."""

import bpy

from ..core.capture.description import PAPER_DEG_PER_PX
from ..core.fit.model import MODELS
from ..core.optics.microfacet import LOBES

#: Model choices: every lobe of the registry (core/optics/microfacet.LOBES), so a new lobe is
#: offered here without a change; labels only where the name is not a Title Case word.
_LABELS = {"ggx": "GGX"}
_MODELS = tuple((name, _LABELS.get(name, name.title()), f"Fit the {LOBES[name].parameter_name}") for name in MODELS)
#: Descriptions of core.fit.flat.AMPLITUDE_MODES (the keys are checked against it in the tests).
_AMPLITUDES = (("free", "Free", "Amplitude fitted (default)"),
               ("paper", "Paper", "f absolute as eq. 10 (image normalized so)"),
               ("physical", "Physical", "Fresnel and shadowing included; the amplitude is F0"))


class UrushiFitFlatProperties(bpy.types.PropertyGroup):
    """Inputs of the flat fit and its last result (``scene.urushi.fit_flat``)."""

    source: bpy.props.EnumProperty(name="Source", items=(("FILE", "EXR File", "An HDR EXR on disk"),
                                                         ("IMAGE", "Image", "An Image datablock")), default="FILE")
    filepath: bpy.props.StringProperty(name="HDR Image",
                                       description="HDR EXR of the flat sample (RGBA, A = 0 invalid)")
    image: bpy.props.PointerProperty(name="Image", type=bpy.types.Image, description="Image datablock with the highlight")
    deg_per_px: bpy.props.FloatProperty(name="Degrees per Pixel", default=PAPER_DEG_PER_PX, min=1e-5, max=5.0,
                                        precision=4, description="Angle of one pixel at the image centre "
                                                                 f"(the paper: {PAPER_DEG_PER_PX}°)")
    # Lengths in Blender units (m at unit scale 1), shown in the scene's length unit.
    distance: bpy.props.FloatProperty(name="Distance", subtype='DISTANCE', unit='LENGTH', default=1.16, min=1e-3,
                                      soft_min=0.1, soft_max=5.0, precision=3,
                                      description="Camera and co-located light distance from the sample "
                                                  "(the paper: 1160 mm)")
    light_radius: bpy.props.FloatProperty(name="Light Radius", subtype='DISTANCE', unit='LENGTH', default=0.0,
                                          min=0.0, soft_max=0.05, precision=4,
                                          description="Radius of the LED; > 0 models its blur")
    light_model: bpy.props.BoolProperty(name="Model Light Size", default=True,
                                        description="Model the light's area (off: the bias is reported)")
    footprint: bpy.props.BoolProperty(name="Pixel Footprint", default=True, description="Integrate over each pixel's area")
    model: bpy.props.EnumProperty(name="Model", items=_MODELS, default="beckmann")
    amplitude: bpy.props.EnumProperty(name="Amplitude", items=_AMPLITUDES, default="free")
    offset: bpy.props.BoolProperty(name="Offset", default=False, description="Fit a constant diffuse floor too")
    method: bpy.props.EnumProperty(name="Method", items=(("profile", "Radial Profile", "1-D, as the paper (fast)"),
                                                         ("2d", "2-D", "Every pixel of the fitted disc")),
                                   default="profile")
    channel: bpy.props.EnumProperty(name="Channel", items=(("Y", "Luminance", "Rec. 709 Y"), ("R", "R", ""),
                                                           ("G", "G", ""), ("B", "B", ""),
                                                           ("mean", "Mean RGB", "(R + G + B) / 3")), default="Y")
    sample_name: bpy.props.StringProperty(name="Sample", description="Library sample to store m in (default: file name)")

    has_result: bpy.props.BoolProperty(default=False, options={'HIDDEN'})
    m: bpy.props.FloatProperty(name="m", precision=6)
    m_stderr: bpy.props.FloatProperty(name="σ(m)", precision=7)
    rmse: bpy.props.FloatProperty(name="RMSE", precision=5)
    grid_i: bpy.props.IntProperty(name="Grid i")
    E_min: bpy.props.FloatProperty(name="E min", precision=6)
    hwhm_px: bpy.props.FloatProperty(name="Half Width (px)", precision=2)
    implied_f0: bpy.props.FloatProperty(name="Implied F0", precision=4)
    result_model: bpy.props.StringProperty(name="Fitted Model")
    plot_image: bpy.props.PointerProperty(type=bpy.types.Image)
    warnings: bpy.props.StringProperty()
    result_json: bpy.props.StringProperty(description="The fit's to_dict() as JSON")


classes: tuple[type, ...] = (UrushiFitFlatProperties,)
