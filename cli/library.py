"""``urushi library publish``: library samples as a Blender asset library .blend (needs bpy)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "library"
HELP = "publish library samples (and/or the paper's presets) as material assets into a .blend asset library"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("publish",), help="publish: write the material assets")
    parser.add_argument("library", nargs="?", metavar="LIB.json",
                        help="sample library JSON/CSV to publish (with --presets: after the presets)")
    parser.add_argument("--presets", action="store_true", help="publish the paper's samples (built-in presets)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT.blend",
                        help="asset .blend; blender_assets.cats.txt is written or extended beside it")
    parser.add_argument("--builder", choices=("cook-torrance", "principled"), default="cook-torrance",
                        help="material builder (default cook-torrance, with a Principled export twin)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="calibration JSON or library for samples with R only (default: the paper's eq. 13)")
    parser.add_argument("--no-previews", action="store_true", help="skip the rendered previews (about 1 s each)")


def files(args: argparse.Namespace):
    """Inputs (library, calibration) and outputs (the .blend and the catalog file beside it)."""
    from ..core.export.asset_catalog import CATALOG_FILE
    from ..core.util.paths import Output

    out = Path(args.out)
    return ([("LIB.json", args.library), ("--calibration", args.calibration)],
            [Output("-o", out), Output("-o", out.parent / CATALOG_FILE)])


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.calibration import library
    from ..core.calibration.load import load_calibration
    from ..core.util.errors import UrushiDependencyError, UrushiInputError

    out = Path(args.out)
    if not args.library and not args.presets:
        raise UrushiInputError("nothing to publish: give LIB.json, --presets or both")
    lib = library.presets() if args.presets else None
    if args.library:
        own = library.read_any(args.library)
        lib = library.merge(lib, own).library if lib is not None else own
    calibration = load_calibration(args.calibration)
    try:
        import bpy  # noqa: F401  (the materials and the .blend need Blender)
    except ImportError as exc:
        raise UrushiDependencyError("`library publish` needs Blender: run it as `blender -b -c urushi library "
                                    "publish ...` or in a Python with the bpy module") from exc
    from ..addon import assets

    result = assets.publish(lib, out, builder=args.builder, calibration=calibration,
                            calibration_label=args.calibration or "paper",
                            previews=not args.no_previews, progress=ctx.progress, staging=ctx.staging)
    for name, reason in result.skipped:
        ctx.warn(f"sample {name!r} skipped: {reason}")
    for name, lines in result.warnings.items():
        for line in lines:
            ctx.warn(f"{name}: {line}")
    ctx.progress(1.0, f"wrote {len(result.assets)} assets to {out}")
    return {"out": str(result.out), "catalog_file": str(result.catalog_file), "assets": list(result.assets),
            "skipped": [name for name, _ in result.skipped], "warnings": result.warnings}
