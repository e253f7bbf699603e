"""Read a height map in any registered format (:mod:`.formats`), and write text grids.

The format is chosen by the file's suffix (``format=`` overrides); the registry in
:mod:`.formats` says which reader decodes it and its *unit rule*: vendor files and
``.x3p`` carry their units and pitch (unit options are refused), text grids, ``.npy`` and
float images need ``height_unit`` and ``pitch``, XYZ lists ``height_unit`` and ``xy_unit``.
docs/roughness.md lists every format with its reader and what is checked.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..util.errors import UrushiInputError
from . import x3p
from .formats import EXTENSIONS, FORMATS, UNITS_FROM_FILE, UNITS_GIVEN, Request, for_path
from .model import HeightMap, unit_factor

__all__ = ["EXTENSIONS", "FORMATS", "load", "save_grid"]


def _pitch_m(path: Path, pitch: Any, pitch_unit: str) -> tuple[float, float]:
    try:
        p = np.asarray(pitch, dtype=np.float64).ravel() * unit_factor(pitch_unit, "pitch_unit")
    except (TypeError, ValueError):
        raise UrushiInputError(f"{path.name}: pitch {pitch!r} is not one or two numbers") from None
    if p.size == 1:
        p = np.repeat(p, 2)
    if p.size != 2 or not np.all(np.isfinite(p)) or np.any(p <= 0):
        raise UrushiInputError(f"{path.name}: pitch {pitch!r} must be one or two positive lengths (dx, dy)")
    return float(p[0]), float(p[1])


def _request(path: Path, units: str, name: str, height_unit: Optional[str], pitch: Any, pitch_unit: str,
             xy_unit: Optional[str], max_bytes: int) -> Request:
    """Apply the format's unit rule: refuse what the file already carries, require what it lacks."""
    if units == UNITS_FROM_FILE:
        if height_unit is not None or pitch is not None or xy_unit is not None:
            raise UrushiInputError(f"{path.name}: {name} files carry their units and pitch; do not pass "
                                   "--height-unit, --pitch-um or --xy-unit")
        return Request(max_bytes=max_bytes)
    if height_unit is None:
        raise UrushiInputError(f"{path.name} carries no units; give the height unit (--height-unit nm, um, mm "
                               "or m)")
    unit_factor(height_unit, "height_unit")
    if units == UNITS_GIVEN:
        if pitch is None:
            raise UrushiInputError(f"{path.name} carries no pitch; give the point spacing (--pitch-um DX [DY])")
        return Request(height_unit=height_unit, pitch_m=_pitch_m(path, pitch, pitch_unit), max_bytes=max_bytes)
    if xy_unit is None:
        raise UrushiInputError(f"{path.name}: an XYZ list carries no units; give --height-unit and --xy-unit")
    if pitch is not None:
        raise UrushiInputError(f"{path.name}: the pitch of an XYZ list comes from its coordinates; do not pass one")
    unit_factor(xy_unit, "xy_unit")
    return Request(height_unit=height_unit, xy_unit=xy_unit, max_bytes=max_bytes)


def _kind(path: Path) -> Optional[str]:
    """What ``path`` is when it is not a regular file (for the message), else None."""
    if path.is_file():
        return None
    if path.is_dir():
        return "a folder, not a file"
    if path.exists():
        return "not a regular file (a FIFO, socket or device)"
    if path.is_symlink():
        return "a symbolic link that leads nowhere (dangling or a loop)"
    return "no such file"


def load(path: str | os.PathLike, *, height_unit: Optional[str] = None, pitch: Any = None,
         pitch_unit: str = "m", xy_unit: Optional[str] = None, format: Optional[str] = None,
         max_bytes: int = x3p.MAX_BYTES) -> HeightMap:
    """Read a height map; heights and pitch are returned in metres.

    Parameters
    ----------
    path
        The file.
    height_unit
        Unit of the heights in the file (``nm``, ``um``, ``mm``, ``m``); only for formats
        without units (grid, XYZ, npy, image).
    pitch, pitch_unit
        ``(dx, dy)`` or one number in ``pitch_unit`` (default metres); grids, npy, images.
    xy_unit
        Unit of the x, y coordinates of an XYZ list.
    format
        A name from :data:`.formats.FORMATS` instead of the suffix's.
    max_bytes
        Largest number of bytes an x3p archive may inflate to.

    Raises
    ------
    UrushiInputError
        Unknown format or unit, missing or superfluous units, unreadable or hostile content,
        fewer than 3 × 3 points, no valid point, more memory than the limit.

    Examples
    --------
    >>> hm = load("scan.plu")                                       # doctest: +SKIP
    >>> hm = load("scan.csv", height_unit="um", pitch=2, pitch_unit="um")  # doctest: +SKIP
    """
    path = Path(path)
    problem = _kind(path)
    if problem:
        raise UrushiInputError(f"{path}: {problem}; check the path")
    fmt = for_path(path, format)
    req = _request(path, fmt.units, fmt.name, height_unit, pitch, pitch_unit, xy_unit, max_bytes)
    try:
        # Hostile bytes may hold signalling NaNs or huge values: the casts and scalings that meet them
        # must not print RuntimeWarnings (stderr is one line); make_heightmap refuses what is implausible.
        with np.errstate(invalid="ignore", over="ignore"):
            return fmt.read(path, req)
    except MemoryError:
        raise UrushiInputError(f"{path.name}: out of memory while reading it; lower the input size or raise "
                               "URUSHI_MAX_MEMORY_GIB only if the machine has the memory") from None
    except OSError as exc:
        raise UrushiInputError(f"{path.name}: cannot be read ({exc.strerror or exc})") from None


def save_grid(path: str | os.PathLike, z: np.ndarray, height_unit: str = "um", delimiter: str = ",") -> Path:
    """Write heights (metres) as a text grid in ``height_unit`` (NaN written as ``nan``), atomically."""
    from ..util.atomic import write_text_atomic

    buf = io.StringIO()
    buf.write(f"# heights in {height_unit}; rows are y, columns are x\n")
    np.savetxt(buf, np.asarray(z, dtype=np.float64) / unit_factor(height_unit, "height_unit"), delimiter=delimiter,
               fmt="%.10g")
    return write_text_atomic(path, buf.getvalue())
