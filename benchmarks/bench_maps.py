"""Texture maps (issue 19, docs/maps.md): what ``urushi maps`` costs, and the maps against the geometry.

Scan: `core.synthetic.textured.two_scale`, 256 × 256 at 2 µm (0.51 mm, the paper's scan
size), fine texture R 0.025 (ℓ 12 µm), coarse R 0.025 (ℓ 120 µm), periodic. Maps: W = 102 µm (the default),
`gradient` normals, `m_from="geometric"`, coating m_c = 0.01 in quadrature. Check (flat capture,
one pixel = one tile, 0.3°/px, 96 × 96 px, Cycles CPU, direct light): (a) the tile as instanced smooth
micro-geometry (65 536 vertices per tile) under the coating, (b) the flat plane with the normal and m maps;
both highlights fitted with `fit_flat`. Times: one render each (Cycles on this machine's CPU), one
`make_maps` call (median of the repeats).
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

COAT = 0.01
CASES = (  # (label, tile points, W µm, fine ℓ µm, coarse ℓ µm, image px, °/px, samples)
    ("bpy test size", 96, 24.0, 10.0, 40.0, 48, 0.4, 64),
    ("full: 0.5 mm scan", 256, 102.0, 12.0, 120.0, 96, 0.3, 256),
)


def _maps(n: int, window_um: float, micro: float, meso: float, repeats: int):
    from urushi.core.heightmap import make_heightmap
    from urushi.core.maps import make_maps
    from urushi.core.synthetic import textured

    s = textured.two_scale((n, n), micro_length=micro * 1e-6, meso_length=meso * 1e-6)
    hm = make_heightmap(s.z, s.pitch)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ms = make_maps(hm, window_m=window_um * 1e-6, tileable="periodic", normals="gradient", m_from="geometric",
                       coat_m=COAT)
        times.append(time.perf_counter() - t0)
    return s, ms, statistics.median(times)


def run(plot_dir: Path, repeats: int) -> str:
    try:
        import bpy
    except ImportError:
        return "## Texture maps (`bench_maps`)\n\nNot run: needs the bpy module (run `make bench`, which uses .venv).\n"
    from urushi.addon import maps_check
    from urushi.core.maps import files

    rows, pictures = [], None
    for label, n, window, micro, meso, width, dpp, samples in CASES:
        s, ms, t_maps = _maps(n, window, micro, meso, max(1, min(repeats, 3)))
        with tempfile.TemporaryDirectory() as tmp:
            files.write(ms, Path(tmp))
            bpy.ops.wm.read_factory_settings(use_empty=True)
            c = maps_check.geometry_vs_maps(tmp, ms.height, s.pitch, COAT, width=width, deg_per_px=dpp, samples=samples)
        geo, mp = c["geometry"], c["maps"]
        expected = math.hypot(ms.separation["R_total"], COAT)
        sep = ms.separation
        rows.append(f"| {label} | {n}² | {sep['R_total']:.4f} | {sep['R_meso']:.4f} | {sep['R_micro']:.4f} | "
                    f"{100 * sep['conservation_defect']:+.3f} | {expected:.4f} | {geo.m:.4f} ± {geo.m_stderr:.4f} | "
                    f"{mp.m:.4f} | {100 * (c['m_ratio'] - 1):+.2f} | {100 * c['profile_rmse']:.1f} | "
                    f"{100 * c['image_rmse']:.1f} | {geo.seconds:.2f} | {mp.seconds:.2f} | {1000 * t_maps:.0f} |")
        pictures = c
    figure = _plot(pictures, plot_dir / "maps_check.png")
    sweep = _window_sweep()
    return "\n".join([
        "## Texture maps (`bench_maps`)", "",
        __doc__.split("\n\n", 1)[1].strip(), "",
        "| case | tile | R_total | R_meso | R_micro | R² defect (%) | √(R² + m_c²) | m (a) geometry | m (b) maps | "
        "(b)/(a) − 1 (%) | profile RMSE (% peak) | image RMSE (% peak) | render (a) (s) | render (b) (s) | "
        "make_maps (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "The RMSE is mostly the geometry's own sampling noise: each of its pixels averages a whole tile of "
        "micro-facets with a finite number of samples, while the maps render averages smooth lobes.", "",
        f"![geometry vs maps]({plot_dir.name}/{figure.name})", "",
        "What W does (the full-size scan, periodic): the split moves, the sum stays (docs/maps.md).", "",
        "| W (µm) | R_meso | R_micro | R² defect (%) | mean m (eq. 13) |", "|---|---|---|---|---|", *sweep, ""])


def _window_sweep() -> list[str]:
    from urushi.core.heightmap import make_heightmap
    from urushi.core.maps import make_maps
    from urushi.core.synthetic import textured

    s = textured.two_scale((256, 256), micro_length=12e-6, meso_length=120e-6)
    hm = make_heightmap(s.z, s.pitch)
    rows = []
    for window_um in (10.0, 30.0, 102.0, 200.0, 400.0):
        ms = make_maps(hm, window_m=window_um * 1e-6)
        sep = ms.separation
        rows.append(f"| {window_um:g} | {sep['R_meso']:.4f} | {sep['R_micro']:.4f} | "
                    f"{100 * sep['conservation_defect']:+.3f} | {ms.statistics['m']['mean']:.5f} |")
    return rows


def _plot(c, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from urushi.core.util.atomic import atomic_path

    a, b = c["geometry"].image, c["maps"].image
    fig = Figure(figsize=(10.5, 3.4), dpi=100)
    FigureCanvasAgg(fig)
    top = float(max(a.max(), b.max()))
    for i, (img, title) in enumerate(((a, f"(a) geometry, m = {c['geometry'].m:.4f} ({c['geometry'].seconds:.1f} s)"),
                                      (b, f"(b) maps, m = {c['maps'].m:.4f} ({c['maps'].seconds:.1f} s)"))):
        ax = fig.add_subplot(1, 3, i + 1)
        ax.imshow(img, cmap="magma", vmin=0.0, vmax=top)
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    ax = fig.add_subplot(1, 3, 3)
    row = a.shape[0] // 2
    x = (np.arange(a.shape[1]) - (a.shape[1] - 1) / 2) * c["deg_per_px"]
    ax.plot(x, a[row - 1:row + 1].mean(0) / top, label="(a) geometry")
    ax.plot(x, b[row - 1:row + 1].mean(0) / top, label="(b) maps")
    ax.set_xlabel("angle from the peak (deg)")
    ax.set_ylabel("relative radiance")
    ax.set_title(f"central profile, RMSE {100 * c['profile_rmse']:.1f} % of the peak", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
