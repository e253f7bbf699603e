"""``urushi merge RAW... -o OUT.exr [--white RAW...] [--exposure FILE=SECONDS ...]``: HDR from a bracket."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer, number, range_problem

NAME = "merge"
HELP = "merge bracketed RAW photos into a linear HDR EXR, optionally relative to a white reference"


#: Exposure times a camera can take [s]: 1 ns to a day (``1e-320`` made every pixel +inf).
EXPOSURE_RANGE_S = (1e-9, 86400.0)


def exposure(text: str) -> str:
    """The argparse type of ``--exposure FILE=SECONDS``: the text, once its time is finite and in range."""
    from ..core.hdr.metadata import parse_overrides
    from ..core.util.errors import UrushiInputError

    try:
        ((_, seconds),) = parse_overrides([text]).items()
    except UrushiInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if range_problem(seconds, *EXPOSURE_RANGE_S):
        raise argparse.ArgumentTypeError(f"{text!r}: the time is out of range; give an exposure time in "
                                         f"[{EXPOSURE_RANGE_S[0]:g}, {EXPOSURE_RANGE_S[1]:g}] s, e.g. 1/250")
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.hdr import ESTIMATORS
    from ..core.hdr.merge import DEFAULT_CLIP_FRACTION

    parser.add_argument("raw", nargs="+", metavar="RAW", help="RAW frames of one static scene, any order (≥ 2)")
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="OUT.exr",
                        help="output EXR (RGBA float32; variance in OUT.variance.exr)")
    parser.add_argument("--white", nargs="+", default=None, metavar="RAW",
                        help="RAW frame(s) of the matte white standard: divide by its robust mean per channel")
    parser.add_argument("--white-region", type=number(0.0, 1.0, lo_open=True, what="a fraction"), default=None, metavar="FRACTION",
                        help="central fraction of the white image's width and height to average (default 0.5)")
    parser.add_argument("--white-box", type=integer(0, 1 << 31, what="pixels"), nargs=4, default=None, metavar=("X0", "Y0", "X1", "Y1"),
                        help="explicit white region in output (half-resolution) pixels, half-open")
    parser.add_argument("--exposure", action="append", default=[], metavar="FILE=SECONDS", type=exposure,
                        help="override a frame's exposure time, e.g. IMG_1.ARW=1/250 (repeatable)")
    parser.add_argument("--clip-fraction", type=number(what="a fraction"), default=DEFAULT_CLIP_FRACTION,
                        help="a photosite counts while below this fraction of (white − black) (default 0.98)")
    parser.add_argument("--estimator", choices=ESTIMATORS, default="sum",
                        help="sum: Σy/Σt (default); debevec: hat weights; inverse-variance: noise-aware")
    parser.add_argument("--read-noise-dn", type=number(0.0, 1e9, what="a read noise in DN"), default=None,
                        help="read noise in DN (with --dn-per-electron; default: estimated from the bracket)")
    parser.add_argument("--dn-per-electron", type=number(0.0, 1e9, lo_open=True, what="a gain in DN per electron"), default=None, help="conversion gain, DN per electron")
    parser.add_argument("--use-estimated-ratios", action="store_true",
                        help="use exposure ratios measured between frames instead of the EXIF times")
    parser.add_argument("--no-variance", action="store_true", help="do not write OUT.variance.exr")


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

    if args.white_region is not None and args.white_box is not None:
        raise UrushiInputError("--white-region and --white-box both given; pass one of them")
    if args.output.suffix.lower() != ".exr":
        raise UrushiInputError(f"-o {args.output}: the output is OpenEXR; give a file name ending in .exr")
    image = hdr.merge(args.raw, white=args.white, clip_fraction=args.clip_fraction, estimator=args.estimator,
                      exposures=args.exposure, read_noise_dn=args.read_noise_dn,
                      dn_per_electron=args.dn_per_electron, use_estimated_ratios=args.use_estimated_ratios,
                      white_region=args.white_box if args.white_box is not None else args.white_region,
                      progress=ctx.progress, warn=ctx.warn)
    if not args.no_variance:
        ctx.output(hdr.variance_path(args.output))  # written by image.write beside the EXR
    image.write(ctx.output(args.output), variance=not args.no_variance)
    out = args.output
    meta = image.meta
    return {"out": str(out), "frames": len(meta["files"]), "clipped_fraction": meta["clipped_fraction"],
            "clipped_pixels": meta["clipped_pixels"], "size": [int(image.rgb.shape[1]), int(image.rgb.shape[0])],
            "exposure_times_s": meta["exposure_times_s"], "unit": meta["unit"],
            "white_factor": (meta["white"] or {}).get("factor"), "white_region": (meta["white"] or {}).get("region"),
            "noise": meta["noise"], "variance": None if args.no_variance else str(hdr.variance_path(out)),
            "warnings": meta["warnings"]}
