"""Synthetic height maps with exact analytic normals (tests, benchmarks, ``urushi demo``).

Every generator returns a :class:`Surface`: heights in metres on a regular grid (row j is
y = j·dy, column i is x = i·dx), the pitch, the *exact* unit normals of the continuous
surface at the grid points, and a validity mask. ``Surface.R_exact`` is R (paper eq. 7)
evaluated on those exact normals — the truth that estimators are compared with.

Laser effects (:func:`with_laser`) add white height noise and drop-outs to the heights but
leave the exact normals those of the noiseless surface, so estimator bias from noise can
be measured. All random generators are deterministic for a given seed.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from ..heightmap.normals import slopes_to_normals
from ..heightmap.statistics import spread

#: R measured by the paper (§3.2) on its samples, used only as targets for synthetic look-alikes.
PAPER_R: dict[str, float] = {"lacquer C": 0.0554, "lacquer D": 0.1062, "acrylic": 0.0310, "PVC": 0.0740}
#: The paper's scan: 251 × 251 points at 2 µm pitch.
PAPER_SHAPE = (251, 251)
PAPER_PITCH = (2e-6, 2e-6)


@dataclasses.dataclass(frozen=True)
class Surface:
    """A synthetic height map with its exact normals (all lengths in metres)."""

    z: np.ndarray
    pitch: tuple[float, float]
    normals: np.ndarray
    mask: np.ndarray
    description: dict[str, Any]

    @property
    def R_exact(self) -> float:
        """R of the exact normals over the valid points (eq. 7)."""
        return spread(self.normals[self.mask]).R


def coordinates(shape: tuple[int, int], pitch: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` in metres of every grid point, each of ``shape`` (ny, nx)."""
    ny, nx = shape
    return np.meshgrid(np.arange(nx) * pitch[0], np.arange(ny) * pitch[1])


def _surface(z: np.ndarray, zx: np.ndarray, zy: np.ndarray, pitch: tuple[float, float], **description: Any) -> Surface:
    return Surface(z=z, pitch=(float(pitch[0]), float(pitch[1])), normals=slopes_to_normals(zx, zy),
                   mask=np.ones(z.shape, bool), description=description)


def sinusoids(shape: tuple[int, int] = PAPER_SHAPE, pitch: tuple[float, float] = PAPER_PITCH,
              components: Sequence[tuple[float, float, float, float]] = ((0.1e-6, 100e-6, 0.0, 0.0),
                                                                          (0.07e-6, 150e-6, 60.0, 1.0)),
              offset: float = 0.0) -> Surface:
    """Sum of plane waves z = offset + Σ A sin(k·r + φ), exact gradient Σ A k cos(k·r + φ).

    The default wavelengths are 50 and 75 pitches: at 2πh/λ the central-difference slope
    error is (kh)²/6, 0.26 % at 50 pitches (0.7 % at 30).

    ``components``: ``(amplitude_m, wavelength_m, direction_deg, phase_rad)``, direction
    measured from +x towards +y.
    """
    x, y = coordinates(shape, pitch)
    z = np.full(x.shape, float(offset))
    zx, zy = np.zeros_like(z), np.zeros_like(z)
    for amp, lam, direction, phase in components:
        kx = 2 * math.pi / lam * math.cos(math.radians(direction))
        ky = 2 * math.pi / lam * math.sin(math.radians(direction))
        arg = kx * x + ky * y + phase
        z += amp * np.sin(arg)
        zx += amp * kx * np.cos(arg)
        zy += amp * ky * np.cos(arg)
    return _surface(z, zx, zy, pitch, kind="sinusoids", components=[list(c) for c in components], offset=offset)


def spherical_cap(shape: tuple[int, int] = PAPER_SHAPE, pitch: tuple[float, float] = PAPER_PITCH,
                  radius: float = 5e-3) -> Surface:
    """Top of a sphere of ``radius`` centred over the grid centre: z = √(ρ² − r²) − ρ.

    Exact normals (x − cx, y − cy, z + ρ)/ρ; ``radius`` must exceed the grid's half diagonal.
    """
    x, y = coordinates(shape, pitch)
    x = x - x.mean()
    y = y - y.mean()
    r2 = x * x + y * y
    if r2.max() >= radius * radius:
        raise ValueError(f"spherical_cap: radius {radius} m is smaller than the grid's half diagonal")
    h = np.sqrt(radius * radius - r2)
    # z = h − ρ computed as −r²/(h + ρ): no cancellation for a shallow cap.
    return _surface(-r2 / (h + radius), -x / h, -y / h, pitch, kind="spherical cap", radius_m=radius)


def tilted_plane(shape: tuple[int, int] = PAPER_SHAPE, pitch: tuple[float, float] = PAPER_PITCH,
                 tilt_deg: float = 10.0, azimuth_deg: float = 0.0, offset: float = 0.0) -> Surface:
    """Plane whose normal is tilted ``tilt_deg`` from +z towards azimuth ``azimuth_deg``."""
    x, y = coordinates(shape, pitch)
    t = math.tan(math.radians(tilt_deg))
    gx, gy = -t * math.cos(math.radians(azimuth_deg)), -t * math.sin(math.radians(azimuth_deg))
    z = offset + gx * x + gy * y
    return _surface(z, np.full(z.shape, gx), np.full(z.shape, gy), pitch, kind="tilted plane",
                    tilt_deg=tilt_deg, azimuth_deg=azimuth_deg)


def scale_to_R(zx: np.ndarray, zy: np.ndarray, target_R: float) -> float:
    """The factor s for which the normals of the slopes s·(zx, zy) have R = ``target_R`` (eq. 7).

    R is nearly proportional to the amplitude for small slopes: iterate s ← s·target/R(s).

    Examples
    --------
    >>> round(scale_to_R(np.array([0.1, -0.1]), np.zeros(2), 0.05), 6)
    0.500626
    """
    s = 1.0
    for _ in range(200):
        r = spread(slopes_to_normals(s * zx, s * zy).reshape(-1, 3)).R
        if abs(r / target_R - 1.0) < 1e-12:
            break
        s *= target_R / r
    return s


def random_surface(shape: tuple[int, int] = PAPER_SHAPE, pitch: tuple[float, float] = PAPER_PITCH,
                   target_R: float = 0.05, correlation_length: float = 20e-6, seed: int = 0) -> Surface:
    """Periodic Gaussian random surface scaled so that its exact R equals ``target_R``.

    White noise filtered by exp(−(q ℓ)²/8) (a Gaussian autocorrelation of length ℓ ≈
    ``correlation_length``). The surface is a trigonometric polynomial, so its spectral
    derivatives are its exact gradient at the grid points.
    """
    ny, nx = shape
    rng = np.random.default_rng(seed)
    qx = 2 * math.pi * np.fft.rfftfreq(nx, pitch[0])
    qy = 2 * math.pi * np.fft.fftfreq(ny, pitch[1])
    QX, QY = np.meshgrid(qx, qy)
    filt = np.exp(-(QX ** 2 + QY ** 2) * correlation_length ** 2 / 8)
    filt[:, -1] = 0.0 if nx % 2 == 0 else filt[:, -1]  # Nyquist terms have no unique derivative
    if ny % 2 == 0:
        filt[ny // 2, :] = 0.0
    spec = np.fft.rfft2(rng.standard_normal(shape)) * filt
    z = np.fft.irfft2(spec, s=shape)
    zx = np.fft.irfft2(1j * QX * spec, s=shape)
    zy = np.fft.irfft2(1j * QY * spec, s=shape)
    s = scale_to_R(zx, zy, target_R)
    return _surface(s * z, s * zx, s * zy, pitch, kind="random", target_R=target_R,
                    correlation_length_m=correlation_length, seed=seed)


def paper_like(sample: str, shape: tuple[int, int] = PAPER_SHAPE, pitch: tuple[float, float] = PAPER_PITCH,
               correlation_length: float = 20e-6, seed: int = 0) -> Surface:
    """A random surface whose exact R is the paper's measured R of ``sample`` (see :data:`PAPER_R`)."""
    if sample not in PAPER_R:
        raise KeyError(f"unknown sample {sample!r}; the paper gives R for {', '.join(PAPER_R)}")
    surf = random_surface(shape, pitch, PAPER_R[sample], correlation_length, seed)
    return dataclasses.replace(surf, description={**surf.description, "sample": sample, "synthetic": True})


def with_laser(surface: Surface, noise_sigma: float = 0.0, dropout_fraction: float = 0.0, seed: int = 1) -> Surface:
    """Add white height noise σz (metres) and random drop-outs (NaN heights, mask False).

    The exact normals stay those of the noiseless surface.
    """
    rng = np.random.default_rng(seed)
    z = surface.z + noise_sigma * rng.standard_normal(surface.z.shape)
    mask = surface.mask & (rng.random(surface.z.shape) >= dropout_fraction)
    z = np.where(mask, z, np.nan)
    return dataclasses.replace(surface, z=z, mask=mask,
                               description={**surface.description, "noise_sigma_m": noise_sigma,
                                            "dropout_fraction": dropout_fraction, "laser_seed": seed})


def normals_on_cone(theta: float, n: int = 360, axis: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``n`` unit normals at exactly angle ``theta`` (radians) from ``axis``, evenly spread in azimuth.

    Their mean direction is ``axis``, so R = sin θ exactly (eq. 7).
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    phi = 2 * math.pi * np.arange(n) / n
    return (math.cos(theta) * a[None, :] + math.sin(theta) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v))
