"""Zygo Mx ``.datx`` (HDF5): the surface dataset with its units, pitch and no-data value.

Layout (as Zygo Mx writes it, and as SurfaceTopography's and Gwyddion's readers read it): a
``/MetaData`` table of (Source, Link, Destination) rows links ``Root`` → ``Measurement`` →
``Surface`` → ``Path``, the HDF5 path of a 2-D dataset (``/Data/Surface/{uuid}``). That dataset
carries the attributes

* ``Unit`` — the unit of the stored values (``NanoMeters``, ``MicroMeters``, ...);
* ``No Data`` — the value that marks an invalid point;
* ``X Converter``/``Y Converter`` — ``(Category, BaseUnit, Parameters)`` with ``LateralCat``,
  ``Pixels`` and the pitch in metres as ``Parameters[1]``;
* ``Z Converter`` — ``HeightCat`` with the same base unit as ``Unit``.

Rows run along y and the X converter applies to the columns (Gwyddion's convention; the peer
SurfaceTopography indexes the same array as [x, y], so its heights are these, transposed).
Values stored in waves or fringes (a ``Unit`` that is not a length) are refused: the readers
that convert them disagree on the factor, and a wrong factor would be a silently wrong R.

HDF5 is a container with features a measurement file never needs and a hostile one could use:
external links, external raw storage and virtual datasets read *other* files. They are refused
before any data is read; sizes are checked against the memory limit before the read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ...util.errors import UrushiInputError, file_error as _fail
from ..model import HeightMap, make_heightmap
from .binary import check_points

#: HDF5 superblock signature (at offset 0 for every file Mx writes).
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"

#: Mx length units → metres (compared case-insensitively; British spellings too).
LENGTH_UNITS = {"meters": 1.0, "millimeters": 1e-3, "micrometers": 1e-6, "microns": 1e-6,
                "nanometers": 1e-9, "angstroms": 1e-10, "picometers": 1e-12}

_H5PY_MISSING = ("reading Zygo .datx needs the h5py package, which this installation lacks: "
                 "`pip install h5py` (the Urushi extension bundles it), or export the map from Mx "
                 "as .x3p or MetroPro .dat")



def _text(value: Any) -> str:
    """An HDF5 string attribute (bytes, str or a one-element array of either) as text."""
    if isinstance(value, np.ndarray):
        value = value.reshape(-1)[0] if value.size == 1 else value
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8", errors="replace")
    return str(value)


def _length_unit(path: Path, unit: str, what: str) -> float:
    key = unit.strip().lower().replace("metres", "meters").replace("metre", "meter")
    key = key if key.endswith("s") else key + "s"
    if key not in LENGTH_UNITS:
        raise _fail(path, f"{what} is {unit!r}, not a length unit (values in waves or fringes are not "
                          "converted: readers disagree on the factor); in Mx export heights in a length unit")
    return LENGTH_UNITS[key]


def _metadata_links(path: Path, h5: Any) -> dict[str, dict[str, str]]:
    """``/MetaData`` rows as {source: {link: destination}}."""
    if "MetaData" not in h5:
        raise _fail(path, "an HDF5 file without the /MetaData table of a Zygo .datx")
    links: dict[str, dict[str, str]] = {}
    try:
        rows = h5["MetaData"][()]
        for row in rows:
            source, link, destination = (_text(row[i]) for i in range(3))
            links.setdefault(source, {})[link] = destination
    except (TypeError, ValueError, IndexError, KeyError, OSError) as exc:
        raise _fail(path, f"its /MetaData table cannot be read ({exc})") from exc
    return links


def _surface_path(path: Path, links: dict[str, dict[str, str]]) -> str:
    """Follow Root → Measurement → Surface → Path through the metadata table."""
    node = "Root"
    for step in ("Measurement", "Surface"):
        node = links.get(node, {}).get(step, "")
        if not node:
            raise _fail(path, f"its /MetaData has no {step} entry on the way to the surface data")
    surface = links.get(node, {}).get("Path", "")
    if not surface.startswith("/"):
        raise _fail(path, "its /MetaData names no HDF5 path for the surface data")
    return surface


def _dataset(path: Path, h5: Any, name: str, h5py: Any) -> Any:
    link = h5.get(name, getlink=True)
    if link is None:
        raise _fail(path, f"the surface dataset {name} named in /MetaData is missing")
    if not isinstance(link, (h5py.HardLink, h5py.SoftLink)):
        raise _fail(path, f"the surface dataset {name} is a link to another file; refused")
    ds = h5[name]
    if not isinstance(ds, h5py.Dataset) or ds.ndim != 2:
        raise _fail(path, f"{name} is not a 2-D dataset")
    if ds.is_virtual or ds.id.get_create_plist().get_external_count() > 0:
        raise _fail(path, f"the surface dataset {name} reads its values from other files; refused")
    if ds.dtype.kind not in "fiu":
        raise _fail(path, f"the surface dataset has values of type {ds.dtype}, not numbers")
    return ds


def _converter(path: Path, ds: Any, axis: str) -> tuple[str, str, np.ndarray]:
    try:
        (conv,) = ds.attrs[f"{axis} Converter"]
        category, base, params = _text(conv[0]), _text(conv[1]), np.asarray(conv[-1], dtype=np.float64)
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise _fail(path, f"its {axis} Converter attribute is missing or malformed") from exc
    return category, base, params


def _pitch(path: Path, ds: Any, axis: str) -> float:
    category, base, params = _converter(path, ds, axis)
    if category != "LateralCat" or base != "Pixels" or params.size < 2:
        raise _fail(path, f"its {axis} Converter is ({category}, {base}); only LateralCat in Pixels with the "
                          "pitch in metres is read")
    pitch = float(params[1])
    if not (np.isfinite(pitch) and 0.0 < pitch < 1.0):
        raise _fail(path, f"its {axis} Converter gives a pitch of {pitch} m")
    return pitch


def _unit_scale(path: Path, ds: Any) -> float:
    try:
        unit = _text(ds.attrs["Unit"])
    except KeyError as exc:
        raise _fail(path, "its surface dataset has no Unit attribute") from exc
    scale = _length_unit(path, unit, "the surface's Unit")
    category, base, _ = _converter(path, ds, "Z")
    if category != "HeightCat" or _length_unit(path, base, "the Z Converter's unit") != scale:
        raise _fail(path, f"its Z Converter ({category}, {base}) does not agree with its Unit {unit!r}")
    return scale


def _no_data(path: Path, ds: Any) -> float:
    try:
        values = np.asarray(ds.attrs["No Data"]).reshape(-1)
        return float(values[0])
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise _fail(path, "its surface dataset has no usable 'No Data' attribute") from exc


def read_datx(path: Path) -> HeightMap:
    """Zygo Mx ``.datx``: heights in metres, pitch from the X/Y converters (module docstring).

    Parameters
    ----------
    path
        The ``.datx`` file.

    Returns
    -------
    HeightMap
        Heights (m), rows along y; points equal to ``No Data`` (or NaN) are invalid.
    """
    with open(path, "rb") as f:
        if f.read(len(HDF5_MAGIC)) != HDF5_MAGIC:
            raise _fail(path, "not an HDF5 file (a Zygo .datx is one)")
    try:
        import h5py
    except ImportError as exc:
        raise _fail(path, _H5PY_MISSING) from exc
    try:
        with h5py.File(path, "r", locking=False) as h5:
            ds = _dataset(path, h5, _surface_path(path, _metadata_links(path, h5)), h5py)
            ny, nx = (int(n) for n in ds.shape)
            check_points(path, ny, nx)
            dx, dy = _pitch(path, ds, "X"), _pitch(path, ds, "Y")
            scale, no_data = _unit_scale(path, ds), _no_data(path, ds)
            raw = ds[()]
    except UrushiInputError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
        # h5py raises OSError/KeyError/RuntimeError for damaged superblocks, B-trees and chunks.
        raise _fail(path, f"the HDF5 container is damaged ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                    ) from exc
    z = raw.astype(np.float64)
    z[raw == no_data] = np.nan
    z *= scale
    source = {"file": str(path), "format": "datx", "height_unit": "m", "units_from": "file"}
    return make_heightmap(z, (dx, dy), None, source, path.name)
