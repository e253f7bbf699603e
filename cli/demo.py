"""``urushi demo``: the whole pipeline on generated SYNTHETIC sample data (docs/demo.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "demo"
HELP = ("run the whole pipeline on generated synthetic samples (laser scans, RAW brackets, a sake cup) "
        "into a folder with report.html, results.json and demo.blend")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    parser.add_argument("--quick", action="store_true",
                        help="fewer and smaller samples and renders (seconds instead of minutes; for tests)")
    parser.add_argument("--no-blender", action="store_true",
                        help="skip the Blender step (materials, sake cup, renders, demo.blend)")
    from .scene import add_device_argument

    add_device_argument(parser)


def files(args: argparse.Namespace):
    """No inputs; the output folder."""
    from ..core.util.paths import Output

    return [], [Output("--out", Path(args.out), folder=True)]


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core import demo
    out = Path(args.out)
    blender = device = None
    if not args.no_blender:
        try:
            import bpy  # noqa: F401  (only to know whether the Blender step can run)
        except ImportError:
            ctx.warn("no bpy module in this Python: the Blender step (materials, sake cup, renders, demo.blend) "
                     "is skipped; run `make demo` (the project's .venv has bpy) or `blender -b -c urushi demo`")
        else:
            from ..addon import demo as blender_demo, render

            device = render.choose_device(args.device).to_dict()
            blender = blender_demo.blender_step
    result = demo.run(ctx.output_folder(out), quick=args.quick, progress=ctx.progress, blender=blender)
    cup = result.blender.get("cup") or {}
    return {"out": str(out), "report": str(out / "report.html"), "results": str(out / "results.json"),
            "blend": str(out / "demo.blend") if result.blender else None, "synthetic": True, "device": device,
            "samples": [{"name": s.sample.name, "R_true": s.R_true, "R": s.roughness.R, "m_true": s.m_true,
                         "m": s.fit.m} for s in result.samples],
            "calibration": {"c0": result.calibration.c0, "c1": result.calibration.c1, "r": result.calibration.r},
            "sake_cup": {"m_true": cup.get("m_true"), "m": cup.get("m_fit"), "R_true": cup.get("R_true"),
                         "R": cup.get("R_from_recovered")} if cup else None,
            "step_seconds": result.clock.seconds, "warnings": result.warnings}
