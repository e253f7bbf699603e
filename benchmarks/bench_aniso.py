"""Anisotropic flat fit (`fit-flat --anisotropic`): error of m_u, m_v and the angle next to its cost.

Images: 512 × 512, 0.0246°/px, rendered by core.synthetic.highlight_aniso from the anisotropic
forward model with every option on (pixel footprint; a 4 mm disc LED at 1160 mm or a point
light; rules of twice the fit's order), read noise 0.1 % of the peak. Error = fitted / true − 1
(angle: degrees). Time: one ``fit_flat(..., compare=False)`` call with and without
``anisotropic=True`` on the same image, interleaved, medians; the ratio is the cost of the
anisotropic fit over the isotropic one (its floor) measured in the same run.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from urushi.core import fit
from urushi.core.synthetic.highlight_aniso import flat_highlight_anisotropic

DEG = 0.0246
#: (m_u, m_v, angle °): ratios 1.25, 2.2 and 4, the paper's m range.
CASES = ((0.0036, 0.00287, 10.0), (0.011, 0.005, 25.0), (0.03, 0.0075, -60.0))
LIGHTS = (("point light", 0.0), ("4 mm disc", 0.004))


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def run(plot_dir: Path, repeats: int) -> str:
    """The Markdown section: one row per (light, case)."""
    rounds = max(1, min(repeats, 3))
    rows = []
    for light_name, radius in LIGHTS:
        for m_u, m_v, angle in CASES:
            img = flat_highlight_anisotropic(m_u, m_v, angle, width=512, height=512, deg_per_px=DEG,
                                             light_radius_m=radius, noise_rel=1e-3, seed=7)
            iso_t, an_t = [], []
            for _ in range(rounds):
                t, _ = _timed(lambda: fit.fit_flat(img, DEG, light_radius_m=radius, compare=False))
                iso_t.append(t)
                t, res = _timed(lambda: fit.fit_flat(img, DEG, light_radius_m=radius, compare=False, anisotropic=True))
                an_t.append(t)
            a = res.anisotropic
            iso, ani = statistics.median(iso_t), statistics.median(an_t)
            d_angle = (a.angle_deg - angle + 90.0) % 180.0 - 90.0
            rows.append(f"| {light_name} | {m_u:g} / {m_v:g} / {angle:g}° | {100 * (a.m_u / m_u - 1):+.3f} | "
                        f"{100 * (a.m_v / m_v - 1):+.3f} | {d_angle:+.4f} | {a.delta_aic:.3g} | {a.n_pixels} | "
                        f"{1000 * iso:.0f} | {1000 * ani:.0f} | {ani / iso:.1f} |")
    lines = [
        "## Anisotropic flat fit (`bench_aniso`)", "",
        __doc__.split("\n\n", 1)[1].strip(), "",
        "| light | true m_u / m_v / angle | m_u error (%) | m_v error (%) | angle error (°) | ΔAIC | pixels | "
        "isotropic fit (ms) | with --anisotropic (ms) | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
    ]
    return "\n".join(lines)
