"""Rendering to NumPy arrays (Blender side of the analysis-by-synthesis fits)."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import bpy
import numpy as np

from ..core.util.errors import UrushiInputError
from ..core.util.results import ResultMixin

# Output settings that render_to_array changes and restores.
_IMAGE_SETTINGS = ("file_format", "color_mode", "color_depth", "exr_codec")


@contextlib.contextmanager
def _still_exr(scene: bpy.types.Scene, multilayer: bool) -> Iterator[Path]:
    """Render ``scene`` once into a temporary 32-bit OpenEXR and yield its path.

    The ``Render Result`` image exposes no pixels in background mode, hence the file. The
    scene's output settings are restored before the caller reads the file; the folder is
    removed afterwards.
    """
    render = scene.render
    settings = render.image_settings
    names = (("media_type",) if hasattr(settings, "media_type") else ()) + _IMAGE_SETTINGS
    saved = {name: getattr(settings, name) for name in names}
    saved_path = render.filepath
    with tempfile.TemporaryDirectory(prefix="urushi-render-") as tmp:
        path = Path(tmp) / "render.exr"
        try:
            if hasattr(settings, "media_type"):  # Blender 5.x: multilayer is a media type
                settings.media_type = 'MULTI_LAYER_IMAGE' if multilayer else 'IMAGE'
            settings.file_format = 'OPEN_EXR_MULTILAYER' if multilayer else 'OPEN_EXR'
            if not multilayer:
                settings.color_mode = 'RGBA'
            settings.color_depth = '32'
            settings.exr_codec = 'ZIP'
            render.filepath = str(path)
            bpy.ops.render.render(write_still=True, scene=scene.name)
        finally:
            for name, value in saved.items():
                setattr(settings, name, value)
            render.filepath = saved_path
        yield path


def render_to_array(scene: bpy.types.Scene) -> np.ndarray:
    """Render ``scene`` with its current engine and return the image.

    The still is written to a temporary 32-bit float OpenEXR (scene-linear, no view
    transform: OpenEXR stores linear values) and read back, because the ``Render Result``
    image exposes no pixels in background mode. The scene's output settings are restored.

    Returns
    -------
    numpy.ndarray
        Shape (height, width, 4), float32, scene-linear Rec.709 RGB and alpha;
        row 0 is the top of the image (docs/design.md).
    """
    from .images import read_image_file

    with _still_exr(scene, multilayer=False) as path:
        return read_image_file(path)


@contextlib.contextmanager
def quiet_output() -> Iterator[None]:
    """Silence what Blender's C/C++ code prints (importer timings on stdout, Cycles' "CUEW initialization
    failed" on stderr): stdout is the command's JSON, stderr its one error line."""
    sys.stdout.flush()
    sys.stderr.flush()
    _flush_c_streams()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        _flush_c_streams()  # what C/C++ buffered (a pipe's stdout is block-buffered) goes to /dev/null too
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def _flush_c_streams() -> None:
    """``fflush(NULL)``: the C library's buffered output (Blender's printf and std::cout share it)."""
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to ask (Windows): nothing buffered to lose
        pass


# --------------------------------------------------------------------------- render device

#: ``--device`` choices: ``auto`` = a GPU when Cycles lists one, else the CPU; ``cpu`` (the default) ; ``gpu``.
DEVICES = ("auto", "cpu", "gpu")
#: Cycles' GPU back-ends, most preferred first (OptiX before CUDA on an NVIDIA card).
GPU_BACKENDS = ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL")
_session = {"device": 'CPU'}  # what every Cycles setup below uses (configure, apply_plan, the demo)


@dataclass(frozen=True)
class RenderDevice(ResultMixin):
    """The device Cycles renders on: what was asked (``auto``/``cpu``/``gpu``), what is used (``CPU``/``GPU``),
    the GPU back-end (``NONE`` on the CPU) and the GPUs' names."""

    requested: str
    device: str
    backend: str
    gpus: tuple[str, ...] = ()


def gpus() -> tuple[str, tuple[str, ...]]:
    """The first GPU back-end (:data:`GPU_BACKENDS`) for which Cycles lists a device, and their names."""
    prefs = bpy.context.preferences.addons["cycles"].preferences
    with quiet_output():  # Cycles prints a warning for every driver library it does not find
        for backend in GPU_BACKENDS:
            try:
                prefs.compute_device_type = backend
            except TypeError:  # not in this build (Metal off macOS)
                continue
            prefs.refresh_devices()
            found = [d for d in prefs.get_devices_for_type(backend) if d.type != 'CPU']
            if found:
                for d in prefs.devices:
                    d.use = d in found  # the GPUs only: a CPU beside them would change the timing, not the image
                return backend, tuple(d.name for d in found)
        prefs.compute_device_type = 'NONE'
    return 'NONE', ()


def choose_device(requested: str = "cpu") -> RenderDevice:
    """Choose the render device of this session (every later Cycles setup uses it) and say which it is.

    Raises
    ------
    UrushiInputError
        ``gpu`` where Cycles lists no GPU, or an unknown choice.
    """
    if requested not in DEVICES:
        raise UrushiInputError(f"--device {requested}: use one of {', '.join(DEVICES)}")
    backend, names = ('NONE', ()) if requested == "cpu" else gpus()
    if requested == "gpu" and not names:
        raise UrushiInputError("--device gpu: Cycles finds no GPU here (" + ", ".join(GPU_BACKENDS) + "); "
                               "use --device cpu, or --device auto to use a GPU only where there is one")
    _session["device"] = 'GPU' if names else 'CPU'
    return RenderDevice(requested, _session["device"], backend, names)


def current_device() -> str:
    """``CPU`` or ``GPU``: the device :func:`choose_device` chose (``CPU`` until it is called)."""
    return _session["device"]


# --------------------------------------------------------------------------- simulation plans

#: Pass name (core.capture.simulation_plan) → (view-layer switch, EXR layer names on 4.2 / 5.x, channels).
_PASSES: dict[str, tuple[str | None, tuple[str, ...], int]] = {
    "combined": (None, ("Combined",), 4),
    "normal": ("use_pass_normal", ("Normal",), 3),
    "position": ("use_pass_position", ("Position",), 3),
    "diffuse_direct": ("use_pass_diffuse_direct", ("DiffDir", "Diffuse Direct"), 3),
    "glossy_indirect": ("use_pass_glossy_indirect", ("GlossInd", "Glossy Indirect"), 3),
    "glossy_color": ("use_pass_glossy_color", ("GlossCol", "Glossy Color"), 3),
}


def apply_plan(scene: bpy.types.Scene, plan, *, filter_width_px: float | None = None) -> None:
    """Configure Cycles (on :func:`current_device`) from a :class:`urushi.core.capture.simulation_plan.SimulationPlan`.

    Sets bounces, caustics, pixel filter, samples, denoiser and motion blur off, the
    passes, the render border (cropped, so the output is the border's size) and the light
    radius of every light in the scene. ``filter_width_px`` overrides the plan's filter
    width (the analytic method's geometry render point-samples pixel centres with 0.01).
    Works on Blender 4.2 and 5.x (the properties used exist in both; checked on 4.2.23/5.2.3).
    """
    from .scenes import use_cycles

    use_cycles(scene)
    cycles = scene.cycles
    cycles.device = current_device()
    cycles.samples = int(plan.samples)
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.max_bounces = int(plan.max_bounces)
    cycles.diffuse_bounces = int(plan.diffuse_bounces)
    cycles.glossy_bounces = int(plan.glossy_bounces)
    cycles.transmission_bounces = int(plan.transmission_bounces)
    cycles.volume_bounces = int(plan.volume_bounces)
    cycles.transparent_max_bounces = int(plan.transparent_bounces)
    cycles.caustics_reflective = bool(plan.caustics_reflective)
    cycles.caustics_refractive = bool(plan.caustics_refractive)
    cycles.pixel_filter_type = plan.pixel_filter
    cycles.filter_width = float(plan.filter_width_px if filter_width_px is None else filter_width_px)
    cycles.blur_glossy = 0.0
    cycles.sample_clamp_direct = 0.0
    cycles.sample_clamp_indirect = 0.0
    cycles.seed = 0
    scene.render.use_motion_blur = bool(plan.motion_blur)
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    for layer in scene.view_layers:
        layer.cycles.use_denoising = False
        for name, (switch, _, _) in _PASSES.items():
            if switch is not None:
                setattr(layer, switch, name in plan.passes)
    set_border(scene, plan.border_px)
    for obj in scene.objects:
        if obj.type == 'LIGHT' and obj.data.type in ('POINT', 'SPOT'):
            obj.data.shadow_soft_size = float(plan.light_radius_m)


def set_border(scene: bpy.types.Scene, border_px: tuple[int, int, int, int] | None) -> None:
    """Render only pixels ``(x0, y0, x1, y1)`` of the nominal resolution (row 0 at the top,
    x1/y1 exclusive), cropped; None renders the whole frame. Blender's border is in
    fractions with y from the bottom."""
    render = scene.render
    if border_px is None:
        render.use_border = False
        render.use_crop_to_border = False
        return
    # Fractions of the nominal size, so a resolution percentage (supersampling) scales the box.
    w, h = render.resolution_x, render.resolution_y
    x0, y0, x1, y1 = border_px
    render.use_border = True
    render.use_crop_to_border = True
    render.border_min_x, render.border_max_x = x0 / w, x1 / w
    render.border_min_y, render.border_max_y = (h - y1) / h, (h - y0) / h


def _read_multilayer(path: Path, passes: tuple[str, ...]) -> dict[str, np.ndarray]:
    from ..core.util.oiio import error_text, openimageio

    oiio = openimageio()
    found: dict[str, np.ndarray] = {}
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise RuntimeError(f"cannot read the render {path}: {error_text(oiio)}")
    try:
        sub = 0
        # Blender 4.2 writes one part with every channel, 5.x one part per pass.
        while inp.seek_subimage(sub, 0):
            spec = inp.spec()
            pixels = np.asarray(inp.read_image(sub, 0, 0, spec.nchannels, "float"), dtype=np.float32)
            pixels = pixels.reshape(spec.height, spec.width, spec.nchannels)
            names = list(spec.channelnames)
            for key in passes:
                _, layers, n = _PASSES[key]
                for layer in layers:
                    idx = [i for i, c in enumerate(names) if c.split(".")[-2:-1] == [layer]]
                    if len(idx) >= n and key not in found:
                        found[key] = np.ascontiguousarray(pixels[..., idx[:n]])
            sub += 1
    finally:
        inp.close()
    missing = [p for p in passes if p not in found]
    if missing:
        raise RuntimeError(f"the render has no {', '.join(missing)} pass (check the view layer's passes)")
    return found


def render_passes(scene: bpy.types.Scene, passes: tuple[str, ...] = ("combined",)) -> dict[str, np.ndarray]:
    """Render ``scene`` once and return the requested passes as float32 arrays.

    Writes a 32-bit multilayer OpenEXR to a temporary folder (the ``Render Result`` has no
    pixels in background mode) and reads it back with OpenImageIO. The scene's output
    settings are restored; the passes must be enabled on the view layer (:func:`apply_plan`).

    Returns
    -------
    dict
        ``combined`` (H, W, 4) RGBA; ``normal`` (H, W, 3) world-space shading normal;
        ``position`` (H, W, 3) world position [m]; ``diffuse_direct`` (H, W, 3). Row 0 is the
        top of the image; with a cropped border the arrays have the border's size.
    """
    with _still_exr(scene, multilayer=True) as path:
        return _read_multilayer(path, tuple(passes))
