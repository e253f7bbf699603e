"""Scene properties: ``scene.urushi`` holds every workflow's settings and results.

Each workflow defines its own ``PropertyGroup`` in this package and is listed in
``UrushiSceneProperties`` as a ``PointerProperty`` (or ``CollectionProperty``), so that a
.blend file keeps the whole measurement with it.
"""

import bpy

from . import campaign_props, capture_props, fit_props, hdr_props, library_props, material_props, roughness_props
from .campaign_props import UrushiCampaignProperties
from .capture_props import UrushiCaptureProperties
from .fit_props import UrushiFitFlatProperties
from .hdr_props import UrushiHDRProperties
from .library_props import UrushiCalibrationProperties, UrushiSampleItem
from .material_props import UrushiMaterialProperties
from .roughness_props import UrushiRoughnessProperties


class UrushiSceneProperties(bpy.types.PropertyGroup):
    """Root of Urushi's data on a scene (``bpy.types.Scene.urushi``)."""

    roughness: bpy.props.PointerProperty(type=UrushiRoughnessProperties)
    hdr: bpy.props.PointerProperty(type=UrushiHDRProperties)
    library: bpy.props.CollectionProperty(type=UrushiSampleItem)
    library_index: bpy.props.IntProperty(name="Active Sample", default=-1)
    calibration: bpy.props.PointerProperty(type=UrushiCalibrationProperties)
    material: bpy.props.PointerProperty(type=UrushiMaterialProperties)
    fit_flat: bpy.props.PointerProperty(type=UrushiFitFlatProperties)
    capture: bpy.props.PointerProperty(type=UrushiCaptureProperties)
    campaign: bpy.props.PointerProperty(type=UrushiCampaignProperties)


#: Registered in this order: each workflow's ``classes`` (groups that others point to first in
#: each tuple), then the root that points to them all.
classes: tuple[type, ...] = (*roughness_props.classes, *hdr_props.classes, *library_props.classes,
                             *material_props.classes, *fit_props.classes, *capture_props.classes,
                             *campaign_props.classes, UrushiSceneProperties)


def _not_animatable(cls: type) -> type:
    """Measurement settings and results are never animated: each property of ``cls`` that names
    no ``options`` gets none (Blender's default is ``{'ANIMATABLE'}``, which puts a keyframe dot
    on every field and would let a frame change alter a measurement's inputs).

    The property modules do not use ``from __future__ import annotations``, so their annotations
    are the deferred properties themselves (no source is evaluated here).
    """
    for name, prop in cls.__annotations__.items():
        if isinstance(prop, str):
            raise TypeError(f"{cls.__module__}.{cls.__name__}.{name}: a string annotation; property modules "
                            "must not use `from __future__ import annotations`")
        keywords = getattr(prop, "keywords", None)  # bpy.props' deferred property: function + keywords
        if keywords is not None:
            keywords.setdefault("options", set())
    return cls


for _cls in classes:
    _not_animatable(_cls)


def register_pointers() -> None:
    bpy.types.Scene.urushi = bpy.props.PointerProperty(type=UrushiSceneProperties)


def unregister_pointers() -> None:
    del bpy.types.Scene.urushi
