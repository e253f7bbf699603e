"""Write a height map in the layout Zygo Mx gives a ``.datx`` (HDF5), for the reader's tests.

No public .datx from a real instrument exists (docs/roughness.md); the layout follows what
Mx writes as documented by the peers that read it (SurfaceTopography, Gwyddion): a /MetaData
(Source, Link, Destination) table leading Root → Measurement → Surface → Path, and the surface
dataset with Unit, No Data and X/Y/Z Converter attributes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import h5py
import numpy as np

SURFACE = "{5f0e4a2c-0000-4000-8000-000000000002}"
MEASUREMENT = "{5f0e4a2c-0000-4000-8000-000000000001}"
_STR = h5py.string_dtype(encoding="ascii")
_CONVERTER = np.dtype([("Category", _STR), ("BaseUnit", _STR), ("Parameters", h5py.vlen_dtype(np.float64))])


def converter(category: str, unit: str, parameters: list[float]) -> np.ndarray:
    c = np.empty(1, dtype=_CONVERTER)
    c[0] = (category, unit, np.array(parameters, dtype=np.float64))
    return c


def write_datx(path: Path, z: np.ndarray, pitch_m: tuple[float, float], *, unit: str = "NanoMeters",
               z_unit: Optional[str] = None, no_data: float = float(np.finfo(np.float64).max),
               metadata: bool = True) -> Path:
    """``z`` (rows along y) in ``unit`` with pitch ``(dx, dy)`` metres; points equal to ``no_data`` invalid."""
    surface_path = f"/Data/Surface/{SURFACE}"
    with h5py.File(path, "w") as h5:
        if metadata:
            rows = [("Root", "Measurement", MEASUREMENT), (MEASUREMENT, "Surface", SURFACE),
                    (SURFACE, "Path", surface_path)]
            table = np.array(rows, dtype=[("Source", _STR), ("Link", _STR), ("Destination", _STR)])
            h5.create_dataset("MetaData", data=table)
        ds = h5.create_dataset(surface_path, data=z)
        ds.attrs["Unit"] = np.array([unit.encode()], dtype="S")
        ds.attrs["No Data"] = np.array([no_data])
        ds.attrs["X Converter"] = converter("LateralCat", "Pixels", [0.0, pitch_m[0], 0.0, 0.0])
        ds.attrs["Y Converter"] = converter("LateralCat", "Pixels", [0.0, pitch_m[1], 0.0, 0.0])
        ds.attrs["Z Converter"] = converter("HeightCat", z_unit or unit, [0.0, 6.328e-7, 0.5, 1.0])
    return path
