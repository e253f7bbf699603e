"""Ray queries against a triangle mesh: one interface, a bpy-free BVH, a brute-force reference.

The simulation plan (:func:`urushi.core.capture.simulation_plan.mirror_paths`) asks whether the
mirror directions of up to 1024 faces hit the mesh again. Testing every ray against every face
costs R × F (28 s for 64 rays on a 510k-face scan, issue 17); a bounding-volume hierarchy costs
about R log F. Anything with a :meth:`RayCaster.cast` method serves: :class:`NumpyBVH` here
(pure NumPy), ``addon.scenes.BlenderRayCaster`` inside Blender (``mathutils.bvhtree.BVHTree``),
:class:`BruteForce` as the reference the tests compare both with.

:class:`NumpyBVH` is a linear BVH: triangles sorted along a 63-bit Morton curve of their
centroids, leaves of :data:`LEAF_SIZE` consecutive triangles, each level the pairwise union of
the one below. Rays are traversed together level by level ("wavefront"): the (ray, node) pairs
whose box the ray crosses go down to the children, the pairs that reach a leaf are tested with
Möller–Trumbore and the nearest hit per ray is kept.
"""

from __future__ import annotations

from typing import NamedTuple, Optional, Protocol

import numpy as np

from .mesh import Mesh

#: Triangles per BVH leaf (8: the box tests of the last levels cost about what the triangles do).
LEAF_SIZE = 8


class Hits(NamedTuple):
    """Nearest hit of each ray: ``hit`` (R,) bool, ``t`` (R,) ray parameter (inf where none) in units
    of the direction's length, ``face`` (R,) int64 index of the face hit (−1 where none)."""

    hit: np.ndarray
    t: np.ndarray
    face: np.ndarray


class RayCaster(Protocol):
    """Nearest-hit ray queries against one mesh (the interface every implementation follows)."""

    def cast(self, origins: np.ndarray, directions: np.ndarray, *, skip_faces: Optional[np.ndarray] = None,
             t_min: float = 0.0) -> Hits:
        """Nearest hit of each ray ``origins + t · directions`` with ``t > t_min``.

        Parameters
        ----------
        origins, directions
            (R, 3) ray origins [m] and directions (need not be unit).
        skip_faces
            (R,) a face each ray ignores (the face it starts on), or None.
        t_min
            Hits at ``t ≤ t_min`` are ignored.
        """
        ...


def _rays(origins, directions) -> tuple[np.ndarray, np.ndarray]:
    return (np.asarray(origins, dtype=np.float64).reshape(-1, 3),
            np.asarray(directions, dtype=np.float64).reshape(-1, 3))


def intersect(o: np.ndarray, d: np.ndarray, v0: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """Ray parameter of each ray–triangle pair (Möller–Trumbore, float64), inf where they miss.

    All arguments broadcast to (..., 3): origins ``o``, directions ``d``, a corner ``v0`` and the
    edges ``e1 = v1 − v0``, ``e2 = v2 − v0``.

    Examples
    --------
    >>> z = np.zeros(3)
    >>> float(intersect(np.array([0.2, 0.2, 1.0]), np.array([0, 0, -2.0]), z, np.eye(3)[0], np.eye(3)[1]))
    0.5
    """
    p = np.cross(d, e2)
    det = np.sum(e1 * p, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tv = o - v0
        u = np.sum(tv * p, axis=-1) * inv
        q = np.cross(tv, e1)
        v = np.sum(d * q, axis=-1) * inv
        t = np.sum(e2 * q, axis=-1) * inv
    ok = (np.abs(det) > 1e-300) & (u >= 0) & (v >= 0) & (u + v <= 1)
    return np.where(ok, t, np.inf)


class BruteForce:
    """Every ray against every face (R × F work): the reference, and fine for small meshes.

    Parameters
    ----------
    mesh
        The mesh.
    chunk
        Ray–triangle pairs tested at once (bounds the memory).
    """

    def __init__(self, mesh: Mesh, chunk: int = 2_000_000) -> None:
        tri = mesh.triangles()
        self._v0, self._e1, self._e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        self._chunk = chunk

    def cast(self, origins, directions, *, skip_faces=None, t_min: float = 0.0) -> Hits:
        o, d = _rays(origins, directions)
        n_faces = self._v0.shape[0]
        t_best, face = np.full(o.shape[0], np.inf), np.full(o.shape[0], -1, dtype=np.int64)
        step = max(1, self._chunk // max(1, n_faces))
        for s in range(0, o.shape[0], step):
            t = intersect(o[s:s + step, None], d[s:s + step, None], self._v0[None], self._e1[None], self._e2[None])
            t[t <= t_min] = np.inf
            if skip_faces is not None:
                t[np.arange(t.shape[0]), np.asarray(skip_faces)[s:s + step]] = np.inf
            face[s:s + step] = np.argmin(t, axis=1)
            t_best[s:s + step] = t[np.arange(t.shape[0]), face[s:s + step]]
        face[~np.isfinite(t_best)] = -1
        return Hits(np.isfinite(t_best), t_best, face)


def _morton(points: np.ndarray) -> np.ndarray:
    """63-bit Morton codes (21 bits per axis) of points quantized in their bounding box."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = np.where(hi > lo, hi - lo, 1.0)
    q = np.clip(((points - lo) / extent * (2 ** 21 - 1)).astype(np.uint64), 0, 2 ** 21 - 1)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        q = (q | (q << np.uint64(shift))) & np.uint64(mask)
    return q[:, 0] | (q[:, 1] << np.uint64(1)) | (q[:, 2] << np.uint64(2))


def _slab(o: np.ndarray, inv: np.ndarray, lo: np.ndarray, hi: np.ndarray, t_min: float) -> np.ndarray:
    """Whether each ray crosses its box at some t > t_min (NaN from 0 · inf leaves an axis unconstrained)."""
    with np.errstate(invalid="ignore"):
        t1, t2 = (lo - o) * inv, (hi - o) * inv
    near = np.fmax.reduce(np.fmin(t1, t2), axis=1)
    far = np.fmin.reduce(np.fmax(t1, t2), axis=1)
    return far >= np.fmax(near, t_min)


class NumpyBVH:
    """A linear BVH over the mesh's triangles (module docstring): R log F ray queries without bpy.

    Parameters
    ----------
    mesh
        The mesh.
    ray_chunk
        Rays traversed together (bounds the (ray, node) pairs in memory).

    Examples
    --------
    >>> from urushi.core.capture.mesh import make_mesh
    >>> bvh = NumpyBVH(make_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    >>> bvh.cast([[0.2, 0.2, 1.0]], [[0, 0, -1.0]]).t.tolist()
    [1.0]
    """

    def __init__(self, mesh: Mesh, ray_chunk: int = 4096) -> None:
        tri = mesh.triangles()
        order = np.argsort(_morton(tri.mean(axis=1)), kind="stable")
        tri = tri[order]
        self._order = order
        self._v0, self._e1, self._e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        pad = 1e-9 * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))  # hits on a box face stay inside
        starts = np.arange(0, tri.shape[0], LEAF_SIZE)
        lo = np.minimum.reduceat(tri.min(axis=1), starts, axis=0) - pad
        hi = np.maximum.reduceat(tri.max(axis=1), starts, axis=0) + pad
        self._levels = [(lo, hi)]  # leaves first, root last
        while lo.shape[0] > 1:
            if lo.shape[0] % 2:  # an odd node out is its parent's only child
                lo = np.vstack([lo, np.full((1, 3), np.inf)])
                hi = np.vstack([hi, np.full((1, 3), -np.inf)])
            lo, hi = np.minimum(lo[0::2], lo[1::2]), np.maximum(hi[0::2], hi[1::2])
            self._levels.append((lo, hi))
        self._ray_chunk = ray_chunk

    def cast(self, origins, directions, *, skip_faces=None, t_min: float = 0.0) -> Hits:
        o, d = _rays(origins, directions)
        skip = None if skip_faces is None else np.asarray(skip_faces, dtype=np.int64)
        out = [self._cast(o[s:s + self._ray_chunk], d[s:s + self._ray_chunk],
                          None if skip is None else skip[s:s + self._ray_chunk], t_min)
               for s in range(0, o.shape[0], self._ray_chunk)]
        if not out:
            return Hits(np.zeros(0, bool), np.zeros(0), np.zeros(0, np.int64))
        t, face = np.concatenate([x[0] for x in out]), np.concatenate([x[1] for x in out])
        return Hits(np.isfinite(t), t, face)

    def _cast(self, o: np.ndarray, d: np.ndarray, skip: Optional[np.ndarray], t_min: float):
        with np.errstate(divide="ignore"):
            inv = 1.0 / d
        ray, node = np.arange(o.shape[0]), np.zeros(o.shape[0], dtype=np.int64)
        for depth, (lo, hi) in enumerate(reversed(self._levels)):
            if depth:  # down to both children that exist
                ray, node = np.repeat(ray, 2), (2 * node[:, None] + np.arange(2)).reshape(-1)
                keep = node < lo.shape[0]
                ray, node = ray[keep], node[keep]
            keep = _slab(o[ray], inv[ray], lo[node], hi[node], t_min)
            ray, node = ray[keep], node[keep]
        # Leaves → their triangles (sorted order), tested pair by pair.
        ray = np.repeat(ray, LEAF_SIZE)
        tri = (LEAF_SIZE * node[:, None] + np.arange(LEAF_SIZE)).reshape(-1)
        keep = tri < self._v0.shape[0]
        ray, tri = ray[keep], tri[keep]
        t = intersect(o[ray], d[ray], self._v0[tri], self._e1[tri], self._e2[tri])
        bad = t <= t_min
        if skip is not None:
            bad |= self._order[tri] == skip[ray]
        t[bad] = np.inf
        best = np.full(o.shape[0], np.inf)
        np.minimum.at(best, ray, t)
        face = np.full(o.shape[0], -1, dtype=np.int64)
        won = np.isfinite(t) & (t == best[ray])
        face[ray[won]] = self._order[tri[won]]
        return best, face


#: Ray-query methods without Blender: name → class built from a :class:`Mesh`.
RAYCAST_METHODS: dict[str, type] = {"bvh": NumpyBVH, "brute": BruteForce}


def make_caster(mesh: Mesh, method: str = "bvh") -> RayCaster:
    """A :class:`RayCaster` for ``mesh`` by method name (:data:`RAYCAST_METHODS`; ``bvh`` by default)."""
    if method not in RAYCAST_METHODS:
        raise ValueError(f"unknown ray-query method {method!r}; use one of {', '.join(RAYCAST_METHODS)}")
    return RAYCAST_METHODS[method](mesh)
