"""Gwyddion native ``.gwy`` files (``GWYP`` serialization), height channel chosen as surfalize does.

A GWY file is ``GWYP`` then one serialized object: a NUL-terminated type name, a uint32 byte
size, and components (NUL-terminated name, one type letter, value; upper case = array with a
uint32 count). Types: ``b`` bool, ``c`` char, ``i`` int32, ``q`` int64, ``d`` double, ``s``
string, ``o`` object. Channels live at ``/N/data`` as ``GwyDataField`` (``xres``, ``yres``,
``xreal``, ``yreal``, ``si_unit_xy``, ``si_unit_z``, ``data``), an optional mask at ``/N/mask``.

Every size is checked against the object that contains it and the file's length, arrays against
the memory limit, and nesting is bounded, before anything is allocated. The height channel is
picked by surfalize 0.19.2's rules (a length unit for z, then a title containing "height" or
"topo", then the lowest number) and its heights and steps are computed with its arithmetic.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from ...util.limits import check_memory
from ..model import HeightMap
from .binary import LENGTH_EXPONENT, READ_BYTES_PER_POINT, Blob, um_per
from .vendor import surface_um

_ATOMS = {"b": "<b", "c": "<c", "i": "<i", "q": "<q", "d": "<d"}
_MAX_DEPTH = 32
_MAX_NAME = 4096


def _cstring(blob: Blob, at: int, end: int) -> tuple[str, int]:
    stop = blob.data.find(b"\x00", at, min(end, at + _MAX_NAME))
    if stop < 0:
        raise blob.fail(f"a GWY name at byte {at} is not terminated; the file is truncated or corrupt")
    raw = blob.data[at:stop]
    try:
        return raw.decode("utf-8"), stop + 1
    except UnicodeDecodeError:
        return raw.decode("latin-1"), stop + 1


def _array(blob: Blob, kind: str, at: int, end: int, depth: int) -> tuple[Any, int]:
    (count,) = blob.unpack("<I", at, "a GWY array")
    at += 4
    if kind in ("o", "s"):
        items = []
        for _ in range(count):  # each item takes at least one byte: bounded by the object's size
            if at >= end:
                raise blob.fail(f"a GWY array of {count} items runs past its object; the file is corrupt")
            item, at = _object(blob, at, depth + 1) if kind == "o" else _cstring(blob, at, end)
            items.append(item)
        return items, at
    item = np.dtype(_ATOMS[kind]).itemsize
    if at + count * item > end:
        raise blob.fail(f"a GWY array of {count} values runs past its object; the file is corrupt")
    check_memory(float(count) * READ_BYTES_PER_POINT, f"{blob.path.name}: reading an array of {count} values")
    return blob.array(at, _ATOMS[kind], count), at + count * item


def _object(blob: Blob, at: int, depth: int) -> tuple[dict[str, Any], int]:
    """One serialized object → ``{type name: {component: value}}`` and the offset after it."""
    if depth > _MAX_DEPTH:
        raise blob.fail(f"GWY objects nest deeper than {_MAX_DEPTH} levels; the file is corrupt")
    name, at = _cstring(blob, at, len(blob))
    (size,) = blob.unpack("<I", at, f"the size of GWY object {name!r}")
    at += 4
    end = at + size
    blob.need(at, size, f"GWY object {name!r}")
    components: dict[str, Any] = {}
    while at < end:
        key, at = _cstring(blob, at, end)
        blob.need(at, 1, f"component {key!r}")
        letter = chr(blob.data[at])
        at += 1
        kind = letter.lower()
        if kind not in _ATOMS and kind not in ("o", "s"):
            raise blob.fail(f"component {key!r} has an unknown type {letter!r}; the file is corrupt")
        if letter.isupper():
            value, at = _array(blob, kind, at, end, depth)
        elif kind == "o":
            value, at = _object(blob, at, depth + 1)
        elif kind == "s":
            value, at = _cstring(blob, at, end)
        else:
            (value,) = blob.unpack(_ATOMS[kind], at, f"component {key!r}")
            at += np.dtype(_ATOMS[kind]).itemsize
            value = value != 0 if kind == "b" else value
        components[key] = value
    if at != end:
        raise blob.fail(f"GWY object {name!r} ends at byte {at}, its size says {end}; the file is corrupt")
    return {name: components}, end


def _field(tree: dict, key: str) -> dict:
    return tree.get(f"/{key}/data", {}).get("GwyDataField", {})


def _unit(field: dict, which: str) -> Any:
    return field.get(which, {}).get("GwySIUnit", {}).get("unitstr")


def _height_channel(blob: Blob, tree: dict) -> str:
    """surfalize's choice: z in a length unit, then a title with height/topo, then the lowest number."""
    keys = sorted({m.group(1) for k in tree for m in [re.search(r"/(\d+)/", k)] if m}, key=int)
    candidates = [k for k in keys if _field(tree, k) and _unit(_field(tree, k), "si_unit_z") in LENGTH_EXPONENT]
    if not candidates:
        raise blob.fail("has no channel with heights in a length unit; save the topography channel in Gwyddion")
    titled = [k for k in candidates if any(g in str(tree.get(f"/{k}/data/title", "")).lower()
                                            for g in ("height", "topo"))]
    return (titled or candidates)[0]


def read_gwy(path: Path) -> HeightMap:
    """Gwyddion ``.gwy``: the height channel, its lengths and units from the data field.

    Steps are ``xreal / xres`` and ``yreal / yres``; a mask channel marks invalid points.
    """
    blob = Blob.read(path)
    if not blob.data.startswith(b"GWYP"):
        raise blob.fail("not a Gwyddion file (it does not start with 'GWYP')")
    root, _ = _object(blob, 4, 0)
    tree = root.get("GwyContainer")
    if tree is None:
        raise blob.fail("top object is not a GwyContainer; the file is corrupt")
    key = _height_channel(blob, tree)
    field = _field(tree, key)
    nx, ny, data = field.get("xres"), field.get("yres"), field.get("data")
    if not isinstance(nx, int) or not isinstance(ny, int) or not isinstance(data, np.ndarray) \
            or nx < 1 or ny < 1 or data.size != nx * ny or data.dtype != np.dtype("<d"):
        raise blob.fail(f"channel {key} declares {nx} x {ny} points but holds "
                        f"{getattr(data, 'size', 'no')} doubles; the file is corrupt")
    factor = um_per(blob, str(_unit(field, "si_unit_xy")), "x/y")
    step_x = field.get("xreal", float("nan")) / nx * factor
    step_y = field.get("yreal", float("nan")) / ny * factor
    z = data * um_per(blob, _unit(field, "si_unit_z"), "height")
    mask = tree.get(f"/{key}/mask", {}).get("GwyDataField", {}).get("data")
    if mask is not None:
        if getattr(mask, "size", -1) != z.size:
            raise blob.fail(f"the mask of channel {key} does not match its {nx} x {ny} points; the file is corrupt")
        z[mask.astype("bool")] = np.nan
    return surface_um(blob, z.reshape(ny, nx), step_x, step_y, "gwy", {"gwy_channel": int(key)})
