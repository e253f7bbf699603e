"""Flat fit (paper §4.2): what each accuracy option costs, error next to time.

Images: 512 × 512, 0.0246°/px, rendered by core.synthetic.highlight from the exact forward
model with every option on (4 mm disc LED at 1160 mm, pixel footprint, rules of twice the
fit's order), read noise 0.1 % of the peak. Error = fitted m / true m − 1. Time = one
``fit_flat`` call (image → m, including peak finding and the profile), compare off, median
of the repeats.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from urushi.core import fit
from urushi.core.synthetic.highlight import flat_highlight

DEG = 0.0246
LIGHT = 0.004
M_VALUES = (0.0015, 0.002222, 0.00287, 0.011236, 0.03)
CONFIGS = (
    ("grid only (m = 1/i)", dict(refine=False, footprint=False, light_model=False)),
    ("refined", dict(footprint=False, light_model=False)),
    ("+ pixel footprint", dict(footprint=True, light_model=False)),
    ("+ light model", dict(footprint=True, light_model=True)),
    ("2-D fit (all on)", dict(footprint=True, light_model=True, method="2d")),
)


def _time(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run(plot_dir: Path, repeats: int) -> str:
    repeats = max(1, min(repeats, 3))
    images = {m: flat_highlight(m, deg_per_px=DEG, light_radius_m=LIGHT, noise_rel=1e-3, seed=11) for m in M_VALUES}
    rows, errs = [], {name: [] for name, _ in CONFIGS}
    times = {name: [] for name, _ in CONFIGS}
    for name, opts in CONFIGS:
        for m in M_VALUES:
            t, res = _time(lambda: fit.fit_flat(images[m], DEG, light_radius_m=LIGHT, compare=False, **opts), repeats)
            err = res.m / m - 1
            errs[name].append(err)
            times[name].append(t)
            rows.append(f"| {name} | {m:g} | {100 * err:+.3f} | {100 * res.m_stderr / m:.3f} | {1000 * t:.0f} |")
    # The speed target: peak + profile + refined fit on 512², default options, point light.
    target_rows = []
    for m in M_VALUES:
        img = flat_highlight(m, deg_per_px=DEG, noise_rel=1e-3, seed=5)
        t, res = _time(lambda: fit.fit_flat(img, DEG, compare=False), max(repeats, 3))
        target_rows.append(f"| {m:g} | {100 * (res.m / m - 1):+.3f} | {1000 * t:.1f} |")
    tc, _ = _time(lambda: fit.fit_flat(images[0.00287], DEG, light_radius_m=LIGHT, compare=True), repeats)
    ratio_rows = _light_model_ratio(images, max(repeats, 5))
    _plot(plot_dir / "fit_error_vs_time.png", errs, times)
    lines = [
        "## Flat fit (`bench_fit`)", "",
        __doc__.split("\n\n", 1)[1].strip(), "",
        "| option set | true m | error (%) | σ(m)/m (%) | time (ms) |", "|---|---|---|---|---|", *rows, "",
        "Each row adds one option to the one above (2-D: all options, every pixel of the fit disc). Without the",
        "light model the 4 mm LED's blur biases m high, most for the narrowest lobes; the fit reports this bias",
        "(`light_bias_estimate`, a warning) rather than hiding it.", "",
        "Speed target (issue 5): peak + profile + refined fit, 512², point light, default options (footprint on):", "",
        "| true m | error (%) | time (ms) |", "|---|---|---|", *target_rows, "",
        f"Model comparison (4 models, light model on, m = 0.00287) adds: total {1000 * tc:.0f} ms.", "",
        "Light-model path / light-off path (issue 17 target ≤ 2×), same image, interleaved rounds, medians. The",
        "light-off fit includes its bias estimate (`core.fit.light_bias`); the point-light fit (radius 0) is the same",
        "fit without it, the light model's own baseline:", "",
        "| true m | light off (ms) | point light (ms) | light model (ms) | ÷ light off | ÷ point light | "
        "light points × footprint |", "|---|---|---|---|---|---|---|",
        *ratio_rows, "",
        "![error vs time](benchmarks/fit_error_vs_time.png)", "",
    ]
    return "\n".join(lines)


def _light_model_ratio(images, rounds: int) -> list:
    """Time of the light-model fit over the light-off fit on the same image, rounds interleaved.

    The light-off fit also estimates the bias it leaves (``core.fit.light_bias``, a profile fit of its
    own); the point-light fit (radius 0) is the same arithmetic without it, the model's own baseline.
    """
    rows = []
    for m in (0.0015, 0.00287):
        t_all = {"off": [], "point": [], "on": []}
        calls = {"off": dict(light_radius_m=LIGHT, light_model=False), "point": dict(light_radius_m=0.0),
                 "on": dict(light_radius_m=LIGHT)}
        for _ in range(rounds):
            for key, kw in calls.items():
                t, res = _time(lambda: fit.fit_flat(images[m], DEG, compare=False, **kw), 1)
                t_all[key].append(t)
        q = res.setup.quadrature
        off, point, on = (statistics.median(t_all[k]) for k in ("off", "point", "on"))
        rows.append(f"| {m:g} | {1000 * off:.0f} | {1000 * point:.0f} | {1000 * on:.0f} | {on / off:.2f} | "
                    f"{on / point:.2f} | {q['light_rings'] * q['light_angles']} × {q['footprint']}² |")
    return rows


def _plot(path: Path, errs, times) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from urushi.core.util.atomic import atomic_path

    fig = Figure(figsize=(6.4, 4.4), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name in errs:
        ax.plot(1000 * np.array(times[name]), 100 * np.abs(errs[name]), "o", label=name)
    ax.axhline(0.5, color="grey", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time per fit (ms)")
    ax.set_ylabel("|m error| (%)")
    ax.set_title("Flat fit: 5 roughnesses × option sets (4 mm LED, 512²)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
