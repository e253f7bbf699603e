"""Normal estimators for R: error against analytic normals versus time and peak memory.

Surfaces: periodic Gaussian random surfaces (exact normals from spectral derivatives) with
R_exact = 0.0554 (the paper's lacquer C) and correlation length 20 µm at 2 µm pitch; at
251² also with 20 nm of laser noise. Times are the normal estimation alone (``estimate``)
and the whole ``roughness()`` call; peak memory is tracemalloc's peak during ``roughness()``.
"""

from __future__ import annotations

import math
import statistics
import time
import tracemalloc
from pathlib import Path

import numpy as np

from urushi.core import heightmap
from urushi.core.util.atomic import atomic_path
from urushi.core.heightmap import normals as N
from urushi.core.synthetic import surfaces as S

CASES = (("pca", 6), ("pca", 9), ("gradient", 6), ("plane3x3", 6))
SIZES = (251, 1001, 2001)


def _label(est: str, k: int) -> str:
    return f"pca k={k}" if est == "pca" else est


def _angle_rms_deg(n: np.ndarray, exact: np.ndarray, ok: np.ndarray) -> float:
    a, b = n[ok], exact[ok]
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return math.degrees(math.sqrt(np.mean(np.arctan2(cross, np.einsum("ij,ij->i", a, b)) ** 2)))


def _row(surf: S.Surface, est: str, k: int, repeats: int) -> dict:
    mask = np.isfinite(surf.z)
    z = np.where(mask, surf.z - np.nanmean(surf.z), np.nan)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        n, ok = N.estimate(z, mask, surf.pitch, est, k)
        times.append(time.perf_counter() - t)
    tracemalloc.start()
    t = time.perf_counter()
    res = heightmap.roughness(surf.z, surf.pitch, detrend="none", normals=est, k=k, keep_arrays=False)
    t_full = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    exact = surf.R_exact
    return {"label": _label(est, k), "n": surf.z.shape[0], "R": res.R, "R_exact": exact,
            "rel_err": res.R / exact - 1, "angle_rms": _angle_rms_deg(n, surf.normals, ok & surf.mask),
            "t_est": statistics.median(times), "t_full": t_full, "peak_mib": peak / 2 ** 20,
            "repeats": repeats, "noise_corrected": res.R_noise_corrected}


def run(plot_dir: Path, repeats: int) -> str:
    rows = []
    for size in SIZES:
        surf = S.random_surface((size, size), target_R=S.PAPER_R["lacquer C"], correlation_length=20e-6, seed=7)
        reps = repeats if size <= 251 else 1  # keeps `make bench` of this module near 2 minutes
        rows += [_row(surf, est, k, reps) for est, k in CASES]
    noisy = S.with_laser(S.random_surface((251, 251), target_R=S.PAPER_R["lacquer C"], correlation_length=20e-6,
                                          seed=7), noise_sigma=20e-9)
    noisy_rows = [_row(noisy, est, k, repeats) for est, k in CASES]

    lines = ["## Height maps: normal estimators for R (`bench_heightmap`)", "",
             "Random surface, R_exact = 0.0554 (lacquer C), correlation length 20 µm, pitch 2 µm, detrend none. "
             "Error = R / R_exact − 1 and the RMS angle between estimated and exact normals; time of the "
             "estimator alone (median of the stated repeats) and of one whole `roughness()` call, which also "
             "estimates the noise, Sdq and the statistics; peak = tracemalloc peak of that call (numpy buffers, "
             "not the interpreter). The machine is shared: compare rows of one run only.", "",
             "| estimator | grid | R | R error | normal error (° RMS) | estimator (s) | roughness() (s) | peak (MiB) | repeats |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['n']}² | {r['R']:.5f} | {100 * r['rel_err']:+.2f} % | {r['angle_rms']:.3f} | "
                     f"{r['t_est']:.3f} | {r['t_full']:.3f} | {r['peak_mib']:.0f} | {r['repeats']} |")
    lines += ["", "With 20 nm white height noise at 251² (R_exact of the noiseless surface 0.0554): noise "
                  "inflates R by ≈ √G·σz; the noise-corrected estimate removes it to first order.", "",
              "| estimator | R | R error | noise-corrected R | its error | estimator (s) |", "|---|---|---|---|---|---|"]
    for r in noisy_rows:
        nc = r["noise_corrected"]
        lines.append(f"| {r['label']} | {r['R']:.5f} | {100 * r['rel_err']:+.2f} % | {nc:.5f} | "
                     f"{100 * (nc / r['R_exact'] - 1):+.2f} % | {r['t_est']:.3f} |")

    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.8), dpi=100)
    ax1, ax2 = fig.subplots(1, 2)
    for est, k in CASES:
        sel = [r for r in rows if r["label"] == _label(est, k)]
        ax1.loglog([r["n"] ** 2 for r in sel], [r["t_est"] for r in sel], "o-", label=_label(est, k))
        ax2.semilogx([r["t_est"] for r in sel], [abs(100 * r["rel_err"]) for r in sel], "o-", label=_label(est, k))
    ax1.set_xlabel("points")
    ax1.set_ylabel("estimator time (s)")
    ax1.legend(fontsize=8)
    ax2.set_xlabel("estimator time (s)")
    ax2.set_ylabel("|R error| (%)")
    ax2.set_title("error vs time (clean surface)")
    fig.tight_layout()
    with atomic_path(plot_dir / "heightmap_estimators.png") as tmp:
        fig.savefig(tmp, format="png")
    lines += ["", "![estimators](benchmarks/heightmap_estimators.png)"]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    print(run(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."), 3))
