"""PLY meshes (``ascii`` and ``binary_little_endian``), read defensively and without Python loops per face.

Scanner software writes PLY with a header that declares every element's count and properties.
The header is checked line by line (counts must be integers, types known), and each element's
count against the bytes the body has left *before* anything is allocated, so a header that lies
(``element vertex 10000000`` on a 2 kB file) is refused with the line it is on, as are bodies
that end early, non-numeric tokens (with their line) and face indices that are not integers.
The common layout, one list of the same length for every face (triangles), is read with one
``numpy.frombuffer`` (binary) or one ``numpy.fromstring`` (ASCII); mixed polygons fall back to a
record walk with the same checks.
"""

from __future__ import annotations

import os
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .mesh import Mesh, check_mesh_memory, fan, make_mesh, unit_scale
from ..util.errors import UrushiInputError

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_STRUCT = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I", "f4": "f", "f8": "d"}
#: Header lines beyond this are not a mesh header (a binary file that starts with "ply").
_MAX_HEADER_LINES = 10_000
_INDEX_LISTS = ("vertex_indices", "vertex_index")


@dataclass
class _Element:
    name: str
    count: int
    line: int                      #: header line of the `element` record
    props: list[tuple]             #: (name, type) or (name, count type, item type)

    def min_bytes(self, binary: bool) -> int:
        """Fewest body bytes one record can take (binary: sizes; ASCII: one digit and a space per value)."""
        if not binary:
            return 2 * len(self.props)
        return sum(np.dtype(p[1]).itemsize for p in self.props)


def _header(fh, path: Path) -> tuple[str, list[_Element], int]:
    """Format, elements and the number of header lines, with each record checked."""
    if fh.readline(16).strip() != b"ply":
        raise UrushiInputError(f"{path}: not a PLY file (first line is not `ply`)")
    fmt, elements = "", []
    for lineno in range(2, _MAX_HEADER_LINES):
        raw = fh.readline(4096)
        if not raw:
            raise UrushiInputError(f"{path}: PLY header has no `end_header`; the file is truncated")
        parts = raw.decode("ascii", errors="replace").split()
        where = f"{path}:{lineno}"
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "end_header":
            break
        if parts[0] == "format" and len(parts) >= 2:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3:
            if not parts[2].isdigit():
                raise UrushiInputError(f"{where}: element count {parts[2][:40]!r} is not a whole number")
            elements.append(_Element(parts[1], int(parts[2]), lineno, []))
        elif parts[0] == "property" and elements and len(parts) in (3, 5):
            kind = parts[1:-1] if parts[1] != "list" else parts[2:4]
            if any(k not in _PLY_TYPES for k in kind) or (parts[1] == "list" and len(parts) != 5):
                raise UrushiInputError(f"{where}: unknown PLY property type in {raw.strip()[:80]!r}")
            elements[-1].props.append((parts[-1], *(_PLY_TYPES[k] for k in kind)))
        else:
            raise UrushiInputError(f"{where}: not a PLY header record: {raw.strip()[:80]!r}")
    else:
        raise UrushiInputError(f"{path}: PLY header longer than {_MAX_HEADER_LINES} lines; not a mesh file")
    if fmt not in ("ascii", "binary_little_endian"):
        raise UrushiInputError(f"{path}: PLY format {fmt or '(none)'} is not supported; "
                               "save it as ascii or binary_little_endian")
    return fmt, elements, lineno


def _check_sizes(elements: list[_Element], body_bytes: int, binary: bool, path: Path) -> None:
    """Every count against the body's length, then vertices and faces against the memory limit."""
    left = body_bytes
    for el in elements:
        need = el.count * el.min_bytes(binary)
        if need > left:
            raise UrushiInputError(f"{path}:{el.line}: the header declares {el.count} {el.name} elements, which need "
                                   f"at least {need} bytes, but only {left} bytes of the file are left; the file is "
                                   "truncated or its header is wrong")
        left -= need
    counts = {el.name: el.count for el in elements}
    # The body is read whole; an ASCII one also becomes a float64 per value, a space mask and token offsets.
    check_mesh_memory(counts.get("vertex", 0), counts.get("face", 0), str(path),
                      extra_bytes=body_bytes * (1 if binary else 14))


# --------------------------------------------------------------------------- binary bodies

def _binary_fixed(buf: bytes, pos: int, el: _Element) -> tuple[dict, int]:
    dt = np.dtype([(f"p{i}", "<" + p[1]) for i, p in enumerate(el.props)])
    arr = np.frombuffer(buf, dtype=dt, count=el.count, offset=pos)
    return {p[0]: arr[f"p{i}"] for i, p in enumerate(el.props)}, pos + dt.itemsize * el.count


def _binary_uniform(buf: bytes, pos: int, el: _Element) -> tuple[dict, int] | None:
    """One list property whose every record has the same length (e.g. all triangles), or None."""
    lists = [i for i, p in enumerate(el.props) if len(p) == 3]
    if len(lists) != 1 or el.count == 0:
        return None
    li = lists[0]
    head = sum(np.dtype(p[1]).itemsize for p in el.props[:li])
    cdt, idt = el.props[li][1], el.props[li][2]
    if pos + head + np.dtype(cdt).itemsize > len(buf):
        return None
    n0 = int(np.frombuffer(buf, dtype="<" + cdt, count=1, offset=pos + head)[0])
    if n0 <= 0:
        return None
    fields = [(f"p{i}", "<" + p[1]) if len(p) == 2 else ("n", "<" + cdt) for i, p in enumerate(el.props)]
    fields.insert(li + 1, ("items", "<" + idt, (n0,)))
    dt = np.dtype(fields)
    if pos + dt.itemsize * el.count > len(buf):
        return None
    arr = np.frombuffer(buf, dtype=dt, count=el.count, offset=pos)
    if not np.all(arr["n"] == n0):
        return None
    out = {p[0]: arr[f"p{i}"] for i, p in enumerate(el.props) if len(p) == 2}
    out[el.props[li][0]] = (np.full(el.count, n0, dtype=np.int64), arr["items"].reshape(-1))
    return out, pos + dt.itemsize * el.count


def _binary_walk(buf: bytes, pos: int, el: _Element, path: Path) -> tuple[dict, int]:
    """Record by record (mixed polygon sizes): every read is bounds-checked."""
    scalars: dict[str, list] = {p[0]: [] for p in el.props if len(p) == 2}
    lists: dict[str, tuple[list, list]] = {p[0]: ([], []) for p in el.props if len(p) == 3}
    try:
        for _ in range(el.count):
            for p in el.props:
                if len(p) == 2:
                    scalars[p[0]].append(struct.unpack_from("<" + _STRUCT[p[1]], buf, pos)[0])
                    pos += np.dtype(p[1]).itemsize
                    continue
                n = struct.unpack_from("<" + _STRUCT[p[1]], buf, pos)[0]
                pos += np.dtype(p[1]).itemsize
                if n < 0:
                    raise UrushiInputError(f"{path}: a {el.name} list has a negative length {n}; the file is corrupt")
                lists[p[0]][0].append(n)
                lists[p[0]][1].extend(struct.unpack_from(f"<{n}{_STRUCT[p[2]]}", buf, pos))
                pos += n * np.dtype(p[2]).itemsize
    except struct.error as exc:
        raise UrushiInputError(f"{path}: the body ends inside the {el.name} elements; the file is truncated "
                               "or its header is wrong") from exc
    out: dict = {k: np.asarray(v, dtype=np.float64) for k, v in scalars.items()}
    out.update({k: (np.asarray(c, dtype=np.int64), np.asarray(f)) for k, (c, f) in lists.items()})
    return out, pos


def _binary_body(buf: bytes, elements: list[_Element], path: Path) -> dict[str, dict]:
    data, pos = {}, 0
    for el in elements:
        if not el.props:
            data[el.name] = {}
        elif all(len(p) == 2 for p in el.props):
            data[el.name], pos = _binary_fixed(buf, pos, el)  # sizes were checked against the body
        else:
            data[el.name], pos = _binary_uniform(buf, pos, el) or _binary_walk(buf, pos, el, path)
    return data


# --------------------------------------------------------------------------- ASCII bodies

def _ascii_values(body: bytes, path: Path, first_line: int) -> np.ndarray:
    """Every whitespace-separated number of the body as float64; a token that is none → its line."""
    b = np.frombuffer(body, dtype=np.uint8)
    space = (b == 32) | ((b >= 9) & (b <= 13))
    starts = np.flatnonzero(~space & np.concatenate([[True], space[:-1]]))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # NumPy < 2.3 warns and stops at a bad token; newer ones raise
            values = np.fromstring(body, dtype=np.float64, sep=" ")
    except ValueError:
        values = np.zeros(0)
    if values.size == starts.size:
        return values
    for k in range(values.size, starts.size):
        token = body[starts[k]:].split(None, 1)[0]
        try:
            float(token)
        except ValueError:
            line = first_line + int(np.count_nonzero(b[:starts[k]] == 10))
            raise UrushiInputError(f"{path}:{line}: {token[:40].decode('ascii', 'replace')!r} is not a number; "
                                   "the file is corrupt") from None
    raise UrushiInputError(f"{path}: the ASCII body holds values that cannot be read as numbers; the file is corrupt")


def _ascii_body(values: np.ndarray, elements: list[_Element], path: Path) -> dict[str, dict]:
    data, pos = {}, 0
    short = f"{path}: the body has fewer values than its header declares; the file is truncated or its header is wrong"
    for el in elements:
        lists = [i for i, p in enumerate(el.props) if len(p) == 3]
        n0 = values[pos + lists[0]] if lists and pos + lists[0] < values.size else 0.0
        width = len(el.props) + (int(n0) if 0 <= n0 < values.size and n0 == int(n0) else values.size)
        if len(lists) <= 1 and pos + el.count * width <= values.size:
            rec = values[pos:pos + el.count * width].reshape(el.count, width)
            if not lists or np.all(rec[:, lists[0]] == width - len(el.props)):
                data[el.name] = _ascii_columns(rec, el, lists)
                pos += el.count * width
                continue
        if not lists:
            raise UrushiInputError(short)
        cols: dict = {}
        for _ in range(el.count):  # mixed lengths: record by record
            for p in el.props:
                if pos >= values.size:
                    raise UrushiInputError(short)
                if len(p) == 2:
                    cols.setdefault(p[0], []).append(values[pos])
                    pos += 1
                    continue
                n = values[pos]
                if not (n >= 0 and n == int(n)) or pos + 1 + int(n) > values.size:
                    raise UrushiInputError(f"{path}: a {el.name} list length {n:g} is not a count of the values "
                                           "that follow; the file is corrupt")
                c, f = cols.setdefault(p[0], ([], []))
                c.append(int(n))
                f.extend(values[pos + 1:pos + 1 + int(n)])
                pos += 1 + int(n)
        data[el.name] = {k: (np.asarray(v[0], np.int64), np.asarray(v[1])) if isinstance(v, tuple) else np.asarray(v)
                         for k, v in cols.items()}
    return data


def _ascii_columns(rec: np.ndarray, el: _Element, lists: list[int]) -> dict:
    out, col = {}, 0
    for p in el.props:
        if len(p) == 2:
            out[p[0]] = rec[:, col]
            col += 1
        else:
            n = int(rec[0, col]) if rec.shape[0] else 0
            out[p[0]] = (np.full(rec.shape[0], n, dtype=np.int64), rec[:, col + 1:col + 1 + n].reshape(-1))
            col += 1 + n
    return out


# --------------------------------------------------------------------------- the mesh

def _faces(data: dict, path: Path) -> np.ndarray:
    if "face" not in data:
        return np.zeros((0, 3), dtype=np.int64)
    lists = [k for k in _INDEX_LISTS if k in data["face"] and isinstance(data["face"][k], tuple)]
    if not lists:
        raise UrushiInputError(f"{path}: PLY faces have no vertex_indices list")
    counts, flat = data["face"][lists[0]]
    if counts.size and counts.min() < 3:
        raise UrushiInputError(f"{path}: a PLY face has fewer than 3 vertices")
    flat = np.asarray(flat)
    if flat.dtype.kind == "f":
        if not np.all(np.isfinite(flat) & (flat == np.round(flat))) or (flat.size and np.abs(flat).max() >= 2.0 ** 62):
            raise UrushiInputError(f"{path}: PLY face indices must be whole numbers within range; the file is corrupt")
    tris, _ = fan(counts, flat.astype(np.int64))
    return tris


def read_ply(path: str | os.PathLike, units: str = "mm") -> Mesh:
    """Read a PLY mesh (``ascii`` or ``binary_little_endian``) into a :class:`Mesh` in metres.

    Vertex ``x y z`` (and ``nx ny nz``, which the winding then follows; without them it is made
    consistent, :mod:`~urushi.core.capture.mesh_orient`) and face index lists, fan-triangulated.
    Other elements (edges, materials) are skipped.

    Parameters
    ----------
    path
        The PLY file.
    units
        Length unit of the coordinates: ``m``, ``cm``, ``mm`` (default) or ``um``.

    Raises
    ------
    UrushiInputError
        Naming the file (and the header line or body line where one applies): unsupported
        format, a header that declares more than the body holds or the memory limit allows,
        non-numeric values, a truncated body, no vertex coordinates, faces out of range.
    """
    path = Path(path)
    scale = unit_scale(units, str(path))
    with open(path, "rb") as fh:
        fmt, elements, header_lines = _header(fh, path)
        start = fh.tell()
        size = os.fstat(fh.fileno()).st_size
        _check_sizes(elements, size - start, fmt != "ascii", path)
        body = fh.read()
    if fmt == "ascii":
        data = _ascii_body(_ascii_values(body, path, header_lines + 1), elements, path)
    else:
        data = _binary_body(body, elements, path)
    vertex = data.get("vertex", {})
    if not {"x", "y", "z"} <= set(vertex):
        raise UrushiInputError(f"{path}: PLY has no vertex element with x, y, z properties")
    verts = np.stack([np.asarray(vertex[c], dtype=np.float64) for c in "xyz"], axis=1)
    faces = _faces(data, path)
    corner = has = None
    if {"nx", "ny", "nz"} <= set(vertex) and faces.size and 0 <= faces.min() and faces.max() < verts.shape[0]:
        vn = np.stack([np.asarray(vertex[c], dtype=np.float64) for c in ("nx", "ny", "nz")], axis=1)
        corner, has = vn[faces], np.ones(faces.shape[0], bool)
    return make_mesh(verts * scale, faces, name=path.stem, source=str(path), corner_normals=corner,
                     has_normals=has, orient=True)
