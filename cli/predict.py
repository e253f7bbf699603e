"""``urushi predict``: m from R or R from m through a calibration (default: the paper's eq. 13)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer, number

NAME = "predict"
HELP = "predict m from R (--R) or R from m (--m) with eq. 13; default calibration: the paper's"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--R", type=float, dest="R", metavar="X", help="laser roughness R → predict m")
    which.add_argument("--m", type=float, dest="m", metavar="Y", help="Beckmann m → predict R")
    which.add_argument("--R-axes", type=float, nargs=2, dest="R_axes", metavar=("R_U", "R_V"),
                       help="per-axis laser roughness R_u ≥ R_v (urushi roughness) → predict m_u, m_v")
    which.add_argument("--m-axes", type=float, nargs=2, dest="m_axes", metavar=("M_U", "M_V"),
                       help="per-axis Beckmann m_u ≥ m_v (fit-flat --anisotropic) → predict R_u, R_v")
    parser.add_argument("--calibration", metavar="FILE",
                        help="calibration JSON (from `urushi calibrate -o`) or a sample library JSON/CSV "
                             "to calibrate from; default: the paper's m = -0.0023 + 0.0831·R")
    parser.add_argument("--level", type=number(0.0, 1.0, lo_open=True, hi_open=True, what="a probability"),
                        default=0.95, help="probability of the intervals (0.95)")
    parser.add_argument("--negative", choices=("clamp", "raise"), default="clamp",
                        help="a prediction below the floor (m 1e-5, R 0): clamp with a warning (default) or fail")


#: Beckmann m this project handles (docs/design.md: at least 1e-5 … 1).
M_RANGE = (1e-5, 1.0)


def _check_inputs(args: argparse.Namespace) -> None:
    """Refuse values no surface can have (NaN, inf and signs are checked by the calibration)."""
    from ..core.util.errors import UrushiInputError

    if args.R is not None and math.isfinite(args.R) and args.R > 1.0:
        raise UrushiInputError(f"R = {args.R:g} exceeds 1, but R is the standard deviation of unit normals "
                               "(eq. 7) and at most 1; give R as a fraction (0.0554, not 5.54 % or degrees)")
    if args.m is not None and args.m > 0 and not M_RANGE[0] <= args.m <= M_RANGE[1]:
        raise UrushiInputError(f"m = {args.m:g} is outside the valid Beckmann range {M_RANGE[0]:g} … {M_RANGE[1]:g}; "
                               "m is the RMS slope of the microfacets (e.g. 0.019 for the paper's sake cup)")


def files(args: argparse.Namespace):
    """The calibration file, if given; no outputs."""
    return [("--calibration", args.calibration)], []


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    _check_inputs(args)
    from ..core.calibration.load import load_calibration

    cal = load_calibration(args.calibration)
    if args.R_axes is not None or args.m_axes is not None:
        return _run_axes(args, cal, ctx)
    if args.R is not None:
        pred = cal.predict_m(args.R, level=args.level, negative=args.negative)
    else:
        pred = cal.predict_R(args.m, level=args.level, negative=args.negative)
    for line in pred.warnings:
        ctx.warn(line)
    if not pred.intervals_available:
        ctx.warn(f"no interval: {pred.note}")
    return pred.to_dict()


def _run_axes(args: argparse.Namespace, cal: Any, ctx: Any) -> dict[str, Any]:
    """``--R-axes`` / ``--m-axes``: per-axis lines from a pairs CSV that has them, else the isotropic line per axis."""
    from ..core.calibration.anisotropic import load_axis_calibration

    axes = load_axis_calibration(args.calibration, cal)
    if args.R_axes is not None:
        pred = axes.predict_m(*args.R_axes, level=args.level, negative=args.negative)
    else:
        pred = axes.predict_R(*args.m_axes, level=args.level, negative=args.negative)
    for axis in (pred.u, pred.v):
        for line in axis.warnings:
            ctx.warn(f"axis {axis.axis}: {line}")
    return pred.to_dict()
