"""Wavefront OBJ meshes (``v``, ``vn`` and ``f`` records), read defensively.

The file is first scanned for its ``v`` and ``f`` records (bytes only, in blocks) so that a mesh too
large for the memory limit is refused before it is read; records are then parsed into typed
arrays (``array.array``: 8 bytes a value, no Python object per number), and every bad record —
a non-numeric token, a vertex with fewer than 3 coordinates, index 0, an index past int64 or
before the first vertex — is refused with its line. Polygons are fan-triangulated.
"""

from __future__ import annotations

import os
from array import array
from pathlib import Path
from typing import Optional

import numpy as np

from .mesh import Mesh, check_mesh_memory, fan, make_mesh, unit_scale
from ..util.errors import UrushiInputError

#: Peak bytes per face record of the parsing itself (typed arrays of corners, normal indices, counts).
_PARSE_BYTES_PER_FACE = 80


#: Longest line accepted [bytes]: a longer one is binary data, not an OBJ record.
MAX_LINE_BYTES = 1 << 20


def count_records(path: Path, block: int = 1 << 23) -> tuple[int, int]:
    """(vertex records, face records) of an OBJ, counted in blocks of bytes (nothing is parsed).

    Raises
    ------
    UrushiInputError
        A line longer than :data:`MAX_LINE_BYTES` (not a text file).
    """
    n_v = n_f = 0
    rest = b"\n"  # each block is counted up to its last newline; the remainder starts the next one
    with open(path, "rb") as fh:
        while chunk := fh.read(block):
            text = rest + chunk
            cut = text.rfind(b"\n")
            whole, rest = text[:cut], text[cut:]
            if len(rest) > MAX_LINE_BYTES:
                raise UrushiInputError(f"{path}: a line longer than {MAX_LINE_BYTES} bytes; this is not an OBJ text file")
            n_v += whole.count(b"\nv ") + whole.count(b"\nv\t")
            n_f += whole.count(b"\nf ") + whole.count(b"\nf\t")
    n_v += rest.count(b"\nv ") + rest.count(b"\nv\t")
    n_f += rest.count(b"\nf ") + rest.count(b"\nf\t")
    return n_v, n_f


def _corner(token: bytes, field: int) -> int:
    """Index in field ``field`` (0 = vertex, 2 = normal) of a corner ``v``, ``v/t``, ``v//n`` or ``v/t/n``; 0 if absent."""
    parts = token.split(b"/")
    return int(parts[field]) if len(parts) > field and parts[field] else 0


def _parse(fh, path: Path) -> tuple[array, array, array, array, array]:
    """Vertices, normals (flat float64), per-corner vertex and normal indices (0-based, −1: none), corners per face."""
    verts, norms = array("d"), array("d")
    corners, corner_normals, counts = array("q"), array("q"), array("q")
    n_v = n_n = 0
    for lineno, line in enumerate(fh, 1):
        parts = line.split()
        if not parts or parts[0] not in (b"v", b"vn", b"f"):
            continue
        where = f"{path}:{lineno}"
        try:
            if parts[0] == b"f":
                if len(parts) < 4:
                    raise UrushiInputError(f"{where}: a face needs at least 3 vertices")
                for token in parts[1:]:
                    i, j = _corner(token, 0), _corner(token, 2)
                    if i == 0 or i < -n_v:
                        raise UrushiInputError(f"{where}: vertex index {i} in {token[:40].decode('ascii', 'replace')!r}"
                                               f" is not one of the {n_v} vertices so far (OBJ counts from 1)")
                    # OBJ indices are 1-based; negative ones count back from the latest record.
                    corners.append(i - 1 if i > 0 else n_v + i)
                    corner_normals.append(j - 1 if j > 0 else (n_n + j if j < 0 else -1))
                counts.append(len(parts) - 1)
            elif len(parts) < 4:
                raise UrushiInputError(f"{where}: `{parts[0].decode()}` needs 3 coordinates x y z")
            elif parts[0] == b"v":
                verts.extend(float(x) for x in parts[1:4])
                n_v += 1
            else:
                norms.extend(float(x) for x in parts[1:4])
                n_n += 1
        except (ValueError, OverflowError) as exc:
            raise UrushiInputError(f"{where}: cannot read {line.strip()[:80].decode('utf-8', 'replace')!r} "
                                   f"({exc}); the file is corrupt") from None
    return verts, norms, corners, corner_normals, counts


def read_obj(path: str | os.PathLike, units: str = "mm") -> Mesh:
    """Read a Wavefront OBJ into a :class:`Mesh` in metres.

    ``f a/b/c``, ``f a//c`` and negative indices are allowed; polygons are fan-triangulated. Faces
    are wound to follow the ``vn`` normals, or consistently without them
    (:func:`urushi.core.capture.mesh_orient.orient`; what changed is in :attr:`Mesh.notes`).

    Parameters
    ----------
    path
        The OBJ file.
    units
        Length unit of the coordinates: ``m``, ``cm``, ``mm`` (default) or ``um``.

    Raises
    ------
    UrushiInputError
        Naming the file and line of a bad record, or the mesh's size when it exceeds the memory limit.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.obj"
    >>> _ = p.write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    >>> read_obj(p, units="m").n_faces
    1
    """
    path = Path(path)
    scale = unit_scale(units, str(path))
    n_v, n_f = count_records(path)
    check_mesh_memory(n_v, n_f, str(path), extra_bytes=_PARSE_BYTES_PER_FACE * n_f)
    with open(path, "rb") as fh:
        verts, norms, corners, corner_normals, counts = _parse(fh, path)
    if not verts:
        raise UrushiInputError(f"{path}: no vertices (`v` lines) found; is this an OBJ file?")
    count = np.frombuffer(counts, dtype=np.int64) if counts else np.zeros(0, np.int64)
    tris, _ = fan(count, np.frombuffer(corners, dtype=np.int64) if corners else np.zeros(0, np.int64))
    corner, has = _corner_normals(np.frombuffer(norms, dtype=np.float64).reshape(-1, 3) if norms else np.zeros((0, 3)),
                                  fan(count, np.frombuffer(corner_normals, dtype=np.int64))[0] if corners else None)
    return make_mesh(np.frombuffer(verts, dtype=np.float64).reshape(-1, 3) * scale, tris, name=path.stem,
                     source=str(path), corner_normals=corner, has_normals=has, orient=True)


def _corner_normals(normals: np.ndarray, index: Optional[np.ndarray]) -> tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """(F, 3, 3) normals of each face's corners and (F,) whether all three exist; (None, None) if none do."""
    if normals.size == 0 or index is None or index.size == 0:
        return None, None
    has = np.all((index >= 0) & (index < normals.shape[0]), axis=1)
    return normals[np.clip(index, 0, normals.shape[0] - 1)], has
