"""``urushi scene``: a Cycles capture scene (camera, light, object) written to a .blend (needs bpy)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer, number

NAME = "scene"
HELP = "build a Cycles scene of the capture geometry (preset or options, OBJ/PLY mesh) into a .blend"


def add_scene_arguments(parser: argparse.ArgumentParser) -> None:
    """The capture options shared by ``scene`` and ``fit-curved`` (lengths in mm, angles in degrees)."""
    from ..core.capture.description import PRESETS

    g = parser.add_argument_group("capture geometry (docs/design.md convention)")
    g.add_argument("--preset", choices=tuple(PRESETS), help="the paper's setups: " + ", ".join(PRESETS))
    g.add_argument("--capture", metavar="JSON", help="a capture description written by `scene --capture-out`")
    g.add_argument("--mesh", metavar="FILE", help="the object: OBJ or PLY (scanner output)")
    g.add_argument("--mesh-units", default="mm", choices=("mm", "cm", "m", "um"),
                   help="length unit of the mesh file (default mm)")
    g.add_argument("--camera-distance-mm", type=number(what="a distance in mm"), metavar="D")
    g.add_argument("--camera-tilt-deg", type=number(what="an angle in degrees"), metavar="T", help="from +Z towards +X")
    g.add_argument("--light-distance-mm", type=number(what="a distance in mm"), metavar="D")
    g.add_argument("--light-tilt-deg", type=number(what="an angle in degrees"), metavar="T", help="from +Z towards -X")
    g.add_argument("--light-radius-mm", type=number(what="a radius in mm"),
                   metavar="R", help="sphere light radius, 0 = point light")
    intr = g.add_mutually_exclusive_group()
    intr.add_argument("--deg-per-px", type=number(what="an angle in degrees"),
                      metavar="DEG", help="angle of one pixel at the centre")
    intr.add_argument("--focal-mm", type=number(0.0, 1e6, lo_open=True, what="a focal length in mm"),
                      metavar="F", help="focal length (with --sensor-mm)")
    g.add_argument("--sensor-mm", type=number(0.0, 1e6, lo_open=True, what="a sensor width in mm"),
                   metavar="W", help="sensor width for --focal-mm")
    g.add_argument("--width", type=integer(what="pixels"), metavar="W", help="image width in pixels")
    g.add_argument("--height", type=integer(what="pixels"), metavar="H", help="image height in pixels")


def add_device_argument(parser: argparse.ArgumentParser) -> None:
    """``--device auto|cpu|gpu``: where Cycles renders (the chosen device is in the JSON result)."""
    parser.add_argument("--device", choices=("auto", "cpu", "gpu"), default="cpu",
                        help="Cycles render device: cpu (default), gpu (exit 2 where Cycles finds none) or auto "
                             "(a GPU where Cycles lists one, else the CPU)")


def capture_from_args(args: argparse.Namespace, image_size: tuple[int, int] | None = None):
    """The :class:`~urushi.core.capture.description.Capture` of the options: preset or file, then overrides."""
    from ..core.capture import description as cap
    from ..core.util.errors import UrushiInputError
    from ..core.util.limits import check_memory

    if args.capture and args.preset:
        raise UrushiInputError("give either --preset or --capture, not both")
    base = cap.Capture.read(args.capture) if args.capture else cap.preset(args.preset or "flat")
    changes: dict[str, Any] = {}
    for opt in ("camera_distance_mm", "camera_tilt_deg", "light_distance_mm", "light_tilt_deg", "light_radius_mm"):
        if getattr(args, opt) is not None:
            changes[opt] = getattr(args, opt)
    if args.deg_per_px is not None:
        changes["deg_per_px"] = args.deg_per_px
    if args.focal_mm is not None or args.sensor_mm is not None:
        if args.focal_mm is None or args.sensor_mm is None:
            raise UrushiInputError("--focal-mm and --sensor-mm go together (focal length and sensor width in mm)")
        changes.update(focal_mm=args.focal_mm, sensor_mm=args.sensor_mm)
    width = args.width if args.width is not None else (image_size[0] if image_size else None)
    height = args.height if args.height is not None else (image_size[1] if image_size else None)
    if width is not None:
        changes["width"] = width
    if height is not None:
        changes["height"] = height
    if changes:
        changes.setdefault("preset", "")
    capture = base.replace(**changes) if changes else base
    check_memory(RENDER_BYTES_PER_PIXEL * capture.width * capture.height,
                 f"a {capture.width} x {capture.height} render of the capture")
    return capture


#: Peak memory of a capture render per pixel (four RGBA float32 buffers: combined and passes): an estimate
#: on the safe side, so that `--width 65536 --height 65536` is refused before Blender starts.
RENDER_BYTES_PER_PIXEL = 64


def bpy_available() -> bool:
    """Whether the bpy module can be imported here (without importing it)."""
    import importlib.util

    if "bpy" in sys.modules:
        return sys.modules["bpy"] is not None  # None: blocked (the fuzzer does)
    return importlib.util.find_spec("bpy") is not None


def require_bpy(command: str):
    from ..core.util.errors import UrushiDependencyError

    try:
        import bpy
    except ImportError as exc:
        raise UrushiDependencyError(f"`{command}` needs Blender: run it as `blender -b -c urushi {command} ...` "
                                    "or in a Python with the bpy module") from exc
    return bpy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scene_arguments(parser)
    parser.add_argument("--m", type=number(1e-5, 1.0, what="a Beckmann m"), metavar="M",
                        help="give the object a Cook-Torrance material of Beckmann m (default: none)")
    parser.add_argument("--ior", type=number(1.0, 3.0, lo_open=True, what="a refractive index"),
                        default=1.5, help="refractive index of that material (default 1.5)")
    parser.add_argument("--noise-target", type=number(0.0, 1.0, lo_open=True, what="a relative noise"), default=0.01,
                        help="per-pixel noise of the plan's render relative to the peak (default 0.01)")
    add_device_argument(parser)
    parser.add_argument("--capture-out", metavar="JSON", help="also write the capture description as JSON")
    parser.add_argument("-o", "--out", required=True, metavar="OUT.blend", help="output .blend file")


def files(args: argparse.Namespace):
    """Inputs (capture description, mesh) and outputs (.blend, capture JSON) of the command."""
    from ..core.capture.description import FILE_FORMAT, Capture
    from ..core.util.paths import Output

    outs = [Output("-o", Path(args.out))]
    if args.capture_out:
        outs.append(Output("--capture-out", Path(args.capture_out), json_format=FILE_FORMAT,
                           legacy_keys=frozenset(f.name for f in dataclasses.fields(Capture))))
    return [("--capture", args.capture), ("--mesh", args.mesh)], outs


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.capture import mesh_io, simulation_plan
    from ..core.util.atomic import atomic_path
    from ..core.util.errors import UrushiInputError

    out = Path(args.out)
    if out.suffix.lower() != ".blend":
        raise UrushiInputError(f"{out}: the output must be a .blend file; use -o NAME.blend")
    capture = capture_from_args(args)
    if args.mesh and not bpy_available():
        mesh_io.read_mesh(args.mesh, args.mesh_units)  # a damaged mesh is named even where Blender is missing
    bpy = require_bpy(NAME)
    from ..addon import meshes, render, scenes

    device = render.choose_device(args.device)  # saved in the .blend's render settings
    surveyed = meshes.check_importable(args.mesh, args.mesh_units) if args.mesh else None  # before the file is replaced
    # A new file whose only scene is the capture scene (no factory Cube/Light/Camera in the renders).
    scene = scenes.fresh_capture_file()
    obj = mesh = None
    if args.mesh:
        ctx.progress(0.1, f"importing {args.mesh}")
        obj, mesh = meshes.import_mesh(args.mesh, args.mesh_units, name=f"{scenes.PREFIX} {Path(args.mesh).stem}",
                                       surveyed=surveyed)
    ctx.progress(0.3, "simulation plan")
    plan = simulation_plan.make_plan(capture, mesh, concave=False if mesh is None else None,
                                     noise_target=args.noise_target,
                                     caster=None if mesh is None else meshes.caster_for(obj, mesh))
    material = None
    if args.m is not None:
        from ..addon import materials

        material = materials.build_material(f"Urushi m={args.m:g}", args.m, ior=args.ior)
    ctx.progress(0.5, "building the capture scene")
    built = scenes.build_capture_scene(scene, capture, obj=obj, material=material)
    render.apply_plan(scene, plan)
    ctx.progress(0.8, f"writing {out}")
    if args.capture_out:
        capture.write(ctx.output(args.capture_out))
    with atomic_path(ctx.output(out)) as tmp:  # atomic_path: Blender's .blend1 backups stay out
        bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, check_existing=False)
    ctx.progress(1.0, "done")
    return {"out": str(out), "scene": scene.name, "capture": capture.to_dict(), "plan": plan.to_dict(),
            "device": device.to_dict(),
            "objects": {"camera": built.camera.name, "light": built.light.name, "object": built.object.name},
            "mesh": None if mesh is None else {"file": args.mesh, "faces": mesh.n_faces, "units": args.mesh_units,
                                               "notes": list(mesh.notes)}}
