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

import floors_heightmap as F
import peers as P
from urushi.core.heightmap import statistics as N_stats

#: Grids of the floor comparison (issue 17: the targets are stated at 2001²).
FLOOR_SIZES = (501, 1001, 2001)
REAL_SCANS = Path(__file__).resolve().parents[1] / "tests" / "data" / "realdata" / "heightmaps"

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


def _timed(fn, *args, **kwargs) -> tuple[float, object]:
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t, out


def _peak_bytes(fn, *args, **kwargs) -> int:
    tracemalloc.start()
    try:
        fn(*args, **kwargs)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def floor_rows(repeats: int) -> list[dict]:
    """``roughness()`` against its floor, interleaved rounds in one process, medians (issue 17)."""
    rows = []
    for size in FLOOR_SIZES:
        surf = S.random_surface((size, size), target_R=S.PAPER_R["lacquer C"], correlation_length=20e-6, seed=7)
        hm = heightmap.make_heightmap(surf.z, surf.pitch)
        for est, floor in (("pca", F.pca_floor), ("gradient", F.gradient_floor)):
            t_floor, t_full = [], []
            for _ in range(max(3, repeats if size <= 1001 else 3)):
                t, _ = _timed(floor, surf.z, surf.pitch)
                t_floor.append(t)
                t, res = _timed(heightmap.roughness, hm, normals=est, keep_arrays=True)
                t_full.append(t)
            inner, ref = res.normals[1:-1, 1:-1], floor(res.deviation, surf.pitch)  # the floor on the same heights
            angle = float(np.max(np.arctan2(np.linalg.norm(np.cross(inner, ref), axis=-1),
                                            np.einsum("...i,...i->...", inner, ref))))
            peak = _peak_bytes(heightmap.roughness, hm, normals=est, keep_arrays=False)
            rows.append({"label": "pca k=6" if est == "pca" else est, "n": size, "t_floor": statistics.median(t_floor),
                         "t_full": statistics.median(t_full), "angle": angle, "bytes_per_point": peak / size ** 2,
                         "rounds": len(t_full)})
            if est == "pca":
                rows[-1]["peer"] = _open3d_row(surf, res)
    return rows


def _open3d_row(surf: S.Surface, res) -> dict:
    """Open3D's KNN = 6 normals on the same heights, once: time, R and the RMS angle to Urushi's normals."""
    seconds, normals, label = P.timed_or_reason("open3d_normals", res.deviation, list(surf.pitch), 6)
    if normals is None:
        return {"label": label}
    inner = (slice(1, -1), slice(1, -1))
    ok = np.ones(res.deviation.shape, bool)
    return {"label": label, "seconds": seconds, "R": N_stats.spread(normals, ok, unit=True).R,
            "angle_deg": _angle_rms_deg(normals[inner], res.normals[inner], ok[inner])}


def _exponent(rows: list[dict], key: str) -> float:
    pts = np.log([r["n"] ** 2 for r in rows])
    return float(np.polyfit(pts, np.log([r[key] for r in rows]), 1)[0])


def floor_section(repeats: int) -> list[str]:
    rows = floor_rows(repeats)
    lines = ["", "### `roughness()` against its floor (issue 17)", "",
             "Floors (`benchmarks/floors_heightmap.py`): pca = the closed-form 3 × 3 covariance of the k = 6 stencil and "
             "its analytic smallest eigenvector at every interior point; gradient = central differences and unit "
             "normals; both band by band, no masks, detrend or statistics. `roughness()` (plane detrend, normals, R "
             "with R_u/R_v, Sdq, Sq/Sa, the noise estimate and, for pca, the tie range) runs in the same process, "
             "interleaved with its floor; times are medians of the rounds. Angle = largest angle between its normals "
             "and the floor's applied to the same detrended heights (interior). Peak = tracemalloc peak of `roughness(keep_arrays=False)` per grid point. "
             "Targets: ratio ≤ 2, angle ≤ 1e-12 rad, ≤ 80 B/point.", "",
             "| estimator | grid | floor (s) | roughness() (s) | ratio | max angle (rad) | peak (B/point) | rounds |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['n']}² | {r['t_floor']:.3f} | {r['t_full']:.3f} | "
                     f"{r['t_full'] / r['t_floor']:.2f} | {r['angle']:.1e} | {r['bytes_per_point']:.0f} | {r['rounds']} |")
    lines += ["", "Peer: Open3D `estimate_normals` (KNN = 6, the same k) on the detrended heights as a point cloud, "
              "one run per grid; R from its normals with Urushi's statistics, RMS angle to Urushi's pca normals "
              "(interior):", "", "| peer | grid | time (s) | × floor | × roughness() | R | RMS angle to Urushi (°) |",
              "|---|---|---:|---:|---:|---:|---:|"]
    for r in (r for r in rows if "peer" in r):
        p = r["peer"]
        lines.append(f"| {p['label']} | {r['n']}² | — | — | — | — | — |" if "seconds" not in p else
                     f"| {p['label']} | {r['n']}² | {p['seconds']:.3f} | {p['seconds'] / r['t_floor']:.1f} | "
                     f"{p['seconds'] / r['t_full']:.1f} | {p['R']:.5f} | {p['angle_deg']:.3f} |")
    lines += ["", "Growth with size (time ∝ points^e, fitted over the three grids): " + ", ".join(
        f"{label}: floor e = {_exponent(sel, 't_floor'):.2f}, roughness() e = {_exponent(sel, 't_full'):.2f}"
        for label in ("pca k=6", "gradient") for sel in [[r for r in rows if r["label"] == label]]) + "."]
    return lines + real_scan_lines()


def real_scan_lines() -> list[str]:
    """The largest real scan in tests/data/realdata that Urushi reads: load and roughness() time, memory."""
    for path in sorted(REAL_SCANS.glob("*"), key=lambda p: p.stat().st_size, reverse=True):
        try:
            t_load, hm = _timed(heightmap.load, path)
        except Exception:  # noqa: BLE001 - a format this build does not read: try the next largest
            continue
        t_r, res = _timed(heightmap.roughness, hm, keep_arrays=False)
        peak = _peak_bytes(heightmap.roughness, hm, keep_arrays=False)
        ny, nx = hm.shape
        return ["", f"Real scan: `{path.name}` ({path.stat().st_size / 1e6:.2f} MB, {nx} × {ny} points, "
                    f"{hm.n_valid} valid), the largest shared scan this build reads.", "",
                "| step | time (s) | peak (MiB) | R | R_tie_range |", "|---|---|---|---|---|",
                f"| load | {t_load:.3f} | — | — | — |",
                f"| roughness() pca k=6, plane | {t_r:.3f} | {peak / 2 ** 20:.0f} | {res.R:.5f} | "
                f"{res.R_tie_range[0]:.5f} – {res.R_tie_range[1]:.5f} |"]
    return ["", "Real scan: none readable in tests/data/realdata/heightmaps."]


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
    lines += floor_section(repeats)
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    print(run(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."), 3))
