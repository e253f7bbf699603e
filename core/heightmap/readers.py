"""Height-map readers: text grids, XYZ lists, ``.npy``, float TIFF/EXR, ``.x3p``.

Formats are chosen by extension (``format=`` overrides): ``.csv .txt .asc`` grid,
``.xyz`` point list, ``.npy``, ``.tif .tiff .exr`` image, ``.x3p``.

Text rules (grid and XYZ)
    * Encoding UTF-8 (a BOM is skipped), else Latin-1. Blank lines are ignored, and so are
      comment lines starting with ``#``, ``%`` or ``!``.
    * **Header rule:** every line before the first *numeric* line is a header line and is
      skipped (they are kept in ``source["header"]``); a line is numeric when each of its
      fields is a number or an invalid-value marker. After the first numeric line, a
      non-numeric line is an error (with its line number), never silently skipped.
    * Delimiter, from the first numeric line: tab if it has one, else ``;``, else ``,``,
      else runs of spaces. With ``;`` a decimal comma is accepted (``1,5;2,25``).
    * Invalid-value markers: an empty field, ``nan``, ``na``, ``n/a``, ``-``, ``*``, ``--``
      (any case). Every row of a grid must have the same number of fields.
    * Grid: line j is row j (y = j·dy), field i is column i (x = i·dx) (docs/design.md).
    * XYZ: three fields x, y, z per line (a header such as ``x y z`` is skipped by the
      rule above). The points must lie on a regular grid (any order); row j is
      y = y_min + j·dy. Grid nodes without a point are invalid; duplicates are errors.

Formats without units (grid, XYZ, npy, image) need ``height_unit`` and ``pitch`` (XYZ:
``xy_unit`` instead of a pitch, which comes from the coordinates). ``.x3p`` is in metres
and refuses unit options. Images: the first channel holds heights, an alpha channel with
value 0 marks invalid points; integer images are refused (their scale is unknown).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..util.errors import UrushiInputError
from . import x3p
from .model import HeightMap, make_heightmap, unit_factor

FORMATS = ("grid", "xyz", "npy", "image", "x3p")
EXTENSIONS = {".csv": "grid", ".txt": "grid", ".asc": "grid", ".xyz": "xyz", ".npy": "npy",
              ".tif": "image", ".tiff": "image", ".exr": "image", ".x3p": "x3p"}
_MISSING = {"", "nan", "-nan", "+nan", "na", "n/a", "-", "*", "--"}
_COMMENT = ("#", "%", "!")


def _delimiter(line: str) -> Optional[str]:
    for d in ("\t", ";", ","):
        if d in line:
            return d
    return None


def _fields(line: str, delim: Optional[str]) -> list[str]:
    return [f.strip() for f in (line.split(delim) if delim else line.split())]


def _number(field: str, decimal_comma: bool) -> Optional[float]:
    f = field.lower()
    if f in _MISSING:
        return float("nan")
    if decimal_comma:
        f = f.replace(",", ".")
    try:
        return float(f)
    except ValueError:
        return None


def _numeric(line: str, delim: Optional[str]) -> Optional[list[float]]:
    comma = delim == ";"
    out = [_number(f, comma) for f in _fields(line, delim)]
    return None if any(v is None for v in out) else out  # type: ignore[return-value]


def _decode(path: Path) -> str:
    raw = path.read_bytes()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def read_table(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Parse a text table by the rules of the module docstring; returns ``(values, info)``."""
    lines = _decode(path).splitlines()
    header: list[str] = []
    delim: Optional[str] = None
    rows: list[list[float]] = []
    width = None
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith(_COMMENT):
            continue
        if not rows:
            d = _delimiter(text)
            values = _numeric(text, d)
            if values is None:
                header.append(text)
                continue
            delim = d
        else:
            values = _numeric(text, delim)
            if values is None:
                raise UrushiInputError(f"{path.name}: line {number} is not numbers ({text[:40]!r}) after the data "
                                       "started; only lines before the first numeric line may be a header")
        if width is None:
            width = len(values)
        elif len(values) != width:
            raise UrushiInputError(f"{path.name}: line {number} has {len(values)} fields, earlier rows have {width}; "
                                   "every row of the grid needs the same number of values")
        rows.append(values)
    if not rows:
        raise UrushiInputError(f"{path.name}: no numeric line found (empty file, or all lines look like a header); "
                               "the file must hold rows of heights")
    names = {"\t": "tab", ";": "semicolon", ",": "comma", None: "whitespace"}
    return np.array(rows, dtype=np.float64), {"header": header, "delimiter": names[delim]}


def _need_units(path: Path, height_unit: Optional[str], pitch: Any) -> None:
    if height_unit is None:
        raise UrushiInputError(f"{path.name} carries no units; give the height unit (height_unit= nm, um, mm or m; "
                               "--height-unit on the command line)")
    if pitch is None:
        raise UrushiInputError(f"{path.name} carries no pitch; give pitch=(dx, dy) with pitch_unit "
                               "(--pitch-um DX [DY] on the command line)")


def _grid_from_xyz(path: Path, xyz: np.ndarray, xy_scale: float) -> tuple[np.ndarray, tuple[float, float], dict]:
    if xyz.shape[1] != 3:
        raise UrushiInputError(f"{path.name}: XYZ list needs 3 columns (x y z), found {xyz.shape[1]}")
    if not np.all(np.isfinite(xyz[:, :2])):
        raise UrushiInputError(f"{path.name}: some x or y coordinates are missing; every point needs x and y")
    axes = []
    for col in (0, 1):
        c = xyz[:, col]
        u = np.unique(c)
        if u.size < 3:
            raise UrushiInputError(f"{path.name}: only {u.size} distinct {'xy'[col]} values; a grid needs at least 3")
        steps = np.diff(u)
        step = float(np.median(steps[steps > 1e-9 * (u[-1] - u[0])]))
        index = np.round((c - u[0]) / step).astype(np.int64)
        # Least-squares step over all points, then require every point within 10 % of its node.
        step = float(np.sum((c - u[0]) * index) / max(np.sum(index * index), 1))
        if np.max(np.abs(c - u[0] - index * step)) > 0.1 * step:
            raise UrushiInputError(f"{path.name}: the {'xy'[col]} coordinates are not on a regular grid; "
                                   "resample the points onto a grid first")
        axes.append((index, step, float(u[0])))
    (ix, dx, x0), (iy, dy, y0) = axes
    ny, nx = int(iy.max()) + 1, int(ix.max()) + 1
    flat = iy * nx + ix
    if np.unique(flat).size != flat.size:
        raise UrushiInputError(f"{path.name}: several points share one grid node; remove duplicate points")
    z = np.full(ny * nx, np.nan)
    z[flat] = xyz[:, 2]
    return z.reshape(ny, nx), (dx * xy_scale, dy * xy_scale), {"origin_m": [x0 * xy_scale, y0 * xy_scale],
                                                                "n_points_listed": int(flat.size)}


def _read_image(path: Path) -> tuple[np.ndarray, Optional[np.ndarray], dict]:
    from ..util.oiio import openimageio

    oiio = openimageio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise UrushiInputError(f"{path.name}: OpenImageIO cannot open it ({oiio.geterror()}); check the file")
    try:
        spec = inp.spec()
        base = spec.format.basetype
        if base not in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE):
            raise UrushiInputError(f"{path.name}: pixel type {spec.format} is not floating point, so the height "
                                   "scale is unknown; save heights as a float TIFF/EXR or use .x3p")
        pixels = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT), dtype=np.float64)
    finally:
        inp.close()
    pixels = pixels.reshape(spec.height, spec.width, spec.nchannels)
    alpha = spec.alpha_channel
    mask = pixels[..., alpha] > 0 if alpha > 0 else None  # channel 0 holds the heights
    return pixels[..., 0], mask, {"channels": spec.nchannels, "pixel_type": str(spec.format)}


def load(path: str | os.PathLike, *, height_unit: Optional[str] = None, pitch: Any = None,
         pitch_unit: str = "m", xy_unit: Optional[str] = None, format: Optional[str] = None,
         max_bytes: int = x3p.MAX_BYTES) -> HeightMap:
    """Read a height map; heights and pitch are returned in metres (module docstring for formats).

    Parameters
    ----------
    path
        The file.
    height_unit
        Unit of the heights in the file (``nm``, ``um``, ``mm``, ``m``); required unless x3p.
    pitch, pitch_unit
        ``(dx, dy)`` or one number in ``pitch_unit`` (default metres); required for grids,
        npy and images.
    xy_unit
        Unit of the x, y coordinates of an XYZ list.
    format
        One of ``grid``, ``xyz``, ``npy``, ``image``, ``x3p`` instead of the extension's.
    max_bytes
        Largest number of bytes an x3p archive may inflate to.

    Raises
    ------
    UrushiInputError
        Unknown format or unit, missing units, unreadable or hostile content, fewer than
        3 × 3 points, no valid point.
    """
    path = Path(path)
    if not path.is_file():
        raise UrushiInputError(f"{path}: no such file; check the path")
    fmt = format or EXTENSIONS.get(path.suffix.lower())
    if fmt not in FORMATS:
        raise UrushiInputError(f"{path.name}: unknown height-map format {path.suffix!r}; use .csv/.txt/.asc, .xyz, "
                               ".npy, .tif/.exr or .x3p (or pass format=)")
    if fmt == "x3p":
        if height_unit is not None or pitch is not None:
            raise UrushiInputError(f"{path.name}: x3p files carry their units (metres) and pitch; "
                                   "do not pass a height unit or pitch")
        return x3p.read(path, max_bytes=max_bytes)
    source: dict[str, Any] = {"file": str(path), "format": fmt, "height_unit": height_unit}
    mask = None
    if fmt == "xyz":
        if height_unit is None or xy_unit is None:
            raise UrushiInputError(f"{path.name}: an XYZ list carries no units; give height_unit and xy_unit "
                                   "(--height-unit and --xy-unit on the command line)")
        if pitch is not None:
            raise UrushiInputError(f"{path.name}: the pitch of an XYZ list comes from its coordinates; do not pass one")
        table, info = read_table(path)
        z, grid_pitch, extra = _grid_from_xyz(path, table, unit_factor(xy_unit, "xy_unit"))
        source.update(info, **extra, xy_unit=xy_unit)
        return make_heightmap(z * unit_factor(height_unit, "height_unit"), grid_pitch, None, source, path.name)
    _need_units(path, height_unit, pitch)
    zscale = unit_factor(height_unit, "height_unit")
    try:
        p = np.asarray(pitch, dtype=np.float64) * unit_factor(pitch_unit, "pitch_unit")
    except (TypeError, ValueError):
        raise UrushiInputError(f"{path.name}: pitch {pitch!r} is not one or two numbers") from None
    if fmt == "grid":
        z, info = read_table(path)
        source.update(info)
    elif fmt == "npy":
        try:
            z = np.load(path, allow_pickle=False)
        except (ValueError, EOFError, OSError) as exc:  # EOFError: empty or truncated file
            raise UrushiInputError(f"{path.name}: not a plain numeric .npy array ({exc}); save with numpy.save of a "
                                   "2-D float array") from None
        if not isinstance(z, np.ndarray) or z.dtype.kind not in "fiub":
            raise UrushiInputError(f"{path.name}: .npy holds {getattr(z, 'dtype', type(z))}, need a numeric 2-D array")
        source["dtype"] = str(z.dtype)
    else:
        z, mask, info = _read_image(path)
        source.update(info)
    return make_heightmap(np.asarray(z, dtype=np.float64) * zscale, p, mask, source, path.name)


def save_grid(path: str | os.PathLike, z: np.ndarray, height_unit: str = "um", delimiter: str = ",") -> Path:
    """Write heights (metres) as a text grid in ``height_unit`` (NaN written as ``nan``), atomically."""
    from ..util.atomic import write_text_atomic

    buf = io.StringIO()
    buf.write(f"# heights in {height_unit}; rows are y, columns are x\n")
    np.savetxt(buf, np.asarray(z, dtype=np.float64) / unit_factor(height_unit, "height_unit"), delimiter=delimiter,
               fmt="%.10g")
    return write_text_atomic(path, buf.getvalue())


