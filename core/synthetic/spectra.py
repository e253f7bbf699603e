"""Synthetic spectral reflectances for demos and tests (labelled synthetic, not measurements).

:func:`red_urushi` imitates a vermilion (shu-urushi) lacquer: a low, flat reflectance in
the blue and green and a logistic rise to a plateau in the red, the shape of HgS/iron-oxide
pigmented coatings. Its parameters are chosen for the look, not fitted to a measurement.
"""

from __future__ import annotations

import numpy as np

from ..optics.spectra import Spectrum


def red_urushi(step_nm: float = 10.0, *, low: float = 0.04, high: float = 0.45,
               edge_nm: float = 595.0, width_nm: float = 12.0) -> Spectrum:
    """Reflectance of a synthetic red lacquer on 380–780 nm (any step), 0–1.

    ``low`` below the edge, ``high`` above it, a logistic edge at ``edge_nm`` of scale
    ``width_nm``.
    """
    wl = np.arange(380.0, 780.0 + 0.5 * step_nm, step_nm)
    values = low + (high - low) / (1.0 + np.exp(-(wl - edge_nm) / width_nm))
    return Spectrum(wl, values, "synthetic red urushi")


def to_csv_text(spectrum: Spectrum) -> str:
    """The spectrum as a two-column CSV with a header (the format :mod:`urushi.core.optics.spectra` reads)."""
    rows = "\n".join(f"{w:g},{v:.6f}" for w, v in zip(spectrum.wavelength_nm, spectrum.values))
    return "wavelength_nm,reflectance\n" + rows + "\n"
