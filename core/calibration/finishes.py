"""Colour and refractive index of the paper's samples, for the presets (docs/library.md).

The paper (Tominaga, Doi & Sakai 2025, §2 and Fig. 1) names the colours — black lacquer
plates C and D, black acrylic and black PVC boards, a red lacquer sake cup — but does not
publish its measured spectra S_d(λ) or refractive indices. So the presets use *documented
stand-ins*, never invented numbers:

* **Colour**: a published, measured reflectance spectrum of a matching colour, converted
  to Blender's scene-linear Rec.709 under D65 by
  :func:`urushi.core.optics.spectra.reflectance_to_rgb` on the paper's 400–700 nm, 5 nm
  grid (eq. 14's S_d·E). The spectra are the ColorChecker patches measured by N. Ohta
  (shipped by colour-science as ``SDS_COLOURCHECKERS["ColorChecker N Ohta"]``): "black 2
  (1.5 D)" for the black samples (body reflectance 3.2–3.6 %; a polished black lacquer is
  probably darker still) and "red" for the vermilion sake cup. The RGB constants below are
  what :func:`colorchecker_rgb` returns (checked in tests/core/test_library.py), stored so
  that loading the presets needs no colour-science.
* **IOR** at the sodium D line: urushi 1.50 (:data:`urushi.core.optics.spectra.URUSHI_IOR`,
  no published measurement; see that module); PMMA (acrylic) 1.4905 at 587.6 nm
  (Sultanova, Kasarova & Nikolov 2009, Acta Physica Polonica A 116, 585); PVC 1.54 (the
  n_D of rigid poly(vinyl chloride) listed in polymer data tables, 1.54–1.55, e.g. the
  Polymer Handbook, Brandrup & Immergut).

Example
-------
>>> FINISHES["black lacquer"].ior
1.5
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..optics.spectra import URUSHI_IOR

#: colour-science's name of N. Ohta's measured ColorChecker spectra.
COLORCHECKER = "ColorChecker N Ohta"


@dataclass(frozen=True)
class Finish:
    """Documented appearance of one kind of sample.

    Attributes
    ----------
    patch
        ColorChecker N Ohta patch whose measured spectrum stands in for S_d(λ).
    rgb
        That spectrum as linear Rec.709 under D65 (0–1), from :func:`colorchecker_rgb`.
    ior
        Refractive index at 589 nm (dimensionless).
    ior_source
        Where the IOR comes from.
    """

    patch: str
    rgb: tuple[float, float, float]
    ior: float
    ior_source: str

    def fields(self) -> dict[str, Any]:
        """The library fields (``ior``, ``color``) of a sample with this finish."""
        return {"ior": self.ior, "color": {"rgb": list(self.rgb)}}

    def note(self) -> str:
        """One line for the sample's notes: where colour and IOR come from."""
        return (f"colour: stand-in spectrum {COLORCHECKER} '{self.patch}' under D65 (not measured on this "
                f"sample); IOR {self.ior:g}: {self.ior_source}")


_BLACK = "black 2 (1.5 D)"
_BLACK_RGB = (0.0326725, 0.0336359, 0.0352774)
_URUSHI = "urushi default, no published measurement (core/optics/spectra.py)"

FINISHES: dict[str, Finish] = {
    "black lacquer": Finish(_BLACK, _BLACK_RGB, URUSHI_IOR, _URUSHI),
    "red lacquer": Finish("red", (0.444895, 0.0286088, 0.0420703), URUSHI_IOR, _URUSHI),
    "black acrylic": Finish(_BLACK, _BLACK_RGB, 1.4905, "PMMA at 587.6 nm, Sultanova et al. 2009"),
    "black PVC": Finish(_BLACK, _BLACK_RGB, 1.54, "rigid PVC n_D 1.54–1.55, polymer data tables"),
}


def colorchecker_rgb(patch: str) -> tuple[float, float, float]:
    """Linear Rec.709 (D65) of a ColorChecker N Ohta patch on the paper's grid (needs colour-science).

    Parameters
    ----------
    patch
        Patch name, e.g. ``"red"``.

    Returns
    -------
    tuple of float
        Scene-linear RGB, 0–1 (``(0.4449, 0.0286, 0.0421)`` for ``"red"``).
    """
    import colour
    import numpy as np

    from ..optics import spectra

    sd = colour.SDS_COLOURCHECKERS[COLORCHECKER][patch]
    spectrum = spectra.Spectrum(np.asarray(sd.wavelengths, dtype=np.float64),
                                np.asarray(sd.values, dtype=np.float64), f"{COLORCHECKER} {patch}")
    return spectra.reflectance_to_rgb(spectrum, "D65").rgb
