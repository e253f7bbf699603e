"""A measured material's provenance as text people read: asset descriptions, MaterialX ``doc``.

The provenance is the plain dict of :func:`urushi.addon.materials.material_provenance`
(m, R, calibration, sample, IOR, builder, date, source files, warnings). This module only
formats it, so the Blender asset description, the ``.mtlx`` document and the CLI say the
same thing, and makes the asset's metadata (:func:`asset_metadata`) from it.

Example
-------
>>> summary({"m": 0.0193, "R": 0.256, "ior": 1.5, "calibration": "paper", "warnings": []})
'Beckmann m = 0.0193; R = 0.256; IOR 1.5; calibration: paper'
"""

from __future__ import annotations

import math
from typing import Any, Mapping


def _g(value: Any) -> str:
    return f"{float(value):.4g}"


def summary(prov: Mapping[str, Any], sep: str = "; ") -> str:
    """One text of the numbers and their origin, warnings last (``WARNING: …``).

    Parameters
    ----------
    prov
        Provenance dict; missing or ``None`` entries are left out.
    sep
        Separator between items (``"\\n"`` for a multi-line description).
    """
    parts = []
    if prov.get("m") is not None:
        stderr = prov.get("m_stderr")
        parts.append(f"Beckmann m = {_g(prov['m'])}" + (f" ± {_g(stderr)}" if stderr else ""))
    if prov.get("R") is not None:
        parts.append(f"R = {_g(prov['R'])}")
    if prov.get("export_roughness") is not None:
        parts.append(f"GGX roughness {_g(prov['export_roughness'])} (exporters)")
    if prov.get("ior") is not None:
        parts.append(f"IOR {_g(prov['ior'])}")
    for key, label in (("calibration", "calibration"), ("sample", "sample"), ("builder", "builder"),
                       ("made_by", "made by"), ("date", "built")):
        if prov.get(key):
            parts.append(f"{label}: {prov[key]}")
    parts += [f"source: {path}" for path in prov.get("source_files") or []]
    parts += [f"WARNING: {line}" for line in prov.get("warnings") or []]
    return sep.join(parts)


def _finite(value: Any) -> bool:
    return not isinstance(value, float) or math.isfinite(value)


def asset_metadata(prov: Mapping[str, Any]) -> dict[str, Any]:
    """The provenance as an asset's metadata: only values Blender's asset indexer survives.

    Blender 5.2.2 writes each asset's metadata to a JSON index (``~/.cache/blender/
    asset-library-indices``) in a worker thread when an Asset Browser lists the library, and
    segfaults on two kinds of value: a NaN or infinite float (written as ``null``, which its
    reader then dereferences as a double) and a list of strings (an ``IDP_IDPARRAY``). So an
    unknown number (``None``, NaN) is left out, lists of strings become one text with a line
    per item (the material's own provenance keeps them the same way), and number lists are
    kept only when every entry is finite (docs/library.md has the reproduction).

    Parameters
    ----------
    prov
        Provenance dict (:func:`urushi.addon.materials.material_provenance`).

    Example
    -------
    >>> asset_metadata({"m": 0.01, "R": None, "ggx_k": float("nan"), "warnings": ["a", "b"],
    ...                 "base_color": [0.1, 0.2, 0.3]})
    {'m': 0.01, 'warnings': 'a\\nb', 'base_color': [0.1, 0.2, 0.3]}
    """
    out: dict[str, Any] = {}
    for key, value in prov.items():
        if isinstance(value, (list, tuple)):
            if all(isinstance(v, str) for v in value):
                value = "\n".join(value)
            elif not all(isinstance(v, (int, float)) and _finite(v) for v in value):
                continue
            else:
                value = list(value)
        if value is None or not _finite(value):
            continue
        out[key] = value
    return out
