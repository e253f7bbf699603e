"""``urushi calibrate``: fit m = c0 + c1·R (eq. 13) to a PAIRS.csv or a sample library."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.calibration.regression import METHODS
from ..core.util.numbers import number

NAME = "calibrate"
HELP = "fit the R–m calibration line m = c0 + c1·R (paper eq. 13) to a PAIRS.csv or LIBRARY.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="PAIRS.csv|LIBRARY.json",
                        help="CSV with a header row and columns R and m (optional: name, R_stderr, m_stderr, "
                             "…), or an Urushi sample library (docs/library.md)")
    parser.add_argument("-o", "--out", metavar="OUT.json", help="write the calibration JSON file here")
    parser.add_argument("--method", choices=METHODS, default="ols",
                        help="ols (default, the paper's), weighted (1/m_stderr²), deming (errors in R and m)")
    parser.add_argument("--ratio", type=number(what="a variance ratio"), default=None,
                        help="deming: var(m error)/var(R error); default from the R_stderr and m_stderr columns")
    parser.add_argument("--plot", metavar="DIR", help="write the Fig. 14 style plot calibration.png into DIR")
    parser.add_argument("--level", type=number(0.0, 1.0, lo_open=True, hi_open=True, what="a probability"),
                        default=0.95, help="probability of the plotted bands (0.95)")


def files(args: argparse.Namespace):
    """Input (pairs or library) and outputs (calibration JSON, plot folder) of the command."""
    from ..core.calibration.regression import FILE_FORMAT
    from ..core.util.paths import Output, folder_outputs

    outs = [Output("-o", Path(args.out), json_format=FILE_FORMAT)] if args.out else []
    return [("PAIRS.csv|LIBRARY.json", args.input)], outs + folder_outputs("--plot", args.plot, ("calibration.png",))


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.calibration import library
    src = Path(args.input)
    ctx.progress(0.0, f"reading {src.name}")
    lib = library.read_any(src)
    cal = library.calibrate(lib, method=args.method, ratio=args.ratio)
    if not cal.intervals_available:
        ctx.warn(cal.note)
    result: dict[str, Any] = {**cal.to_dict(), "input": str(src), "samples": list(cal.labels)}
    from ..core.calibration.anisotropic import load_axis_calibration, save_with_axes

    axes = load_axis_calibration(src, cal)
    per_axis = axes.source == "per-axis"  # the pairs have R_u, m_u, R_v, m_v: one line per axis too
    if per_axis:
        result["axes"] = axes.to_dict()
    if args.out:
        if per_axis:
            save_with_axes(cal, axes, ctx.output(args.out))
        else:
            cal.save(ctx.output(args.out))
        result["out"] = str(args.out)
    if args.plot:
        from ..core.calibration.plots import plot_calibration

        plot_calibration(cal, ctx.output_folder(args.plot) / "calibration.png", level=args.level)
        result["plot"] = str(Path(args.plot) / "calibration.png")
    ctx.progress(1.0, f"m = {cal.c0:.6g} + {cal.c1:.6g}·R, r = {cal.r:.4f}, n = {cal.n}")
    return result
