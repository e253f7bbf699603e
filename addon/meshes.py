"""Scanner meshes inside Blender: Blender's own OBJ/PLY importers, and ray queries through its BVH.

:func:`import_mesh` reads a file with ``bpy.ops.wm.obj_import`` / ``wm.ply_import`` (C++; 6.8× faster
than the pure-Python reader on a 510k-face OBJ, issue 17) and returns the Blender object and the
:class:`~urushi.core.capture.mesh.Mesh` the simulation plan works on, with the winding rules of the
core readers: faces follow the file's normals (kept as the object's custom normals), or are made
consistent without them. Files Blender would read differently (a record that is not all numbers,
:func:`survey`) go to the core reader, and what Blender reads is checked against the file's own counts
(PLY header, OBJ records): when they differ, or Blender fails, the core reader reads the file and says
what is wrong with it (one ``UrushiInputError`` naming the file and line).

:class:`BlenderRayCaster` is the :class:`~urushi.core.capture.raycast.RayCaster` of a mesh built on
``mathutils.bvhtree.BVHTree``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import bpy
import numpy as np

from ..core.capture import mesh_obj, mesh_ply
from ..core.capture.mesh import Mesh, check_mesh_memory, make_mesh, unit_scale
from ..core.capture.mesh_io import read_mesh
from ..core.capture.raycast import Hits
from ..core.util.errors import UrushiInputError
from .render import quiet_output


def survey(path: Path) -> tuple[int, int, bool]:
    """(vertices, faces) the file declares (PLY header: polygons) or holds (OBJ: the triangles its records make),
    checked against the memory limit before anything is imported, and whether Blender's importer reads it as the core reader would.

    Blender's importers read a token that is not a number as 0 without a word, and keep single precision;
    so Blender reads an OBJ only when its records hold nothing but numbers
    (:func:`~urushi.core.capture.mesh_obj.scan`), and a PLY only in binary with single-precision
    coordinates (any bytes are numbers there, and nothing is rounded; other PLY files the core reader
    reads with NumPy, about as fast).
    """
    if path.suffix.lower() == ".ply":
        with open(path, "rb") as fh:
            fmt, elements, _ = mesh_ply._header(fh, path)
            start = fh.tell()
            mesh_ply._check_sizes(elements, os.fstat(fh.fileno()).st_size - start, fmt != "ascii", path)
        counts = {el.name: el.count for el in elements}
        vertex = next((el for el in elements if el.name == "vertex"), None)
        single = vertex is not None and all(p[1] == "f4" for p in vertex.props if p[0] in ("x", "y", "z"))
        return counts.get("vertex", 0), counts.get("face", 0), fmt == "binary_little_endian" and single
    n_v, n_f, plain = mesh_obj.scan(path)
    check_mesh_memory(n_v, n_f, str(path))
    return n_v, n_f, plain


def _checked_survey(path: Path, units: str) -> tuple[int, int, bool]:
    """:func:`survey` of a file whose units and suffix are checked first (a wrong one: the core reader's error)."""
    unit_scale(units, str(path))
    if not path.is_file() or path.suffix.lower() not in (".obj", ".ply"):
        read_mesh(path, units)  # says what is wrong (missing, unknown format)
    return survey(path)


def check_importable(path: str | os.PathLike, units: str = "mm") -> tuple[int, int, bool]:
    """Refuse what :func:`import_mesh` would refuse, before anything in Blender's data changes.

    A command that replaces the open file (``urushi scene`` starts an empty one) must fail before
    that step, so that a failed command changes nothing. The survey (counts, memory) is cheap; the
    core reader runs only for a file Blender would not read as declared, or one without faces.
    Returns the survey, for :func:`import_mesh`'s ``surveyed`` (so the file is scanned once).
    """
    path = Path(path)
    found = _checked_survey(path, units)
    _, n_faces, blender_reads = found
    if n_faces == 0 or not blender_reads:
        read_mesh(path, units)
    return found


def _blender_import(path: Path) -> Optional[bpy.types.Object]:
    """The one mesh object Blender's importer makes of ``path`` in the file's own units and axes, or None."""
    before = set(bpy.data.objects)
    axes = dict(forward_axis='Y', up_axis='Z', global_scale=1.0)  # the file's coordinates as they are
    try:
        with quiet_output():
            if path.suffix.lower() == ".obj":
                bpy.ops.wm.obj_import(filepath=str(path), use_split_objects=False, use_split_groups=False, **axes)
            else:
                bpy.ops.wm.ply_import(filepath=str(path), merge_verts=False, **axes)
    except RuntimeError:
        pass
    new = [o for o in bpy.data.objects if o not in before]
    if len(new) == 1 and new[0].type == 'MESH':
        return new[0]
    for obj in new:
        bpy.data.objects.remove(obj)
    return None


def _as_declared(data: bpy.types.Mesh, path: Path, n_vertices: int, n_faces: int) -> bool:
    """Whether Blender read what the file declares: a PLY's vertices and polygons, an OBJ's triangles (a
    polygon Blender cleaned of a repeated corner, or dropped, has fewer)."""
    if path.suffix.lower() == ".ply":
        return len(data.vertices) == n_vertices and len(data.polygons) == n_faces
    data.calc_loop_triangles()
    return len(data.loop_triangles) == n_faces


def _arrays(data: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Vertices, loop triangles and (when the file had normals) their corners' normals, from a Blender mesh."""
    # Buffers of Blender's own types (float32, int32) are copied as they are, not converted value by value.
    v = np.empty(len(data.vertices) * 3, dtype=np.float32)
    data.vertices.foreach_get("co", v)
    data.calc_loop_triangles()
    tris = np.empty(len(data.loop_triangles) * 3, dtype=np.int32)
    data.loop_triangles.foreach_get("vertices", tris)
    normals = None
    if data.has_custom_normals:
        normals = np.empty(len(data.loop_triangles) * 9, dtype=np.float32)
        data.loop_triangles.foreach_get("split_normals", normals)
        normals = normals.reshape(-1, 3, 3).astype(np.float64)
    return v.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3).astype(np.int64), normals


def fill_mesh_data(data: bpy.types.Mesh, mesh: Mesh, corner_normals: Optional[np.ndarray] = None) -> None:
    """Write ``mesh``'s triangles into empty Blender mesh data (``foreach_set``, no Python lists),
    smooth-shaded; ``corner_normals`` (F, 3, 3) become its custom normals."""
    n_v, n_f = mesh.n_vertices, mesh.n_faces
    data.vertices.add(n_v)
    data.vertices.foreach_set("co", mesh.vertices.astype(np.float32).reshape(-1))
    data.loops.add(3 * n_f)
    data.loops.foreach_set("vertex_index", mesh.faces.astype(np.int32).reshape(-1))
    data.polygons.add(n_f)
    data.polygons.foreach_set("loop_start", np.arange(0, 3 * n_f, 3, dtype=np.int32))
    data.update(calc_edges=True)
    data.shade_smooth()  # the scanner's surface is smooth; Cycles interpolates the normals
    if corner_normals is not None:
        data.normals_split_custom_set(corner_normals.reshape(-1, 3).tolist())


def import_mesh(path: str | os.PathLike, units: str = "mm", name: Optional[str] = None,
                surveyed: Optional[tuple[int, int, bool]] = None) -> tuple[bpy.types.Object, Mesh]:
    """Import an OBJ or PLY with Blender's importer: the object (metres, identity transform) and its :class:`Mesh`.

    The object is linked to the active collection, as every importer does. Its faces follow the file's
    normals, or are wound consistently (the core readers' rules, :mod:`~urushi.core.capture.mesh_orient`);
    when that changes a face, the object is rebuilt from the triangles with the file's normals.
    ``surveyed``: what :func:`check_importable` returned for this file, so it is not scanned again.

    Raises
    ------
    UrushiInputError
        What the core reader finds wrong with a file Blender cannot read, or reads other than it declares;
        a mesh over the memory limit.
    """
    path = Path(path)
    scale = unit_scale(units, str(path))
    n_vertices, n_faces, blender_reads = surveyed if surveyed is not None else _checked_survey(path, units)
    obj = _blender_import(path) if blender_reads else None
    if obj is None or not _as_declared(obj.data, path, n_vertices, n_faces):
        if obj is not None:
            bpy.data.objects.remove(obj)
        mesh = read_mesh(path, units)  # raises for a damaged file; else Blender read it differently
        obj = bpy.data.objects.new(name or path.stem, bpy.data.meshes.new(name or path.stem))
        fill_mesh_data(obj.data, mesh)
        bpy.context.collection.objects.link(obj)
        return obj, mesh
    from mathutils import Matrix

    obj.data.transform(Matrix.Diagonal((scale, scale, scale, 1.0)))  # file units → metres in the data
    if name:
        obj.name = obj.data.name = name
    v, tris, normals = _arrays(obj.data)
    try:
        mesh = make_mesh(v, tris, name=path.stem, source=str(path), corner_normals=normals,
                         has_normals=None if normals is None else np.ones(tris.shape[0], bool), orient=True)
    except UrushiInputError:
        bpy.data.objects.remove(obj)  # a failed import leaves nothing behind
        read_mesh(path, units)  # the core reader's error names the file's first defect (and its line)
        raise
    if normals is None:
        obj.data.shade_smooth()
    if np.array_equal(mesh.faces, tris):
        return obj, mesh
    if normals is not None:
        flipped = np.any(mesh.faces != tris, axis=1)
        normals[flipped] = normals[flipped][:, [0, 2, 1]]
    old = obj.data
    obj.data = bpy.data.meshes.new(old.name)
    bpy.data.meshes.remove(old)
    fill_mesh_data(obj.data, mesh, normals)
    return obj, mesh


class BlenderRayCaster:
    """:class:`~urushi.core.capture.raycast.RayCaster` on ``mathutils.bvhtree.BVHTree`` (single precision).

    ``obj``: the object ``mesh`` was imported as (:func:`import_mesh`), when its polygons are the mesh's
    triangles in the same order; the tree is then built from its data in C (0.9 s for 1 M faces instead of
    2.3 s through Python lists). It must be in the view layer, at the identity transform.

    A ray that hits its skipped face, or closer than ``t_min``, is continued just past that hit
    (up to 8 times), so the nearest other hit is found as the NumPy BVH finds it.
    """

    _MAX_CONTINUES = 8

    def __init__(self, mesh: Mesh, obj: Optional[bpy.types.Object] = None) -> None:
        self._mesh, self._obj = mesh, obj
        self._tree = None  # built on the first query: a convex mesh's plan casts no ray
        self._eps = 1e-7 * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))

    def cast(self, origins, directions, *, skip_faces=None, t_min: float = 0.0) -> Hits:
        from mathutils import Vector
        from mathutils.bvhtree import BVHTree

        if self._tree is None and self._obj is not None:
            self._tree = BVHTree.FromObject(self._obj, bpy.context.evaluated_depsgraph_get())
        elif self._tree is None:
            self._tree = BVHTree.FromPolygons(self._mesh.vertices.tolist(), self._mesh.faces.tolist(),
                                              all_triangles=True)

        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        t = np.full(o.shape[0], np.inf)
        face = np.full(o.shape[0], -1, dtype=np.int64)
        for i in range(o.shape[0]):
            length = float(np.linalg.norm(d[i]))
            if not length > 0:
                continue
            unit = Vector(d[i] / length)
            start, travelled = Vector(o[i]), 0.0
            for _ in range(self._MAX_CONTINUES):
                loc, _, index, dist = self._tree.ray_cast(start, unit)
                if index is None:
                    break
                travelled += dist
                if (skip_faces is None or index != skip_faces[i]) and travelled / length > t_min:
                    t[i], face[i] = travelled / length, index
                    break
                start = loc + unit * self._eps
                travelled += self._eps
        return Hits(np.isfinite(t), t, face)



def caster_for(obj: bpy.types.Object, mesh: Mesh) -> BlenderRayCaster:
    """The ray caster of an imported object: from its data when its polygons are ``mesh``'s triangles."""
    same = len(obj.data.polygons) == mesh.n_faces and tuple(obj.matrix_world) == tuple(obj.matrix_world.Identity(4))
    return BlenderRayCaster(mesh, obj if same else None)
