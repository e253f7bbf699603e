"""``urushi roughness``: physical roughness R of a laser height map (paper §3)."""

from __future__ import annotations

import argparse
from typing import Any

NAME = "roughness"
HELP = "roughness R (std-dev of surface normals) of a height map (.csv/.txt/.asc/.xyz/.npy/.tif/.exr/.x3p)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="height map; x3p carries its units, other formats need "
                                                     "--height-unit and --pitch-um (XYZ lists: --xy-unit)")
    parser.add_argument("--pitch-um", nargs="+", type=float, metavar=("DX", "DY"),
                        help="grid pitch in micrometres: DX, or DX DY for anisotropic grids")
    parser.add_argument("--height-unit", choices=("nm", "um", "mm", "m"), help="unit of the heights in FILE")
    parser.add_argument("--xy-unit", choices=("nm", "um", "mm", "m"), help="unit of x, y in an XYZ list")
    parser.add_argument("--format", choices=("grid", "xyz", "npy", "image", "x3p"),
                        help="file format, instead of the one the extension implies")
    parser.add_argument("--detrend",
                        help="none | plane | poly:N | moving-average:W (W points, odd) | gaussian:LC_UM "
                             "(ISO 16610-61 cutoff in um); default plane")
    parser.add_argument("--border", choices=("drop", "keep"),
                        help="filter detrends: drop points within the half window of the border (default) or keep them")
    # --recipe and --sdq-differences are checked by core against its registries (RECIPES, SDQ_METHODS):
    # importing them here would load scipy for every command.
    parser.add_argument("--recipe", metavar="NAME",
                        help="paper: moving-average:51 over the whole scan, then R on a centred 201 x 101 region "
                             "(or --region); docs/roughness.md")
    parser.add_argument("--normals", choices=("pca", "gradient", "plane3x3"), default="pca",
                        help="normal estimator (default pca, as MATLAB pcnormals)")
    parser.add_argument("--k", type=int, default=6, help="neighbours of the pca estimator, query point included (default 6)")
    parser.add_argument("--crop", nargs=4, type=int, metavar=("X0", "Y0", "W", "H"),
                        help="region of interest in grid points (column, row, width, height), applied first "
                             "(before detrending)")
    parser.add_argument("--region", nargs=4, type=int, metavar=("X0", "Y0", "W", "H"),
                        help="analysis region in grid points of the (cropped) map, applied after detrending: "
                             "R, Sdq, Sq count only its points")
    parser.add_argument("--sdq-differences", metavar="central|forward", default="central",
                        help="Sdq from central differences (default) or forward differences (as surfalize)")
    parser.add_argument("--noise-nm", type=float, metavar="SIGMA",
                        help="known height noise in nm (default: estimated from local quadratic fits)")
    parser.add_argument("--noise-reference", metavar="FILE",
                        help="scan of a flat reference (same units and pitch): its R is the noise floor")
    parser.add_argument("--plot", metavar="DIR", help="write deviation.png, normals.png, shaded.png into DIR")


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Load, compute R, optionally plot; the JSON keys are those of ``RoughnessResult.to_dict()``."""
    from ..core import heightmap
    from ..core.util.errors import UrushiInputError

    if args.pitch_um is not None and len(args.pitch_um) not in (1, 2):
        raise UrushiInputError(f"--pitch-um takes DX or DX DY, got {len(args.pitch_um)} values")
    opts = dict(height_unit=args.height_unit, pitch=args.pitch_um, pitch_unit="um", xy_unit=args.xy_unit,
                format=args.format)
    ctx.progress(0.0, f"reading {args.file}")
    hm = heightmap.load(args.file, **opts)
    reference = heightmap.load(args.noise_reference, **opts) if args.noise_reference else None
    res = heightmap.roughness(hm, crop=args.crop, region=args.region, recipe=args.recipe, detrend=args.detrend,
                              border=args.border, normals=args.normals, k=args.k,
                              sdq_differences=args.sdq_differences,
                              noise_sigma=None if args.noise_nm is None else args.noise_nm * 1e-9,
                              noise_reference=reference, keep_arrays=bool(args.plot), progress=ctx.progress)
    for line in res.warnings:
        ctx.warn(line)
    out = res.to_dict()
    if args.plot:
        from ..core.heightmap import plots

        out["plots"] = {k: str(v) for k, v in plots.plot_all(res, args.plot).items()}
    return out
