"""Curved-object fit: accuracy versus time of the analytic and render methods (paper §6.2).

The way a user meets it: a 256² photo with the paper's camera (0.0246°/px, sake-cup geometry)
of a sphere and of a cylinder (radius 20 mm) of known Beckmann m ∈ {0.005, 0.02}. The
"photo" is a Cycles render at 2048 spp with another seed than the fits (so the render
method cannot reuse the photo's noise), zero outside a box around the highlight.

* ``render``: one Cycles render per search evaluation at 16 … 4096 spp; its accuracy is
  limited by Monte-Carlo noise.
* ``analytic``: geometry render with s² point samples per pixel (fixed s = 2, 4, 8, or the
  default ``auto``: s = 4, then one re-render with the s that the fitted highlight width asks
  for), numpy model (:class:`urushi.core.fit.curved.SpecularModel`) and fit; the verification
  render at the plan's samples is timed separately.

Equal accuracy: the cheapest render-method row whose |m error| is at most the analytic
(``auto``) error; if no row reaches it, the most expensive row gives a lower bound (≥).

Concave objects (issue 21, :func:`concave_section`): a hemispherical bowl seen from above in
the sake-cup geometry, the demo's sake cup, the V-grooved plate and the towel holder, each
photographed with every light path (12 bounces, caustics) at 1024 spp and another seed;
fitted with direct light only (analytic), interreflection-aware (the default where the plan
finds interreflection) and the render method at the plan's samples and at the interreflection
method's own (which it raises for texture below a pixel; else 4× the plan's), in turn,
``repeats`` times (median time). The ratio render / interreflection is measured in the same run.
``python benchmarks/bench_curved.py --concave`` runs that part alone.
Needs bpy (skipped with a note otherwise).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

M_VALUES = (0.005, 0.02)
RENDER_SPP = (16, 64, 256, 1024, 4096)
SUPERSAMPLES = (2, 4, 8, None)     # None: automatic (the default)
SIZE = 256
PHOTO_SPP = 2048
PHOTO_SEED = 7


def _photo(scene, obj, cap, m, fit, render, curved, sp, np):
    """Probe at 4 spp over the whole frame for the highlight box, then the photo inside it."""
    render.apply_plan(scene, sp.make_plan(cap, concave=False).with_changes(samples=4))
    with fit._MaterialSwap(obj, fit.specular_material(m, 1.5)):
        probe = render.render_passes(scene)["combined"]
        box = curved.prepare(probe[..., :3]).border_px
        grow = 8
        box = (max(0, box[0] - grow), max(0, box[1] - grow), min(cap.width, box[2] + grow),
               min(cap.height, box[3] + grow))
        render.apply_plan(scene, sp.make_plan(cap, concave=False, border_px=box).with_changes(samples=PHOTO_SPP))
        scene.cycles.seed = PHOTO_SEED
        part = render.render_passes(scene)["combined"]
    photo = np.zeros((cap.height, cap.width, 4), np.float32)
    photo[box[1]:box[3], box[0]:box[2]] = part
    return photo[..., :3]


def _plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({(r["shape"], r["m"]) for r in rows})
    fig, axes = plt.subplots(1, len(cases), figsize=(3.4 * len(cases), 3.4), sharey=True)
    for ax, (shape, m) in zip(axes, cases):
        sel = [r for r in rows if r["shape"] == shape and r["m"] == m]
        ren = [r for r in sel if r["method"] == "render"]
        ana = [r for r in sel if r["method"] == "analytic"]
        brk = [r for r in sel if r["method"] == "render, bracket"]
        ax.loglog([r["time"] for r in ren], [max(r["err"], 1e-5) for r in ren], "o-", label="render (16…4096 spp)")
        ax.loglog([r["time"] for r in brk], [max(r["err"], 1e-5) for r in brk], "D", label="render from analytic m")
        for r in ren:
            ax.annotate(str(r["spp"]), (r["time"], max(r["err"], 1e-5)), fontsize=7)
        ax.loglog([r["time"] for r in ana], [max(r["err"], 1e-5) for r in ana], "s-", label="analytic, fit only (s=2,4,8,auto)")
        ax.loglog([r["time"] + r["verify"] for r in ana if r["verify"]],
                  [max(r["err"], 1e-5) for r in ana if r["verify"]], "^", label="analytic + verification")
        ax.set_title(f"{shape}, m = {m}", fontsize=9)
    _finish_time_plot(fig, axes, "|m / m_true − 1|", path)


def _results_table(rows: list[dict], reps: int) -> list[str]:
    """The section's heading, what was run, and one table row per fit."""
    lines = ["## Curved-object fit (`bench_curved`)", "",
             f"{SIZE}² Cycles photos ({PHOTO_SPP} spp, seed {PHOTO_SEED}) of a sphere and a cylinder (radius 20 mm, "
             "sake-cup geometry, 0.0246°/px) with known m, fitted by both methods; median of "
             f"{reps} run(s) for analytic (search tolerance 1e-4 in ln m), one for render (deterministic, seed 0; the paper's "
             "Brent search over the interval, ~13 renders, tolerance 2e-3; `render, bracket`: the default, 4 renders "
             "around the analytic m of one geometry render). `time` excludes the analytic verification render, "
             "which is listed separately (at the plan's spp, noise target 1 %). Plot: "
             "`curved_accuracy_vs_time.png`.", "",
             "| object | m | border (px) | method | s² or spp | renders | \\|m error\\| | time (s) | verify (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        x0, y0, x1, y1 = r["border"]
        what = ((f"s={r['ss']}" if r["ss"] else f"s=auto ({r['s_used']})") if r["method"] == "analytic"
                else f"{r['spp']} spp")
        verify = f"{r['verify']:.2f} ({r['spp']} spp, rms {100 * r['verify_rmse']:.2f} %)" if r["verify"] else ""
        lines.append(f"| {r['shape']} | {r['m']} | {x1 - x0}×{y1 - y0} | {r['method']} | {what} | {r['renders']} | "
                     f"{100 * r['err']:.3f} % | {r['time']:.3f} | {verify} |")
    return lines


def _equal_accuracy_table(rows: list[dict], plans: dict) -> list[str]:
    """Per object and m: the cheapest render rows that reach the analytic fit's error, as time ratios."""
    lines: list[str] = []
    lines += ["", "Equal accuracy (render rows vs analytic s = auto). *first*: the cheapest render row whose error is "
              "at most the analytic error (Monte-Carlo luck can put a cheap row there); *reliable*: the cheapest row "
              "from which every costlier row reaches it too. ≥: no row reaches it (the costliest row is a lower bound).", "",
              "| object | m | analytic error | analytic fit (s) | + verify (s) | render row, first | ratio fit only / with verify | "
              "render row, reliable | ratio fit only / with verify |", "|---|---|---|---|---|---|---|---|---|"]
    for shape, m_true in plans:
        ana = next(r for r in rows if (r["shape"], r["m"], r["method"], r["ss"]) == (shape, m_true, "analytic", SUPERSAMPLES[-1]))
        ren = sorted((r for r in rows if (r["shape"], r["m"], r["method"]) == (shape, m_true, "render")),
                     key=lambda r: r["time"])
        ok = [r["err"] <= ana["err"] for r in ren]
        first = next((i for i, hit in enumerate(ok) if hit), None)
        reliable = next((i for i in range(len(ren)) if all(ok[i:])), None)
        cells = []
        for i in (first, reliable):
            row, bound = (ren[i], "") if i is not None else (ren[-1], "≥ ")
            cells.append(f"{row['spp']} spp ({100 * row['err']:.3f} %, {row['time']:.2f} s) | "
                         f"{bound}{row['time'] / ana['time']:.0f}x / {bound}{row['time'] / (ana['time'] + ana['verify']):.1f}x")
        lines.append(f"| {shape} | {m_true} | {100 * ana['err']:.3f} % | {ana['time']:.3f} | {ana['verify']:.2f} | "
                     + " | ".join(cells) + " |")
    return lines


def run(plot_dir: Path, repeats: int) -> str:
    try:
        import bpy
    except ImportError:
        return "## Curved-object fit (`bench_curved`)\n\nNot run: needs the bpy module (run `make bench`, which uses .venv).\n"
    import numpy as np

    from urushi.addon import curved as fit, render, scenes
    from urushi.core.capture import description as capture, simulation_plan as sp
    from urushi.core.fit import curved
    from urushi.core.synthetic import shapes

    cap = capture.preset("sake-cup", width=SIZE, height=SIZE)
    reps = max(1, repeats)
    rows, plans, started = [], {}, time.perf_counter()
    for shape in ("sphere", "cylinder"):
        mesh = shapes.sphere(0.02, 64, 128) if shape == "sphere" else shapes.cylinder(0.02, 0.06, 192, 2)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        obj = scenes.build_capture_scene(scene, cap, mesh=mesh).object
        for m_true in M_VALUES:
            photo = _photo(scene, obj, cap, m_true, fit, render, curved, sp, np)
            meas = curved.prepare(photo)
            # The plan as fit_curved makes it, from the photo's own gradients (noise target 1 %).
            base = sp.make_plan(cap, mesh, variance=sp.single_sample_variance(meas.image, cap),
                                peak=meas.peak - meas.floor, border_px=meas.border_px)
            plans[(shape, m_true)] = base
            cases = [("analytic", s, base, True) for s in SUPERSAMPLES]
            # The paper's render method (Brent over the interval), and the default that starts from the analytic m.
            cases += [("render", 4, base.with_changes(samples=spp), False) for spp in RENDER_SPP]
            cases += [("render, bracket", 4, base.with_changes(samples=spp), True) for spp in (256, 1024)]
            for method, ss, plan, bracket in cases:
                times, errs, verify_t = [], [], []
                # A render-method fit is deterministic (seed 0) and already averages over its
                # ~13 renders: one run; the cheap analytic rows get the repeats.
                for _ in range(reps if method == "analytic" else 1):
                    res = fit.fit_curved(scene, cap, obj, photo, method=method.split(",")[0], plan=plan, supersample=ss,
                                         verify=(method == "analytic" and ss == SUPERSAMPLES[-1]), bracket=bracket)
                    times.append(res.seconds - res.seconds_verify)
                    verify_t.append(res.seconds_verify)
                    errs.append(abs(res.m / m_true - 1))
                rows.append({"shape": shape, "m": m_true, "method": method, "ss": ss, "spp": plan.samples,
                             "renders": res.renders - (1 if res.seconds_verify else 0), "s_used": res.supersample,
                             "err": statistics.median(errs), "time": statistics.median(times),
                             "verify": statistics.median(verify_t), "verify_rmse": res.verify_rmse_rel,
                             "border": meas.border_px})
    _plot(rows, plot_dir / "curved_accuracy_vs_time.png")
    lines = _results_table(rows, reps) + _equal_accuracy_table(rows, plans)
    lines += ["", f"Whole benchmark: {time.perf_counter() - started:.0f} s."]
    return "\n".join(lines) + "\n" + concave_section(plot_dir, repeats)


CONCAVE_PHOTO_SPP = 1024


def _concave_cases(np, capture, shapes):
    """(name, mesh, capture, true m, fit border or None): the four concave targets of issue 21."""
    theta = np.linspace(0.0, np.pi / 2, 24)
    bowl = shapes.revolve(0.02 * np.sin(theta), 0.02 * (1 - np.cos(theta)), 96, name="bowl")
    return [
        ("bowl", bowl, capture.preset("sake-cup", width=96, height=96), 0.02, None),
        ("sake cup", shapes.sake_cup(), capture.preset("sake-cup", width=128, height=128), 0.01897, None),
        ("V-grooved plate", shapes.v_grooved_plate(0.16, 0.16, 0.5e-3, land_fraction=0.3),
         capture.preset("flat", width=40, height=40, deg_per_px=0.12), 0.02, (0, 0, 40, 40)),
        ("towel holder", shapes.towel_holder(), capture.preset("towel-holder", width=128, height=128), 0.03, None),
    ]


def concave_section(plot_dir: Path, repeats: int) -> str:
    """The concave rows (module docstring) as Markdown, and ``concave_accuracy_vs_time.png``."""
    try:
        import bpy
    except ImportError:
        return "\n## Concave objects (`bench_curved`)\n\nNot run: needs the bpy module.\n"
    import numpy as np

    from urushi.addon import curved as fit, render, scenes
    from urushi.core.capture import description as capture, simulation_plan as sp
    from urushi.core.fit import curved
    from urushi.core.synthetic import shapes

    rows, started = [], time.perf_counter()
    for name, mesh, cap, m_true, border in _concave_cases(np, capture, shapes):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        obj = scenes.build_capture_scene(scene, cap, mesh=mesh).object
        render.apply_plan(scene, sp.all_effects_plan(cap, CONCAVE_PHOTO_SPP))
        scene.cycles.seed = PHOTO_SEED
        with fit._MaterialSwap(obj, fit.specular_material(m_true, 1.5)):
            photo = render.render_passes(scene)["combined"][..., :3]
        kw = dict(mesh=mesh, border_px=border, profile="mask" if border else "line")
        # The plan as fit_curved makes it from the photo (noise target 1 %), and the same at 4x the samples.
        meas = curved.prepare(photo, border_px=border)
        base = sp.make_plan(cap, mesh, has_diffuse_floor=meas.has_diffuse_floor, noise_target=0.01,
                            variance=sp.single_sample_variance(meas.image, cap), peak=meas.peak - meas.floor,
                            border_px=meas.border_px)
        # Render rows at the plan's samples and at the interreflection method's own (it raises them for
        # texture below a pixel; else 4x the plan's): equal samples is equal accuracy (docs/capture.md).
        warm = fit.fit_curved(scene, cap, obj, photo, method="interreflection", verify=False, plan=base, **kw)
        ir_spp = max(e.samples for e in warm.render_log if e.kind == "all paths")
        cases = [("analytic", base), ("interreflection", base), ("render", base),
                 ("render", base.with_changes(samples=ir_spp if ir_spp > base.samples else 4 * base.samples))]
        found: dict[int, list] = {i: [] for i in range(len(cases))}
        for _ in range(max(1, repeats)):        # interleaved, so that load changes hit every method alike
            for i, (method, plan) in enumerate(cases):
                found[i].append(fit.fit_curved(scene, cap, obj, photo, method=method, verify=False, plan=plan, **kw))
        for i, (method, _) in enumerate(cases):
            res = found[i][-1]
            rows.append({"object": name, "method": method, "spp": res.plan["samples"], "renders": res.renders,
                         "err": res.m / m_true - 1, "sigma": res.m_stderr / res.m, "share": res.indirect_share,
                         "time": statistics.median(r.seconds for r in found[i]),
                         "log": ", ".join(f"{e.kind} {e.samples} spp {e.seconds:.2f} s" for e in res.render_log)})
    _plot_concave(rows, plot_dir / "concave_accuracy_vs_time.png")
    return _concave_markdown(rows, repeats, time.perf_counter() - started)



def _concave_markdown(rows: list, repeats: int, seconds: float) -> str:
    lines = ["", "## Concave objects: interreflection-aware vs render method (`bench_curved`, issue 21)", "",
             f"Photos with every light path (12 bounces, caustics, {CONCAVE_PHOTO_SPP} spp, seed {PHOTO_SEED}); fits "
             "at the plan's samples (noise target 1 %) or the interreflection method's own (else 4x), "
             f"median time of {max(1, repeats)} interleaved run(s), no "
             "verification render. *share*: the light in the fitted region that arrived after more than one "
             "reflection (interreflection method). Plot: `concave_accuracy_vs_time.png`.", "",
             "| object | method | spp | renders | m error | σ(m) | share | time (s) | renders (what, samples, seconds) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        share = "" if r["share"] is None else f"{100 * r['share']:.1f} %"
        lines.append(f"| {r['object']} | {r['method']} | {r['spp']} | {r['renders']} | {100 * r['err']:+.2f} % | "
                     f"{100 * r['sigma']:.2f} % | {share} | {r['time']:.2f} | {r['log']} |")
    lines += ["", "Equal accuracy: the cheapest render row whose |m error| is at most the interreflection "
              "method's, else the costliest (≥). Ratio = its time / the interreflection time, same run.", "",
              "| object | interreflection error, time | render row | ratio |", "|---|---|---|---|"]
    for name in dict.fromkeys(r["object"] for r in rows):
        ir = next(r for r in rows if r["object"] == name and r["method"] == "interreflection")
        ren = sorted((r for r in rows if r["object"] == name and r["method"] == "render"), key=lambda r: r["time"])
        hit = next((r for r in ren if abs(r["err"]) <= abs(ir["err"])), None)
        row, bound = (hit, "") if hit is not None else (ren[-1], "≥ ")
        lines.append(f"| {name} | {100 * ir['err']:+.2f} %, {ir['time']:.2f} s | {row['spp']} spp, "
                     f"{100 * row['err']:+.2f} %, {row['time']:.2f} s | {bound}{row['time'] / ir['time']:.1f}x |")
    lines += ["", f"Concave part: {seconds:.0f} s."]
    return "\n".join(lines) + "\n"


def _plot_concave(rows: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    names = list(dict.fromkeys(r["object"] for r in rows))
    marks = {"analytic": "s", "interreflection": "o", "render": "D"}
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.3), sharey=True)
    for ax, name in zip(axes, names):
        for method, mark in marks.items():
            sel = [r for r in rows if r["object"] == name and r["method"] == method]
            ax.loglog([r["time"] for r in sel], [max(abs(r["err"]), 1e-4) for r in sel], mark, label=method)
            for r in sel:
                ax.annotate(f"{r['renders']}r", (r["time"], max(abs(r["err"]), 1e-4)), fontsize=7)
        ax.axhline(0.01, color="0.6", lw=0.8, ls="--")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(name, fontsize=9)
    _finish_time_plot(fig, axes, "|m / m_true − 1|  (dashed: 1 %)", path)


def _finish_time_plot(fig, axes, ylabel: str, path) -> None:
    """Label the error-vs-time panels and write the figure atomically."""
    import matplotlib.pyplot as plt

    from urushi.core.util.atomic import atomic_path

    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    import sys

    if "--concave" in sys.argv:
        out = Path(sys.argv[sys.argv.index("--concave") + 1]) if len(sys.argv) > sys.argv.index("--concave") + 1 \
            else Path("docs/benchmarks")
        print(concave_section(out, 2))

