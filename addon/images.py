"""The one place where Blender images and NumPy arrays meet, and where plots become images.

Arrays follow the convention of docs/design.md: shape (H, W, 4), float32, scene-linear RGBA,
row 0 at the *top*. Blender stores pixel rows bottom to top, so every conversion flips here
and nowhere else.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import bpy
import numpy as np

from ..core.util.errors import UrushiError, UrushiInputError


def image_to_array(image: bpy.types.Image) -> np.ndarray:
    """Pixels of an Image datablock as an (H, W, 4) float32 array, row 0 at the top.

    Images with fewer channels are widened: grey to RGB, alpha 1.

    Raises
    ------
    UrushiInputError
        The image has no pixels (not loaded, or its file is missing).

    Examples
    --------
    >>> image = bpy.data.images.new("x", 4, 2, float_buffer=True)
    >>> image_to_array(image).shape
    (2, 4, 4)
    """
    w, h = image.size
    channels = image.channels
    if w == 0 or h == 0:
        raise UrushiInputError(f"image {image.name!r} has no pixels; load or reload it")
    buf = np.empty(w * h * channels, dtype=np.float32)
    image.pixels.foreach_get(buf)
    px = buf.reshape(h, w, channels)[::-1]  # Blender stores the bottom row first
    if channels == 4:
        return np.ascontiguousarray(px)
    rgb = px[..., :3] if channels >= 3 else np.repeat(px[..., :1], 3, axis=-1)
    return np.concatenate([rgb, np.ones((h, w, 1), np.float32)], axis=-1)


def array_to_image(pixels: np.ndarray, name: str) -> bpy.types.Image:
    """Write an (H, W, 4) array (row 0 at the top) into the float image ``name``.

    The image of that name is reused when it has the same size (a panel keeps pointing at
    it), replaced otherwise.
    """
    h, w = pixels.shape[:2]
    image = bpy.data.images.get(name)
    if image is None or tuple(image.size) != (w, h):
        if image is not None:
            bpy.data.images.remove(image)
        image = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    image.pixels.foreach_set(np.ascontiguousarray(pixels[::-1], dtype=np.float32).ravel())
    image.update()
    return image


def read_image_file(path: str | Path) -> np.ndarray:
    """Read an image file through Blender (e.g. its render output) into an array.

    The temporary datablock is removed again, so nothing is left in ``bpy.data``.
    """
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        return image_to_array(image)
    finally:
        bpy.data.images.remove(image)


def _drop(owner: bpy.types.bpy_struct, attr: str) -> None:
    """Clear ``owner.attr``; the old image goes when nothing else (an Image Editor) uses it."""
    old = getattr(owner, attr)
    setattr(owner, attr, None)
    if old is not None and old.users == 0:
        bpy.data.images.remove(old)


@dataclass(frozen=True)
class DrawnPlots:
    """PNG plots drawn into a temporary folder, waiting to become images (or why there are none)."""

    files: Mapping[str, Path]
    folder: Path | None
    error: str | None = None


#: matplotlib settings of the plots drawn for a panel: the sidebar shows a 600 px plot at
#: 300–450 px, where matplotlib's 10 pt (15 px at 110 dpi) text would be 8–10 px; at 14 pt the
#: tick labels are about 14 px there. The plots' own sizes are relative ("small", …), so they
#: scale with it; the CLI's plots keep matplotlib's default.
PANEL_PLOT_STYLE = {"font.size": 14.0, "lines.linewidth": 2.0, "lines.markersize": 8.0}
#: Largest side (px) of a plot's preview: the panel draws the preview, not the image.
PREVIEW_MAX_PX = 1024


def draw_plots(draw: Callable[[Path], Mapping[str, Path]]) -> DrawnPlots:
    """Run ``draw(folder)`` in a new temporary folder, in :data:`PANEL_PLOT_STYLE`; no bpy, so a job's
    worker thread may call it.

    ``draw`` returns field name → PNG path. A missing matplotlib or a plot error is kept as
    :attr:`DrawnPlots.error`: the result the plots illustrate still stands.
    """
    folder = Path(tempfile.mkdtemp(prefix="urushi-plot-"))
    try:
        import matplotlib

        with matplotlib.rc_context(PANEL_PLOT_STYLE):
            return DrawnPlots(dict(draw(folder)), folder)
    except (ImportError, UrushiError, OSError) as exc:
        shutil.rmtree(folder, ignore_errors=True)
        return DrawnPlots({}, None, str(exc))


def _sharp_preview(image: bpy.types.Image) -> None:
    """The image's preview at its own size (up to :data:`PREVIEW_MAX_PX`): Blender's own preview is
    256 px, which the panel then enlarges to the sidebar's width and blurs the axis labels."""
    w, h = image.size
    step = max(1, -(-max(w, h) // PREVIEW_MAX_PX))   # ceil: every step-th pixel
    pixels = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(pixels)
    pixels = np.ascontiguousarray(pixels.reshape(h, w, 4)[::step, ::step])
    preview = image.preview_ensure()
    preview.image_size = (pixels.shape[1], pixels.shape[0])
    preview.image_pixels_float.foreach_set(pixels.ravel())


def show_plots(owner: bpy.types.bpy_struct, names: Mapping[str, str], drawn: DrawnPlots) -> str | None:
    """Put drawn plots, packed, on ``owner``'s image pointers, replacing the old images.

    The old images are cleared even when there are no new plots, so a plot of an earlier
    result never shows beside a new one. The PNGs are packed into the .blend (their folder is
    removed) and their previews made here, because a panel's ``draw()`` may only read.

    Parameters
    ----------
    owner
        Property group with ``PointerProperty(type=Image)`` fields.
    names
        Field name → image name, e.g. ``{"plot_image": "Urushi flat fit"}``.
    drawn
        From :func:`draw_plots`.

    Returns
    -------
    str or None
        ``drawn.error``: why there are no plots, for the caller's warning.

    Examples
    --------
    >>> drawn = draw_plots(lambda folder: {"plot_image": plots.plot_profile(res, folder / "p.png")})
    >>> show_plots(props, {"plot_image": "Urushi flat fit"}, drawn)
    """
    for attr in names:
        _drop(owner, attr)
    if drawn.folder is None:
        return drawn.error
    try:
        for attr, name in names.items():
            image = bpy.data.images.load(str(drawn.files[attr]), check_existing=False)
            image.name = name
            image.pack()  # the plot travels with the .blend; the temporary file goes away
            _sharp_preview(image)
            setattr(owner, attr, image)
    finally:
        shutil.rmtree(drawn.folder, ignore_errors=True)
    return None
