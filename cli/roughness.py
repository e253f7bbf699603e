"""``urushi roughness``: physical roughness R of a laser height map (paper §3)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.heightmap import formats
from ..core.util.numbers import integer, number

NAME = "roughness"
HELP = f"roughness R (std-dev of surface normals) of a height map ({formats.extension_list()})"
_GIVEN = ", ".join(f.name for f in formats.FORMATS.values() if f.units != formats.UNITS_FROM_FILE)


def add_scan_arguments(parser: argparse.ArgumentParser, metavar: str = "FILE") -> None:
    """The height map and its unit options (``roughness``, ``maps``): read by :func:`scan_options`."""
    parser.add_argument("file", metavar=metavar, help=f"height map; instrument files and x3p carry their units, "
                                                      f"{_GIVEN} need --height-unit and --pitch-um (XYZ lists: "
                                                      "--xy-unit instead of --pitch-um)")
    parser.add_argument("--pitch-um", nargs="+", type=number(0.0, 1e6, lo_open=True, what="a pitch in um"),
                        metavar=("DX", "DY"),
                        help="grid pitch in micrometres: DX, or DX DY for anisotropic grids")
    parser.add_argument("--height-unit", choices=("nm", "um", "mm", "m"), help=f"unit of the heights in {metavar}")
    parser.add_argument("--xy-unit", choices=("nm", "um", "mm", "m"), help="unit of x, y in an XYZ list")
    parser.add_argument("--format", choices=formats.names(),
                        help="file format, instead of the one the extension implies (docs/roughness.md lists them)")


def scan_options(args: argparse.Namespace) -> dict[str, Any]:
    """``heightmap.load`` keyword arguments from the options of :func:`add_scan_arguments`."""
    from ..core.util.errors import UrushiInputError

    if args.pitch_um is not None and len(args.pitch_um) not in (1, 2):
        raise UrushiInputError(f"--pitch-um takes DX or DX DY, got {len(args.pitch_um)} values")
    return dict(height_unit=args.height_unit, pitch=args.pitch_um, pitch_unit="um", xy_unit=args.xy_unit,
                format=args.format)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scan_arguments(parser)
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
    parser.add_argument("--k", type=integer(3, 64, what="a neighbour count"),
                        default=6, help="neighbours of the pca estimator, query point included (default 6)")
    parser.add_argument("--crop", nargs=4, type=integer(0, 1 << 31, what="grid points"), metavar=("X0", "Y0", "W", "H"),
                        help="region of interest in grid points (column, row, width, height), applied first "
                             "(before detrending)")
    parser.add_argument("--region", nargs=4, type=integer(0, 1 << 31, what="grid points"),
                        metavar=("X0", "Y0", "W", "H"),
                        help="analysis region in grid points of the (cropped) map, applied after detrending: "
                             "R, Sdq, Sq count only its points")
    parser.add_argument("--sdq-differences", metavar="central|forward", default="central",
                        help="Sdq from central differences (default) or forward differences (as surfalize)")
    parser.add_argument("--noise-nm", type=number(0.0, 1e9, what="a height noise in nm"), metavar="SIGMA",
                        help="known height noise in nm (default: estimated from local quadratic fits)")
    parser.add_argument("--noise-reference", metavar="FILE",
                        help="scan of a flat reference (same units and pitch; a file with its own units uses "
                             "them): its R is the noise floor")
    parser.add_argument("--plot", metavar="DIR", help="write deviation.png, normals.png, shaded.png into DIR")


def files(args: argparse.Namespace):
    """Inputs (the height map, the noise reference) and outputs (the plot folder) of the command."""
    from ..core.util.paths import folder_outputs

    return ([("FILE", args.file), ("--noise-reference", args.noise_reference)],
            folder_outputs("--plot", args.plot, PLOT_NAMES))


#: What ``--plot DIR`` writes (core.heightmap.plots.plot_all).
PLOT_NAMES = ("deviation.png", "normals.png", "shaded.png")


#: Largest ratio of the two pitches: the pca stencil's search grows with it (a 1e9 ratio needed 15 GiB).
MAX_PITCH_RATIO = 1e3


def check_work(args: argparse.Namespace, hm: Any) -> None:
    """Bound the work that the options size, from the map's shape and pitch, before any of it.

    Raises UrushiInputError for a detrend window reaching past the map (``gaussian:1e9``
    would build a kernel of 10⁹ points) and for pitches more than :data:`MAX_PITCH_RATIO` apart.
    """
    from ..core.heightmap import detrend
    from ..core.util.errors import UrushiInputError
    from ..core.util.limits import check_window

    pitch = min(hm.pitch)
    # No --detrend: the default (plane) or the recipe's fixed window, which no option sizes.
    kind, param = detrend.parse(args.detrend) if args.detrend is not None else ("plane", None)
    if kind == "gaussian":
        check_window(4.0 * detrend.GAUSS_SIGMA_PER_CUTOFF * param / pitch, hm.shape, f"--detrend {args.detrend}")
    elif kind == "moving-average":
        width = param[1] if param[0] == "points" else param[1] / pitch
        check_window(width / 2.0, hm.shape, f"--detrend {args.detrend}")
    check_pitch_ratio(hm)


def check_pitch_ratio(hm: Any) -> None:
    """Refuse pitches more than :data:`MAX_PITCH_RATIO` apart (a unit mistake in DX or DY) before any work."""
    from ..core.util.errors import UrushiInputError

    if max(hm.pitch) > MAX_PITCH_RATIO * min(hm.pitch):
        raise UrushiInputError(f"--pitch-um: the pitches {hm.pitch[0] * 1e6:g} and {hm.pitch[1] * 1e6:g} um differ by "
                               f"more than {MAX_PITCH_RATIO:g} times; check the units of DX and DY")


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Load, compute R, optionally plot; the JSON keys are those of ``RoughnessResult.to_dict()``."""
    from ..core import heightmap

    opts = scan_options(args)
    ctx.progress(0.0, f"reading {args.file}")
    hm = heightmap.load(args.file, **opts)
    reference = None
    if args.noise_reference:  # a reference file with its own units takes none of the unit options
        own = formats.for_path(Path(args.noise_reference), args.format).units == formats.UNITS_FROM_FILE
        reference = heightmap.load(args.noise_reference, **(dict(format=args.format) if own else opts))
    for grid in (hm, reference) if reference is not None else (hm,):
        check_work(args, grid)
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

        written = plots.plot_all(res, ctx.output_folder(args.plot))  # staged: moved in on success
        out["plots"] = {k: str(Path(args.plot) / v.name) for k, v in written.items()}
    return out
