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


def _allowed(chars: bytes) -> np.ndarray:
    table = np.zeros(256, dtype=bool)
    table[np.frombuffer(chars, dtype=np.uint8)] = True
    return table


#: Bytes of a plain ``v``/``vn`` record (its keyword, decimal numbers) and of a plain ``f`` record.
_NUMBER_BYTES = _allowed(b"0123456789+-.eE \t\r\n")
_FACE_BYTES = _allowed(b"0123456789-/ \t\r\n")


def _block(block: bytes) -> tuple[int, int, bool]:
    """(``v`` records, triangles of the ``f`` records, plain) of whole lines that follow a newline: plain when every ``v``,
    ``vn`` and ``f`` line holds only the bytes of decimal numbers and indices (what any OBJ reader reads
    the same way). Vectorized: the newlines, and the lines of the few bytes outside each set."""
    b = np.frombuffer(block + b"\n\n", dtype=np.uint8)
    nl = np.flatnonzero(b == 10)[:-2]  # the two guards only keep nl + 2 inside the array
    head, after = b[nl + 1], b[nl + 2]
    spaced = (after == 32) | (after == 9) | (after == 10) | (after == 13)  # a bare `f` is a (bad) record too
    vertex = (head == ord("v")) & spaced
    number_line = vertex | ((head == ord("v")) & (after == ord("n")))
    face_line = (head == ord("f")) & spaced
    # Tokens per line (a `v` with 2 coordinates is read with a 0 by other readers): token starts, summed.
    space = (b == 32) | ((b >= 9) & (b <= 13))
    starts = np.cumsum(~space & np.concatenate([[True], space[:-1]]), dtype=np.int32)
    tokens = np.diff(np.append(starts[nl], starts[-1]))
    plain = bool(np.all(tokens[number_line | face_line] >= 4))
    for table, lines in ((_NUMBER_BYTES, number_line), (_FACE_BYTES, face_line)):
        odd = np.flatnonzero(~table[b[:len(block)]])
        line = np.searchsorted(nl, odd, side="right") - 1
        offset = odd - nl[line]  # the keyword (v, vn, f) is the one place a letter belongs
        keyword = (offset == 1) | ((offset == 2) & (head[line] == ord("v")) & (after[line] == ord("n")))
        plain = plain and not np.any(lines[line] & ~keyword)
    triangles = int(np.sum(np.maximum(tokens[face_line] - 3, 0)))  # a face of k corners: k - 2 triangles
    return int(np.count_nonzero(vertex)), triangles, plain and _well_formed(
        b, nl, number_line, face_line, starts)


def _well_formed(b: np.ndarray, nl: np.ndarray, number_line: np.ndarray, face_line: np.ndarray,
                 token: np.ndarray) -> bool:
    """Numbers of number characters that still read two ways (``9758-22806``, ``1.2.3``, ``1e``, ``1e305``,
    index ``0``): signs only at a token's start or after an exponent, one point and one exponent per token,
    an exponent between a digit and a digit or sign, no point after it, positive exponents of one digit; in
    faces a ``-`` only at an index's start and no index 0. ``token``: the running count of token starts per byte (bytes of a token share it)."""
    n = b.size - 2
    kind = np.zeros(nl.size + 1, dtype=np.int8)
    kind[:-1] = np.where(number_line, 1, np.where(face_line, 2, 0))
    line_of = np.cumsum(b[:n] == 10, dtype=np.int32) - 1  # b[0] is a newline: line 0 starts there
    where = kind[line_of]
    prev = np.concatenate([[10], b[:n - 1]])
    nxt = b[1:n + 1]
    sep = (prev == 32) | (prev == 9)
    digit = lambda x: (x >= 48) & (x <= 57)  # noqa: E731
    sign = ((b[:n] == 43) | (b[:n] == 45))
    exp = (b[:n] == 101) | (b[:n] == 69)
    dot = b[:n] == 46
    num = where == 1
    bad = num & sign & ~(sep | (prev == 101) | (prev == 69))
    bad |= num & exp & ~((digit(prev) | (prev == 46)) & (digit(nxt) | (nxt == 43) | (nxt == 45)))
    for mark in (dot, exp):
        ids = token[:n][num & mark]
        if ids.size > 1 and np.any(ids[1:] == ids[:-1]):
            return False
    e_pos, d_pos = np.flatnonzero(num & exp), np.flatnonzero(num & dot)
    first = e_pos + 1 + (b[np.minimum(e_pos + 1, n)] == 43)  # the exponent's first digit (after a +)
    if e_pos.size and np.any(digit(b[np.minimum(first, n)]) & digit(b[np.minimum(first + 1, n)])):
        return False  # 1e10 and up: single precision (Blender's) cannot hold every such number
    if e_pos.size and d_pos.size:  # a point after an exponent of its own token
        before = np.searchsorted(e_pos, d_pos) - 1
        if np.any((before >= 0) & (token[e_pos[np.maximum(before, 0)]] == token[d_pos])):
            return False
    face = where == 2
    starts_index = sep | (prev == 47)
    bad |= face & (b[:n] == 45) & ~starts_index
    bad |= face & (b[:n] == 48) & starts_index & ~digit(nxt)  # a lone 0 (or -0): not an OBJ index
    return not bool(np.any(bad))


def scan(path: Path, block: int = 1 << 23) -> tuple[int, int, bool]:
    """(vertex records, triangles the face records make, plain) of an OBJ, in blocks of bytes (nothing is parsed).

    ``plain``: every ``v``/``vn``/``f`` record holds only the characters of numbers (:func:`_block`), so
    another reader (Blender's) reads what this one would; otherwise this one should say what is wrong.

    Raises
    ------
    UrushiInputError
        A line longer than :data:`MAX_LINE_BYTES` (not a text file).
    """
    n_v = n_f = 0
    plain = True
    rest = b"\n"  # each block is read up to its last newline; the remainder starts the next one
    with open(path, "rb") as fh:
        while chunk := fh.read(block):
            text = rest + chunk
            cut = text.rfind(b"\n")
            whole, rest = text[:cut], text[cut:]
            if len(rest) > MAX_LINE_BYTES:
                raise UrushiInputError(f"{path}: a line longer than {MAX_LINE_BYTES} bytes; this is not an OBJ text file")
            if whole:
                v, f, ok = _block(whole)
                n_v, n_f, plain = n_v + v, n_f + f, plain and ok
    v, f, ok = _block(rest)
    return n_v + v, n_f + f, plain and ok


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
    n_v, n_f, _ = scan(path)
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
