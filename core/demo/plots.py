"""The demo's figures (PNG, Agg): one panel per sample where the paper shows one figure each.

Height maps (Fig. 5), normal distributions (Fig. 6), HDR images, HDR profiles with the
Beckmann fit (Fig. 13), E(i) of the paper's grid (Fig. 12), the R–m calibration with the
paper's line (Fig. 14), and recovered against true values.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import hdr
from ..calibration import regression
from ..util.atomic import atomic_path
from ..heightmap.plots import equal_area

_COLS = 4


def _grid(n: int, width: float = 3.0, height: float = 2.7):
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    rows = max(1, math.ceil(n / _COLS))
    cols = min(n, _COLS)
    fig = Figure(figsize=(width * cols, height * rows), dpi=100)
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(n)]
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def height_maps(runs: Sequence, path: Path) -> Path:
    """Detrended height deviation (µm) of every scan; drop-outs white."""
    fig, axes = _grid(len(runs))
    for ax, s in zip(axes, runs):
        res = s.roughness
        dev = np.where(res.normal_mask | np.isfinite(res.deviation), res.deviation, np.nan) * 1e6
        ny, nx = dev.shape
        dx, dy = res.settings["pitch_m"]
        im = ax.imshow(dev, cmap="viridis", interpolation="nearest", extent=[0, nx * dx * 1e6, ny * dy * 1e6, 0])
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03, label="µm")
        ax.set_title(f"{s.sample.name}: Sq = {res.Sq_m * 1e9:.0f} nm", fontsize=9)
        ax.set_xlabel("x (µm)", fontsize=8)
        ax.tick_params(labelsize=7)
    return _save(fig, path)


def normal_distributions(runs: Sequence, path: Path) -> Path:
    """Normals about n0 on an equal-area disc (≈ degrees), log counts; ring at asin R."""
    fig, axes = _grid(len(runs))
    reach_deg = 4.0 * max(math.degrees(math.asin(min(s.roughness.R, 1.0))) for s in runs)
    for ax, s in zip(axes, runs):
        res = s.roughness
        xy = np.degrees(equal_area(res.normals[res.normal_mask], res.n0))
        h, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=81, range=[[-reach_deg, reach_deg]] * 2)
        ax.imshow(np.log10(h.T + 1), origin="lower", cmap="magma",
                  extent=[-reach_deg, reach_deg, -reach_deg, reach_deg])
        t = np.linspace(0, 2 * math.pi, 200)
        ring = res.asin_R_deg
        ax.plot(ring * np.cos(t), ring * np.sin(t), color="cyan", lw=0.8)
        ax.set_title(f"{s.sample.name}: R = {res.R:.4f} (true {s.R_true:.4f})", fontsize=9)
        ax.set_xlabel("about n0 (≈ °)", fontsize=8)
        ax.tick_params(labelsize=7)
    return _save(fig, path)


def hdr_images(runs: Sequence, path: Path) -> Path:
    """log10 of the merged HDR luminance (relative to the white standard)."""
    fig, axes = _grid(len(runs))
    for ax, s in zip(axes, runs):
        img = hdr.read(s.hdr_file)
        lum = img.rgb.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
        im = ax.imshow(np.log10(np.maximum(lum, 1e-4)), cmap="inferno", interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03, label="log10 Y")
        ax.set_title(f"{s.sample.name}: {len(s.raw_files)} DNG frames", fontsize=9)
        ax.set_axis_off()
    return _save(fig, path)


def hdr_profiles(runs: Sequence, path: Path) -> Path:
    """Radial profile of each HDR highlight against φ, with the fitted Beckmann curve (log scale)."""
    fig, axes = _grid(len(runs))
    for ax, s in zip(axes, runs):
        f = s.fit
        phi = np.degrees(f.curves.profile_phi)
        ax.semilogy(phi, f.curves.profile.mean, "k.", ms=2.5, label="HDR profile")
        ax.semilogy(phi, f.curves.profile_fit, "r-", lw=1.2, label=f"Beckmann m = {f.m:.4g}")
        ax.set_title(f"{s.sample.name}: m = {f.m:.4g} (true {s.m_true:.4g})", fontsize=9)
        ax.set_xlabel("φ (degrees)", fontsize=8)
        ax.set_ylabel("relative to white", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def grid_errors(runs: Sequence, path: Path) -> Path:
    """The paper's E(i) over the grid m = 1/i (eq. 12) around each minimum."""
    fig, axes = _grid(len(runs))
    for ax, s in zip(axes, runs):
        f = s.fit
        if f.grid.curve_i is None or len(f.grid.curve_i) == 0:
            ax.set_title(f"{s.sample.name}: no grid", fontsize=9)
            continue
        ax.plot(f.grid.curve_i, f.grid.curve_E, "b-", lw=1)
        ax.plot([f.grid.grid_i], [f.grid.E_min], "ro", ms=4)
        ax.set_title(f"{s.sample.name}: i = {f.grid.grid_i} → m = {f.grid.grid_m:.4g}", fontsize=9)
        ax.set_xlabel("i (m = 1/i)", fontsize=8)
        ax.set_ylabel("E(i)", fontsize=8)
        ax.tick_params(labelsize=7)
    return _save(fig, path)


def calibration(cal: regression.Calibration, runs: Sequence, path: Path,
                extra: Sequence[tuple[str, float, float]] = ()) -> Path:
    """Recovered (R, m) with the fitted line and band, the paper's line, the true pairs."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0), dpi=100)
    ax = fig.add_subplot()
    R = np.linspace(0.0, 0.3, 200)
    band = cal.band(R)
    ax.fill_between(R, band["prediction_low"], band["prediction_high"], color="tab:blue", alpha=0.15,
                    label="95 % prediction band (recovered)")
    ax.plot(R, band["m"], "b-", label=f"recovered: m = {cal.c0:.4f} + {cal.c1:.4f}·R")
    paper = regression.PAPER
    ax.plot(R, paper.c0 + paper.c1 * R, "k--", label=f"paper (eq. 13): m = {paper.c0} + {paper.c1}·R")
    ax.plot([s.R_true for s in runs], [s.m_true for s in runs], "o", mfc="none", mec="0.4", label="true (R, m)")
    ax.plot(cal.R_data, cal.m_data, "b.", ms=8, label="recovered (R, m)")
    for s in runs:
        ax.annotate(s.sample.name, (s.roughness.R, s.fit.m), fontsize=7, xytext=(4, -9), textcoords="offset points")
    for label, r, m in extra:
        ax.plot([r], [m], "r^", ms=8, label=label)
    ax.set_xlim(0.0, 0.3)
    ax.set_ylim(-0.001, 0.025)
    ax.set_xlabel("R (laser: std-dev of normals, eq. 7)")
    ax.set_ylabel("m (Beckmann, HDR fit)")
    ax.set_title("R–m calibration (SYNTHETIC samples)")
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path)


def recovered_vs_true(runs: Sequence, path: Path) -> Path:
    """Relative error of R and m per sample (recovered / true − 1, per cent)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.4), dpi=100)
    ax = fig.add_subplot()
    x = np.arange(len(runs))
    eR = [100 * (s.roughness.R / s.R_true - 1) for s in runs]
    em = [100 * (s.fit.m / s.m_true - 1) for s in runs]
    ax.bar(x - 0.2, eR, 0.4, label="R (laser, PCA k = 6)")
    ax.bar(x + 0.2, em, 0.4, label="m (HDR fit)")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels([s.sample.name for s in runs], fontsize=8)
    ax.set_ylabel("recovered / true − 1 (%)")
    ax.set_title("Recovered against true values")
    ax.legend(fontsize=8)
    return _save(fig, path)


def to_srgb8(rgb: np.ndarray, white: float | None = None) -> np.ndarray:
    """Linear RGB → 8-bit sRGB for viewing: divided by ``white`` (default: the 99.5th
    percentile of the brightest channel), clipped, sRGB transfer curve."""
    lin = np.asarray(rgb, dtype=np.float64)[..., :3]
    scale = white if white is not None else max(float(np.percentile(lin.max(axis=-1), 99.5)), 1e-12)
    x = np.clip(lin / scale, 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(255 * srgb).astype(np.uint8)


def save_rgb(rgb: np.ndarray, path: Path, white: float | None = None) -> Path:
    """Save a linear RGB image as an sRGB PNG (see :func:`to_srgb8`)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.image as mpimg

    with atomic_path(path) as tmp:
        mpimg.imsave(tmp, to_srgb8(rgb, white), format="png")
    return path


def montage(images: Sequence[np.ndarray], labels: Sequence[str], path: Path, white: float | None = None) -> Path:
    """Linear RGB renders side by side with captions, one common exposure (``white``)."""
    fig, axes = _grid(len(images), 2.6, 2.8)
    common = white if white is not None else max(float(np.percentile(np.asarray(im)[..., :3].max(axis=-1), 99.5))
                                                 for im in images)
    for ax, im, label in zip(axes, images, labels):
        ax.imshow(to_srgb8(im, common), interpolation="nearest")
        ax.set_title(label, fontsize=8)
        ax.set_axis_off()
    return _save(fig, path)
