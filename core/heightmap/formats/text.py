"""Text height maps: grids (``.csv .txt .asc``) and XYZ point lists (``.xyz``).

Text rules (grid and XYZ)
    * Encoding UTF-8 (a BOM is skipped), else Latin-1 (a header may hold ``µm`` in Latin-1;
      a data line with stray bytes is not numbers and is refused with its line number).
      Blank lines are ignored, and so are comment lines starting with ``#``, ``%`` or ``!``.
    * **Header rule:** every line before the first *numeric* line is a header line and is
      skipped (kept in ``source["header"]``); a line is numeric when each of its fields is a
      number or an invalid-value marker. After the first numeric line, a non-numeric line
      is an error (with its line number), never silently skipped.
    * Delimiter, from the first numeric line: tab if it has one, else ``;``, else ``,``,
      else runs of spaces. With ``;`` a decimal comma is accepted (``1,5;2,25``).
    * Invalid-value markers: an empty field, ``nan``, ``na``, ``n/a``, ``-``, ``*``, ``--``
      (any case). Every row of a grid must have the same number of fields.
    * A field longer than :data:`MAX_FIELD_CHARS` is not a number (no instrument writes
      one); a line longer than :data:`MAX_LINE_CHARS` is refused before it is split.
    * The file is read line by line into one float64 buffer, and the number of values is
      checked against the memory limit as it grows, so a huge table is refused when it
      reaches the limit, not after it has exhausted memory.
    * Grid: line j is row j (y = j·dy), field i is column i (x = i·dx) (docs/design.md).
    * XYZ: three fields x, y, z per line (a header such as ``x y z`` is skipped by the
      rule above). The points must lie on a regular grid (any order); row j is
      y = y_min + j·dy. Grid nodes without a point are invalid; duplicates are errors.
"""

from __future__ import annotations

import codecs
from array import array
from pathlib import Path
from typing import Any, Iterator, Optional

import numpy as np

from ...util.errors import UrushiInputError
from ...util.limits import check_memory, max_memory_bytes
from ..model import HeightMap, make_heightmap, unit_factor
from .binary import READ_BYTES_PER_POINT
from .request import Request

_MISSING = {"", "nan", "-nan", "+nan", "na", "n/a", "-", "*", "--"}
_COMMENT = ("#", "%", "!")
#: Longest field read as a number (a float64 needs ≤ 25 characters; 64 allows padding).
MAX_FIELD_CHARS = 64
#: Longest line (a 100 000-column grid of 12-character numbers is 1.3 MB).
MAX_LINE_CHARS = 4 << 20


def _delimiter(line: str) -> Optional[str]:
    for d in ("\t", ";", ","):
        if d in line:
            return d
    return None


def _number(field: str, decimal_comma: bool) -> Optional[float]:
    f = field.strip().lower()
    if f in _MISSING:
        return float("nan")
    if len(f) > MAX_FIELD_CHARS:
        return None
    if decimal_comma:
        f = f.replace(",", ".")
    try:
        return float(f)
    except ValueError:
        return None


def _numeric(line: str, delim: Optional[str]) -> Optional[list[float]]:
    comma = delim == ";"
    out = [_number(f, comma) for f in (line.split(delim) if delim else line.split())]
    return None if any(v is None for v in out) else out  # type: ignore[return-value]


def _encoding(path: Path) -> str:
    """``utf-8-sig`` when the whole file decodes as UTF-8, else ``latin-1`` (streamed, O(1) memory)."""
    decoder = codecs.getincrementaldecoder("utf-8")()
    with open(path, "rb") as f:
        try:
            for block in iter(lambda: f.read(1 << 20), b""):
                decoder.decode(block)
            decoder.decode(b"", final=True)
        except UnicodeDecodeError:
            return "latin-1"
    return "utf-8-sig"


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    """Numbered lines in the file's encoding, each bounded by :data:`MAX_LINE_CHARS`."""
    with open(path, encoding=_encoding(path), newline=None) as f:
        for number, line in enumerate(iter(lambda: f.readline(MAX_LINE_CHARS + 1), ""), start=1):
            if len(line) > MAX_LINE_CHARS:
                raise UrushiInputError(f"{path.name}: line {number} is longer than {MAX_LINE_CHARS} characters; "
                                       "this is not a text height map")
            yield number, line


def read_table(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Parse a text table by the rules of the module docstring.

    Returns
    -------
    values, info
        ``(rows, columns)`` float64 array and ``{"header": [...], "delimiter": name}``.

    Examples
    --------
    A file ``x;y\\n1,5;2\\n3;4`` gives ``[[1.5, 2], [3, 4]]`` and ``header == ["x;y"]``.
    """
    budget = max_memory_bytes() // READ_BYTES_PER_POINT
    header: list[str] = []
    delim: Optional[str] = None
    values = array("d")
    width, n_rows, chars, size = None, 0, 0, path.stat().st_size
    try:
        for number, line in _lines(path):
            chars += len(line)
            text = line.strip()
            if not text or text.startswith(_COMMENT):
                continue
            if n_rows == 0:
                d = _delimiter(text)
                row = _numeric(text, d)
                if row is None:
                    header.append(text[:200])
                    continue
                delim = d
            else:
                row = _numeric(text, delim)
                if row is None:
                    raise UrushiInputError(f"{path.name}: line {number} is not numbers ({text[:40]!r}) after the "
                                           "data started; only lines before the first numeric line may be a header")
            if width is None:
                width = len(row)
            elif len(row) != width:
                raise UrushiInputError(f"{path.name}: line {number} has {len(row)} fields, earlier rows have "
                                       f"{width}; every row of the grid needs the same number of values")
            values.extend(row)
            n_rows += 1
            if len(values) > budget:  # extrapolate the whole table from the share of the file read so far
                total = len(values) * max(size / max(chars, 1), 1.0)
                check_memory(READ_BYTES_PER_POINT * total, f"{path.name}: reading its table of about {total:.3g} "
                                                           f"values (more than {budget} by line {number})")
    except OSError as exc:
        raise UrushiInputError(f"{path.name}: cannot be read ({exc.strerror or exc})") from None
    if not n_rows:
        raise UrushiInputError(f"{path.name}: no numeric line found (empty file, or all lines look like a header); "
                               "the file must hold rows of heights")
    names = {"\t": "tab", ";": "semicolon", ",": "comma", None: "whitespace"}
    table = np.frombuffer(values, dtype=np.float64).reshape(n_rows, width)
    return table, {"header": header, "delimiter": names[delim]}


def read_grid(path: Path, req: Request) -> HeightMap:
    """A text grid in ``req.height_unit`` with pitch ``req.pitch_m`` (see the module docstring)."""
    z, info = read_table(path)
    z *= unit_factor(req.height_unit, "height_unit")  # in place: the table is ours, and may be 12 M values
    source = {"file": str(path), "format": "grid", "height_unit": req.height_unit, **info}
    return make_heightmap(z, req.pitch_m, None, source, path.name)


def _axis(path: Path, c: np.ndarray, name: str) -> tuple[np.ndarray, float, float]:
    u = np.unique(c)
    if u.size < 3:
        raise UrushiInputError(f"{path.name}: only {u.size} distinct {name} values; a grid needs at least 3")
    steps = np.diff(u)
    step = float(np.median(steps[steps > 1e-9 * (u[-1] - u[0])]))
    index = np.round((c - u[0]) / step).astype(np.int64)
    # Least-squares step over all points, then require every point within 10 % of its node.
    step = float(np.sum((c - u[0]) * index) / max(np.sum(index * index), 1))
    if np.max(np.abs(c - u[0] - index * step)) > 0.1 * step:
        raise UrushiInputError(f"{path.name}: the {name} coordinates are not on a regular grid; "
                               "resample the points onto a grid first")
    return index, step, float(u[0])


def read_xyz(path: Path, req: Request) -> HeightMap:
    """An XYZ list: x, y in ``req.xy_unit``, z in ``req.height_unit``; the pitch from the coordinates."""
    xyz, info = read_table(path)
    if xyz.shape[1] != 3:
        raise UrushiInputError(f"{path.name}: XYZ list needs 3 columns (x y z), found {xyz.shape[1]}")
    if not np.all(np.isfinite(xyz[:, :2])):
        raise UrushiInputError(f"{path.name}: some x or y coordinates are missing; every point needs x and y")
    (ix, dx, x0), (iy, dy, y0) = _axis(path, xyz[:, 0], "x"), _axis(path, xyz[:, 1], "y")
    ny, nx = int(iy.max()) + 1, int(ix.max()) + 1
    if ny * nx > max_memory_bytes() // READ_BYTES_PER_POINT:
        raise UrushiInputError(f"{path.name}: the points span a {nx} x {ny} grid, beyond the memory limit; "
                               "check the coordinates, or raise URUSHI_MAX_MEMORY_GIB")
    flat = iy * nx + ix
    if np.unique(flat).size != flat.size:
        raise UrushiInputError(f"{path.name}: several points share one grid node; remove duplicate points")
    z = np.full(ny * nx, np.nan)
    z[flat] = xyz[:, 2]
    s = unit_factor(req.xy_unit, "xy_unit")
    source = {"file": str(path), "format": "xyz", "height_unit": req.height_unit, **info,
              "origin_m": [x0 * s, y0 * s], "n_points_listed": int(flat.size), "xy_unit": req.xy_unit}
    return make_heightmap(z.reshape(ny, nx) * unit_factor(req.height_unit, "height_unit"), (dx * s, dy * s), None,
                          source, path.name)
