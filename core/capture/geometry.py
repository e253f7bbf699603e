"""Capture geometry of docs/design.md: pinhole camera, light, flat sample, half-vectors.

Conventions (docs/design.md, "Capture geometry convention")
-----------------------------------------------------
* World right-handed, Z up; the sample at the origin, a flat sample in the plane z = 0
  with mean normal +Z. Lengths in metres, angles in radians.
* Camera at ``d_c (sin θ_c, 0, cos θ_c)`` looking at the origin; light at
  ``d_l (−sin θ_l, 0, cos θ_l)``.
* Camera basis: ``forward`` towards the target, ``up`` = world +Y projected onto the
  image plane, ``right = forward × up`` (a camera straight above sees +X right, +Y up).
* Pinhole with square pixels and the principal point at the image centre;
  ``f_px = 1 / tan(deg_per_px)``.
* Pixel coordinates: ``x`` = column, ``y`` = row, pixel *centres* at integers, row 0 at
  the top of the image. The principal point is ``((W − 1)/2, (H − 1)/2)``. Sub-pixel
  positions (peak positions, footprint samples) use the same continuous coordinates.
"""

from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from ..optics.microfacet import tan2_about, tan2_from_components

Vec3 = Tuple[float, float, float]


def focal_px_from_deg_per_px(deg_per_px: float) -> float:
    """Focal length in pixels of a pinhole whose central pixel spans ``deg_per_px`` degrees.

    ``f_px = 1 / tan(deg_per_px)`` (docs/design.md). 0.0246°/px gives 2329.1 px.
    """
    if not (deg_per_px > 0.0 and math.isfinite(deg_per_px)):
        raise ValueError(f"deg_per_px = {deg_per_px}: must be a positive number of degrees")
    return 1.0 / math.tan(math.radians(deg_per_px))


def camera_position(distance_m: float, tilt_rad: float = 0.0) -> np.ndarray:
    """Camera centre ``d (sin θ, 0, cos θ)``: tilted from +Z towards +X, in metres."""
    return distance_m * np.array([math.sin(tilt_rad), 0.0, math.cos(tilt_rad)])


def light_position(distance_m: float, tilt_rad: float = 0.0) -> np.ndarray:
    """Light centre ``d (−sin θ, 0, cos θ)``: tilted from +Z towards −X, in metres."""
    return distance_m * np.array([-math.sin(tilt_rad), 0.0, math.cos(tilt_rad)])


def camera_basis(position: ArrayLike, target: ArrayLike = (0.0, 0.0, 0.0),
                 world_up: ArrayLike = (0.0, 1.0, 0.0)) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal camera frame ``(right, up, forward)``.

    ``forward`` points from ``position`` to ``target``; ``up`` is ``world_up`` with its
    component along ``forward`` removed; ``right = forward × up``.

    Raises
    ------
    ValueError
        When ``forward`` is parallel to ``world_up`` (no image up direction).
    """
    p = np.asarray(position, dtype=np.float64)
    fwd = np.asarray(target, dtype=np.float64) - p
    fwd = fwd / np.linalg.norm(fwd)
    wu = np.asarray(world_up, dtype=np.float64)
    up = wu - np.dot(wu, fwd) * fwd
    norm = np.linalg.norm(up)
    if norm < 1e-12:
        raise ValueError("camera looks along its up vector; choose another world_up")
    up = up / norm
    right = np.cross(fwd, up)
    return right, up, fwd


def pixel_offsets(x: ArrayLike, y: ArrayLike, width: int, height: int) -> Tuple[np.ndarray, np.ndarray]:
    """Image-plane offsets ``(u, v)`` in pixels from the principal point: u right, v up."""
    u = np.asarray(x, dtype=np.float64) - 0.5 * (width - 1)
    v = 0.5 * (height - 1) - np.asarray(y, dtype=np.float64)
    return u, v


def pixel_rays(width: int, height: int, f_px: float, x: Optional[ArrayLike] = None,
               y: Optional[ArrayLike] = None) -> np.ndarray:
    """Camera-frame ray directions ``(u, v, f_px)`` (not normalized), shape (..., 3).

    Components are along (right, up, forward). Without ``x``/``y`` the rays go through the
    centres of all pixels, shape (height, width, 3), row 0 = top of the image.
    """
    if x is None or y is None:
        y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    u, v = pixel_offsets(x, y, width, height)
    return np.stack(np.broadcast_arrays(u, v, np.full_like(u, f_px)), axis=-1)


def rays_to_world(rays_cam: ArrayLike, basis: Tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """Rotate camera-frame rays (right, up, forward components) into world coordinates."""
    r = np.asarray(rays_cam, dtype=np.float64)
    right, up, fwd = basis
    return r[..., 0:1] * right + r[..., 1:2] * up + r[..., 2:3] * fwd


def plane_points(camera: ArrayLike, rays_world: ArrayLike) -> np.ndarray:
    """Points where rays from ``camera`` hit the plane z = 0, (..., 3); NaN if they miss."""
    c = np.asarray(camera, dtype=np.float64)
    r = np.asarray(rays_world, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -c[2] / r[..., 2]
    t = np.where(t > 0.0, t, np.nan)
    return c + t[..., None] * r


def half_vectors(points: ArrayLike, camera: ArrayLike, light: ArrayLike) -> np.ndarray:
    """Half-vectors ``v̂ + l̂`` (not normalized) at surface ``points`` (..., 3).

    ``camera`` and ``light`` broadcast against ``points`` (one position, or one per
    sample: light-area samples have shape (..., 3)).
    """
    p = np.asarray(points, dtype=np.float64)
    v = np.asarray(camera, dtype=np.float64) - p
    l = np.asarray(light, dtype=np.float64) - p
    v = v / np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    l = l / np.sqrt(np.sum(l * l, axis=-1, keepdims=True))
    return v + l


def flat_points(width: int, height: int, deg_per_px: float, distance_m: float,
                x: Optional[ArrayLike] = None, y: Optional[ArrayLike] = None,
                camera_tilt_rad: float = 0.0) -> np.ndarray:
    """Points on the plane z = 0 seen by pixels (x, y) of the capture camera, (..., 3) in m.

    Without ``x``/``y``: every pixel centre, shape (height, width, 3).
    """
    cam = camera_position(distance_m, camera_tilt_rad)
    rays = rays_to_world(pixel_rays(width, height, focal_px_from_deg_per_px(deg_per_px), x, y),
                         camera_basis(cam))
    return plane_points(cam, rays)


def flat_tan2(width: int, height: int, deg_per_px: float, distance_m: float,
              light: Optional[ArrayLike] = None, normal: ArrayLike = (0.0, 0.0, 1.0),
              x: Optional[ArrayLike] = None, y: Optional[ArrayLike] = None,
              camera_tilt_rad: float = 0.0) -> np.ndarray:
    """tan²φ of the half-vector with respect to the sample normal, per pixel (paper Fig. 9).

    Parameters
    ----------
    width, height, deg_per_px
        The camera (pixel count and angle of the central pixel in degrees).
    distance_m
        Camera distance from the origin (m).
    light
        Light position (m), broadcasting against the pixels' points (so a light-area sample
        axis can be appended). ``None``: co-located with the camera (the paper's setup).
    normal
        Sample normal (need not be unit); +Z for a level sample.
    x, y
        Pixel coordinates (see module docstring); default every pixel centre.

    Returns
    -------
    ndarray
        tan²φ from components. For the co-located camera straight above a level sample this
        is ``(u² + v²) / f_px²``: φ of a pixel is its viewing angle.
    """
    cam = camera_position(distance_m, camera_tilt_rad)
    pts = flat_points(width, height, deg_per_px, distance_m, x, y, camera_tilt_rad)
    if light is None:
        h = cam - pts  # co-located: h ∝ v exactly, no normalization needed
    else:
        h = half_vectors(pts, cam, light)
    n = np.asarray(normal, dtype=np.float64)
    if n[0] == 0.0 and n[1] == 0.0:
        return tan2_from_components(h[..., 0], h[..., 1], h[..., 2])
    return tan2_about(h, n)


def normal_from_peak(width: int, height: int, deg_per_px: float, distance_m: float,
                     peak_xy: Tuple[float, float], light: Optional[ArrayLike] = None) -> np.ndarray:
    """Unit sample normal that puts the specular peak at pixel ``peak_xy``.

    At the peak the half-vector equals the normal (to first order the sample's tilt moves
    the seen point negligibly, ~d·tilt² in height), so ``n = ĥ(peak)``.
    """
    cam = camera_position(distance_m)
    pts = flat_points(width, height, deg_per_px, distance_m, np.array(peak_xy[0]), np.array(peak_xy[1]))
    h = cam - pts if light is None else half_vectors(pts, cam, light)
    return h / np.linalg.norm(h)


# --------------------------------------------------------------------------- quadrature

def footprint_offsets(order: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Legendre product rule over one pixel: offsets (dx, dy) in px and weights.

    ``order`` nodes per axis on [−½, ½] (exact for polynomials of degree 2·order − 1 in
    each axis); ``order = 1`` is the pixel centre alone. Weights sum to 1 (box average).
    """
    nodes, w = np.polynomial.legendre.leggauss(max(int(order), 1))
    dx, dy = np.meshgrid(0.5 * nodes, 0.5 * nodes, indexing="xy")
    ww = np.outer(w, w) / 4.0
    return dx.ravel(), dy.ravel(), ww.ravel()


def disk_rule(rings: int, angles: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area-uniform quadrature on the unit disk: points (a, b) and weights summing to 1.

    Gauss–Legendre in ρ² (so each ring carries equal area per weight) times ``angles``
    equally spaced angles, staggered by half a step from ring to ring. One ring of four
    points at ρ = √½ already integrates the second moments exactly (the blur's variance).
    """
    u, wu = np.polynomial.legendre.leggauss(max(int(rings), 1))
    rho = np.sqrt(0.5 * (u + 1.0))
    wr = 0.5 * wu
    k = np.arange(max(int(angles), 1))
    a, b, w = [], [], []
    for i, (r, wi) in enumerate(zip(rho, wr)):
        ang = 2.0 * math.pi * (k + 0.5 * (i % 2)) / len(k)
        a.append(r * np.cos(ang))
        b.append(r * np.sin(ang))
        w.append(np.full(len(k), wi / len(k)))
    return np.concatenate(a), np.concatenate(b), np.concatenate(w)


def light_samples(center: ArrayLike, radius_m: float, rings: int, angles: int,
                  shape: str = "disk") -> Tuple[np.ndarray, np.ndarray]:
    """Sample points (K, 3) and weights (K,) over a round light of radius ``radius_m``.

    ``"disk"``: a flat disc centred at ``center`` facing the origin. ``"sphere"``: a
    uniformly bright sphere, which from the sample looks like the disc through its centre
    of radius ``r / √(1 − (r/d)²)`` (same cone of directions, half-angle ``asin(r/d)``).
    Equal area weights: over a light of ~0.2° the cosines and 1/distance² weighting vary
    by < 1e-5, far below what the fit resolves. ``radius_m = 0`` gives the point light.
    """
    c = np.asarray(center, dtype=np.float64)
    if radius_m <= 0.0:
        return c[None, :], np.ones(1)
    d = float(np.linalg.norm(c))
    if shape == "sphere":
        if radius_m >= d:
            raise ValueError(f"light radius {radius_m} m ≥ its distance {d} m")
        radius_m = radius_m / math.sqrt(1.0 - (radius_m / d) ** 2)
    elif shape != "disk":
        raise ValueError(f"light shape {shape!r}: use 'disk' or 'sphere'")
    # Any orthonormal pair spanning the disc's plane (perpendicular to the line to the origin).
    e1, e2, _ = camera_basis(c, world_up=(0.0, 1.0, 0.0) if abs(c[1]) < 0.9 * d else (1.0, 0.0, 0.0))
    a, b, w = disk_rule(rings, angles)
    pts = c + radius_m * (a[:, None] * e1 + b[:, None] * e2)
    return pts, w
