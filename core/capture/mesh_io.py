"""Triangle meshes from 3D scanners: OBJ and PLY (ASCII and binary little-endian) in, and out.

The paper (§6.1) feeds the scanner's OBJ files to the renderer. Urushi reads them into a
:class:`Mesh` of float64 vertices in **metres** and int64 triangle indices; polygons are
fan-triangulated. Scanner files are usually in millimetres, so ``units="mm"`` is the
default (the CLI's ``--mesh-units``).

Readers raise :class:`~urushi.core.util.errors.UrushiInputError` with the file name and a remedy
for files that cannot be used: no faces, indices out of range, non-finite coordinates,
unknown PLY layouts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from . import mesh_orient
from ..util.atomic import atomic_path
from ..util.errors import UrushiInputError
from ..util.results import ResultMixin

#: Metres per unit of each accepted ``--mesh-units`` value.
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}


@dataclass(frozen=True)
class Mesh(ResultMixin):
    """A triangle mesh in metres.

    Attributes
    ----------
    vertices
        (N, 3) float64 vertex positions [m].
    faces
        (F, 3) int64 vertex indices of counter-clockwise triangles (outward normals).
    name
        Object name (the file stem for meshes read from disk).
    notes
        What the reader changed to make the winding follow the file's normals or be
        consistent (:mod:`urushi.core.capture.mesh_orient`); empty when nothing was.
    """

    vertices: np.ndarray = field(metadata={"json": False})
    faces: np.ndarray = field(metadata={"json": False})
    name: str = "mesh"
    notes: tuple[str, ...] = ()

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def triangles(self) -> np.ndarray:
        """(F, 3, 3) corner positions [m] of every triangle."""
        return self.vertices[self.faces]

    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals from the corner order (right-hand rule); degenerate faces give 0."""
        tri = self.triangles()
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(cross, axis=1, keepdims=True)
        return np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (min, max) [m]."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)


def make_mesh(vertices: np.ndarray, faces: np.ndarray, name: str = "mesh", source: str = "mesh",
              corner_normals: Optional[np.ndarray] = None, has_normals: Optional[np.ndarray] = None,
              orient: bool = False) -> Mesh:
    """Validate arrays and build a :class:`Mesh` (``source`` names the input in error messages).

    ``orient``: make the winding follow ``corner_normals`` ((F, 3, 3) file normals of each face's
    corners, for the faces where ``has_normals``) or consistent (:func:`mesh_orient.orient`); the
    readers do, so a file's winding errors cannot flip the shading normals.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 3:
        raise UrushiInputError(f"{source}: need at least 3 vertices with x y z, got shape {v.shape}; "
                               "check that the file is a triangle mesh")
    if f.size == 0:
        raise UrushiInputError(f"{source}: the mesh has no faces (a point cloud?); "
                               "export the scan as a triangulated surface")
    if f.ndim != 2 or f.shape[1] != 3:
        raise UrushiInputError(f"{source}: faces must be triangles (F x 3), got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise UrushiInputError(f"{source}: face indices must be integers")
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise UrushiInputError(f"{source}: face indices range {f.min()}..{f.max()} but there are "
                               f"{v.shape[0]} vertices; the file is truncated or corrupt")
    if not np.all(np.isfinite(v)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(v), axis=1)))
        raise UrushiInputError(f"{source}: {bad} vertices have NaN or infinite coordinates; "
                               "repair the scan (e.g. remove unreferenced/invalid vertices)")
    notes: list[str] = []
    if orient:
        f, notes = mesh_orient.orient(v, f, corner_normals, has_normals, source)
    return Mesh(vertices=v, faces=f, name=name, notes=tuple(notes))


def _scale(units: str, source: str) -> float:
    if units not in UNIT_SCALE:
        raise UrushiInputError(f"{source}: unknown mesh units {units!r}; use one of {', '.join(UNIT_SCALE)}")
    return UNIT_SCALE[units]


def _fan(polygon: list[int]) -> list[tuple[int, int, int]]:
    return [(polygon[0], polygon[i], polygon[i + 1]) for i in range(1, len(polygon) - 1)]


def read_obj(path: str | os.PathLike, units: str = "mm") -> Mesh:
    """Read a Wavefront OBJ (``v``, ``vn`` and ``f`` records; ``f a/b/c``, ``f a//c`` and negative
    indices allowed). Faces are wound to follow the ``vn`` normals, or consistently without them
    (:func:`urushi.core.capture.mesh_orient.orient`; what changed is in :attr:`Mesh.notes`).

    Parameters
    ----------
    path
        The OBJ file.
    units
        Length unit of the coordinates: ``m``, ``cm``, ``mm`` (default) or ``um``.
    """
    path = Path(path)
    scale = _scale(units, str(path))
    verts: list[list[float]] = []
    norms: list[list[float]] = []
    tris: list[tuple[int, int, int]] = []
    tri_normals: list[tuple[int, int, int]] = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "vn" and len(parts) >= 4:
                try:
                    norms.append([float(x) for x in parts[1:4]])
                except ValueError as exc:
                    raise UrushiInputError(f"{path}:{lineno}: bad normal {line.strip()!r}; "
                                           "expected `vn x y z`") from exc
            elif parts[0] == "v":
                try:
                    verts.append([float(x) for x in parts[1:4]])
                except ValueError as exc:
                    raise UrushiInputError(f"{path}:{lineno}: bad vertex {line.strip()!r}; "
                                           "expected `v x y z`") from exc
                if len(verts[-1]) != 3:
                    raise UrushiInputError(f"{path}:{lineno}: vertex needs 3 coordinates")
            elif parts[0] == "f":
                try:
                    idx = [int(p.split("/")[0]) for p in parts[1:]]
                except ValueError as exc:
                    raise UrushiInputError(f"{path}:{lineno}: bad face {line.strip()!r}") from exc
                if len(idx) < 3:
                    raise UrushiInputError(f"{path}:{lineno}: a face needs at least 3 vertices")
                n = len(verts)
                # OBJ indices are 1-based; negative ones count back from the latest vertex.
                idx = [i - 1 if i > 0 else n + i for i in idx]
                tris.extend(_fan(idx))
                tri_normals.extend(_fan(_obj_normal_indices(parts[1:], len(norms))))
    if not verts:
        raise UrushiInputError(f"{path}: no vertices (`v` lines) found; is this an OBJ file?")
    corner, has = _corner_normals(np.asarray(norms, dtype=np.float64).reshape(-1, 3),
                                  np.asarray(tri_normals, dtype=np.int64).reshape(-1, 3))
    return make_mesh(np.asarray(verts) * scale, np.asarray(tris, dtype=np.int64).reshape(-1, 3),
                     name=path.stem, source=str(path), corner_normals=corner, has_normals=has, orient=True)


def _obj_normal_indices(corners: list[str], n_normals: int) -> list[int]:
    """0-based ``vn`` index of each face corner (``v/vt/vn`` or ``v//vn``), −1 where a corner has none."""
    out = []
    for corner in corners:
        fields = corner.split("/")
        try:
            i = int(fields[2]) if len(fields) >= 3 and fields[2] else 0
        except ValueError:
            i = 0
        out.append(i - 1 if i > 0 else (n_normals + i if i < 0 else -1))
    return out


def _corner_normals(normals: np.ndarray, index: np.ndarray) -> tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """(F, 3, 3) normals of each face's corners and (F,) whether all three exist; (None, None) if none do."""
    if normals.size == 0 or index.size == 0:
        return None, None
    has = np.all((index >= 0) & (index < normals.shape[0]), axis=1)
    return normals[np.clip(index, 0, normals.shape[0] - 1)], has


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _ply_header(fh, path: Path) -> tuple[str, list[tuple[str, int, list[tuple]]]]:
    if fh.readline().strip() != b"ply":
        raise UrushiInputError(f"{path}: not a PLY file (first line is not `ply`)")
    fmt = ""
    elements: list[tuple[str, int, list[tuple]]] = []
    while True:
        raw = fh.readline()
        if not raw:
            raise UrushiInputError(f"{path}: PLY header has no `end_header`; the file is truncated")
        parts = raw.decode("ascii", errors="replace").split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "end_header":
            break
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property":
            if not elements:
                raise UrushiInputError(f"{path}: PLY property before any element")
            try:
                if parts[1] == "list":
                    elements[-1][2].append((parts[4], _PLY_TYPES[parts[2]], _PLY_TYPES[parts[3]]))
                else:
                    elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]]))
            except KeyError as exc:
                raise UrushiInputError(f"{path}: unknown PLY property type in {raw.strip()!r}") from exc
    if fmt not in ("ascii", "binary_little_endian"):
        raise UrushiInputError(f"{path}: PLY format {fmt or '(none)'} is not supported; "
                               "save it as ascii or binary_little_endian")
    return fmt, elements


def read_ply(path: str | os.PathLike, units: str = "mm") -> Mesh:
    """Read a PLY mesh (``ascii`` or ``binary_little_endian``): vertex x y z (and nx ny nz, which the
    winding then follows; else it is made consistent, as for OBJ) and face index lists."""
    path = Path(path)
    scale = _scale(units, str(path))
    with open(path, "rb") as fh:
        fmt, elements = _ply_header(fh, path)
        body = fh.read()
    data: dict[str, object] = {}
    if fmt == "ascii":
        tokens = body.split()
        pos = 0
        for name, count, props in elements:
            rows = []
            for _ in range(count):
                row = []
                for prop in props:
                    if len(prop) == 3:
                        n = int(tokens[pos]); pos += 1
                        row.append([int(t) for t in tokens[pos:pos + n]]); pos += n
                    else:
                        row.append(float(tokens[pos])); pos += 1
                rows.append(row)
            data[name] = (props, rows)
            if pos > len(tokens):
                raise UrushiInputError(f"{path}: PLY body is shorter than its header says; the file is truncated")
    else:
        buf = memoryview(body)
        pos = 0
        for name, count, props in elements:
            if all(len(p) == 2 for p in props):
                dt = np.dtype([(p[0], "<" + p[1]) for p in props])
                need = dt.itemsize * count
                if pos + need > len(buf):
                    raise UrushiInputError(f"{path}: PLY body is shorter than its header says; the file is truncated")
                data[name] = (props, np.frombuffer(buf[pos:pos + need], dtype=dt))
                pos += need
                continue
            rows = []
            for _ in range(count):
                row = []
                for prop in props:
                    if len(prop) == 3:
                        cdt, idt = np.dtype("<" + prop[1]), np.dtype("<" + prop[2])
                        n = int(np.frombuffer(buf[pos:pos + cdt.itemsize], dtype=cdt)[0]); pos += cdt.itemsize
                        row.append(np.frombuffer(buf[pos:pos + n * idt.itemsize], dtype=idt).tolist())
                        pos += n * idt.itemsize
                    else:
                        sdt = np.dtype("<" + prop[1])
                        row.append(float(np.frombuffer(buf[pos:pos + sdt.itemsize], dtype=sdt)[0]))
                        pos += sdt.itemsize
                rows.append(row)
            data[name] = (props, rows)
    if "vertex" not in data:
        raise UrushiInputError(f"{path}: PLY has no vertex element")
    vprops, vdata = data["vertex"]
    names = [p[0] for p in vprops]
    if not {"x", "y", "z"} <= set(names):
        raise UrushiInputError(f"{path}: PLY vertices lack x, y, z properties")
    verts = _ply_columns(vdata, names, ("x", "y", "z"))
    vn = _ply_columns(vdata, names, ("nx", "ny", "nz")) if {"nx", "ny", "nz"} <= set(names) else None
    tris: list[tuple[int, int, int]] = []
    if "face" in data:
        fprops, fdata = data["face"]
        lists = [i for i, p in enumerate(fprops) if len(p) == 3 and p[0] in ("vertex_indices", "vertex_index")]
        if not lists:
            raise UrushiInputError(f"{path}: PLY faces have no vertex_indices list")
        for row in fdata:
            poly = list(row[lists[0]])
            if len(poly) < 3:
                raise UrushiInputError(f"{path}: a PLY face has fewer than 3 vertices")
            tris.extend(_fan([int(i) for i in poly]))
    faces = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    corner, has = (None, None) if vn is None or faces.size == 0 or faces.max() >= vn.shape[0] else \
        (vn[faces], np.ones(faces.shape[0], bool))
    return make_mesh(verts * scale, faces, name=path.stem, source=str(path), corner_normals=corner,
                     has_normals=has, orient=True)


def _ply_columns(vdata, names: list[str], columns: tuple[str, ...]) -> np.ndarray:
    """(N, len(columns)) float64 of the named vertex properties (binary record array or ASCII rows)."""
    if isinstance(vdata, np.ndarray):
        return np.stack([vdata[c].astype(np.float64) for c in columns], axis=1)
    idx = [names.index(c) for c in columns]
    return np.asarray([[row[i] for i in idx] for row in vdata], dtype=np.float64).reshape(-1, len(columns))


def read_mesh(path: str | os.PathLike, units: str = "mm") -> Mesh:
    """Read an OBJ or PLY file (chosen by extension) into a :class:`Mesh` in metres."""
    path = Path(path)
    if not path.is_file():
        raise UrushiInputError(f"{path}: mesh file not found; check the path")
    suffix = path.suffix.lower()
    if suffix == ".obj":
        return read_obj(path, units)
    if suffix == ".ply":
        return read_ply(path, units)
    raise UrushiInputError(f"{path}: unknown mesh format {suffix or '(no extension)'}; use .obj or .ply")


def write_obj(mesh: Mesh, path: str | os.PathLike, units: str = "mm") -> Path:
    """Write ``mesh`` as an OBJ in ``units`` (atomically)."""
    scale = 1.0 / _scale(units, str(path))
    lines = [f"# urushi mesh {mesh.name}, units {units}", f"o {mesh.name}"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices * scale]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def write_ply(mesh: Mesh, path: str | os.PathLike, units: str = "mm", binary: bool = True) -> Path:
    """Write ``mesh`` as a PLY (binary little-endian by default, else ASCII) in ``units``."""
    scale = 1.0 / _scale(units, str(path))
    fmt = "binary_little_endian" if binary else "ascii"
    header = (f"ply\nformat {fmt} 1.0\ncomment urushi mesh {mesh.name}, units {units}\n"
              f"element vertex {mesh.n_vertices}\nproperty double x\nproperty double y\nproperty double z\n"
              f"element face {mesh.n_faces}\nproperty list uchar int vertex_indices\nend_header\n")
    verts = mesh.vertices * scale
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(header.encode("ascii"))
            if binary:
                fh.write(verts.astype("<f8").tobytes())
                face_dt = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
                rec = np.empty(mesh.n_faces, dtype=face_dt)
                rec["n"] = 3
                rec["i"] = mesh.faces
                fh.write(rec.tobytes())
            else:
                fh.write("".join(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in verts).encode("ascii"))
                fh.write("".join(f"3 {a} {b} {c}\n" for a, b, c in mesh.faces).encode("ascii"))
    return Path(path)


def ray_hits(mesh: Mesh, origins: np.ndarray, directions: np.ndarray, *, skip_faces: np.ndarray | None = None,
             t_min: float = 0.0, chunk: int = 2_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Nearest intersection of rays with the mesh (Möller–Trumbore, vectorized, float64).

    Parameters
    ----------
    origins, directions
        (R, 3) ray origins [m] and directions (need not be unit).
    skip_faces
        (R,) index of a face each ray ignores (the face it starts on), or None.
    t_min
        Hits closer than ``t_min`` (in units of the direction's length) are ignored.
    chunk
        Ray-triangle pairs tested at once (memory bound).

    Returns
    -------
    hit, t
        (R,) bool and (R,) ray parameter of the nearest hit (inf where none).
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    tri = mesh.triangles()
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    best = np.full(o.shape[0], np.inf)
    step = max(1, chunk // max(1, mesh.n_faces))
    for s in range(0, o.shape[0], step):
        oo, dd = o[s:s + step, None, :], d[s:s + step, None, :]
        p = np.cross(dd, e2[None])
        det = np.sum(e1[None] * p, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = oo - v0[None]
            u = np.sum(tv * p, axis=-1) * inv
            q = np.cross(tv, e1[None])
            v = np.sum(dd * q, axis=-1) * inv
            t = np.sum(e2[None] * q, axis=-1) * inv
        ok = (np.abs(det) > 1e-300) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > t_min)
        if skip_faces is not None:
            ok[np.arange(ok.shape[0]), np.asarray(skip_faces)[s:s + step]] = False
        best[s:s + step] = np.where(ok, t, np.inf).min(axis=1)
    return np.isfinite(best), best
