"""A maps folder: float EXRs and ``maps.json`` (what ``urushi maps -o DIR`` writes; docs/maps.md).

Every map is a float32 OpenEXR at the scan's pitch, written so that Blender's UV (u, v) is the
scan's (x, y) / size: the file's top row is the scan's last row (largest y; EXR row 0 is the
top, Blender's v = 0 the bottom). Each file's header holds ``urushi:maps`` (JSON: map, unit,
pitch_m, size_m); ``maps.json`` holds everything (pitch, size, window, calibration, R statistics).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..hdr.io import write_exr
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json
from ..util.results import to_jsonable
from .build import MapSet

#: ``format`` of maps.json.
FORMAT = "urushi-maps"
VERSION = 1
#: Map → (file, channels, unit, what it holds).
FILES: dict[str, tuple[str, tuple[str, ...], str, str]] = {
    "normal": ("normal.exr", ("R", "G", "B"), "1", "tangent-space mesoscale normals, OpenGL +Y: (n + 1) / 2"),
    "height": ("height.exr", ("Y",), "m", "heights after form removal (and tiling), metres"),
    "R": ("R.exr", ("Y",), "1", "R_micro: spread of normals within the window (eq. 7)"),
    "m": ("m.exr", ("Y",), "1", "Beckmann m of the microscale"),
    "roughness": ("roughness.exr", ("Y",), "1", "the builder's Roughness input (Cycles squares it)"),
    "anisotropy": ("anisotropy.exr", ("R", "G", "B"), "1, 1, deg", "R_u, R_v and the angle of R_u from +x (deg)"),
}
JSON_NAME = "maps.json"
NAMES: tuple[str, ...] = (*(f[0] for f in FILES.values()), JSON_NAME)


def _pixels(maps: MapSet, name: str) -> np.ndarray:
    from .encode import encode_normals

    a = {"normal": lambda: encode_normals(maps.normals), "height": lambda: maps.height, "R": lambda: maps.R,
         "m": lambda: maps.m, "roughness": lambda: maps.roughness, "anisotropy": lambda: maps.anisotropy}[name]()
    a = a[::-1]  # top row of the file = largest y (module docstring)
    return (a[..., None] if a.ndim == 2 else a).astype(np.float32)


def describe(maps: MapSet, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The contents of ``maps.json``: the :class:`MapSet` fields, the files and what each holds."""
    return {"format": FORMAT, "version": VERSION, **maps.to_dict(), **(extra or {}),
            "files": {k: {"file": f, "channels": list(c), "unit": u, "about": a} for k, (f, c, u, a) in FILES.items()},
            "orientation": "file top row = scan's last row (largest y): Blender UV (u, v) = (x, y) / size_m"}


def write(maps: MapSet, folder: Path, extra: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write every map and ``maps.json`` into ``folder`` (a staged, empty folder); returns name → path."""
    folder = Path(folder)
    header = {"pitch_m": list(maps.pitch_m), "size_m": list(maps.size_m)}
    out = {}
    for name, (file, channels, unit, _about) in FILES.items():
        path = folder / file
        write_exr(path, _pixels(maps, name), channels,
                  {"Software": "Urushi", "urushi:maps": json.dumps({"map": name, "unit": unit, **header})})
        out[name] = path
    out["json"] = folder / JSON_NAME
    out["json"].write_text(json.dumps(to_jsonable(describe(maps, extra)), indent=2) + "\n")
    return out


#: Numbers of maps.json that a material reads (section, key; a dict value: its ``mean``).
_NUMBERS = (("separation", "R_micro"), ("statistics", "m"), ("statistics", "m_floored_points"))


def read_description(folder: str | Path) -> dict[str, Any]:
    """``maps.json`` of a maps folder, checked: format, size, and every map file present.

    Raises
    ------
    UrushiInputError
        Not a maps folder, another format, a size that is not two positive lengths, a missing map.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise UrushiInputError(f"{folder}: not a folder; give the folder `urushi maps -o DIR` wrote")
    if not (folder / JSON_NAME).is_file():
        raise UrushiInputError(f"{folder}: holds no {JSON_NAME}; give the folder `urushi maps -o DIR` wrote")
    d = read_json(folder / JSON_NAME, "give the folder `urushi maps -o DIR` wrote")
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise UrushiInputError(f"{folder / JSON_NAME}: not a maps description (format {FORMAT!r}); "
                               "make it with `urushi maps SCAN -o DIR`")
    size = d.get("size_m")
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(s, (int, float)) and 0 < s < 10 for s in size)):
        raise UrushiInputError(f"{folder / JSON_NAME}: size_m {size!r} is not two lengths in metres")
    for section, key in _NUMBERS:
        value = (d.get(section) or {}).get(key) if isinstance(d.get(section), dict) else None
        value = value.get("mean") if isinstance(value, dict) else value
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise UrushiInputError(f"{folder / JSON_NAME}: {section}.{key} is missing or not a number; "
                                   "run `urushi maps` again into this folder")
    missing = [f for f, *_ in FILES.values() if not (folder / f).is_file()]
    if missing:
        raise UrushiInputError(f"{folder}: missing {', '.join(missing)}; run `urushi maps` again into this folder")
    return d
