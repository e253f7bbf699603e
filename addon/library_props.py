"""Property groups of the sample library and the R–m calibration, saved with the .blend.

``scene.urushi.library`` is a collection of :class:`UrushiSampleItem` (one per sample of
``core.calibration.library``), ``scene.urushi.library_index`` the active row of the panel's list and
``scene.urushi.calibration`` the last calibration (:class:`UrushiCalibrationProperties`).
Blender properties cannot be ``None``, so every optional number has a ``has_…`` flag;
dictionaries (settings, spectra) are JSON text. Convert with :mod:`urushi.addon.library`.
"""

import bpy

_SOURCE_ITEMS = [
    ("measured", "Measured", "Measured with Urushi (laser scan and/or HDR fit)"),
    ("from the paper", "From the Paper", "Published by Tominaga, Doi & Sakai (2025)"),
    ("synthetic", "Synthetic", "Generated data with known truth (tests, demo)"),
]
_METHOD_ITEMS = [
    ("ols", "Least Squares", "Ordinary least squares, as in the paper (eq. 13)"),
    ("weighted", "Weighted", "Weighted by 1/m_stderr² of each sample"),
    ("deming", "Deming", "Errors in both R and m (needs both standard errors)"),
]


class UrushiSampleItem(bpy.types.PropertyGroup):
    """One measured sample (``name`` is the sample's name, unique in the library)."""

    kind: bpy.props.StringProperty(name="Kind", default="lacquer", description="lacquer, plastic, paint, …")
    source: bpy.props.EnumProperty(name="Source", items=_SOURCE_ITEMS, default="measured")
    has_R: bpy.props.BoolProperty(name="Has R", description="The laser roughness R was measured")
    R: bpy.props.FloatProperty(name="R", min=0.0, precision=5,
                               description="Laser roughness: standard deviation of surface normals (eq. 7), dimensionless")
    R_stderr: bpy.props.FloatProperty(name="R Std. Error", min=0.0, precision=5,
                                      description="Standard error of R (0 = unknown)")
    R_settings: bpy.props.StringProperty(name="R Settings", default="{}",
                                         description="Roughness options as JSON (detrend, normals, pitch, …)")
    R_input_sha256: bpy.props.StringProperty(name="Height Map SHA-256")
    has_m: bpy.props.BoolProperty(name="Has m", description="The Beckmann roughness m was measured")
    m: bpy.props.FloatProperty(name="m", min=0.0, precision=6,
                               description="Beckmann roughness (RMS slope, eq. 10), dimensionless")
    m_stderr: bpy.props.FloatProperty(name="m Std. Error", min=0.0, precision=6,
                                      description="Standard error of m (0 = unknown)")
    fit_settings: bpy.props.StringProperty(name="Fit Settings", default="{}",
                                           description="HDR fit options as JSON (model, amplitude, deg/px, …)")
    m_input_sha256: bpy.props.StringProperty(name="HDR Image SHA-256")
    has_ior: bpy.props.BoolProperty(name="Has IOR")
    ior: bpy.props.FloatProperty(name="IOR", default=1.5, min=1.0, max=3.0, precision=3,
                                 description="Refractive index (dimensionless)")
    has_F0: bpy.props.BoolProperty(name="Has F0")
    F0: bpy.props.FloatProperty(name="F0", min=0.0, max=1.0, precision=4,
                                description="Normal-incidence Fresnel reflectance (fraction)")
    has_color: bpy.props.BoolProperty(name="Has Color")
    color: bpy.props.FloatVectorProperty(name="Color", subtype='COLOR', size=3, min=0.0, default=(0.18, 0.18, 0.18),
                                         description="Diffuse colour, scene-linear RGB")
    spectrum: bpy.props.StringProperty(name="Spectrum", default="",
                                       description='Reflectance spectrum as JSON {"wavelength_nm": [...], "reflectance": [...]}')
    notes: bpy.props.StringProperty(name="Notes")
    created: bpy.props.StringProperty(name="Created", description="UTC, ISO 8601")
    modified: bpy.props.StringProperty(name="Modified", description="UTC, ISO 8601")
    use_in_calibration: bpy.props.BoolProperty(name="Use in Calibration", default=True,
                                               description="Include this sample when calibrating R–m")
    maps_dir: bpy.props.StringProperty(name="Maps Folder", default="",
                                       description="Folder of `urushi maps` for this sample (its texture maps)")
    maps_sha256: bpy.props.StringProperty(name="Maps SHA-256", description="SHA-256 of the folder's maps.json")


class UrushiCalibrationProperties(bpy.types.PropertyGroup):
    """The scene's R–m calibration (eq. 13); ``data`` is the full calibration file as JSON."""

    method: bpy.props.EnumProperty(name="Method", items=_METHOD_ITEMS, default="ols")
    valid: bpy.props.BoolProperty(name="Calibrated", description="A calibration has been computed")
    c0: bpy.props.FloatProperty(name="c0", precision=6)
    c1: bpy.props.FloatProperty(name="c1", precision=6)
    c0_stderr: bpy.props.FloatProperty(name="c0 Std. Error", precision=6)
    c1_stderr: bpy.props.FloatProperty(name="c1 Std. Error", precision=6)
    r: bpy.props.FloatProperty(name="r", precision=4)
    r2: bpy.props.FloatProperty(name="r²", precision=4)
    residual_sd: bpy.props.FloatProperty(name="Residual SD", precision=6)
    n: bpy.props.IntProperty(name="Samples")
    R_min: bpy.props.FloatProperty(name="R Min", precision=4)
    R_max: bpy.props.FloatProperty(name="R Max", precision=4)
    intervals_available: bpy.props.BoolProperty(name="Intervals")
    note: bpy.props.StringProperty(name="Note")
    data: bpy.props.StringProperty(name="Calibration JSON", description="The calibration file contents")
    plot: bpy.props.PointerProperty(name="Plot", type=bpy.types.Image, description="R–m plot (Fig. 14)")


classes: tuple[type, ...] = (UrushiSampleItem, UrushiCalibrationProperties)
