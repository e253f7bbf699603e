"""PNG plots of a roughness result (paper Figs. 5–7), with matplotlib's Agg backend.

* ``deviation.png`` — the height-deviation map in µm (Fig. 5);
* ``normals.png`` — the distribution of normals about n0 on a Lambert equal-area
  hemisphere (a 2-D histogram, so millions of normals plot quickly; Fig. 6);
* ``shaded.png`` — the surface shaded by its normals, Lambertian, light 45° above the
  horizon from azimuth 135° (upper left) (Fig. 7).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..util.atomic import atomic_path
from ..util.errors import UrushiInputError
from .model import RoughnessResult

PLOTS = ("deviation", "normals", "shaded")


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(5.6, 4.6), dpi=110)


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def _extent_um(res: RoughnessResult) -> list[float]:
    ny, nx = res.deviation.shape
    dx, dy = res.settings["pitch_m"]
    return [0.0, nx * dx * 1e6, ny * dy * 1e6, 0.0]


def equal_area(normals: np.ndarray, n0: tuple[float, float, float]) -> np.ndarray:
    """Lambert azimuthal equal-area coordinates of unit normals about ``n0``: ``(N, 2)``.

    Radius 2 sin(θ/2) with θ the angle from n0 (so r = √2 at 90°); axes follow x, y of
    the map after rotating n0 onto +z.
    """
    a = np.asarray(n0, dtype=np.float64)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(a, z)
    s, c = np.linalg.norm(v), float(a @ z)
    if s < 1e-15:
        rot = np.eye(3)
    else:  # Rodrigues rotation of n0 onto +z
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + vx + vx @ vx * ((1 - c) / s ** 2)
    m = normals @ rot.T
    theta = np.arctan2(np.hypot(m[:, 0], m[:, 1]), m[:, 2])
    phi = np.arctan2(m[:, 1], m[:, 0])
    r = 2 * np.sin(theta / 2)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def plot_deviation(res: RoughnessResult, path: Path) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    im = ax.imshow(res.deviation * 1e6, extent=_extent_um(res), cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, label="height deviation (µm)")
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    ax.set_title(f"Height deviation ({res.settings['detrend']}), Sq = {res.Sq_m * 1e9:.3g} nm")
    return _save(fig, path)


def plot_normals(res: RoughnessResult, path: Path) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    n = res.normals[res.normal_mask]
    xy = equal_area(n, res.n0)
    # Half-width: enough for 4 R (or the full hemisphere), in equal-area radius units.
    reach = min(math.sqrt(2.0), max(4 * 2 * math.sin(math.asin(min(res.R, 1.0)) / 2), 1e-6))
    h, edges, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=121, range=[[-reach, reach], [-reach, reach]])
    scale = 180 / math.pi  # small angles: equal-area radius ≈ θ (rad)
    im = ax.imshow(np.log10(h.T + 1), origin="lower", cmap="magma",
                   extent=[-reach * scale, reach * scale, -reach * scale, reach * scale])
    fig.colorbar(im, ax=ax, label="log10(1 + normals per bin)")
    t = np.linspace(0, 2 * math.pi, 200)
    ring = 2 * math.sin(math.asin(min(res.R, 1.0)) / 2) * scale
    ax.plot(ring * np.cos(t), ring * np.sin(t), color="cyan", lw=1, label=f"θ = asin R = {res.asin_R_deg:.2f}°")
    ax.legend(loc="upper right", fontsize="small")
    ax.set_xlabel("equal-area x about n0 (≈ degrees)")
    ax.set_ylabel("equal-area y about n0 (≈ degrees)")
    ax.set_title(f"Normals ({res.settings['estimator']}), R = {res.R:.4g}, N = {res.n_valid}")
    return _save(fig, path)


def plot_shaded(res: RoughnessResult, path: Path) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    el, az = math.radians(45.0), math.radians(135.0)
    light = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    shade = np.clip(np.einsum("ijk,k->ij", np.nan_to_num(res.normals), light), 0.0, None)
    shade[~res.normal_mask] = np.nan
    ax.imshow(shade, extent=_extent_um(res), cmap="gray", interpolation="nearest")
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    ax.set_title("Shaded by normals, light 45° above the surface")
    return _save(fig, path)


def plot_all(res: RoughnessResult, folder: str | os.PathLike) -> dict[str, Path]:
    """Write ``deviation.png``, ``normals.png`` and ``shaded.png`` into ``folder`` (created)."""
    if res.normals is None or res.deviation is None:
        raise UrushiInputError("plots: the result was computed with keep_arrays=False; recompute with arrays")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return {"deviation": plot_deviation(res, folder / "deviation.png"),
            "normals": plot_normals(res, folder / "normals.png"),
            "shaded": plot_shaded(res, folder / "shaded.png")}
