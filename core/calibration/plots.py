"""The R–m calibration plot (paper Fig. 14): samples, the line of eq. 13 and its bands.

Drawn with matplotlib's Agg canvas directly (no pyplot, no global backend change, so it is
safe inside Blender) and saved atomically as PNG.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ..util.atomic import atomic_path
from .regression import Calibration


def plot_calibration(cal: Calibration, path: str | os.PathLike, *, level: float = 0.95,
                     extra_points: Sequence[tuple[str, float, float]] = (),
                     title: str | None = None, dpi: int = 120) -> Path:
    """Save the R–m scatter with the regression line and its bands as PNG.

    Parameters
    ----------
    cal
        The calibration; its ``R_data``/``m_data`` (if any) are drawn as points with their
        ``labels``. Without data (e.g. :data:`~urushi.core.calibration.regression.PAPER`) only the line
        is drawn, over R = 0 … 0.45, with a note that the paper's points are not published.
        The m axis stops just below 0: negative m is not a roughness.
    path
        Output PNG file (written atomically).
    level
        Probability of the confidence and prediction bands (when available).
    extra_points
        ``(label, R, m)`` drawn as hollow markers (e.g. predictions), not part of the fit.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    R = np.asarray(cal.R_data, dtype=np.float64)
    m = np.asarray(cal.m_data, dtype=np.float64)
    xs = [R] + [np.array([p[1]]) for p in extra_points]
    known = np.concatenate(xs) if any(x.size for x in xs) else np.array([0.0, 0.45])
    lo, hi = float(known.min()), float(known.max())
    pad = 0.08 * (hi - lo if hi > lo else 1.0)
    grid = np.linspace(max(0.0, lo - pad), hi + pad, 200)
    band = cal.band(grid, level)

    fig = Figure(figsize=(6.0, 5.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if cal.intervals_available:
        ax.fill_between(grid, band["prediction_low"], band["prediction_high"], color="tab:blue",
                        alpha=0.15, lw=0, label=f"{100 * level:.0f} % prediction band")
        ax.fill_between(grid, band["confidence_low"], band["confidence_high"], color="tab:blue",
                        alpha=0.30, lw=0, label=f"{100 * level:.0f} % confidence band")
    ax.plot(grid, band["m"], color="tab:blue", lw=1.8,
            label=f"m = {cal.c0:.4g} + {cal.c1:.4g}·R  (r = {cal.r:.4f}, {cal.method})")
    if R.size:
        ax.plot(R, m, "o", color="black", ms=5, label=f"samples (n = {cal.n})")
        for label, x, y in zip(cal.labels, R, m):
            ax.annotate(label, (x, y), xytext=(4, 4), textcoords="offset points", fontsize="x-small")
    for label, x, y in extra_points:
        ax.plot([x], [y], "o", mfc="none", color="tab:red", ms=7)
        ax.annotate(label, (x, y), xytext=(4, -10), textcoords="offset points", fontsize="x-small", color="tab:red")
    if not cal.intervals_available:
        reason = ("paper's data not published: no bands" if cal.source == "paper"
                  else "n < 3: no bands")
        ax.text(0.02, 0.97, reason, transform=ax.transAxes, va="top", fontsize="small", color="0.3")
    ax.axhline(0.0, color="0.6", lw=0.6)
    # m < 0 is not a roughness: cut the line and bands at a sliver below 0 (predictions clamp there).
    top = ax.get_ylim()[1]
    ax.set_ylim(-0.03 * top, top)
    ax.set_xlabel("R (laser roughness: std. dev. of surface normals, eq. 7)")
    ax.set_ylabel("m (Beckmann roughness, eq. 10)")
    ax.set_title(title or f"R–m calibration (eq. 13), source: {cal.source}", fontsize="medium")
    ax.grid(True, alpha=0.3)
    # Outside the axes, so that it never hides a sample.
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    return path
