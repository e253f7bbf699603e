"""``urushi maps``: texture maps of a measured material from a laser scan (issue 19; docs/maps.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer, number
from .roughness import add_scan_arguments, scan_options

NAME = "maps"
HELP = "normal, height, R, m and roughness maps (float EXR) of a height map, at its pitch, with maps.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scan_arguments(parser, "SCAN")
    parser.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder (the EXRs and maps.json)")
    parser.add_argument("--window-um", type=number(0.0, 1e6, lo_open=True, what="a window in um"), default=102.0,
                        metavar="W", help="scale separation: normals varying over more than W go into the normal "
                                          "map, their spread within W into the R/m/roughness maps (default 102, the "
                                          "paper's 51-point base window at 2 um)")
    parser.add_argument("--tileable", choices=("periodic", "mirror", "none"), default="periodic",
                        help="periodic: seamless tile of the same size (default); mirror: 2 x 2 mirror images; "
                             "none: as measured")
    parser.add_argument("--m-from", choices=("calibration", "geometric"), default="calibration",
                        help="calibration: m = c0 + c1 R (eq. 13, default); geometric: the Beckmann m with the "
                             "R map's spread (what the relief alone does)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="calibration JSON or library for --m-from calibration (default: the paper's eq. 13)")
    parser.add_argument("--coat-m", type=number(0.0, 1.0, what="a Beckmann m"), default=0.0, metavar="M",
                        help="roughness below the scan's pitch, added to the m map in quadrature (default 0)")
    parser.add_argument("--builder", choices=("cook-torrance", "principled"), default="cook-torrance",
                        help="material builder whose Roughness input roughness.exr holds (default cook-torrance: √m)")
    parser.add_argument("--detrend", default="plane", metavar="none|plane|poly:N",
                        help="form removed before the maps (default plane)")
    parser.add_argument("--normals", choices=("pca", "gradient", "plane3x3"), default="pca",
                        help="normal estimator (default pca, as urushi roughness)")
    parser.add_argument("--k", type=integer(3, 64, what="a neighbour count"), default=6,
                        help="neighbours of the pca estimator (default 6)")
    parser.add_argument("--crop", nargs=4, type=integer(0, 1 << 31, what="grid points"), metavar=("X0", "Y0", "W", "H"),
                        help="use only this part of the scan (column, row, width, height in grid points)")


def files(args: argparse.Namespace):
    """Inputs (the scan, the calibration) and outputs (the maps folder and its files)."""
    from ..core.maps.files import NAMES
    from ..core.util.paths import folder_outputs

    return [("SCAN", args.file), ("--calibration", args.calibration)], folder_outputs("-o", args.out, NAMES)


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Load the scan, make the maps, write them into the staged folder; the JSON is ``maps.json``'s."""
    from ..core import heightmap
    from ..core.heightmap.pipeline import crop_map
    from ..core.maps import files, make_maps
    from .roughness import check_pitch_ratio

    ctx.progress(0.0, f"reading {args.file}")
    hm = crop_map(heightmap.load(args.file, **scan_options(args)), args.crop)
    check_pitch_ratio(hm)
    maps = make_maps(hm, window_m=args.window_um * 1e-6, tileable=args.tileable, detrend=args.detrend,
                     normals=args.normals, k=args.k, m_from=args.m_from, calibration=args.calibration,
                     builder=args.builder, coat_m=args.coat_m, progress=ctx.progress)
    floored = maps.statistics["m_floored_points"]
    if floored:
        ctx.warn(f"{floored} of {maps.R.size} points have R below eq. 13's zero (m < {maps.statistics['m_floor']:g}); "
                 "their m is the floor: the calibration does not reach that smooth a surface")
    extra = {"scan": str(args.file), "crop": None if args.crop is None else list(args.crop)}
    written = files.write(maps, ctx.output_folder(args.out), extra)
    return {**files.describe(maps, extra), "out": str(args.out),
            "paths": {k: str(Path(args.out) / p.name) for k, p in written.items()}}
