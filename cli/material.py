"""``urushi material``: a measured material (paper §6.1) written to a .blend file (needs bpy)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer, number

NAME = "material"
HELP = "build a measured Blender material from m, R (through eq. 13) or a library sample into a .blend"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--m", type=number(what="a Beckmann m"),
                       dest="m", metavar="M", help="Beckmann roughness m (RMS slope)")
    which.add_argument("--R", type=number(what="a roughness R"),
                       dest="R", metavar="R", help="laser roughness R → m by the calibration")
    which.add_argument("--sample", metavar="NAME",
                       help="a sample of --library (default: the paper's presets, e.g. 'sake cup')")
    parser.add_argument("--m-v", type=number(what="a Beckmann m"), dest="m_v", metavar="M_V",
                        help="anisotropic: Beckmann m along v (≤ --m, which is then m_u), e.g. from fit-flat "
                             "--anisotropic or predict --R-axes")
    parser.add_argument("--anisotropy-angle-deg", type=number(-360.0, 360.0, what="an angle in degrees"), default=0.0,
                        metavar="DEG", help="anisotropic: angle of u from the scan's +x axis (the fit's angle_deg)")
    parser.add_argument("--tangent-uv-map", default="", metavar="NAME",
                        help="anisotropic: UV map whose u is the scan's +x on the object (default: the active one)")
    parser.add_argument("--library", metavar="FILE", help="sample library JSON/CSV for --sample")
    parser.add_argument("--calibration", metavar="FILE",
                        help="calibration JSON or library for R → m (default: the paper's m = -0.0023 + 0.0831·R)")
    parser.add_argument("--builder", choices=("cook-torrance", "principled"), default="cook-torrance",
                        help="cook-torrance: Beckmann, eq. 14, Cycles (default); principled: GGX-matched, Cycles and EEVEE")
    parser.add_argument("--ior", type=number(what="a refractive index"),
                        help="refractive index (default: the sample's, else 1.50 for urushi)")
    parser.add_argument("--spectrum", metavar="CSV", help="diffuse spectral reflectance CSV (wavelength_nm, value)")
    parser.add_argument("--illuminant", default="D65", metavar="NAME|CSV",
                        help="illuminant for --spectrum: D65, A, LED-B1 … (colour-science) or a CSV (default D65)")
    parser.add_argument("--base-color", type=number(what="a linear RGB value"), nargs=3, metavar=("R", "G", "B"),
                        help="linear RGB diffuse colour (when there is no spectrum)")
    parser.add_argument("--name", help="material name (default from the sample or m)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT.blend", help="output .blend file")
    parser.add_argument("--mtlx", metavar="OUT.mtlx",
                        help="also write a MaterialX document (GGX-matched roughness, IOR, base colour)")
    parser.add_argument("--mtlx-shader", choices=("standard_surface", "open_pbr_surface"),
                        default="standard_surface", help="MaterialX shading model for --mtlx (default standard_surface)")


def files(args: argparse.Namespace):
    """Inputs (library, calibration, spectrum, illuminant CSV) and outputs (the .blend, the MaterialX file)."""
    from ..core.util.paths import Output

    illuminant = args.illuminant if args.illuminant and args.illuminant.lower().endswith(".csv") else None
    outputs = [Output("-o", Path(args.out))] + ([Output("--mtlx", Path(args.mtlx))] if args.mtlx else [])
    return ([("--library", args.library), ("--calibration", args.calibration), ("--spectrum", args.spectrum),
             ("--illuminant", illuminant)], outputs)


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.util.atomic import atomic_path
    from ..core.util.errors import UrushiInputError

    out = Path(args.out)
    if out.suffix.lower() != ".blend":
        raise UrushiInputError(f"{out}: the output must be a .blend file; use -o NAME.blend")
    mtlx = Path(args.mtlx) if args.mtlx else None
    if mtlx is not None and mtlx.suffix.lower() != ".mtlx":
        raise UrushiInputError(f"{mtlx}: --mtlx must name a .mtlx file")
    if args.m_v is not None and args.m is None:
        raise UrushiInputError("--m-v needs --m (m_u): get both from fit-flat --anisotropic or from "
                               "predict --R-axes R_U R_V")
    from .scene import bpy_available, require_bpy

    if args.spectrum and not bpy_available():  # damaged colour inputs are named even where Blender is missing
        from ..core.optics import spectra

        spectra.read_spectrum_csv(args.spectrum)
        spectra.illuminant(args.illuminant)
    bpy = require_bpy(NAME)
    from ..addon import materials

    ctx.progress(0.1, "resolving roughness and colour")
    inputs = materials.resolve_inputs(m=args.m, R=args.R, sample=args.sample, library_path=args.library,
                                      calibration_path=args.calibration, ior=args.ior,
                                      spectrum_path=args.spectrum, illuminant=args.illuminant,
                                      base_color=args.base_color)
    for note in inputs.notes:
        ctx.progress(0.2, note)
    ctx.progress(0.4, f"building the {args.builder} material")
    mat = materials.build_material(args.name or inputs.name, inputs.m, builder=args.builder, ior=inputs.ior,
                                   base_color=inputs.base_color, provenance=inputs.provenance(), m_v=args.m_v,
                                   anisotropy_angle_deg=args.anisotropy_angle_deg, tangent_uv_map=args.tangent_uv_map)
    prov = materials.material_provenance(mat)
    for warning in prov["warnings"]:  # the input warnings (eq. 13 clamped, extrapolated) included
        ctx.warn(warning)
    document = None
    if mtlx is not None and args.m_v is not None:
        ctx.warn("--mtlx writes an isotropic document with m = m_u: the anisotropy (--m-v) is not exported to MaterialX")
    if mtlx is not None:  # made before anything is written, so a bad document writes nothing
        from ..core.export import materialx, provenance

        document = materialx.document(mat.name, m=inputs.m, ior=inputs.ior, base_color=inputs.base_color,
                                      shader=args.mtlx_shader, doc=provenance.summary(prov))
    ctx.progress(0.8, f"writing {out}")
    with atomic_path(ctx.output(out)) as tmp:
        bpy.data.libraries.write(str(tmp), {mat}, fake_user=True)
    if mtlx is not None:  # staged like the .blend: both go in after the command succeeded, or neither
        ctx.output(mtlx).write_text(document, encoding="utf-8")
    ctx.progress(1.0, "done")
    return {"materials": [mat.name], "out": str(out), "builder": args.builder, "m": inputs.m, "R": inputs.R,
            "ior": inputs.ior, "base_color": list(inputs.base_color), "roughness_input": prov["roughness_input"],
            "export_roughness": prov["export_roughness"], "alpha": prov["alpha"], "warnings": prov["warnings"],
            "notes": list(inputs.notes), "mtlx": str(mtlx) if mtlx else None, "m_v": prov["m_v"],
            "anisotropy_angle_deg": prov["anisotropy_angle_deg"]}
