"""Settings of the "measured material" workflow (``scene.urushi.material``)."""

import bpy

from .materials import BUILDER_INFO

SOURCES = [
    ('M', "m", "Beckmann roughness m measured by the flat fit"),
    ('R', "R", "Laser roughness R, converted to m through the calibration (eq. 13)"),
    ('SAMPLE', "Library sample", "A sample of the library (its m, or its R through the calibration)"),
]
#: Enum items of every builder choice (this panel, Apply Sample to Selected, Rebuild).
BUILDER_ITEMS = [(key, label, description) for key, (label, description) in BUILDER_INFO.items()]


class UrushiMaterialProperties(bpy.types.PropertyGroup):
    """Inputs of "Create measured material" and the last preview swatch."""

    source: bpy.props.EnumProperty(name="From", items=SOURCES, default='M')
    m: bpy.props.FloatProperty(name="m", description="Beckmann roughness (RMS slope, dimensionless)",
                               default=0.0193, min=1e-5, max=1.0, precision=5, step=0.01)
    R: bpy.props.FloatProperty(name="R", description="Laser roughness (std-dev of normals, dimensionless)",
                               default=0.256, min=0.0, max=10.0, precision=4)
    m_v: bpy.props.FloatProperty(name="m_v", default=0.0, min=0.0, max=1.0, precision=5, step=0.01,
                                 description="Beckmann roughness across the tangent (m is along it); 0 makes an "
                                             "isotropic material")
    anisotropy_angle: bpy.props.FloatProperty(name="Anisotropy Angle", default=0.0, subtype='ANGLE',
                                              description="Angle of the rougher axis from the UV map's u direction "
                                                          "(the scan's +x)")
    sample: bpy.props.StringProperty(name="Sample", description="Library sample name: of the Library file, else of the scene's "
                                                 "library, else of the paper's presets",
                                     default="sake cup")
    library_path: bpy.props.StringProperty(name="Library",
                                           description="Sample library JSON/CSV (empty: the scene's library, "
                                                       "or the paper's presets when it is empty)")
    calibration_path: bpy.props.StringProperty(name="Calibration",
                                               description="Calibration JSON for R → m (empty: the scene's "
                                                           "calibration, else the paper's eq. 13)")
    builder: bpy.props.EnumProperty(name="Builder", items=BUILDER_ITEMS, default='cook-torrance')
    ior: bpy.props.FloatProperty(name="IOR", description="Refractive index of the lacquer (urushi ≈ 1.50)",
                                 default=1.5, min=1.0001, max=3.0, precision=3)
    base_color: bpy.props.FloatVectorProperty(name="Base Color", subtype='COLOR', size=3, min=0.0, max=1.0,
                                              default=(0.18, 0.18, 0.18),
                                              description="Diffuse colour, scene-linear (used without a spectrum)")
    spectrum_path: bpy.props.StringProperty(name="Spectrum",
                                            description="Diffuse spectral reflectance CSV (wavelength nm, value)")
    illuminant: bpy.props.StringProperty(name="Illuminant", default="D65",
                                         description="D65, A, LED-B1 … or a CSV of relative spectral power")
    preview_image: bpy.props.PointerProperty(name="Preview", type=bpy.types.Image)


classes: tuple[type, ...] = (UrushiMaterialProperties,)
