"""What a measured material is made from: m, R through eq. 13, or a library sample (paper §6.1).

:func:`resolve_inputs` turns the user's choice (an m, an R and a calibration, or a sample of a
library, with a spectrum or colour) into :class:`MaterialInputs` for
:func:`urushi.addon.materials.build_material`, with notes on how each number was obtained and
the warnings on the way (eq. 13 extrapolated or clamped), which the material keeps.
No bpy is needed here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.calibration import library as core_library
from ..core.calibration.library import Library, Sample
from ..core.calibration.load import load_calibration
from ..core.calibration.regression import Calibration
from ..core.optics import spectra
from ..core.optics.microfacet import ior_from_f0
from ..core.optics.spectra import URUSHI_IOR
from ..core.util.errors import UrushiInputError
from .materials import DEFAULT_BASE_COLOR, check_color, check_m


@dataclass(frozen=True)
class MaterialInputs:
    """Everything :func:`build_material` needs, resolved from m, R or a library sample."""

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
        """The ``provenance`` argument of :func:`build_material`."""
        return {"R": self.R, "calibration": self.calibration, "sample": self.sample,
                "source_files": list(self.source_files), "warnings": list(self.warnings)}


def resolve_inputs(*, m: float | None = None, R: float | None = None, sample: str | None = None,
                   library_path: str | None = None, calibration_path: str | None = None,
                   ior: float | None = None, spectrum_path: str | None = None,
                   illuminant: str = "D65", base_color: Sequence[float] | None = None,
                   library: Library | None = None, calibration: Calibration | None = None) -> MaterialInputs:
    """Resolve exactly one of ``m``, ``R`` (through a calibration, eq. 13) or a library ``sample``.

    Parameters
    ----------
    m, R, sample
        Beckmann m; laser roughness R; or a sample name of the library (``library_path``,
        default the paper's presets, :func:`urushi.core.calibration.library.presets`). A sample uses its
        m, else its R through the calibration, and its IOR/F0 and colour when present.
    calibration_path
        Calibration JSON, or a sample library to calibrate from, for R → m (as
        ``urushi predict --calibration``); default :data:`urushi.core.calibration.regression.PAPER`.
    ior
        Overrides the sample's IOR; default :data:`urushi.core.optics.spectra.URUSHI_IOR`.
    spectrum_path, illuminant
        Base colour from a reflectance CSV under an illuminant (name or CSV), via
        :func:`urushi.core.optics.spectra.reflectance_to_rgb` (Bradford-adapted to D65).
    base_color
        Linear RGB base colour (used when there is no spectrum).
    library, calibration
        An already loaded library / calibration instead of ``library_path`` / ``calibration_path``
        (the scene's, when publishing assets).
    """

    if sum(v is not None for v in (m, R, sample)) != 1:
        raise UrushiInputError("give exactly one of m, R or a library sample")
    notes: list[str] = []
    warnings: list[str] = []
    files: list[str] = []
    calibration_label = ""
    sample_name = ""
    color_rgb: tuple[float, float, float] | None = None
    color_spectrum: spectra.Spectrum | None = None
    sample_ior = None
    if sample is not None:
        lib = library or (core_library.read_any(library_path) if library_path else core_library.presets())
        if library_path:
            files.append(str(library_path))
        entry = lib.get(sample)
        sample_name = entry.name
        m, R, sample_ior, color_rgb, color_spectrum = _sample_fields(entry)
    if m is None:
        calib = calibration or load_calibration(calibration_path)
        if calibration_path and calibration is None:
            files.append(str(calibration_path))
        if float(R) > 1.0:
            raise UrushiInputError(f"R = {float(R):g} exceeds 1, but R is the standard deviation of unit normals "
                                   "(eq. 7) and at most 1; give R as a fraction (0.0554, not 5.54 % or degrees)")
        prediction = calib.predict_m(float(R))
        m = prediction.m
        calibration_label = (str(calibration_path) if calibration_path and calibration is None else calib.source) + \
            f": m = {calib.c0:g} + {calib.c1:g}·R (eq. 13)"
        notes.append(f"m = {m:.6g} from R = {float(R):g} through {calibration_label}")
        warnings.extend(prediction.warnings)
    if spectrum_path:
        color_spectrum = spectra.read_spectrum_csv(spectrum_path)
        files.append(str(spectrum_path))
    if color_spectrum is not None:
        result = spectra.reflectance_to_rgb(color_spectrum, illuminant)
        color_rgb = tuple(max(0.0, c) for c in result.rgb)  # type: ignore[assignment]
        notes.append(f"base colour from the spectrum {color_spectrum.name} under {result.illuminant}, "
                     f"{result.adaptation or 'no'} adaptation to D65, 400–700 nm at 5 nm")
        if str(illuminant).lower().endswith(".csv"):
            files.append(str(illuminant))
    if base_color is not None and color_rgb is None:
        color_rgb = check_color("base colour", base_color)
    name = f"Urushi {sample_name}" if sample_name else f"Urushi m={float(m):.4g}"
    return MaterialInputs(name=name, m=check_m(m), R=None if R is None else float(R),
                          calibration=calibration_label, sample=sample_name,
                          ior=float(ior if ior is not None else (sample_ior or URUSHI_IOR)),
                          base_color=color_rgb or DEFAULT_BASE_COLOR, source_files=tuple(files),
                          notes=tuple(notes), warnings=tuple(warnings))


def _sample_fields(entry: Sample) -> tuple:
    """(m, R, IOR, RGB, spectrum) of a sample: m if measured, else its R for eq. 13."""
    if entry.m is None and entry.R is None:
        raise UrushiInputError(f"sample {entry.name!r} has neither m nor R; measure one of them first")
    m, R = (entry.m, None) if entry.m is not None else (None, entry.R)
    ior = entry.ior if entry.ior is not None else (float(ior_from_f0(entry.F0)) if entry.F0 is not None else None)
    rgb = spectrum = None
    if entry.color and "rgb" in entry.color:
        rgb = tuple(entry.color["rgb"])
    elif entry.color and "spectrum" in entry.color:
        s = entry.color["spectrum"]
        spectrum = spectra.Spectrum(np.asarray(s["wavelength_nm"], float), np.asarray(s["reflectance"], float),
                                    entry.name)
    return m, R, ior, rgb, spectrum
