"""The check of texture maps against the scanned geometry itself (issue 19; docs/maps.md, "Check").

In the flat capture (co-located camera and point light, :func:`~.scenes.build_flat_capture`):

(a) **geometry**: the height map as real micro-geometry — a mesh at the scan's resolution (one
    vertex per height, smooth shading, the tile repeated by vertex instancing over the sample
    plane) under a smooth Beckmann coating of roughness ``coat_m`` (what the scan cannot resolve);
(b) **maps**: the flat sample plane with the normal map and the m map of the same folder, made
    with ``m_from="geometric"`` and the same coating added in quadrature (``make_maps(coat_m=…)``).

Both highlights are fitted with :func:`urushi.core.fit.fit_flat`; their m agree when the maps
carry the spread of the scan's normals (normal map: over W; m map: within W). The profile RMSE
between the two images, in units of the peak, says how alike they look.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import bpy

from . import materials, render, scenes

PREFIX = "Urushi Check"


@dataclass(frozen=True)
class CheckRender:
    """One render of the check: image (H, W) of the green channel, fitted m, seconds."""

    image: np.ndarray
    m: float
    m_stderr: float
    seconds: float


def tile_mesh(height: np.ndarray, pitch: tuple[float, float], name: str = f"{PREFIX} Tile") -> bpy.types.Mesh:
    """A smooth-shaded grid mesh of one periodic tile: (ny+1) × (nx+1) vertices, the last row and column the
    first again (the tile's wrap-around), x = i·dx, y = j·dy, z = height (metres)."""
    ny, nx = height.shape
    z = np.pad(height, ((0, 1), (0, 1)), mode="wrap")
    ys, xs = np.mgrid[0:ny + 1, 0:nx + 1]
    verts = np.stack([xs * pitch[0], ys * pitch[1], z], axis=-1).reshape(-1, 3)
    idx = np.arange((ny + 1) * (nx + 1)).reshape(ny + 1, nx + 1)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], axis=-1).reshape(-1, 4)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    mesh.loops.add(quads.size)
    mesh.loops.foreach_set("vertex_index", quads.astype(np.int32).ravel())
    mesh.polygons.add(len(quads))
    mesh.polygons.foreach_set("loop_start", np.arange(0, quads.size, 4, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(quads), 4, dtype=np.int32))
    mesh.update()
    mesh.polygons.foreach_set("use_smooth", np.ones(len(quads), dtype=bool))
    mesh.update()
    return mesh


def displaced_sample(scene: bpy.types.Scene, height: np.ndarray, pitch: tuple[float, float], half_size_m: float,
                     material: bpy.types.Material) -> bpy.types.Object:
    """The tile mesh instanced at every tile origin of a square of half side ``half_size_m`` (vertex instancing:
    Cycles keeps one copy of the geometry)."""
    ny, nx = height.shape
    size = (nx * pitch[0], ny * pitch[1])
    tile = bpy.data.objects.new(f"{PREFIX} Tile", tile_mesh(height, pitch))
    tile.data.materials.append(material)
    counts = [int(math.ceil(2.0 * half_size_m / s)) for s in size]
    gx, gy = np.meshgrid(np.arange(counts[0]) * size[0] - half_size_m, np.arange(counts[1]) * size[1] - half_size_m)
    grid = bpy.data.meshes.new(f"{PREFIX} Tile Origins")
    grid.vertices.add(gx.size)
    grid.vertices.foreach_set("co", np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], -1).astype(np.float32).ravel())
    grid.update()
    parent = bpy.data.objects.new(f"{PREFIX} Sample", grid)
    parent.instance_type = 'VERTS'
    for obj in (parent, tile):
        scene.collection.objects.link(obj)
    tile.parent = parent
    return parent


def _fit(img: np.ndarray, deg_per_px: float, distance_m: float) -> tuple[float, float]:
    from ..core import fit

    rgb = np.repeat(img[..., None], 3, axis=-1).astype(np.float32)
    res = fit.fit_flat(rgb, deg_per_px, distance_m=distance_m, compare=False)
    return float(res.m), float(res.m_stderr)


def _capture(width: int, deg_per_px: float, distance_m: float, samples: int) -> scenes.CaptureObjects:
    scene = bpy.context.scene
    for obj in list(scene.collection.objects):
        bpy.data.objects.remove(obj)
    return scenes.build_flat_capture(scene, width=width, height=width, deg_per_px=deg_per_px,
                                     distance_m=distance_m, samples=samples)


def _timed_render(deg_per_px: float, distance_m: float) -> CheckRender:
    start = time.perf_counter()
    img = render.render_to_array(bpy.context.scene)[..., 1].astype(np.float64)
    seconds = time.perf_counter() - start
    m, se = _fit(img, deg_per_px, distance_m)
    return CheckRender(img, m, se, seconds)


def geometry_vs_maps(folder: str | Path, height: np.ndarray, pitch: tuple[float, float], coat_m: float, *,
                     width: int = 64, deg_per_px: float = 0.3, samples: int = 64, ior: float = 1.5) -> dict[str, Any]:
    """Render (a) and (b) of the module docstring and compare them; returns the two renders and the numbers.

    The distance is chosen so that one pixel covers one tile (the highlight of each pixel averages the
    whole scan), ``deg_per_px`` so that the lobe spans many pixels.
    """
    ny, nx = height.shape
    tile = max(nx * pitch[0], ny * pitch[1])
    distance = tile / math.tan(math.radians(deg_per_px))
    cap = _capture(width, deg_per_px, distance, samples)
    black = (0.0, 0.0, 0.0)
    flat = materials.build_material(f"{PREFIX} Maps", coat_m, ior=ior, base_color=black, maps=str(folder),
                                    maps_uv_unit_m=cap.plane.dimensions.x)  # its UVs span the plane once
    cap.plane.data.materials.append(flat)
    maps_render = _timed_render(deg_per_px, distance)
    cap = _capture(width, deg_per_px, distance, samples)
    half = cap.plane.dimensions.x / 2.0
    bpy.data.objects.remove(cap.plane)
    coat = materials.build_material(f"{PREFIX} Coating", coat_m, ior=ior, base_color=black)
    displaced_sample(bpy.context.scene, height, pitch, half, coat)
    geo_render = _timed_render(deg_per_px, distance)
    row = width // 2
    prof_a, prof_b = (r.image[row - 1:row + 1].mean(0) for r in (geo_render, maps_render))
    peak = float(prof_a.max())
    return {"geometry": geo_render, "maps": maps_render, "distance_m": distance, "deg_per_px": deg_per_px,
            "m_ratio": maps_render.m / geo_render.m,
            "profile_rmse": float(np.sqrt(np.mean((prof_a - prof_b) ** 2)) / peak),
            "image_rmse": float(np.sqrt(np.mean((geo_render.image - maps_render.image) ** 2)) / peak)}
