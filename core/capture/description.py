"""The capture description: where camera, light and object are, and what the camera sees.

A :class:`Capture` is the measurement setup of a photo in the geometry convention of
docs/design.md ("Capture geometry convention"): the object at the origin, the camera at
``d_c (sin θ_c, 0, cos θ_c)`` looking at it, the light at ``d_l (−sin θ_l, 0, cos θ_l)``,
a pinhole camera with square pixels and the principal point at the image centre.

Lengths are stored in millimetres (the command-line unit) and converted to metres by
the accessors; angles in degrees. The intrinsics are given either as ``deg_per_px``
(the angle of one pixel at the centre, ``f_px = 1/tan(deg_per_px)``) or as focal length
and sensor width in millimetres (``f_px = focal_mm / sensor_mm · width``).

The paper's setups are :data:`PRESETS`: ``flat`` (Fig. 9, co-located at 1160 mm),
``sake-cup`` (§6.1, camera 500 mm tilted 15°, light 1300 mm tilted 15° the other way)
and ``towel-holder`` (§6.2, camera 300 mm, light 1160 mm). All use the paper's camera,
0.0246° per pixel, 512 × 512.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json
from ..util.numbers import check_number
from ..util.results import ResultMixin

#: The paper's camera: 0.0246 degrees per pixel on a 512 x 512 crop (§4.2).
PAPER_DEG_PER_PX = 0.0246
PAPER_SIZE = 512
#: The ``format`` key of a capture description file (older files without it are read too).
FILE_FORMAT = "urushi-capture"


@dataclass(frozen=True)
class Capture(ResultMixin):
    """Camera, light and image of one photograph (docs/design.md geometry convention).

    Attributes
    ----------
    camera_distance_mm, camera_tilt_deg
        Camera at ``d_c (sin θ_c, 0, cos θ_c)`` [mm, degrees], looking at the origin.
    light_distance_mm, light_tilt_deg
        Light at ``d_l (−sin θ_l, 0, cos θ_l)`` [mm, degrees].
    light_radius_mm
        Radius of a sphere light [mm]; 0 is a point light.
    width, height
        Image size [px].
    deg_per_px
        Angle of one pixel at the image centre [degrees], or None when the focal length
        and sensor width are given instead.
    focal_mm, sensor_mm
        Focal length and sensor width [mm] (both or neither).
    preset
        Name of the preset this was made from ("" if none).
    """

    camera_distance_mm: float = 1160.0
    camera_tilt_deg: float = 0.0
    light_distance_mm: float = 1160.0
    light_tilt_deg: float = 0.0
    light_radius_mm: float = 0.0
    width: int = PAPER_SIZE
    height: int = PAPER_SIZE
    deg_per_px: Optional[float] = PAPER_DEG_PER_PX
    focal_mm: Optional[float] = None
    sensor_mm: Optional[float] = None
    preset: str = ""

    def __post_init__(self) -> None:
        def positive(name: str, value: Any, what: str) -> None:
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise UrushiInputError(f"{name} = {value!r}: {what} must be a positive number")

        positive("camera distance", self.camera_distance_mm, "the camera distance (mm)")
        positive("light distance", self.light_distance_mm, "the light distance (mm)")
        for name, value in (("camera tilt", self.camera_tilt_deg), ("light tilt", self.light_tilt_deg)):
            if not isinstance(value, (int, float)) or not math.isfinite(value) or not -90.0 < value < 90.0:
                raise UrushiInputError(f"{name} = {value!r} degrees: must lie strictly between -90 and 90 "
                                       "(measured from the object's +Z axis)")
        if not math.isfinite(self.light_radius_mm) or self.light_radius_mm < 0:
            raise UrushiInputError(f"light radius = {self.light_radius_mm!r} mm: use 0 for a point light "
                                   "or a positive sphere radius")
        if self.light_radius_mm >= self.light_distance_mm:
            raise UrushiInputError(f"light radius {self.light_radius_mm} mm is not smaller than the light "
                                   f"distance {self.light_distance_mm} mm; check the units (mm)")
        for name, value in (("width", self.width), ("height", self.height)):
            if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= 65536:
                raise UrushiInputError(f"image {name} = {value!r}: must be a whole number of pixels, 1..65536")
        has_dpp = self.deg_per_px is not None
        has_focal = self.focal_mm is not None or self.sensor_mm is not None
        if has_dpp == has_focal:
            raise UrushiInputError("give the camera's intrinsics either as --deg-per-px or as "
                                   "--focal-mm with --sensor-mm (exactly one of the two)")
        if has_dpp:
            if not math.isfinite(self.deg_per_px) or not 0 < self.deg_per_px < 10:
                raise UrushiInputError(f"deg_per_px = {self.deg_per_px!r}: must lie in (0, 10) degrees "
                                       "(the paper's camera has 0.0246)")
        else:
            if self.focal_mm is None or self.sensor_mm is None:
                raise UrushiInputError("--focal-mm needs --sensor-mm (the sensor width in mm) and vice versa")
            positive("focal length", self.focal_mm, "the focal length (mm)")
            positive("sensor width", self.sensor_mm, "the sensor width (mm)")
        if self.fov_x_rad() >= math.radians(170.0):
            raise UrushiInputError(f"the horizontal field of view is {math.degrees(self.fov_x_rad()):.1f} degrees; "
                                   "check deg_per_px / focal length and the image width")

    # ------------------------------------------------------------------ intrinsics
    def focal_px(self) -> float:
        """Focal length in pixels: ``1/tan(deg_per_px)`` or ``focal_mm / sensor_mm · width``."""
        if self.deg_per_px is not None:
            from .geometry import focal_px_from_deg_per_px

            return float(focal_px_from_deg_per_px(self.deg_per_px))
        return float(self.focal_mm / self.sensor_mm * self.width)

    def effective_deg_per_px(self) -> float:
        """Angle of the central pixel [degrees], ``atan(1/f_px)`` (equals ``deg_per_px`` if given)."""
        return self.deg_per_px if self.deg_per_px is not None else math.degrees(math.atan(1.0 / self.focal_px()))

    def fov_x_rad(self) -> float:
        """Horizontal field of view ``2 atan((W/2)/f_px)`` [rad]."""
        return 2.0 * math.atan(0.5 * self.width / self.focal_px())

    # ------------------------------------------------------------------ positions (metres)
    def camera_position_m(self) -> np.ndarray:
        """Camera position [m] (docs/design.md: ``d_c (sin θ_c, 0, cos θ_c)``)."""
        from .geometry import camera_position

        return np.asarray(camera_position(self.camera_distance_mm * 1e-3, math.radians(self.camera_tilt_deg)),
                          dtype=np.float64)

    def light_position_m(self) -> np.ndarray:
        """Light position [m] (docs/design.md: ``d_l (−sin θ_l, 0, cos θ_l)``)."""
        from .geometry import light_position

        return np.asarray(light_position(self.light_distance_mm * 1e-3, math.radians(self.light_tilt_deg)),
                          dtype=np.float64)

    @property
    def light_radius_m(self) -> float:
        return self.light_radius_mm * 1e-3

    def pixel_footprint_m(self) -> float:
        """Size of one pixel on a plane through the origin facing the camera [m]."""
        return self.camera_distance_mm * 1e-3 / self.focal_px()

    # ------------------------------------------------------------------ variants and I/O
    def replace(self, **changes: Any) -> "Capture":
        """A copy with some fields changed (validated again). Setting ``deg_per_px`` clears
        the focal length and sensor width, and vice versa."""
        if changes.get("deg_per_px") is not None:
            changes.setdefault("focal_mm", None)
            changes.setdefault("sensor_mm", None)
        elif changes.get("focal_mm") is not None or changes.get("sensor_mm") is not None:
            changes.setdefault("deg_per_px", None)
        return dataclasses.replace(self, **changes)

    def to_json(self) -> str:
        """The description file's text: :meth:`to_dict` with ``format`` first."""
        return json.dumps({"format": FILE_FORMAT, **self.to_dict()}, indent=2)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "capture") -> "Capture":
        """Build from a ``to_dict()`` dictionary; unknown keys are an error (typos would be silent)."""
        if not isinstance(data, dict):
            raise UrushiInputError(f"{source}: a capture description must be a JSON object")
        data = dict(data)
        if data.pop("format", FILE_FORMAT) != FILE_FORMAT:
            raise UrushiInputError(f"{source}: format is not {FILE_FORMAT!r}; give a capture description "
                                   "written by `urushi scene --capture-out`")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise UrushiInputError(f"{source}: unknown capture keys {unknown}; known keys are {sorted(names)}")
        values = dict(data)
        for f in dataclasses.fields(cls):  # types first: "0.0246" or true is a typo, not a number
            value = values.get(f.name)
            if f.name == "preset":
                if not isinstance(value, (str, type(None))):
                    raise UrushiInputError(f"{source}: preset = {value!r:.40} must be a text")
            elif value is not None or f.name not in ("deg_per_px", "focal_mm", "sensor_mm"):
                if f.name in values:
                    check_number(source, f.name, value, what="a number")
        for key in ("width", "height"):
            if isinstance(values.get(key), float) and values[key].is_integer():
                values[key] = int(values[key])
        return cls(**values)

    @classmethod
    def read(cls, path: str | os.PathLike) -> "Capture":
        """Read a JSON capture description written by :meth:`write`."""
        data = read_json(path, "give a capture description written by `urushi scene` or Capture.write")
        return cls.from_dict(data, source=str(path))

    def write(self, path: str | os.PathLike) -> Path:
        """Write the description as JSON (atomically)."""
        return write_text_atomic(path, self.to_json() + "\n")


#: The paper's setups (docs/design.md "Reference values"); the camera is the paper's 0.0246°/px, 512².
PRESETS: dict[str, Capture] = {
    "flat": Capture(1160.0, 0.0, 1160.0, 0.0, preset="flat"),
    "sake-cup": Capture(500.0, 15.0, 1300.0, 15.0, preset="sake-cup"),
    "towel-holder": Capture(300.0, 0.0, 1160.0, 0.0, preset="towel-holder"),
}


def preset(name: str, **changes: Any) -> Capture:
    """The preset ``name`` (``flat``, ``sake-cup``, ``towel-holder``) with optional changes."""
    if name not in PRESETS:
        raise UrushiInputError(f"unknown capture preset {name!r}; use one of {', '.join(PRESETS)}")
    base = PRESETS[name]
    return base.replace(**changes) if changes else base
