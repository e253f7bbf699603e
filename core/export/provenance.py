"""A measured material's provenance as text people read: asset descriptions, MaterialX ``doc``.

The provenance is the plain dict of :func:`urushi.addon.materials.material_provenance`
(m, R, calibration, sample, IOR, builder, date, source files, warnings). This module only
formats it, so the Blender asset description, the ``.mtlx`` document and the CLI say the
same thing.

Example
-------
>>> summary({"m": 0.0193, "R": 0.256, "ior": 1.5, "calibration": "paper", "warnings": []})
'Beckmann m = 0.0193; R = 0.256; IOR 1.5; calibration: paper'
"""

from __future__ import annotations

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
