"""``urushi fit-curved``: Beckmann m (and R) from an HDR photo of a curved object (paper §6.2; needs bpy)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.util.numbers import number

NAME = "fit-curved"
HELP = "fit Beckmann m to an HDR photo of a curved object by rendering its mesh (analytic or render method)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.fit import curved
    from .scene import add_device_argument, add_scene_arguments

    parser.add_argument("--hdr", required=True, metavar="IMAGE", nargs="+",
                        help="linear HDR photo (EXR; A = 0 marks clipped); several photos of the same capture: one "
                             "result per photo under 'results', Blender loaded and the scene built once")
    add_scene_arguments(parser)
    parser.add_argument("--method", choices=curved.METHODS, default="auto",
                        help="auto (default): interreflection where the plan finds glossy interreflection, else "
                             "analytic; analytic: one geometry render + numpy model (direct light); "
                             "interreflection: analytic direct light + a rendered all-paths correction "
                             "(1 geometry + at most 3 renders); "
                             "render: a render per step")
    parser.add_argument("--amplitude", choices=curved.AMPLITUDES, default="free",
                        help="free (default) or absolute (photo normalized by a white reference)")
    parser.add_argument("--background", choices=curved.BACKGROUNDS, default="auto",
                        help="what besides the highlight the fit models (default auto: diffuse if there is a floor)")
    parser.add_argument("--profile", choices=curved.PROFILES, default="line",
                        help="line: across the highlight line (Fig. 19, default); mask: every pixel of the region")
    parser.add_argument("--register", action="store_true", help="shift the photo onto the model's highlight")
    parser.add_argument("--ior", type=number(what="a refractive index"),
                        default=1.5, help="refractive index of the coating (default 1.5)")
    parser.add_argument("--noise-target", type=number(0.0, 1.0, lo_open=True, what="a relative noise"),
                        default=0.01, help="plan's noise target (default 0.01)")
    parser.add_argument("--m-min", type=number(what="a Beckmann m"),
                        default=curved.M_BOUNDS[0], help="search interval low end")
    parser.add_argument("--m-max", type=number(what="a Beckmann m"),
                        default=curved.M_BOUNDS[1], help="search interval high end")
    parser.add_argument("--calibration", metavar="FILE", help="calibration JSON for R (default: the paper's eq. 13)")
    parser.add_argument("--plot", metavar="DIR", help="write the captured vs fitted profile plot here")
    add_device_argument(parser)


def files(args: argparse.Namespace):
    """Inputs (photos, capture, mesh, calibration) and the plot folder of the command."""
    from ..core.util.paths import folder_outputs

    plots = [f"{Path(path).stem}_fit_curved_{args.method}.png" for path in args.hdr]
    return ([*(("--hdr", path) for path in args.hdr), ("--capture", args.capture), ("--mesh", args.mesh),
             ("--calibration", args.calibration)], folder_outputs("--plot", args.plot, plots))


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """Fit each photo; one photo gives its ``CurvedFit.to_dict()``, several ``{"count", "results"}``.

    Every photo is read and checked (same size, the capture's) before the first render; a photo
    that fails its fit fails the command, naming it, and no plot is written.
    """
    from ..core import hdr
    from ..core.capture.photo import read_photo_inputs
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
    first = read_photo_inputs(args.hdr[0], lambda size: capture_from_args(args, image_size=size), args.mesh,
                              args.mesh_units)
    capture, mesh = first.capture, first.mesh
    images = [first.photo, *(hdr.read(path) for path in args.hdr[1:])]
    h, w = images[0].rgb.shape[:2]
    for path, image in zip(args.hdr, images):
        if image.rgb.shape[:2] != (h, w):
            raise UrushiInputError(f"--hdr {path}: {image.rgb.shape[1]} x {image.rgb.shape[0]} px, but "
                                   f"{args.hdr[0]} is {w} x {h}; photos fitted together share one capture")
    for note in mesh.notes:  # the reader rewound faces (file normals, or a consistent winding): say so
        ctx.warn(note)
    from ..core.calibration.load import load_calibration

    calibration = load_calibration(args.calibration)
    require_bpy(NAME)
    from ..addon import curved as fit, render, scenes

    device = render.choose_device(args.device).to_dict()
    scene = scenes.fresh_capture_file()  # the capture scene alone: nothing else renders
    built = scenes.build_capture_scene(scene, capture, mesh=mesh)
    results, many = [], len(images) > 1
    for k, (path, image) in enumerate(zip(args.hdr, images)):
        try:
            result = fit.fit_curved(scene, capture, built.object, image.rgb, image.valid, method=args.method,
                                    amplitude=args.amplitude, background=args.background, profile=args.profile,
                                    ior=args.ior, mesh=mesh, noise_target=args.noise_target, register=args.register,
                                    bounds=(args.m_min, args.m_max), calibration=calibration,
                                    progress=_progress(ctx, k, len(images)))
        except UrushiInputError as exc:
            if not many:
                raise
            raise UrushiInputError(f"{path}: {exc}") from None
        for warning in result.warnings:
            ctx.warn(f"{path}: {warning}" if many else warning)
        results.append((path, result))
    outs = [{**_output(path, result, args, ctx, mesh.notes), "device": device} for path, result in results]
    if len(outs) == 1:
        return outs[0]
    return {"count": len(outs), "device": device,
            "results": [{"image": str(path), **out} for (path, _), out in zip(results, outs)]}


def _progress(ctx: Any, k: int, n: int):
    """Photo k of n's progress as a share of the whole command."""
    return lambda f, msg: ctx.progress((k + f) / n, msg if n == 1 else f"photo {k + 1}/{n}: {msg}")


def _output(path: str, result, args: argparse.Namespace, ctx: Any, notes: tuple[str, ...] = ()) -> dict[str, Any]:
    from ..core.fit import curved

    out = result.to_dict()
    out["warnings"] = list(notes) + out["warnings"]
    if args.plot:
        name = f"{Path(path).stem}_fit_curved_{args.method}.png"
        curved.plot_profiles(result, ctx.output_folder(args.plot) / name,  # staged: moved in on success
                             title=f"{Path(path).name}: {result.method} fit")
        out["plot"] = str(Path(args.plot) / name)
    return out
