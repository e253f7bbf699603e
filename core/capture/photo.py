"""What a fit of a photographed object starts from: the HDR photo, the capture at the photo's size,
and the object's mesh (paper §6.2). Shared by ``urushi fit-curved`` and Blender's Fit Roughness to
Photo, so both read and check their inputs the same way before any render."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Optional

from ..hdr import HDRImage, read as read_hdr
from . import mesh_io
from .description import Capture


@dataclass(frozen=True)
class PhotoInputs:
    """The photo (linear RGB, validity mask), the capture sized to it, the mesh in metres or None."""

    photo: HDRImage
    capture: Capture
    mesh: Optional[mesh_io.Mesh]


def read_photo_inputs(hdr_path: str | os.PathLike, capture_for: Callable[[tuple[int, int]], Capture],
                      mesh_path: str | os.PathLike | None = None, mesh_units: str = "mm") -> PhotoInputs:
    """Read the photo, make its capture and read the mesh; UrushiInputError on a bad file.

    Parameters
    ----------
    hdr_path
        Linear HDR photo (EXR; A = 0 marks clipped pixels).
    capture_for
        ``capture_for((width, height))`` → the capture whose camera has the photo's size in
        pixels (the size sets the camera's resolution and focal length in pixels).
    mesh_path, mesh_units
        OBJ or PLY of the object and its length unit; None: the caller's object.

    Examples
    --------
    >>> from urushi.core.capture import description
    >>> inputs = read_photo_inputs("cup.exr", lambda size: description.preset("sake-cup", width=size[0],
    ...                            height=size[1]), "cup.obj")
    """
    photo = read_hdr(hdr_path)
    h, w = photo.rgb.shape[:2]
    mesh = mesh_io.read_mesh(mesh_path, mesh_units) if mesh_path else None
    return PhotoInputs(photo, capture_for((w, h)), mesh)
