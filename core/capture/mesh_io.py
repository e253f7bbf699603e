"""Triangle meshes from 3D scanners: OBJ and PLY (ASCII and binary little-endian) in, and out.

The paper (§6.1) feeds the scanner's OBJ files to the renderer. Urushi reads them into a
:class:`~urushi.core.capture.mesh.Mesh` of float64 vertices in **metres** and int64 triangle
indices; polygons are fan-triangulated. Scanner files are usually in millimetres, so
``units="mm"`` is the default (the CLI's ``--mesh-units``). The readers
(:mod:`~urushi.core.capture.mesh_obj`, :mod:`~urushi.core.capture.mesh_ply`) raise
:class:`~urushi.core.util.errors.UrushiInputError` naming the file (and line) for files that cannot be
used, and refuse a mesh too large for the memory limit before reading it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .mesh import UNIT_SCALE, Mesh, make_mesh, unit_scale
from .mesh_obj import read_obj
from .mesh_ply import read_ply
from ..util.atomic import atomic_path
from ..util.errors import UrushiInputError

__all__ = ["UNIT_SCALE", "Mesh", "make_mesh", "read_mesh", "read_obj", "read_ply", "write_obj", "write_ply"]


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
    scale = 1.0 / unit_scale(units, str(path))
    lines = [f"# urushi mesh {mesh.name}, units {units}", f"o {mesh.name}"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices * scale]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def write_ply(mesh: Mesh, path: str | os.PathLike, units: str = "mm", binary: bool = True) -> Path:
    """Write ``mesh`` as a PLY (binary little-endian by default, else ASCII) in ``units``."""
    scale = 1.0 / unit_scale(units, str(path))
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
