"""Property groups of the HDR merge workflow: ``scene.urushi.hdr`` (saved with the .blend).

The bracket and the white reference are lists of :class:`UrushiHDRFrame`; the merge's result
(frames' exposure times as read, clipped fraction, white factor, the image) is filled in by
``operators/merge_hdr.py`` and only read by ``panels/hdr.py``.
"""

import bpy

_ESTIMATOR_ITEMS = [
    ("sum", "Σy / Σt", "Sum of signals over sum of exposures of the unsaturated frames (default, unbiased)"),
    ("debevec", "Debevec Hat", "Weighted by Debevec & Malik's hat function of the pixel value"),
    ("inverse-variance", "Inverse Variance", "Weighted by the inverse of the noise-model variance"),
]


class UrushiHDRFrame(bpy.types.PropertyGroup):
    """One RAW frame (``name`` is the file name)."""

    filepath: bpy.props.StringProperty(name="File", subtype='FILE_PATH', description="RAW file of this frame")
    exposure_override_s: bpy.props.FloatProperty(
        name="Exposure Override", default=0.0, min=0.0, precision=6, unit='TIME_ABSOLUTE',
        description="Exposure time in seconds to use instead of the file's metadata (0 = use the metadata)")
    exposure_s: bpy.props.FloatProperty(name="Exposure", precision=6, unit='TIME_ABSOLUTE',
                                        description="Exposure time used by the last merge, seconds")
    saturated_percent: bpy.props.FloatProperty(name="Saturated", subtype='PERCENTAGE', min=0.0, max=100.0,
                                               description="Photosites at or above the clip point in this frame, %")


class UrushiHDRProperties(bpy.types.PropertyGroup):
    """Settings and last result of ``Merge HDR Bracket``."""

    frames: bpy.props.CollectionProperty(type=UrushiHDRFrame, name="Bracket")
    white_frames: bpy.props.CollectionProperty(type=UrushiHDRFrame, name="White Reference")
    output_path: bpy.props.StringProperty(
        name="Output", subtype='FILE_PATH', default="",
        description="EXR to write (empty: <first frame>_hdr.exr beside the RAW files)")
    clip_fraction: bpy.props.FloatProperty(
        name="Clip Fraction", default=0.98, min=0.5, max=1.0, precision=3,
        description="A photosite counts while below this fraction of (white − black), dimensionless")
    estimator: bpy.props.EnumProperty(name="Estimator", items=_ESTIMATOR_ITEMS, default="sum")
    white_region: bpy.props.FloatProperty(
        name="White Region", default=0.5, min=0.01, max=1.0, subtype='FACTOR',
        description="Central fraction of the white image's width and height averaged for the white factor")
    use_estimated_ratios: bpy.props.BoolProperty(
        name="Use Estimated Ratios", default=False,
        description="Use the exposure ratios measured between frames instead of the EXIF times")
    # Result of the last merge (written by the operator only).
    has_result: bpy.props.BoolProperty(name="Has Result")
    image: bpy.props.PointerProperty(type=bpy.types.Image, name="HDR Image")
    result_path: bpy.props.StringProperty(name="Result File", subtype='FILE_PATH')
    clipped_percent: bpy.props.FloatProperty(name="Clipped", subtype='PERCENTAGE', precision=4,
                                             description="Pixels clipped in every frame (A = 0), %")
    clipped_pixels: bpy.props.IntProperty(name="Clipped Pixels")
    has_white: bpy.props.BoolProperty(name="Has White Factor")
    white_factor: bpy.props.FloatVectorProperty(name="White Factor", size=3, precision=4,
                                                description="Robust mean of the white reference per channel, DN/s")
    unit: bpy.props.StringProperty(name="Unit", description="Unit of the HDR values")
    meta_json: bpy.props.StringProperty(name="Metadata", description="The merge's metadata as JSON")


#: Registered in this order (the frame item before the group that holds it).
classes: tuple[type, ...] = (UrushiHDRFrame, UrushiHDRProperties)
