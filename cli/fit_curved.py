"""``urushi fit-curved``: Beckmann m (and R) from an HDR photo of a curved object (paper §6.2; needs bpy)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "fit-curved"
HELP = "fit Beckmann m to an HDR photo of a curved object by rendering its mesh (analytic or render method)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.fit import curved
    from .scene import add_scene_arguments

    parser.add_argument("--hdr", required=True, metavar="IMAGE", help="linear HDR photo (EXR; A = 0 marks clipped)")
    add_scene_arguments(parser)
    parser.add_argument("--method", choices=curved.METHODS, default="analytic",
                        help="analytic: one geometry render + numpy model (default); render: a render per step")
    parser.add_argument("--amplitude", choices=curved.AMPLITUDES, default="free",
                        help="free (default) or absolute (photo normalized by a white reference)")
    parser.add_argument("--background", choices=curved.BACKGROUNDS, default="auto",
                        help="what besides the highlight the fit models (default auto: diffuse if there is a floor)")
    parser.add_argument("--profile", choices=curved.PROFILES, default="line",
                        help="line: across the highlight line (Fig. 19, default); mask: every pixel of the region")
    parser.add_argument("--register", action="store_true", help="shift the photo onto the model's highlight")
    parser.add_argument("--ior", type=float, default=1.5, help="refractive index of the coating (default 1.5)")
    parser.add_argument("--noise-target", type=float, default=0.01, help="plan's noise target (default 0.01)")
    parser.add_argument("--m-min", type=float, default=curved.M_BOUNDS[0], help="search interval low end")
    parser.add_argument("--m-max", type=float, default=curved.M_BOUNDS[1], help="search interval high end")
    parser.add_argument("--calibration", metavar="FILE", help="calibration JSON for R (default: the paper's eq. 13)")
    parser.add_argument("--plot", metavar="DIR", help="write the captured vs fitted profile plot here")


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.capture.photo import read_photo_inputs
    from ..core.fit import curved
    from ..core.util.errors import UrushiInputError
    from .scene import capture_from_args, require_bpy

    if not args.mesh:
        raise UrushiInputError("fit-curved needs the object's shape: give --mesh FILE (OBJ or PLY)")
    # Option checks first: a bad option must not cost a render (nor print Blender's render log).
    if not 0.0 < args.m_min < args.m_max:
        raise UrushiInputError(f"--m-min {args.m_min:g} --m-max {args.m_max:g}: need 0 < m-min < m-max "
                               "(the interval the fit searches)")
    if not 1.0 < args.ior <= 3.0:
        raise UrushiInputError(f"--ior {args.ior:g}: a dielectric lacquer needs 1 < IOR <= 3 (urushi ≈ 1.5)")
    inputs = read_photo_inputs(args.hdr, lambda size: capture_from_args(args, image_size=size), args.mesh,
                               args.mesh_units)
    image, capture, mesh = inputs.photo, inputs.capture, inputs.mesh
    from ..core.calibration.load import load_calibration

    calibration = load_calibration(args.calibration)
    require_bpy(NAME)
    from ..addon import curved as fit, scenes

    scene = scenes.fresh_capture_file()  # the capture scene alone: nothing else renders
    built = scenes.build_capture_scene(scene, capture, mesh=mesh)
    result = fit.fit_curved(scene, capture, built.object, image.rgb, image.valid, method=args.method,
                            amplitude=args.amplitude, background=args.background, profile=args.profile,
                            ior=args.ior, mesh=mesh, noise_target=args.noise_target, register=args.register,
                            bounds=(args.m_min, args.m_max), calibration=calibration, progress=ctx.progress)
    for warning in result.warnings:
        ctx.warn(warning)
    out = result.to_dict()
    if args.plot:
        folder = Path(args.plot)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{Path(args.hdr).stem}_fit_curved_{args.method}.png"
        curved.plot_profiles(result, path, title=f"{Path(args.hdr).name}: {args.method} fit")
        out["plot"] = str(path)
    return out
