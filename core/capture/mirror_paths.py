"""Mirror paths: does a second glossy reflection reach the camera (the simulation plan's concavity test)?

For each lit, visible face of the mesh, the mirror directions of the view and of the light are cast
against the mesh (:mod:`.raycast`); a hit means light can reach the camera after two glossy
reflections, which a direct-light-only render leaves out. Split from :mod:`.simulation_plan`,
which decides the bounces from :func:`mirror_paths`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .description import Capture
from .mesh import Mesh
from .raycast import RayCaster, make_caster
from ..util.results import ResultMixin


def _unit_normals(tri: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals of (F, 3, 3) triangles from their corner order (0 for degenerate ones)."""
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1, keepdims=True)
    return np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)


def _candidate_faces(mesh: Mesh, rel_tol: float = 1e-3, max_vertices: int = 1500,
                     max_hull_points: int = 8192, max_faces: int = 65_536) -> np.ndarray:
    """Faces whose mirror rays might hit the mesh: off the convex hull, or on it but facing inwards.

    A face on the hull whose normal points out of the hull cannot send a ray back onto the
    mesh (the whole mesh lies behind its plane). Faces with a vertex inside the hull by more
    than ``rel_tol`` of the size, and hull faces that face the hull's inside (the visible side
    of an open bowl: every vertex of a hemisphere is on its hull, issue 21), are candidates.
    Interreflection is scale-free (a 0.2 mm V-groove on a 16 cm plate reflects like a 2 cm
    one), so the size is capped by the mesh's own detail: 20 × the median shortest edge of
    a face; a scanner's noise, well below its edge length, stays below the tolerance.
    The ray test uses a few hundred candidates, so a mesh of more than ``max_faces`` faces is
    judged on a seeded subset of them (a scan of 1 M faces: 65k, 16× less work).
    """
    from scipy.spatial import ConvexHull, QhullError

    v = mesh.vertices
    rng = np.random.default_rng(0)
    faces = np.arange(mesh.n_faces) if mesh.n_faces <= max_faces else \
        np.sort(rng.choice(mesh.n_faces, max_faces, replace=False))
    corners = mesh.faces[faces]
    tri = v[corners]
    shortest = np.min(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    size = min(float(np.linalg.norm(np.ptp(v, axis=0))), 20.0 * float(np.median(shortest)))
    # A scan's hull has as many facets as it has vertices (a 1 M-face cup: 500k): the hull of a seeded
    # subset (with each axis' extremes) lies inside the true one and decides the same at scanner detail.
    pool = np.arange(len(v)) if len(v) <= max_hull_points else np.unique(np.concatenate(
        [rng.choice(len(v), max_hull_points, replace=False), np.argmin(v, axis=0), np.argmax(v, axis=0)]))
    centred = v[pool] - v[pool].mean(axis=0)
    if np.linalg.svd(centred, compute_uv=False)[-1] <= rel_tol * size * math.sqrt(len(pool)):
        return np.zeros(0, dtype=np.int64)  # (nearly) planar: a flat sample is convex
    try:
        hull = ConvexHull(v[pool])
    except QhullError:
        return np.zeros(0, dtype=np.int64)
    # Hull vertices are on the hull; test a seeded subset of the others (enough to decide,
    # and the ray test only needs some of the concave faces).
    on_hull = pool[hull.vertices]
    off_hull = np.zeros(len(v), dtype=bool)
    off_hull[corners] = True  # the vertices of the faces judged
    off_hull[on_hull] = False
    others = np.flatnonzero(off_hull)
    if others.size > max_vertices:
        others = rng.choice(others, max_vertices, replace=False)
    depth = np.concatenate([-np.max(v[k] @ hull.equations[:, :3].T + hull.equations[:, 3], axis=1)  # ≥ 0 inside
                            for k in np.array_split(others, max(1, others.size // 128))]) if others.size else others
    inside = np.zeros(len(v), dtype=bool)
    inside[others[depth > rel_tol * size]] = True
    # Facing inwards: the face normal points towards the hull's centre (beyond the tolerance).
    centre = v[on_hull].mean(axis=0)
    inward = np.sum(_unit_normals(tri) * (centre - tri.mean(axis=1)), axis=1) > rel_tol * size
    return faces[inside[corners].any(axis=1) | inward]


def project_to_pixels(points: np.ndarray, capture: Capture) -> np.ndarray:
    """(N, 2) pixel coordinates (x = column, y = row from the top) of world points [m] in the capture camera."""
    from .geometry import camera_basis

    cam = capture.camera_position_m()
    right, up, fwd = camera_basis(cam)
    d = np.asarray(points, dtype=np.float64) - cam
    depth = d @ fwd
    f = capture.focal_px()
    with np.errstate(divide="ignore", invalid="ignore"):
        x = f * (d @ right) / depth + 0.5 * (capture.width - 1)
        y = 0.5 * (capture.height - 1) - f * (d @ up) / depth
    return np.stack([x, y], axis=1)


@dataclass(frozen=True)
class MirrorPaths(ResultMixin):
    """What the mirror-path test found: faces tested, how many send the view or light direction
    onto the mesh again, and of those, how many the camera sees inside the fit border."""

    tested: int
    hits: int
    tested_in_border: int
    hits_in_border: int

    @property
    def fraction(self) -> float:
        return self.hits / self.tested if self.tested else 0.0


def mirror_paths(mesh: Mesh, camera: np.ndarray, light: np.ndarray, *, capture: Optional[Capture] = None,
                 border_px: Optional[Sequence[int]] = None, max_faces: int = 512, chunk: int = 64,
                 seed: int = 0, caster: Optional[RayCaster] = None) -> MirrorPaths:
    """Ray-test the mirror directions of lit, seen candidate faces (:func:`_candidate_faces`).

    Up to ``max_faces`` faces (seeded random order; those whose centre projects inside
    ``border_px`` first, when a capture and a border are given) are tested in chunks, stopping
    after the first chunk with a hit inside the border (or anywhere, without one). A hit means
    light can reach the camera after two glossy reflections. ``caster`` answers the ray queries
    (:mod:`~urushi.core.capture.raycast`; Blender's BVH inside Blender); by default a NumPy BVH
    is built, only when there are candidate faces.
    """
    candidates = _candidate_faces(mesh)
    if candidates.size == 0:
        return MirrorPaths(0, 0, 0, 0)
    caster = caster if caster is not None else make_caster(mesh)
    tri = mesh.vertices[mesh.faces[candidates]]
    n = _unit_normals(tri)
    c = tri.mean(axis=1)
    v = camera[None, :] - c
    l = light[None, :] - c
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    l /= np.linalg.norm(l, axis=1, keepdims=True)
    nv = np.sum(n * v, axis=1)
    nl = np.sum(n * l, axis=1)
    keep = np.random.default_rng(seed).permutation(np.flatnonzero((nv > 0) & (nl > 0)))
    in_border = np.zeros(candidates.size, bool)
    if capture is not None and border_px is not None:
        x0, y0, x1, y1 = border_px
        xy = project_to_pixels(c, capture)
        in_border = (xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)
        keep = np.concatenate([keep[in_border[keep]], keep[~in_border[keep]]])
    keep = keep[:max_faces]
    scale = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    hits = tested = hits_b = tested_b = 0
    for s in range(0, keep.size, chunk):
        k = keep[s:s + chunk]
        mirror_v = 2.0 * nv[k, None] * n[k] - v[k]
        mirror_l = 2.0 * nl[k, None] * n[k] - l[k]
        hit = caster.cast(np.vstack([c[k], c[k]]), np.vstack([mirror_v, mirror_l]),
                          skip_faces=np.concatenate([candidates[k], candidates[k]]), t_min=1e-9 * scale).hit
        hit = hit[:k.size] | hit[k.size:]
        hits += int(np.count_nonzero(hit))
        tested += k.size
        hits_b += int(np.count_nonzero(hit & in_border[k]))
        tested_b += int(np.count_nonzero(in_border[k]))
        if hits_b or (hits and not in_border.any()):
            break
    return MirrorPaths(tested, hits, tested_b, hits_b)


def mirror_interreflection_fraction(mesh: Mesh, camera: np.ndarray, light: np.ndarray,
                                    max_faces: int = 512, chunk: int = 32, seed: int = 0) -> float:
    """Fraction of tested faces (lit, seen, candidates) whose mirror direction of the view or of
    the light hits the mesh again; 0 for a convex mesh (:func:`mirror_paths` without a border)."""
    return mirror_paths(mesh, camera, light, max_faces=max_faces, chunk=chunk, seed=seed).fraction
