"""The triangle mesh Urushi works with: float64 vertices in metres, int64 triangles, validated.

:func:`make_mesh` is where every reader's arrays end up (OBJ and PLY readers in
:mod:`~urushi.core.capture.mesh_obj` and :mod:`~urushi.core.capture.mesh_ply`, Blender's importers
in ``addon.scenes``); :func:`fan` triangulates polygons; :func:`check_mesh_memory` refuses a mesh
too large for the memory limit from its counts, before anything is allocated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import mesh_orient
from ..util.errors import UrushiInputError
from ..util.limits import check_memory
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
    if np.abs(v).max() > MAX_COORDINATE_M:
        raise UrushiInputError(f"{source}: a coordinate of {np.abs(v).max():.3g} m; the file is corrupt "
                               "(or --mesh-units is wrong)")
    notes: list[str] = []
    if orient:
        f, notes = mesh_orient.orient(v, f, corner_normals, has_normals, source)
    return Mesh(vertices=v, faces=f, name=name, notes=tuple(notes))


def unit_scale(units: str, source: str) -> float:
    """Metres per unit of ``units`` (a ``--mesh-units`` value); ``source`` names the input in the error."""
    if units not in UNIT_SCALE:
        raise UrushiInputError(f"{source}: unknown mesh units {units!r}; use one of {', '.join(UNIT_SCALE)}")
    return UNIT_SCALE[units]


def fan(counts: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan-triangulate polygons given as corner counts and their concatenated corners.

    Parameters
    ----------
    counts
        (P,) corners of each polygon (≥ 3).
    corners
        (Σ counts,) the polygons' corners, one after the other (vertex indices, or anything per corner).

    Returns
    -------
    triangles, polygon
        (Σ (counts − 2), 3) corners of the triangles (c0, ci, ci+1) and (T,) the polygon of each.

    Examples
    --------
    >>> tri, poly = fan(np.array([4, 3]), np.array([0, 1, 2, 3, 4, 5, 6]))
    >>> tri.tolist(), poly.tolist()
    ([[0, 1, 2], [0, 2, 3], [4, 5, 6]], [0, 0, 1])
    """
    counts = np.asarray(counts, dtype=np.int64)
    corners = np.asarray(corners)
    n_tri = counts - 2
    starts = np.cumsum(counts) - counts
    poly = np.repeat(np.arange(counts.size), n_tri)
    k = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)  # triangle within its polygon
    s = starts[poly]
    return np.stack([corners[s], corners[s + k + 1], corners[s + k + 2]], axis=1), poly


#: Largest coordinate accepted [m]: beyond it a file is corrupt, and Blender (single precision) would
#: hold infinities in the file's own units (1e30 m = 1e36 µm < 3.4e38).
MAX_COORDINATE_M = 1e30

#: Peak bytes a mesh costs per vertex and per triangle while it is read and validated (float64 and int64
#: arrays, the file's corner normals, the winding's edge sort; measured with tracemalloc on a 1 M-face
#: sphere: about 330 B per triangle and 90 B per vertex), on the safe side.
BYTES_PER_VERTEX, BYTES_PER_FACE = 160, 480


def check_mesh_memory(n_vertices: int, n_faces: int, source: str, extra_bytes: float = 0.0) -> None:
    """Refuse a mesh of ``n_vertices`` and ``n_faces`` (triangles, or an upper bound) that would not fit the
    memory limit (``URUSHI_MAX_MEMORY_GIB``), before it is read; ``extra_bytes``: the reader's own buffers."""
    check_memory(BYTES_PER_VERTEX * float(n_vertices) + BYTES_PER_FACE * float(n_faces) + float(extra_bytes),
                 f"reading the mesh {source} ({n_vertices} vertices, {n_faces} faces)")
