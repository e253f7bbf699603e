"""``urushi fit-flat``: Beckmann roughness m from an HDR image of a flat sample (paper §4.2)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from ..core.util.numbers import number

NAME = "fit-flat"
HELP = "fit the Beckmann roughness m to the highlight in an HDR image of a flat sample (eq. 10-12)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", metavar="IMAGE", nargs="+",
                        help="HDR EXR (RGBA, A = 0 invalid; IMAGE.variance.exr used if present); several: one "
                             "result per image, in order, under 'results'")
    parser.add_argument("--deg-per-px", type=number(what="the angle of one pixel in degrees"),
                        required=True, metavar="DEG",
                        help="angle of one pixel at the image centre in degrees (the paper: 0.0246)")
    parser.add_argument("--distance-mm", type=number(0.0, 1e9, lo_open=True, what="a distance in mm"),
                        default=1160.0, metavar="D",
                        help="camera (and co-located light) distance from the sample, mm (default 1160)")
    parser.add_argument("--light-radius-mm", type=number(0.0, 1e9, what="a radius in mm"), default=0.0, metavar="R",
                        help="radius of the light, mm; > 0 turns the light model on (default 0: point light)")
    parser.add_argument("--light-shape", choices=("disk", "sphere"), default="disk", help="shape of the light (default disk)")
    parser.add_argument("--light-position-mm", type=number(-1e9, 1e9, what="a coordinate in mm"),
                        nargs=3, metavar=("X", "Y", "Z"),
                        help="light centre in mm when it is not at the camera (world axes of docs/design.md)")
    parser.add_argument("--no-light-model", action="store_true",
                        help="treat the light as a point even with --light-radius-mm (the bias is reported)")
    parser.add_argument("--no-footprint", action="store_true", help="evaluate the model at pixel centres only")
    parser.add_argument("--model", choices=("beckmann", "ggx", "phong", "gaussian"), default="beckmann",
                        help="lobe to fit (default beckmann, eq. 10)")
    parser.add_argument("--amplitude", choices=("free", "paper", "physical"), default="free",
                        help="free: fitted scale (default); paper: f absolute as eq. 10; physical: scale = F0")
    parser.add_argument("--offset", action="store_true", help="fit a constant offset (diffuse floor) too")
    parser.add_argument("--method", choices=("profile", "2d"), default="profile",
                        help="radial profile (default) or direct fit to every pixel")
    parser.add_argument("--anisotropic", action="store_true",
                        help="also fit an anisotropic Beckmann lobe (m_u, m_v, angle) to every pixel; the isotropic "
                             "result is unchanged and 'anisotropic' says whether the AIC supports anisotropy")
    parser.add_argument("--grid-only", action="store_true", help="the paper's method only: m = 1/i, no refinement")
    parser.add_argument("--no-compare", action="store_true", help="skip the model comparison")
    parser.add_argument("--weights", choices=("auto", "variance", "none"), default="auto",
                        help="pixel weights: 1/variance when available (auto, default), required, or none")
    parser.add_argument("--channel", choices=("Y", "R", "G", "B", "mean"), default="Y",
                        help="intensity channel (default Y, Rec. 709 luminance)")
    parser.add_argument("--peak", type=number(-1e9, 1e9, what="a pixel coordinate"), nargs=2, metavar=("X", "Y"),
                        help="manual peak position in pixels (x = column, y = row from the top)")
    parser.add_argument("--fit-radius-px", type=number(what="a radius in pixels"),
                        metavar="R", help="radius of the fitted disc (default 5 half widths)")
    parser.add_argument("--ior", type=number(1.0, 3.0, lo_open=True, what="a refractive index"),
                        default=1.5, help="physical mode: index for the Fresnel term (default 1.5)")
    parser.add_argument("--white-reflectance", type=number(0.0, 1.0, lo_open=True, what="a reflectance"), default=1.0,
                        help="physical mode: reflectance of the white reference (default 1.0)")
    parser.add_argument("--plot", metavar="DIR", help="write fit_flat_profile.png (Fig. 13) and fit_flat_grid.png (Fig. 12); "
                        "with several images IMAGE_profile.png and IMAGE_grid.png")


def files(args: argparse.Namespace):
    """Inputs (each EXR and its variance side file) and outputs (the plot folder) of the command."""
    from ..core.hdr import variance_path
    from ..core.util.paths import folder_outputs

    images = [Path(image) for image in args.image]
    inputs = [("IMAGE", image) for image in images]
    inputs += [("IMAGE (variance)", variance_path(image)) for image in images if os.path.lexists(variance_path(image))]
    stems = ["fit_flat"] if len(images) == 1 else [image.stem for image in images]
    names = [f"{stem}_{kind}.png" for stem in stems for kind in ("profile", "grid")]
    return inputs, folder_outputs("--plot", args.plot, names)


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Fit each image and optionally plot; the JSON keys are those of ``FlatFit.to_dict()`` (+ ``plots``).

    One image: that object. Several (one process, so imports are paid once): ``{"count": n, "results":
    [...]}`` with each result's ``image``; any image's bad input fails the command (naming the image) and
    nothing is written, as plots are written only after every fit succeeded.
    """
    from ..core.util.errors import UrushiInputError

    images = list(args.image)  # files(args) checked them, and the plot folder, before any fit
    if len(images) == 1:
        return _output(_fit(images[0], args, ctx, ctx.progress), args, ctx, "fit_flat")
    fits = []
    for k, image in enumerate(images):
        ctx.progress(k / len(images), f"image {k + 1} of {len(images)}: {image}")
        try:
            fits.append(_fit(image, args, ctx, None, prefix=f"{image}: "))
        except UrushiInputError as exc:
            raise UrushiInputError(f"{image}: {exc}") from None
    results = [{"image": str(image), **_output(res, args, ctx, Path(image).stem)} for image, res in zip(images, fits)]
    return {"count": len(results), "results": results}


def _fit(image: str, args: argparse.Namespace, ctx: Any, progress: Any, prefix: str = ""):
    """``fit_flat`` of one image with the command's options; its warnings go to ``ctx`` after ``prefix``."""
    from ..core import fit

    res = fit.fit_flat(
        image, args.deg_per_px, distance_m=args.distance_mm / 1000.0,
        light_radius_m=args.light_radius_mm / 1000.0, light_shape=args.light_shape,
        light_position_m=None if args.light_position_mm is None else [v / 1000.0 for v in args.light_position_mm],
        light_model=not args.no_light_model, footprint=not args.no_footprint, model=args.model,
        amplitude=args.amplitude, offset=args.offset, method=args.method, refine=not args.grid_only,
        compare=not args.no_compare, weights=args.weights, channel=args.channel,
        peak=None if args.peak is None else tuple(args.peak), fit_radius_px=args.fit_radius_px, ior=args.ior,
        white_reflectance=args.white_reflectance, anisotropic=args.anisotropic, progress=progress)
    for line in res.warnings:
        ctx.warn(prefix + line)
    return res


def _output(res, args: argparse.Namespace, ctx: Any, stem: str) -> dict[str, Any]:
    out = res.to_dict()
    if args.plot:
        from ..core.fit import plots

        written = plots.write_plots(res, ctx.output_folder(args.plot), stem=stem)  # staged: moved in on success
        out["plots"] = [str(Path(args.plot) / p.name) for p in written]
    return out
