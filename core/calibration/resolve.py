"""One path from (m | R | library sample) to the numbers of a measured material (paper §5, §6.1).

Every way of making a measured material goes through :func:`resolve_m`: the sidebar's Create
Measured Material, "Apply Sample to Selected" and ``urushi material``. Callers pass the library
and the calibration as objects, so Blender can pass the scene's own (the calibration the user
just computed) and the CLI the files it was given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..optics import spectra
from ..optics.microfacet import ior_from_f0
from ..util.errors import UrushiInputError
from . import library as core_library
from . import regression

#: Valid Beckmann m (docs/design.md: at least 1e-5 … 1).
M_RANGE = (1e-5, 1.0)

#: Default diffuse colour: photographic mid-grey, scene-linear.
DEFAULT_BASE_COLOR = (0.18, 0.18, 0.18)


def check_m(m: float) -> float:
    """``m`` as a float, or UrushiInputError when it is outside :data:`M_RANGE`."""
    m = float(m)
    if not (math.isfinite(m) and M_RANGE[0] <= m <= M_RANGE[1]):
        raise UrushiInputError(f"Beckmann m = {m:g} is outside {M_RANGE[0]:g}…{M_RANGE[1]:g}; "
                               "check the value (m is the RMS slope, e.g. 0.019 for the paper's sake cup)")
    return m


def check_color(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    """Three finite linear RGB values >= 0, or UrushiInputError naming ``name``."""
    values = tuple(float(v) for v in value)
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise UrushiInputError(f"{name} = {value!r}: need three linear RGB values >= 0")
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class MaterialInputs:
    """Everything a material builder needs, resolved from m, R or a library sample."""

    name: str
    m: float
    R: float | None
    calibration: str
    sample: str
    ior: float
    base_color: tuple[float, float, float]
    source_files: tuple[str, ...]
    notes: tuple[str, ...]     #: how m and the colour were obtained
    warnings: tuple[str, ...]  #: problems on the way (e.g. eq. 13 extrapolated or clamped)

    def provenance(self) -> dict[str, Any]:
        """The ``provenance`` argument of ``addon.materials.build_material``."""
        return {"R": self.R, "calibration": self.calibration, "sample": self.sample,
                "source_files": list(self.source_files), "warnings": list(self.warnings)}


@dataclass(frozen=True)
class _Sample:
    """What a library sample contributes: its m or R, IOR and colour."""

    name: str
    m: float | None
    R: float | None
    ior: float | None
    rgb: tuple[float, float, float] | None
    spectrum: spectra.Spectrum | None


def _sample(lib: core_library.Library, name: str) -> _Sample:
    entry = lib.get(name)
    if entry.m is None and entry.R is None:
        raise UrushiInputError(f"sample {entry.name!r} has neither m nor R; measure one of them first")
    ior = entry.ior if entry.ior is not None else (float(ior_from_f0(entry.F0)) if entry.F0 is not None else None)
    rgb = spectrum = None
    if entry.color and "rgb" in entry.color:
        rgb = tuple(entry.color["rgb"])
    elif entry.color and "spectrum" in entry.color:
        s = entry.color["spectrum"]
        spectrum = spectra.Spectrum(np.asarray(s["wavelength_nm"], float), np.asarray(s["reflectance"], float),
                                    entry.name)
    return _Sample(entry.name, entry.m, entry.R if entry.m is None else None, ior, rgb, spectrum)


def resolve_m(*, m: float | None = None, R: float | None = None, sample: str | None = None,
              library: core_library.Library | None = None, library_file: str | None = None,
              calibration: regression.Calibration | None = None, calibration_label: str = "paper",
              calibration_file: str | None = None, ior: float | None = None, spectrum_path: str | None = None,
              illuminant: str = "D65", base_color: Sequence[float] | None = None) -> MaterialInputs:
    """Resolve exactly one of ``m``, ``R`` (through eq. 13, m = c0 + c1·R) or a library ``sample``.

    Parameters
    ----------
    m, R, sample
        Beckmann m (dimensionless RMS slope); laser roughness R (dimensionless, ≤ 1); or a
        sample name of ``library``. A sample gives its m, else its R through the calibration,
        and its IOR/F0 and colour when present.
    library, library_file
        The library of ``sample`` (default the paper's presets,
        :func:`urushi.core.calibration.library.presets`) and the file it came from (provenance).
    calibration, calibration_label, calibration_file
        Eq. 13 for R → m (default :data:`urushi.core.calibration.regression.PAPER`), how the
        material's provenance names it, and its file (listed among the source files when used).
    ior
        Overrides the sample's IOR; default :data:`urushi.core.optics.spectra.URUSHI_IOR`.
    spectrum_path, illuminant
        Base colour from a reflectance CSV under an illuminant (name or CSV), via
        :func:`urushi.core.optics.spectra.reflectance_to_rgb` (Bradford-adapted to D65).
    base_color
        Linear RGB base colour (used when there is no spectrum).

    Examples
    --------
    >>> inputs = resolve_m(R=0.256)            # the paper's calibration
    >>> round(inputs.m, 4), inputs.calibration.startswith("paper")
    (0.019, True)
    """
    if sum(v is not None for v in (m, R, sample)) != 1:
        raise UrushiInputError("give exactly one of m, R or a library sample")
    notes: list[str] = []
    warnings: list[str] = []
    files: list[str] = []
    picked = None
    if sample is not None:
        picked = _sample(library if library is not None else core_library.presets(), sample)
        m, R = picked.m, picked.R
        if library_file:
            files.append(str(library_file))
    label = ""
    if m is None:
        if float(R) > 1.0:
            raise UrushiInputError(f"R = {float(R):g} exceeds 1, but R is the standard deviation of unit normals "
                                   "(eq. 7) and at most 1; give R as a fraction (0.0554, not 5.54 % or degrees)")
        cal = calibration if calibration is not None else regression.PAPER
        prediction = cal.predict_m(float(R))
        m = prediction.m
        label = f"{calibration_label}: m = {cal.c0:g} + {cal.c1:g}·R (eq. 13)"
        notes.append(f"m = {m:.6g} from R = {float(R):g} through {label}")
        warnings.extend(prediction.warnings)
        if calibration_file:
            files.append(str(calibration_file))
    color = _color(picked, spectrum_path, illuminant, base_color, notes, files)
    name = f"Urushi {picked.name}" if picked else f"Urushi m={float(m):.4g}"
    return MaterialInputs(name=name, m=check_m(m), R=None if R is None else float(R), calibration=label,
                          sample=picked.name if picked else "",
                          ior=float(ior if ior is not None else ((picked and picked.ior) or spectra.URUSHI_IOR)),
                          base_color=color or DEFAULT_BASE_COLOR, source_files=tuple(files),
                          notes=tuple(notes), warnings=tuple(warnings))


def _color(picked: _Sample | None, spectrum_path: str | None, illuminant: str, base_color: Sequence[float] | None,
           notes: list[str], files: list[str]) -> tuple[float, float, float] | None:
    """The base colour: a spectrum file, else the sample's spectrum or RGB, else ``base_color``."""
    rgb = picked.rgb if picked else None
    spectrum = picked.spectrum if picked else None
    if spectrum_path:
        spectrum = spectra.read_spectrum_csv(spectrum_path)
        files.append(str(spectrum_path))
    if spectrum is not None:
        result = spectra.reflectance_to_rgb(spectrum, illuminant)
        rgb = tuple(max(0.0, c) for c in result.rgb)
        notes.append(f"base colour from the spectrum {spectrum.name} under {result.illuminant}, "
                     f"{result.adaptation or 'no'} adaptation to D65, 400–700 nm at 5 nm")
        if str(illuminant).lower().endswith(".csv"):
            files.append(str(illuminant))
    if base_color is not None and rgb is None:
        rgb = check_color("base colour", base_color)
    return rgb
