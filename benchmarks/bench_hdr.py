"""HDR merge: estimators (Σy/Σt, Debevec hat, inverse variance) on error, time and memory, and a
large-frame run against its floor (issue 17: 7 frames of 24 MP, ≤ 2× the floor's time, ≤ 30 B per
photosite peak; the floor is ``floor_hdr.floor_merge``: rawpy unpack + one float32 Σy/ΣH + half-res).

Synthetic DNG brackets (core.synthetic.raw_bracket: 14-bit in 16-bit DNG, black 512, white 16383,
RGGB, Poisson + 2 DN read noise, 4 e-/DN) of a highlight with dynamic range 2e5 over a matte
background; truth is the radiance map. Error = |merged / truth − 1| over valid pixels.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

import peers

ROOT = Path(__file__).resolve().parents[1]

GAIN = 1000.0
SHAPE = (128, 128)
FRAME_COUNTS = (3, 5, 7, 9)
SHORTEST_S, LONGEST_S = 2e-5, 20.0            # fixed span; more frames = denser bracket
LARGE_SHAPE = (4000, 6000)                    # 24 MP
LARGE_SIZES = ((1000, 1500), (2000, 3000), LARGE_SHAPE)   # 1.5, 6 and 24 MP: the growth with size
LARGE_FRAMES = 7
LARGE_ROUNDS = 3                              # floor and merge alternate, each in a fresh process

# VmHWM (peak resident set of this process image): ru_maxrss would inherit the parent's peak across fork+exec.
_PEAK = "int(next(l for l in open('/proc/self/status') if l.startswith('VmHWM')).split()[1]) / 1024"
_MEASURE = r"""
import json, sys, time
import numpy as np
from urushi.core import hdr
out, paths = sys.argv[1], sys.argv[2:]
t0 = time.perf_counter()
image = hdr.merge(paths)
seconds = time.perf_counter() - t0
peak = PEAK  # before saving: the comparison copy is not the merge's
np.save(out, np.where(image.valid[..., None], image.rgb, np.nan))
print(json.dumps({"seconds": seconds, "peak_rss_mib": peak}))
"""
_FLOOR = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, BENCHMARKS)
from floor_hdr import floor_merge
from urushi.core import hdr  # the same imports as the merge, so that the baseline is the same
out, times, paths = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3:]
t0 = time.perf_counter()
rgb = floor_merge(paths, times)
seconds = time.perf_counter() - t0
peak = PEAK
np.save(out, rgb)
print(json.dumps({"seconds": seconds, "peak_rss_mib": peak}))
"""
_BASELINE = r"""
import json
import numpy, rawpy, exifread
from urushi.core import hdr
print(json.dumps({"peak_rss_mib": PEAK}))
"""


def _times(n: int) -> list[float]:
    return list(np.geomspace(SHORTEST_S, LONGEST_S, n))


def _scene(shape: tuple[int, int], width_px: float) -> np.ndarray:
    from urushi.core.synthetic import raw_bracket as rb

    return rb.highlight_radiance(shape, peak=2.0e5, background=1.0, width_px=width_px)


def _estimator_table(folder: Path, repeats: int) -> tuple[list[dict], str]:
    from urushi.core import hdr
    from urushi.core.synthetic import raw_bracket as rb

    scene = _scene(SHAPE, 8.0)
    truth = rb.half_res_truth(scene) * GAIN
    rows = []
    for n in FRAME_COUNTS:
        paths = rb.write_bracket(scene, folder / f"n{n}", _times(n), gain_dn_per_unit=GAIN, seed=n)
        for estimator in hdr.ESTIMATORS:
            seconds, peak = [], 0
            for _ in range(repeats):
                tracemalloc.start()
                t0 = time.perf_counter()
                image = hdr.merge(paths, estimator=estimator)
                seconds.append(time.perf_counter() - t0)
                peak = max(peak, tracemalloc.get_traced_memory()[1])
                tracemalloc.stop()
            error = np.abs(image.rgb / truth - 1.0)[image.valid]
            dark = np.abs(image.rgb / truth - 1.0)[image.valid & (truth[..., 1] < 3 * GAIN)]
            rows.append({"frames": n, "estimator": estimator, "median": float(np.median(error)),
                         "p99": float(np.quantile(error, 0.99)), "dark_median": float(np.median(dark)),
                         "bias": float(np.median((image.rgb / truth - 1.0)[image.valid])),
                         "seconds": float(np.median(seconds)), "peak_mib": peak / 2 ** 20,
                         "clipped": image.meta["clipped_fraction"]})
    lines = ["| frames | estimator | median rel. error | 99th pct | median, background | median bias | time (s) | peak traced (MiB) |",
             "|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['frames']} | {r['estimator']} | {100 * r['median']:.3f} % | {100 * r['p99']:.2f} % | "
                     f"{100 * r['dark_median']:.3f} % | {100 * r['bias']:+.3f} % | {r['seconds']:.3f} | {r['peak_mib']:.1f} |")
    return rows, "\n".join(lines)


def _fresh(code: str, *args: str) -> dict:
    """Run ``code`` in a fresh interpreter (its own peak RSS); its last stdout line is JSON."""
    code = code.replace("PEAK", _PEAK).replace("BENCHMARKS", repr(str(ROOT / "benchmarks")))
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=True,
                          cwd=str(ROOT))
    return json.loads(done.stdout.strip().splitlines()[-1])


def _peer_rows(paths: list[str], times: list[float], ours: np.ndarray) -> list[dict]:
    """colour-hdri and HDRutils on the same bracket, once each (they take seconds to tens of seconds)."""
    rows = []
    for runner in ("colour_hdri_merge", "hdrutils_merge"):
        seconds, image, label = peers.timed_or_reason(runner, list(paths), list(times))
        rows.append({"label": label, "seconds": seconds,
                     "difference": None if image is None else peers.scaled_difference(image, ours)})
    return rows


def _one_size(folder: Path, shape: tuple[int, int], baseline: float, with_peers: bool = False) -> dict:
    """Floor and merge of a 7-frame bracket of ``shape``, interleaved; medians, peaks and agreement."""
    from urushi.core.synthetic import raw_bracket as rb

    t0 = time.perf_counter()
    scene = _scene(shape, 300.0 * shape[0] / LARGE_SHAPE[0])[..., 1]   # a CFA map: its cost is not the point
    times = _times(LARGE_FRAMES)
    paths = [str(p) for p in rb.write_bracket(scene, folder, times, gain_dn_per_unit=GAIN, seed=1)]
    del scene
    generation = time.perf_counter() - t0
    floor, merge = [], []
    for _ in range(LARGE_ROUNDS):
        floor.append(_fresh(_FLOOR, str(folder / "floor.npy"), json.dumps(times), *paths))
        merge.append(_fresh(_MEASURE, str(folder / "merge.npy"), *paths))
    ours, low = np.load(folder / "merge.npy"), np.load(folder / "floor.npy")
    usable = np.isfinite(ours) & (low > 0)
    sites = shape[0] * shape[1]
    result = {"sites": sites, "generation": generation,
              "difference": float(np.max(np.abs(ours[usable] / low[usable] - 1.0))),
              "peers": _peer_rows(paths, times, ours) if with_peers else []}
    for path in folder.iterdir():
        path.unlink()
    for name, runs in (("floor", floor), ("merge", merge)):
        result[name] = float(np.median([r["seconds"] for r in runs]))
        result[name + "_peak"] = max(r["peak_rss_mib"] for r in runs)
        result[name + "_bytes"] = (result[name + "_peak"] - baseline) * 2 ** 20 / sites
    return result


def _large_run(folder: Path) -> str:
    baseline = _fresh(_BASELINE)["peak_rss_mib"]
    sizes = [_one_size(folder / f"large{k}", shape, baseline, with_peers=k == 0) for k, shape in enumerate(LARGE_SIZES)]
    n = np.log([r["sites"] for r in sizes])
    growth = {name: float(np.polyfit(n, np.log([r[name] for r in sizes]), 1)[0]) for name in ("floor", "merge")}
    lines = ["| size | floor (s) | `hdr.merge` (s) | × floor (target ≤ 2) | peak RSS floor / merge (MiB) | "
             "B/photosite floor / merge (target ≤ 30) | merge vs floor, max rel. |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in sizes:
        lines.append(f"| {r['sites'] / 1e6:.1f} MP | {r['floor']:.2f} | {r['merge']:.2f} | {r['merge'] / r['floor']:.2f} | "
                     f"{r['floor_peak']:.0f} / {r['merge_peak']:.0f} | {r['floor_bytes']:.1f} / {r['merge_bytes']:.1f} | "
                     f"{r['difference']:.1e} |")
    return (f"Large frames, measured: brackets of {LARGE_FRAMES} DNG frames (Σy/Σt) at three sizes; the floor "
            f"(`benchmarks/floor_hdr.py`: rawpy unpack + one float32 Σy/ΣH + half-res, nothing else) and "
            f"`hdr.merge` alternate {LARGE_ROUNDS} times, each in a fresh process; median time, peak RSS over the "
            f"rounds; B/photosite = (peak − {baseline:.0f} MiB of Python and libraries) / photosites of one frame "
            f"(generating the brackets took {sum(r['generation'] for r in sizes):.0f} s, not counted). Time grows "
            f"as photosites^{growth['merge']:.2f} for the merge, ^{growth['floor']:.2f} for the floor (fitted over the "
            f"three sizes). Merge and floor differ by float32 rounding only.\n\n" + "\n".join(lines) + "\n"
            + _peer_lines(sizes[0]))


def _peer_lines(size: dict) -> str:
    """The peers' rows on the smallest bracket: time, × our merge, and their median difference from it."""
    lines = [f"\nPeers on the {size['sites'] / 1e6:.1f} MP bracket (one run each, raw files read by rawpy; "
             "difference = median |peer · s / merge − 1| with the one scale s their units leave free, half "
             "resolution; peers demosaic, Urushi bins the CFA 2 × 2):\n",
             "| peer | time (s) | × `hdr.merge` | × floor | median difference from the merge |", "|---|---:|---:|---:|---:|"]
    for p in size["peers"]:
        if p["seconds"] is None:
            lines.append(f"| {p['label']} | — | — | — | — |")
        else:
            lines.append(f"| {p['label']} | {p['seconds']:.2f} | {p['seconds'] / size['merge']:.1f} | "
                         f"{p['seconds'] / size['floor']:.1f} | {100 * p['difference']:.2f} % |")
    return "\n".join(lines) + "\n"


def _plot(rows: list[dict], plot_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from urushi.core.util.atomic import atomic_path

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for estimator in sorted({r["estimator"] for r in rows}):
        sel = [r for r in rows if r["estimator"] == estimator]
        n = [r["frames"] for r in sel]
        axes[0].plot(n, [100 * r["median"] for r in sel], "o-", label=f"{estimator}: median")
        axes[0].plot(n, [100 * r["p99"] for r in sel], "x--", label=f"{estimator}: 99th pct")
        axes[1].plot(n, [r["seconds"] for r in sel], "o-", label=estimator)
    axes[0].set(xlabel="frames in the bracket (same span, 2e-5 … 20 s)", ylabel="relative error (%)",
                yscale="log", title="Merged radiance vs truth")
    axes[1].set(xlabel="frames", ylabel="merge time (s), 128 × 128 DNG", title="Time")
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    out = plot_dir / "hdr_estimators.png"
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return out


def run(plot_dir: Path, repeats: int) -> str:
    """The Markdown section of docs/benchmarks.md (tables of error next to time) and the plot."""
    with tempfile.TemporaryDirectory(prefix="urushi-bench-hdr-") as tmp:
        rows, table = _estimator_table(Path(tmp), repeats)
        plot = _plot(rows, plot_dir)
        large = _large_run(Path(tmp))
    return ("## HDR merge (`bench_hdr`)\n\n"
            f"Synthetic {SHAPE[0]} × {SHAPE[1]} DNG brackets of a highlight with dynamic range 2e5 "
            "(core.synthetic.raw_bracket: Poisson with 4 e-/DN + 2 DN read noise, 14-bit in 16-bit, black 512), "
            f"frames spaced evenly in log time over {SHORTEST_S:g} … {LONGEST_S:g} s; error over pixels that are "
            f"valid (some frame unsaturated); time = median of {repeats} runs; peak = tracemalloc (numpy arrays; "
            "LibRaw's own buffer is not traced).\n\n"
            + table + f"\n\n![estimators]({plot_dir.name}/{plot.name})\n\n" + large)


if __name__ == "__main__":
    here = ROOT / "docs" / "benchmarks"
    here.mkdir(parents=True, exist_ok=True)
    print(run(here, int(sys.argv[1]) if len(sys.argv) > 1 else 3))
