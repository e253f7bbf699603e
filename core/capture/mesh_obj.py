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


def _classes() -> bytes:
    table = np.full(256, _OTHER, dtype=np.uint8)
    for cls, chars in ((_DIGIT, b"0123456789"), (_SPACE, b" \t\r\x0b\x0c"), (_NEWLINE, b"\n"), (_SIGN, b"+-"),
                       (_DOT, b"."), (_EXP, b"eE"), (_SLASH, b"/")):
        table[np.frombuffer(chars, dtype=np.uint8)] = cls
    return table.tobytes()


_DIGIT, _SPACE, _NEWLINE, _SIGN, _DOT, _EXP, _SLASH, _OTHER = range(8)
#: Byte → class, for ``bytes.translate`` (a C loop: 8x faster than indexing a NumPy table with the bytes);
#: the checks look only at the bytes of class ≥ _SIGN (a few per record) and at token starts.
_CLASS = _classes()


def _block(block: bytes) -> tuple[int, int, bool]:
    """(``v`` records, triangles of the ``f`` records, plain) of whole lines that follow a newline.

    Plain: every ``v``/``vn`` record has ≥ 3 numbers and every ``f`` record ≥ 3 indices, written so that
    any reader reads them alike — digits, a sign at a number's start or after its exponent, one point and
    one exponent (of one digit when positive: single precision) per number, no point after the exponent;
    indices without a 0. Vectorized over the newlines, the token starts and the few bytes that are not
    digits or spaces: the token of such a byte is a binary search among the token starts, and its line
    the token's (running counts over every byte cost 2/3 of the scan).
    """
    guarded = block + b"\n\n\n"
    b = np.frombuffer(guarded, dtype=np.uint8)
    cls = np.frombuffer(guarded.translate(_CLASS), dtype=np.uint8)
    newline = cls == _NEWLINE
    nl = np.flatnonzero(newline)[:-3]  # the guards keep nl + 2 and every pos + 2 inside the array
    head, after = b[nl + 1], b[nl + 2]
    spaced = (cls[nl + 2] == _SPACE) | (cls[nl + 2] == _NEWLINE)  # a bare `f` is a (bad) record too
    number_line = (head == ord("v")) & (spaced | (after == ord("n")))
    face_line = (head == ord("f")) & spaced
    kind = np.where(number_line, 1, np.where(face_line, 2, 0)).astype(np.int8)
    gap = (cls == _SPACE) | newline
    start = np.zeros_like(gap)
    np.greater(gap[:-1], gap[1:], out=start[1:])  # a gap, then a byte that is none
    starts = np.flatnonzero(start)  # none before b[0] (a newline) nor in the guards
    tokens = np.diff(np.searchsorted(starts, nl, side="right"), append=starts.size)  # per line
    start_line = np.repeat(np.arange(nl.size), tokens)
    triangles = int(np.sum(np.maximum(tokens[face_line] - 3, 0)))  # a face of k corners: k - 2 triangles
    counts = int(np.count_nonzero(number_line & (after != ord("n")))), triangles
    if np.any(tokens[kind > 0] < 4):
        return (*counts, False)
    pos = np.flatnonzero(cls >= _SIGN)
    # The token of a byte (how many token starts stand at or before it) gives its line too.
    token = np.searchsorted(starts, pos, side="right")
    line = start_line[token - 1]
    k, c, offset = kind[line], cls[pos], pos - nl[line]
    keyword = (offset == 1) | ((offset == 2) & (k == 1) & (after[line] == ord("n")))
    prev, nxt, nxt2 = cls[pos - 1], cls[pos + 1], cls[pos + 2]
    number, face = (k == 1) & ~keyword, (k == 2) & ~keyword
    bad = number & ((c == _OTHER) | (c == _SLASH))
    bad |= number & (c == _SIGN) & ~((prev == _SPACE) | (prev == _EXP))
    bad |= number & (c == _EXP) & ~(((prev == _DIGIT) | (prev == _DOT)) & ((nxt == _DIGIT) | (nxt == _SIGN)))
    at_exp = np.flatnonzero(number & (c == _EXP))  # a positive exponent of two digits
    e = pos[at_exp]
    plus = b[e + 1] == ord("+")
    bad[at_exp] |= (b[e + 1] != ord("-")) & (np.where(plus, nxt2[at_exp], nxt[at_exp]) == _DIGIT) & (
        cls[np.minimum(e + 2 + plus, b.size - 1)] == _DIGIT)
    at_dot = number & (c == _DOT)
    dots, dot_token, exp_token = pos[at_dot], token[at_dot], token[at_exp]
    if any(t.size > 1 and np.any(t[1:] == t[:-1]) for t in (dot_token, exp_token)):
        return (*counts, False)  # two points, or two exponents, in one number
    if exp_token.size and dot_token.size:  # a point after its number's exponent
        at = np.minimum(np.searchsorted(exp_token, dot_token), exp_token.size - 1)
        same = exp_token[at] == dot_token
        if np.any(dots[same] > e[at[same]]):
            return (*counts, False)
    bad |= face & ~((c == _SLASH) | (c == _SIGN))
    bad |= face & (c == _SIGN) & ~((prev == _SPACE) | (prev == _SLASH))
    bad |= face & (b[pos + 1] == ord("0")) & (nxt2 != _DIGIT)  # "/0", "-0": an index 0
    face_start = starts[kind[start_line] == 2]
    lone_zero = (b[face_start] == ord("0")) & (cls[face_start + 1] != _DIGIT)
    return (*counts, not (np.any(bad) or np.any(lone_zero)))


def scan(path: str | os.PathLike, block: int = 1 << 20) -> tuple[int, int, bool]:
    """(vertex records, triangles the face records make, plain) of an OBJ, in blocks of bytes (nothing is parsed).

    ``plain``: every ``v``/``vn``/``f`` record holds only the characters of numbers (:func:`_block`), so
    another reader (Blender's) reads what this one would; otherwise this one should say what is wrong.

    Raises
    ------
    UrushiInputError
        A line longer than :data:`MAX_LINE_BYTES` (not a text file).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.obj"
    >>> _ = p.write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nv 1 1 0\\nf 1 2 4 3\\n")
    >>> scan(p)
    (4, 2, True)
    """
    path = Path(path)
    n_v = n_f = 0
    plain = True
    rest = b"\n"  # each block is read up to its last newline; the remainder starts the next one
    # 1 MiB blocks: the classification's arrays stay in the cache (1.7x faster than 8 MiB ones here).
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
