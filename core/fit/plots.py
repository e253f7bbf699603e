"""Plots of a flat fit: the profile with fitted curves (paper Fig. 13) and E(i) (Fig. 12).

Drawn with matplotlib's Agg canvas directly (no pyplot, safe inside Blender), saved
atomically as PNG.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import List

import numpy as np

from ..util.atomic import atomic_path
from ..util.errors import UrushiDependencyError
from .flat import FlatFit


def _figure():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise UrushiDependencyError("matplotlib is needed for plots; install it with `pip install matplotlib`") from exc
    fig = Figure(figsize=(6.4, 4.4), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def plot_profile(res: FlatFit, path: str | os.PathLike) -> Path:
    """Radial profile (black) against φ in degrees with the fitted model (red) and the
    other models of the comparison (thin lines), as in the paper's Fig. 13."""
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    phi = np.degrees(res.curves.profile_phi)
    prof = res.curves.profile
    ax.errorbar(phi, prof.mean, yerr=np.nan_to_num(prof.sem), fmt="o", ms=2.5, color="black", lw=0.6,
                label="HDR profile (bin mean ± s.e.)")
    for name, pred in (res.curves.comparison_fits or {}).items():
        if name != res.model:
            ax.plot(phi, pred, lw=0.9, ls="--", label=f"{name} (free amplitude)")
    ax.plot(phi, res.curves.profile_fit, color="red", lw=1.6,
            label=f"{res.model}: m = {res.m:.5g} ± {res.m_stderr:.2g}")
    ax.set_xlabel("φ, angle from the specular peak (°)")
    ax.set_ylabel("intensity (image units)")
    opts = [f"{res.amplitude_mode} amplitude", "offset" if res.linear.offset else "no offset",
            "light model" if res.setup.light_model else "point light",
            "pixel footprint" if res.setup.footprint else "point pixels"]
    ax.set_title(f"Flat fit, {res.method}: RMSE {res.rmse:.3g}\n{', '.join(opts)}", fontsize="medium")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_grid(res: FlatFit, path: str | os.PathLike) -> Path:
    """E(i) of the paper's grid m = 1/i (eq. 12), with its minimum, as in Fig. 12."""
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(res.grid.curve_i, res.grid.curve_E, "-o", ms=2.5, color="black", lw=0.8)
    ax.plot([res.grid.grid_i], [res.grid.E_min], "o", color="red", ms=6,
            label=f"minimum i = {res.grid.grid_i} (m = {res.grid.grid_m:.6g}), E = {res.grid.E_min:.4g}")
    ax.set_xlabel("i  (m = 1/i)")
    ax.set_ylabel("E = Σ w (I − f)²")
    ax.set_yscale("log" if res.grid.curve_E.max() > 30 * max(res.grid.E_min, 1e-300) else "linear")
    ax.set_title("Grid search of eq. 12", fontsize="medium")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(path))


def write_plots(res: FlatFit, folder: str | os.PathLike, stem: str = "fit_flat") -> List[Path]:
    """Write ``STEM_profile.png`` and (for Beckmann/GGX) ``STEM_grid.png`` into ``folder``."""
    folder = Path(folder)
    out = [plot_profile(res, folder / f"{stem}_profile.png")]
    if res.grid.curve_i is not None and res.grid.grid_i is not None and math.isfinite(res.grid.E_min or math.nan):
        out.append(plot_grid(res, folder / f"{stem}_grid.png"))
    return out
