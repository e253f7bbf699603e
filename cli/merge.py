"""``urushi merge RAW... -o OUT.exr [--white RAW...] [--exposure FILE=SECONDS ...]``: HDR from a bracket."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

NAME = "merge"
HELP = "merge bracketed RAW photos into a linear HDR EXR, optionally relative to a white reference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.hdr import ESTIMATORS
    from ..core.hdr.merge import DEFAULT_CLIP_FRACTION

    parser.add_argument("raw", nargs="+", metavar="RAW", help="RAW frames of one static scene, any order (≥ 2)")
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="OUT.exr",
                        help="output EXR (RGBA float32; variance in OUT.variance.exr)")
    parser.add_argument("--white", nargs="+", default=None, metavar="RAW",
                        help="RAW frame(s) of the matte white standard: divide by its robust mean per channel")
    parser.add_argument("--white-region", type=float, default=None, metavar="FRACTION",
                        help="central fraction of the white image's width and height to average (default 0.5)")
    parser.add_argument("--white-box", type=int, nargs=4, default=None, metavar=("X0", "Y0", "X1", "Y1"),
                        help="explicit white region in output pixels (half resolution for a mosaic), half-open")
    parser.add_argument("--exposure", action="append", default=[], metavar="FILE=SECONDS",
                        help="override a frame's exposure time, e.g. IMG_1.ARW=1/250 (repeatable)")
    parser.add_argument("--clip-fraction", type=float, default=DEFAULT_CLIP_FRACTION,
                        help="a photosite counts while below this fraction of (white − black) (default 0.98)")
    parser.add_argument("--estimator", choices=ESTIMATORS, default="sum",
                        help="sum: Σy/Σt (default); debevec: hat weights; inverse-variance: noise-aware")
    parser.add_argument("--read-noise-dn", type=float, default=None,
                        help="read noise in DN (with --dn-per-electron; default: estimated from the bracket)")
    parser.add_argument("--dn-per-electron", type=float, default=None, help="conversion gain, DN per electron")
    parser.add_argument("--use-estimated-ratios", action="store_true",
                        help="use exposure ratios measured between frames instead of the EXIF times")
    parser.add_argument("--no-variance", action="store_true", help="do not write OUT.variance.exr")


def _check_options(args: argparse.Namespace) -> None:
    """Refuse out-of-range or non-finite numbers here, so that the message names the flag."""
    from ..core.util.errors import UrushiInputError

    if args.white_region is not None and args.white_box is not None:
        raise UrushiInputError("--white-region and --white-box both given; pass one of them")
    if (args.read_noise_dn is None) != (args.dn_per_electron is None):
        raise UrushiInputError("give both --read-noise-dn and --dn-per-electron, or neither (then the noise "
                               "is estimated from the bracket)")
    ranges = [("--clip-fraction", args.clip_fraction, 0.0, 1.0, "e.g. 0.98"),
              ("--white-region", args.white_region, 0.0, 1.0, "e.g. 0.5"),
              ("--read-noise-dn", args.read_noise_dn, None, math.inf, "≥ 0, e.g. 2.5"),
              ("--dn-per-electron", args.dn_per_electron, 0.0, math.inf, "> 0, e.g. 0.25")]
    for flag, value, low, high, example in ranges:
        if value is None:
            continue
        inside = (value >= 0 if low is None else value > low) and value <= high and math.isfinite(value)
        if not inside:
            bounds = f"a finite number {example}" if high == math.inf else f"in ({low:g}, {high:g}], {example}"
            raise UrushiInputError(f"{flag} {value}: must be {bounds}")
    if args.white_box is not None:
        x0, y0, x1, y1 = args.white_box
        if not (0 <= x0 < x1 and 0 <= y0 < y1):
            raise UrushiInputError(f"--white-box {x0} {y0} {x1} {y1}: need 0 ≤ X0 < X1 and 0 ≤ Y0 < Y1 "
                                   f"(half-open, in output pixels)")


def files(args: argparse.Namespace):
    """Inputs (frames, white frames) and outputs (the EXR and its variance side file)."""
    from ..core.hdr import variance_path
    from ..core.util.paths import Output

    frames = [("RAW", p) for p in args.raw] + [("--white", p) for p in args.white or ()]
    side = [] if args.no_variance else [Output("-o", variance_path(args.output))]
    return frames, [Output("-o", args.output), *side]


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Merge, write the EXR; return ``out``, ``frames``, ``clipped_fraction`` and more."""
    from ..core import hdr
    from ..core.util.errors import UrushiInputError

    _check_options(args)
    if args.output.suffix.lower() != ".exr":
        raise UrushiInputError(f"-o {args.output}: the output is OpenEXR; give a file name ending in .exr")
    image = hdr.merge(args.raw, white=args.white, clip_fraction=args.clip_fraction, estimator=args.estimator,
                      exposures=args.exposure, read_noise_dn=args.read_noise_dn,
                      dn_per_electron=args.dn_per_electron, use_estimated_ratios=args.use_estimated_ratios,
                      white_region=args.white_box if args.white_box is not None else args.white_region,
                      progress=ctx.progress, warn=ctx.warn)
    if not args.no_variance:
        ctx.output(hdr.variance_path(args.output))  # written by image.write beside the EXR
    image.write(ctx.output(args.output), variance=not args.no_variance)  # staged: moved in on success
    out = args.output
    meta = image.meta
    return {"out": str(out), "frames": len(meta["files"]), "clipped_fraction": meta["clipped_fraction"],
            "clipped_pixels": meta["clipped_pixels"], "size": [int(image.rgb.shape[1]), int(image.rgb.shape[0])],
            "exposure_times_s": meta["exposure_times_s"], "unit": meta["unit"],
            "white_factor": (meta["white"] or {}).get("factor"), "white_region": (meta["white"] or {}).get("region"),
            "noise": meta["noise"], "variance": None if args.no_variance else str(hdr.variance_path(out)),
            "warnings": meta["warnings"]}
