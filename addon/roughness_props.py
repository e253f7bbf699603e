"""Settings and last result of "Measure Roughness" (``scene.urushi.roughness``).

Pitches and the Gaussian cutoff are plain floats in µm, not ``subtype='DISTANCE'`` lengths:
Blender shows a length in the scene's length unit, and a new scene's is metres, so a 2 µm
pitch would read "0.000002 m" (or "0 m" at the default precision) until the user changes the
scene's units. The unit is in the label instead, as in the CLI flag (``--pitch-um``).
"""

from pathlib import Path

import bpy

_UNITS = [("nm", "nm", "Nanometres"), ("um", "µm", "Micrometres"), ("mm", "mm", "Millimetres"), ("m", "m", "Metres")]


class UrushiRoughnessProperties(bpy.types.PropertyGroup):
    """Height-map file, units, detrending, normal estimator, crop, and the last R measured."""

    filepath: bpy.props.StringProperty(name="Height Map",
                                       description=".csv/.txt/.asc grid, .xyz list, .npy, float .tif/.exr, or .x3p")
    height_unit: bpy.props.EnumProperty(name="Height Unit", items=_UNITS, default="um",
                                        description="Unit of the heights in the file (x3p: ignored, metres)")
    xy_unit: bpy.props.EnumProperty(name="XY Unit", items=_UNITS, default="um",
                                    description="Unit of the x, y coordinates of an XYZ list")
    pitch_x_um: bpy.props.FloatProperty(name="Pitch X (µm)", default=2.0, min=1e-4, soft_min=0.01, soft_max=1000.0,
                                        precision=4, description="Spacing of the points along a row, micrometres")
    pitch_y_um: bpy.props.FloatProperty(name="Pitch Y (µm)", default=2.0, min=1e-4, soft_min=0.01, soft_max=1000.0,
                                        precision=4, description="Spacing of the rows, micrometres")
    detrend: bpy.props.EnumProperty(name="Detrend", default="plane", items=[
        ("none", "None", "Heights minus their mean"),
        ("plane", "Plane", "Least-squares plane"),
        ("poly", "Polynomial", "Least-squares 2-D polynomial"),
        ("moving-average", "Moving Average", "The paper's base surface: W × W moving average"),
        ("gaussian", "Gaussian (ISO 16610-61)", "Areal Gaussian high-pass, 50 % transmission at the cutoff")])
    poly_degree: bpy.props.IntProperty(name="Degree", default=2, min=0, max=12)
    window_points: bpy.props.IntProperty(name="Window (points)", default=51, min=3, max=10001, step=2,
                                         description="Odd number of points of the moving-average window")
    cutoff_um: bpy.props.FloatProperty(name="Cutoff λc (µm)", default=80.0, min=1e-3, soft_min=1.0, soft_max=8000.0,
                                       description="Gaussian cutoff wavelength, micrometres")
    border: bpy.props.EnumProperty(name="Border", default="drop", items=[
        ("drop", "Drop", "Leave out points whose filter window leaves the map"),
        ("keep", "Keep", "Keep them (normalized filtering only)")])
    normals: bpy.props.EnumProperty(name="Normals", default="pca", items=[
        ("pca", "PCA (k nearest)", "Plane through the k nearest points, as MATLAB pcnormals"),
        ("gradient", "Central Differences", "Gradient by central differences"),
        ("plane3x3", "Plane 3×3", "Least-squares plane over 3 × 3 points")])
    k: bpy.props.IntProperty(name="k", default=6, min=3, max=64, description="Neighbours, the point itself included")
    use_crop: bpy.props.BoolProperty(name="Crop", description="Measure a region of interest only")
    crop_x: bpy.props.IntProperty(name="X0", min=0)
    crop_y: bpy.props.IntProperty(name="Y0", min=0)
    crop_w: bpy.props.IntProperty(name="Width", default=201, min=3)
    crop_h: bpy.props.IntProperty(name="Height", default=101, min=3)
    use_region: bpy.props.BoolProperty(name="Analysis Region",
                                       description="Count only this region in R, after detrending the whole map "
                                                   "(the paper: 201 × 101 of a 251 × 251 scan)")
    region_x: bpy.props.IntProperty(name="X0", default=25, min=0)
    region_y: bpy.props.IntProperty(name="Y0", default=75, min=0)
    region_w: bpy.props.IntProperty(name="Width", default=201, min=3)
    region_h: bpy.props.IntProperty(name="Height", default=101, min=3)
    sample_name: bpy.props.StringProperty(name="Sample", description="Library sample that receives R "
                                                                      "(empty: the file name)")

    has_result: bpy.props.BoolProperty(name="Has Result")
    R: bpy.props.FloatProperty(name="R", precision=5, description="Standard deviation of the surface normals")
    Sdq: bpy.props.FloatProperty(name="Sdq", precision=5, description="RMS gradient (ISO 25178-2)")
    asin_R_deg: bpy.props.FloatProperty(name="asin R (°)", precision=3)
    Sq_nm: bpy.props.FloatProperty(name="Sq (nm)", precision=2)
    n_valid: bpy.props.IntProperty(name="Normals")
    R_u: bpy.props.FloatProperty(name="R_u", precision=5, description="Spread of the normals along the rougher axis")
    R_v: bpy.props.FloatProperty(name="R_v", precision=5, description="Spread across it (R² = R_u² + R_v²)")
    anisotropy_angle_deg: bpy.props.FloatProperty(name="Angle (°)", precision=1,
                                                  description="Direction of R_u from the scan's +x axis")
    R_tie_low: bpy.props.FloatProperty(name="R Tie Low", precision=5)
    R_tie_high: bpy.props.FloatProperty(name="R Tie High", precision=5,
                                        description="R over the equally near PCA neighbour choices (systematic)")
    R_tie_choice: bpy.props.StringProperty(name="Tie Choice", description="The neighbour choice used for R")
    R_noise_floor: bpy.props.FloatProperty(name="Noise Floor R", precision=5)
    R_noise_corrected: bpy.props.FloatProperty(name="R Noise-Corrected (estimate)", precision=5)
    noise_sigma_nm: bpy.props.FloatProperty(name="Noise σz (nm)", precision=2)
    settings_json: bpy.props.StringProperty(name="Settings", description="Everything needed to reproduce R (JSON)")
    warnings: bpy.props.StringProperty(name="Warnings")
    preview_deviation: bpy.props.PointerProperty(name="Height Deviation", type=bpy.types.Image)
    preview_normals: bpy.props.PointerProperty(name="Normal Distribution", type=bpy.types.Image)
    preview_shaded: bpy.props.PointerProperty(name="Shaded", type=bpy.types.Image)

    def detrend_spec(self) -> str:
        """The core detrend specification string of these settings."""
        if self.detrend == "poly":
            return f"poly:{self.poly_degree}"
        if self.detrend == "moving-average":
            return f"moving-average:{self.window_points}"
        if self.detrend == "gaussian":
            return f"gaussian:{self.cutoff_um:g}"
        return self.detrend


def unit_fields(filepath: str) -> tuple[str, ...]:
    """The unit properties that apply to the height map ``filepath``: none where the format carries
    its units (x3p, instrument files), else the height unit with the pitch (a bare grid) or with the
    x/y unit (an XYZ list; the pitch comes from the coordinates). The rule is the format's
    (:data:`urushi.core.heightmap.formats.FORMATS`); an unknown suffix counts as a bare grid.

    >>> unit_fields("scan.x3p"), unit_fields("scan.xyz")
    ((), ('height_unit', 'xy_unit'))
    """
    from ..core.heightmap import formats

    fmt = formats.FORMATS.get(formats.EXTENSIONS.get(Path(filepath).suffix.lower(), ""))
    return {formats.UNITS_FROM_FILE: (), formats.UNITS_XYZ: ("height_unit", "xy_unit")}.get(
        fmt.units if fmt is not None else formats.UNITS_GIVEN, ("height_unit", "pitch_x_um", "pitch_y_um"))


classes: tuple[type, ...] = (UrushiRoughnessProperties,)
