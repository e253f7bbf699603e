"""Synthetic textured surfaces with exact normals, the truths of the texture maps (issue 19, docs/maps.md).

``graded``
    Roughness that changes across the scan: z = a(x)·h(x, y) + a mesoscale wave, h a periodic
    Gaussian random surface (:func:`~.surfaces.random_surface`) of R = 1 in the small-slope
    sense, a(x) running linearly from ``R_left`` to ``R_right``. The spread within a window at
    column x is a(x) (the term a′·h is below 1e-3 of it for the defaults): the R map must follow it.
``brushed``
    Brushed metal: grooves along ``angle_deg`` (from +x towards +y), a random profile across
    them (many sinusoids, wavelengths 4–40 pitches, random phases), plus a weak isotropic fine
    texture; the largest spread is across the grooves, at ``angle_deg`` + 90°.

``two_scale``
    A periodic tile with Gaussian slopes at a fine and a coarse scale: the surface of the check of
    the maps against the geometry (docs/maps.md).

All return a :class:`~.surfaces.Surface` whose ``normals`` are those of the continuous surface
(analytic gradient), and whose ``description`` states the truth.
"""

from __future__ import annotations

import math

import numpy as np

from ..heightmap.normals import slopes_to_normals
from .surfaces import PAPER_PITCH, Surface, coordinates, random_surface, scale_to_R


def graded(shape: tuple[int, int] = (128, 256), pitch: tuple[float, float] = PAPER_PITCH,
           R_left: float = 0.02, R_right: float = 0.08, correlation_length: float = 6e-6,
           meso_slope: float = 0.0, meso_wavelength: float = 256e-6, seed: int = 0) -> Surface:
    """Roughness graded along x (module docstring), plus an optional mesoscale wave along x.

    Parameters
    ----------
    R_left, R_right
        Spread of the fine texture at the first and last column.
    correlation_length
        Of the fine texture, metres.
    meso_slope, meso_wavelength
        Slope amplitude and wavelength (metres) of z += A sin(2πx/Λ), A = slope·Λ/2π.

    The truth at given columns: :func:`graded_truth`.
    """
    h = random_surface(shape, pitch, 1e-3, correlation_length, seed)
    unit = 1e3  # h scaled to R = 1 in the small-slope limit: its slopes times a give R ≈ a
    z_h = h.z * unit
    hx, hy = -h.normals[..., 0] / h.normals[..., 2] * unit, -h.normals[..., 1] / h.normals[..., 2] * unit
    x, _ = coordinates(shape, pitch)
    width = (shape[1] - 1) * pitch[0]
    a = R_left + (R_right - R_left) * x / width
    k = 2.0 * math.pi / meso_wavelength
    amp = meso_slope / k
    z = a * z_h + amp * np.sin(k * x)
    zx = (R_right - R_left) / width * z_h + a * hx + meso_slope * np.cos(k * x)
    zy = a * hy
    return Surface(z=z, pitch=(float(pitch[0]), float(pitch[1])), normals=slopes_to_normals(zx, zy),
                   mask=np.ones(shape, bool),
                   description={"kind": "graded", "R_left": R_left, "R_right": R_right,
                                "correlation_length_m": correlation_length, "meso_slope": meso_slope,
                                "meso_wavelength_m": meso_wavelength, "seed": seed, "columns": shape[1],
                                "pitch_x_m": float(pitch[0])})


def graded_truth(surface: Surface, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The truth of a :func:`graded` surface at ``columns``: the fine texture's spread a(x) and the
    mesoscale wave's slope along x.

    Examples
    --------
    >>> graded_truth(graded((32, 64), R_left=0.02, R_right=0.06), np.array([0, 63]))[0].round(3).tolist()
    [0.02, 0.06]
    """
    d, col = surface.description, np.asarray(columns, dtype=np.float64)
    a = d["R_left"] + (d["R_right"] - d["R_left"]) * col / (d["columns"] - 1)
    k = 2.0 * math.pi / d["meso_wavelength_m"]
    return a, d["meso_slope"] * np.cos(k * col * d["pitch_x_m"])


def brushed(shape: tuple[int, int] = (192, 192), pitch: tuple[float, float] = PAPER_PITCH, angle_deg: float = 30.0,
            target_R: float = 0.06, fine_fraction: float = 0.15, n_waves: int = 48, seed: int = 0) -> Surface:
    """Brushed-metal-like grooves along ``angle_deg`` (module docstring) with exact normals.

    Parameters
    ----------
    angle_deg
        Direction of the grooves from +x towards +y.
    target_R
        R of the whole surface (exact normals).
    fine_fraction
        Share of the slope variance in the isotropic fine texture (the rest is across the grooves).

    Examples
    --------
    >>> s = brushed((64, 64), angle_deg=0.0)
    >>> round(s.R_exact, 4), s.description["spread_angle_deg"]
    (0.06, 90.0)
    """
    rng = np.random.default_rng(seed)
    x, y = coordinates(shape, pitch)
    b = math.radians(angle_deg)
    across = -x * math.sin(b) + y * math.cos(b)       # coordinate perpendicular to the grooves
    lam = np.geomspace(4.0, 40.0, n_waves) * min(pitch)
    q = 2.0 * math.pi / lam
    amp = 1.0 / q                                      # equal slope amplitude per wave
    phase = rng.uniform(0.0, 2.0 * math.pi, n_waves)
    z_g = np.zeros(shape)
    s_g = np.zeros(shape)                              # d z_g / d across
    for a_i, q_i, p_i in zip(amp, q, phase):
        z_g += a_i * np.sin(q_i * across + p_i)
        s_g += a_i * q_i * np.cos(q_i * across + p_i)
    fine = random_surface(shape, pitch, 1e-3, 3.0 * min(pitch), seed + 1)
    fx, fy = (-fine.normals[..., i] / fine.normals[..., 2] for i in (0, 1))
    rms_g, rms_f = float(np.sqrt(np.mean(s_g ** 2))), float(np.sqrt(np.mean(fx ** 2 + fy ** 2)))
    wg, wf = math.sqrt(1.0 - fine_fraction) / rms_g, math.sqrt(fine_fraction) / rms_f
    zx = wg * s_g * -math.sin(b) + wf * fx
    zy = wg * s_g * math.cos(b) + wf * fy
    s = scale_to_R(zx, zy, target_R)
    z = s * (wg * z_g + wf * fine.z)
    return Surface(z=z, pitch=(float(pitch[0]), float(pitch[1])), normals=slopes_to_normals(s * zx, s * zy),
                   mask=np.ones(shape, bool),
                   description={"kind": "brushed", "angle_deg": angle_deg, "target_R": target_R,
                                "fine_fraction": fine_fraction, "seed": seed,
                                "spread_angle_deg": (angle_deg + 90.0) % 180.0})


def two_scale(shape: tuple[int, int] = (256, 256), pitch: tuple[float, float] = PAPER_PITCH,
              R_micro: float = 0.025, micro_length: float = 12e-6, R_meso: float = 0.025,
              meso_length: float = 120e-6, seed: int = 3) -> Surface:
    """A periodic tile with a fine and a coarse Gaussian texture (:func:`~.surfaces.random_surface` each):
    the surface of the geometry-vs-maps check, whose normals are Gaussian at both scales, as Beckmann's.

    Examples
    --------
    >>> s = two_scale((64, 64), micro_length=8e-6, meso_length=40e-6)
    >>> 0.03 < s.R_exact < 0.04
    True
    """
    micro = random_surface(shape, pitch, R_micro, micro_length, seed)
    meso = random_surface(shape, pitch, R_meso, meso_length, seed + 1)
    zx = sum(-s.normals[..., 0] / s.normals[..., 2] for s in (micro, meso))
    zy = sum(-s.normals[..., 1] / s.normals[..., 2] for s in (micro, meso))
    return Surface(z=micro.z + meso.z, pitch=(float(pitch[0]), float(pitch[1])), normals=slopes_to_normals(zx, zy),
                   mask=np.ones(shape, bool),
                   description={"kind": "two-scale", "R_micro": R_micro, "micro_length_m": micro_length,
                                "R_meso": R_meso, "meso_length_m": meso_length, "seed": seed})
