"""The sample library on a Blender scene: the API other workflows call to store results.

The scene keeps the library in ``scene.urushi.library`` (saved with the .blend). Records
are exchanged with :mod:`urushi.core.calibration.library` as plain dicts (the JSON objects of the
library file): :func:`sample_to_record` and :func:`record_to_sample`.

    from urushi.addon import library
    item = library.add_or_update_sample(scene, "lacquer C", R=0.0554, R_settings={"k": 6})
    item = library.add_or_update_sample(scene, "lacquer C", m=0.00287, m_stderr=1e-4)

Fields not given keep their values, so R and m may be stored by different workflows.
"""

from __future__ import annotations

import json
import math
from typing import Any

import bpy
import numpy as np

from ..core.calibration import library as core_library
from ..core.calibration import regression
from ..core.util.errors import UrushiInputError

# Record key → item property, where the names differ.
_SETTINGS = {"R_settings": "R_settings", "m_settings": "fit_settings"}
_OPTIONAL = ("R", "m", "ior", "F0")          # None ↔ has_<key> = False
_STDERR = ("R_stderr", "m_stderr")           # None ↔ 0


def sample_to_record(item: bpy.types.PropertyGroup) -> dict[str, Any]:
    """The core.calibration.library record (a plain dict) of one scene sample item."""
    rec: dict[str, Any] = {"name": item.name, "kind": item.kind, "source": item.source,
                           "notes": item.notes, "created": item.created, "modified": item.modified,
                           "use_in_calibration": bool(item.use_in_calibration),
                           "R_input_sha256": item.R_input_sha256 or None,
                           "m_input_sha256": item.m_input_sha256 or None,
                           "maps_dir": item.maps_dir, "maps_sha256": item.maps_sha256 or None}
    for key in _OPTIONAL:
        rec[key] = float(getattr(item, key)) if getattr(item, f"has_{key}") else None
    for key in _STDERR:
        rec[key] = float(getattr(item, key)) or None
    for key, prop in _SETTINGS.items():
        rec[key] = json.loads(getattr(item, prop) or "{}")
    if item.spectrum:
        rec["color"] = {"spectrum": json.loads(item.spectrum)}
    elif item.has_color:
        rec["color"] = {"rgb": [float(c) for c in item.color]}
    else:
        rec["color"] = None
    return rec


def _write_fields(item: bpy.types.PropertyGroup, fields: dict[str, Any]) -> None:
    """Set item properties from record-style fields (already validated by core.calibration.library)."""
    for key, value in fields.items():
        if key == "name":
            item.name = value
        elif key in _OPTIONAL:
            setattr(item, f"has_{key}", value is not None)
            if value is not None:
                setattr(item, key, float(value))
        elif key in _STDERR:
            setattr(item, key, 0.0 if value is None else float(value))
        elif key in _SETTINGS:
            setattr(item, _SETTINGS[key], json.dumps(value or {}))
        elif key == "color":
            item.has_color = bool(value and "rgb" in value)
            item.spectrum = json.dumps(value["spectrum"]) if value and "spectrum" in value else ""
            if item.has_color:
                item.color = value["rgb"]
        elif key in ("R_input_sha256", "m_input_sha256", "maps_sha256"):
            setattr(item, key, value or "")
        else:
            setattr(item, key, value)


def find_sample(scene: bpy.types.Scene, name: str) -> bpy.types.PropertyGroup | None:
    """The scene's sample called ``name``, or None."""
    return scene.urushi.library.get(name)


def active_sample(scene: bpy.types.Scene) -> bpy.types.PropertyGroup | None:
    """The sample selected in the library list, or ``None`` when the selection is empty or stale."""
    props = scene.urushi
    return props.library[props.library_index] if 0 <= props.library_index < len(props.library) else None


def record_to_sample(scene: bpy.types.Scene, record: dict[str, Any]) -> bpy.types.PropertyGroup:
    """Store a core.calibration.library record on the scene: replace the sample of that name, or add it.

    The record is validated first (UrushiInputError naming the field), so a bad record
    leaves the scene unchanged.
    """
    sample = core_library.sample_from_dict(record, "record")
    rec = sample.to_dict()
    item = find_sample(scene, sample.name)
    if item is None:
        item = scene.urushi.library.add()
    stamp = core_library.now_iso()
    rec["created"] = rec["created"] or item.created or stamp
    rec["modified"] = rec["modified"] or stamp
    _write_fields(item, rec)
    return item


def add_or_update_sample(scene: bpy.types.Scene, name: str, **fields: Any) -> bpy.types.PropertyGroup:
    """Create the sample ``name`` or update the fields given; return its item.

    Parameters
    ----------
    scene
        The scene whose library holds the sample.
    name
        Sample name (unique in the library).
    **fields
        Any field of :class:`urushi.core.calibration.library.Sample` — ``R``, ``R_stderr``,
        ``R_settings`` (dict), ``R_input_sha256``, ``m``, ``m_stderr``, ``m_settings`` or
        ``fit_settings`` (dict), ``m_input_sha256``, ``kind``, ``ior``, ``F0``, ``color``
        (``(r, g, b)`` or a core colour dict), ``notes``, ``source``, ``use_in_calibration``.
        Fields not given keep their current values; ``modified`` is set to now.
    """
    if "fit_settings" in fields:
        fields["m_settings"] = fields.pop("fit_settings")
    color = fields.get("color")
    if color is not None and not isinstance(color, dict):
        fields["color"] = {"rgb": [float(c) for c in color]}
    item = find_sample(scene, name)
    record = sample_to_record(item) if item is not None else {"name": name, "created": ""}
    record.update(fields)
    record["name"] = name
    record["modified"] = ""  # record_to_sample stamps it
    return record_to_sample(scene, record)


def library_from_scene(scene: bpy.types.Scene) -> core_library.Library:
    """The scene's samples as a validated :class:`urushi.core.calibration.library.Library`."""
    return core_library.Library(samples=tuple(
        core_library.sample_from_dict(sample_to_record(item), "scene library", f"sample {i}")
        for i, item in enumerate(scene.urushi.library)))


def _as_stored(sample: core_library.Sample) -> core_library.Sample:
    """``sample`` with the numbers the scene keeps in float32 properties rounded as it keeps them,
    so that merging a sample again finds the stored one identical (Load Paper Presets twice made
    a "(2)" copy of every preset: 0.0554 is stored as 0.05539999902)."""
    rec = sample.to_dict()
    for key in (*_OPTIONAL, *_STDERR):
        if rec.get(key) is not None:
            rec[key] = float(np.float32(rec[key]))
    if rec.get("color") and "rgb" in rec["color"]:
        rec["color"] = {**rec["color"], "rgb": [float(np.float32(c)) for c in rec["color"]["rgb"]]}
    return core_library.sample_from_dict(rec, "record")


def merge_into_scene(scene: bpy.types.Scene, other: core_library.Library) -> core_library.MergeResult:
    """Merge ``other`` into the scene's library (core.calibration.library.merge: nothing is lost)."""
    other = core_library.Library(samples=tuple(_as_stored(s) for s in other.samples))
    result = core_library.merge(library_from_scene(scene), other)
    existing = {item.name for item in scene.urushi.library}
    for sample in result.library.samples:
        if sample.name not in existing:
            record_to_sample(scene, sample.to_dict())
    return result


def unique_name(scene: bpy.types.Scene, base: str) -> str:
    """``base`` or ``base (2)``, ``base (3)``, … whichever is free in the scene's library."""
    if find_sample(scene, base) is None:
        return base
    k = 2
    while find_sample(scene, f"{base} ({k})") is not None:
        k += 1
    return f"{base} ({k})"


def _finite(v: float) -> float:
    return v if math.isfinite(v) else 0.0


def calibration_to_scene(scene: bpy.types.Scene, cal: regression.Calibration,
                         plot: bpy.types.Image | None = None) -> None:
    """Store a calibration (and its plot image) on the scene."""
    props = scene.urushi.calibration
    for key in ("c0", "c1", "c0_stderr", "c1_stderr", "r", "r2", "residual_sd"):
        setattr(props, key, _finite(getattr(cal, key)))
    props.n = cal.n
    props.R_min, props.R_max = cal.calibrated_R_range or (0.0, 0.0)
    props.intervals_available = cal.intervals_available
    props.note = cal.note
    props.data = json.dumps(cal.to_file_dict())
    props.valid = True
    if plot is not None:
        props.plot = plot


def calibration_from_scene(scene: bpy.types.Scene) -> regression.Calibration:
    """The scene's calibration, or :data:`urushi.core.calibration.regression.PAPER` when there is none."""
    props = scene.urushi.calibration
    if not props.valid or not props.data:
        return regression.PAPER
    try:
        return regression.Calibration.from_dict(json.loads(props.data), "scene calibration")
    except json.JSONDecodeError:
        raise UrushiInputError("the scene's calibration data is damaged; calibrate again") from None
