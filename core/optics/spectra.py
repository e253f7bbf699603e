"""Spectral reflectance and illuminants → Blender's scene-linear Rec.709 colours (paper §6.1).

The paper renders spectrally (eq. 14): colour signal C(λ) = S_d(λ)·E(λ) for the diffuse
term, S_p(λ) = 1 for the specular one, sampled every 5 nm over 400–700 nm, then converted
to XYZ and sRGB. Blender renders in RGB, so the spectra are collapsed to colours here:

* **Base colour** (diffuse reflectance S_d):
  XYZ = Σ S_d E x̄ Δλ / Σ E ȳ Δλ (CIE 1931 2° observer; a perfect white diffuser has Y = 1),
  then a von Kries chromatic adaptation with the Bradford cone matrix from the illuminant's
  own white (Σ E x̄, Σ E ȳ, Σ E z̄, normalised) to the Rec.709/D65 white, then the
  Rec.709 XYZ → RGB matrix. The result is the white-balanced colour of the surface under
  that light: a perfect white diffuser is (1, 1, 1) under every illuminant. With
  ``adaptation=None`` no adaptation is done (the XYZ are taken as seen by a D65-adapted
  observer, which matches ``colour.XYZ_to_sRGB`` for D65 exactly).
* **Light colour** (illuminant E): XYZ of E itself normalised to Y = 1, converted with the
  same matrix and **no** adaptation, so a tungsten lamp (A) renders orange in a scene whose
  white is D65. Put the lamp's power in the light's strength, not in this colour.

Blender's scene-linear space is Rec.709 primaries with a D65 white (the default OCIO
configuration of Blender 4.2–5.2), which is what ``colour``'s ``"ITU-R BT.709"`` space with
linear encoding gives.

Spectra are linearly interpolated onto the paper's grid, 400–700 nm every 5 nm
(:data:`PAPER_GRID_NM`), before integration; a spectrum must cover that range. Linear
interpolation is used (not Sprague) because measured reflectances are often irregularly
sampled and must not overshoot between samples.

Default refractive index of cured urushi lacquer: :data:`URUSHI_IOR` = 1.50 (F0 ≈ 0.040).
We found no published measurement of the refractive index of cured urushi; the value is
that of the organic film-forming polymers it resembles (PMMA 1.49, epoxy ≈ 1.55 at
589 nm; Mitsuba's ``roughplastic`` default 1.49). Between n = 1.45 and 1.55, F0 ranges
0.034–0.047, so the specular amplitude carries about ±15 % uncertainty from this choice.
IOR ↔ F0 conversions are :func:`urushi.core.optics.microfacet.f0_from_ior` / ``ior_from_f0``.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..util.errors import UrushiDependencyError, UrushiInputError
from ..util.results import ResultMixin

#: Wavelength grid of the paper (§6.1): 400–700 nm in 5 nm steps, in nanometres.
PAPER_GRID_NM: np.ndarray = np.arange(400.0, 700.0 + 0.5, 5.0)

#: Default refractive index of cured urushi lacquer (dimensionless); see the module docstring.
URUSHI_IOR: float = 1.50

#: Observer used for every conversion.
CMFS_NAME = "CIE 1931 2 Degree Standard Observer"

#: colour-science's name of Blender's scene-linear space (Rec.709 primaries, D65 white).
BLENDER_LINEAR_SPACE = "ITU-R BT.709"


def _colour() -> Any:
    try:
        import colour  # noqa: PLC0415  (slow import: only when a spectrum is converted)
    except ImportError as exc:
        raise UrushiDependencyError(
            "colour-science is not importable; install it with `pip install colour-science`") from exc
    return colour


@dataclass(frozen=True)
class Spectrum(ResultMixin):
    """A sampled spectrum.

    Attributes
    ----------
    wavelength_nm
        Strictly increasing wavelengths, nm.
    values
        Reflectance (0–1) or relative spectral power, one per wavelength.
    name
        Where it came from (file name, illuminant name or generator).
    """

    wavelength_nm: np.ndarray = field(metadata={"json": False})
    values: np.ndarray = field(metadata={"json": False})
    name: str = ""


@dataclass(frozen=True)
class ColourResult(ResultMixin):
    """A spectrum collapsed to a Blender colour.

    Attributes
    ----------
    rgb
        Scene-linear Rec.709 RGB (Blender's working space), may exceed [0, 1] for
        out-of-gamut colours.
    XYZ
        CIE 1931 XYZ before adaptation, Y = 1 for a perfect white diffuser (reflectance)
        or for the light itself (illuminant).
    illuminant
        Name of the illuminant used.
    adaptation
        Chromatic adaptation applied (``"Bradford"`` von Kries to D65) or ``None``.
    grid_nm
        (first, last, step) of the integration grid, nm.
    """

    rgb: tuple[float, float, float]
    XYZ: tuple[float, float, float]
    illuminant: str
    adaptation: str | None
    grid_nm: tuple[float, float, float]


def parse_spectrum_csv(text: str, name: str = "spectrum") -> Spectrum:
    """Parse a two-column spectrum: wavelength (nm) and value.

    Accepts comma, semicolon, tab or whitespace delimiters, an optional header row and
    comment lines starting with ``#``. Extra columns are ignored. Rows may come in any
    order; they are sorted by wavelength.

    Raises
    ------
    UrushiInputError
        Fewer than two numeric rows, non-numeric values, duplicate wavelengths, or
        negative/non-finite numbers.
    """
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UrushiInputError(f"{name}: no data rows; expected lines 'wavelength_nm,value'")
    sample = "\n".join(lines[:5])
    try:
        delimiter = csv.Sniffer().sniff(sample, delimiters=",;\t").delimiter
    except csv.Error:
        delimiter = None  # whitespace-separated
    rows: list[tuple[float, float]] = []
    for number, line in enumerate(lines, start=1):
        cells = next(csv.reader(io.StringIO(line), delimiter=delimiter)) if delimiter else line.split()
        cells = [c.strip() for c in cells if c.strip()]
        if len(cells) < 2:
            raise UrushiInputError(f"{name}: row {number} has {len(cells)} column(s); "
                                   "need two columns, wavelength in nm and value")
        try:
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            if number == 1 and not rows:  # a header row
                continue
            raise UrushiInputError(f"{name}: row {number} is not numeric ({line.strip()!r}); "
                                   "only the first row may be a header") from None
    if len(rows) < 2:
        raise UrushiInputError(f"{name}: {len(rows)} numeric row(s); need at least two samples")
    data = np.array(rows, dtype=np.float64)
    if not np.all(np.isfinite(data)):
        raise UrushiInputError(f"{name}: contains NaN or infinite values; fix the file")
    data = data[np.argsort(data[:, 0], kind="stable")]
    if np.any(np.diff(data[:, 0]) <= 0):
        raise UrushiInputError(f"{name}: duplicate wavelengths; each wavelength may appear once")
    if np.any(data[:, 1] < 0):
        raise UrushiInputError(f"{name}: negative values; reflectance and power must be >= 0")
    return Spectrum(data[:, 0], data[:, 1], name)


def read_spectrum_csv(path: str | Path, *, kind: str = "reflectance") -> Spectrum:
    """Read a spectrum CSV (see :func:`parse_spectrum_csv`).

    Parameters
    ----------
    path
        The CSV file.
    kind
        ``"reflectance"``: values above 1.5 are taken as percent and divided by 100 (a
        reflectance of a non-fluorescent surface never exceeds 1); values above 100 are an
        error. ``"illuminant"``: relative power, any positive scale.
    """
    from ..util.jsonfile import read_text

    path = Path(path)
    text = read_text(path, "give a CSV of wavelength_nm,value rows").removeprefix("\ufeff")  # a BOM is allowed
    spectrum = parse_spectrum_csv(text, name=path.name)
    if kind == "reflectance":
        peak = float(spectrum.values.max())
        if peak > 100.0:
            raise UrushiInputError(f"{path.name}: reflectance up to {peak:g}; expected 0–1 or "
                                   "0–100 %; is this an illuminant? use --illuminant for that")
        if peak > 1.5:
            spectrum = Spectrum(spectrum.wavelength_nm, spectrum.values / 100.0, spectrum.name)
    elif kind != "illuminant":
        raise ValueError(f"kind must be 'reflectance' or 'illuminant', not {kind!r}")
    return spectrum


def resample(spectrum: Spectrum, grid_nm: np.ndarray = PAPER_GRID_NM) -> np.ndarray:
    """Linearly interpolate ``spectrum`` onto ``grid_nm`` (default 400–700 nm, 5 nm).

    Raises
    ------
    UrushiInputError
        When the spectrum does not cover the grid (no extrapolation).
    """
    wl = spectrum.wavelength_nm
    lo, hi = float(grid_nm[0]), float(grid_nm[-1])
    if wl[0] > lo + 1e-9 or wl[-1] < hi - 1e-9:
        raise UrushiInputError(f"{spectrum.name}: covers {wl[0]:g}–{wl[-1]:g} nm; it must cover "
                               f"{lo:g}–{hi:g} nm (no extrapolation); measure or pad the range")
    return np.interp(np.asarray(grid_nm, dtype=np.float64), wl, spectrum.values)


def illuminant_names() -> list[str]:
    """Names accepted by :func:`illuminant` (colour-science's ``SDS_ILLUMINANTS``)."""
    return list(_colour().SDS_ILLUMINANTS.keys())


def illuminant(name_or_path: str | Path) -> Spectrum:
    """An illuminant by name (``"D65"``, ``"A"``, ``"LED-B1"`` … from colour-science,
    case-insensitive) or from a CSV file of relative spectral power."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix.lower() in (".csv", ".txt", ".tsv") or path.is_file():
        return read_spectrum_csv(path, kind="illuminant")
    colour = _colour()
    names = {key.lower(): key for key in colour.SDS_ILLUMINANTS.keys()}
    key = names.get(text.lower())
    if key is None:
        leds = ", ".join(k for k in colour.SDS_ILLUMINANTS.keys() if k.startswith("LED"))
        raise UrushiInputError(f"unknown illuminant {text!r}; use D65, A, E, FL2, one of the CIE LED "
                               f"series ({leds}) or a CSV file of wavelength_nm,power")
    sd = colour.SDS_ILLUMINANTS[key]
    return Spectrum(np.asarray(sd.wavelengths, dtype=np.float64),
                    np.asarray(sd.values, dtype=np.float64), key)


def _as_spectrum(value: Spectrum | str | Path) -> Spectrum:
    return value if isinstance(value, Spectrum) else illuminant(value)


def _cmfs_on(grid_nm: np.ndarray) -> np.ndarray:
    """CIE 1931 2° colour-matching functions on ``grid_nm``, shape (n, 3)."""
    colour = _colour()
    cmfs = colour.MSDS_CMFS[CMFS_NAME]
    return np.stack([np.interp(grid_nm, cmfs.wavelengths, cmfs.values[:, i]) for i in range(3)], axis=1)


def _integrate(values: np.ndarray, power: np.ndarray, cmfs: np.ndarray) -> np.ndarray:
    """XYZ of ``values·power`` with Y of ``power`` alone = 1 (rectangle rule on a uniform grid,
    the CIE 15 summation; Δλ cancels in the ratio)."""
    return (values * power) @ cmfs / float(power @ cmfs[:, 1])


def _xyz_to_linear_rec709(XYZ: np.ndarray) -> np.ndarray:
    space = _colour().RGB_COLOURSPACES[BLENDER_LINEAR_SPACE]
    return np.asarray(space.matrix_XYZ_to_RGB, dtype=np.float64) @ XYZ


def _rec709_white_XYZ() -> np.ndarray:
    colour = _colour()
    return colour.xy_to_XYZ(colour.RGB_COLOURSPACES[BLENDER_LINEAR_SPACE].whitepoint)


def reflectance_to_rgb(reflectance: Spectrum, light: Spectrum | str | Path = "D65", *,
                       adaptation: str | None = "Bradford",
                       grid_nm: np.ndarray = PAPER_GRID_NM) -> ColourResult:
    """Base colour for Blender from a spectral reflectance under an illuminant (eq. 14, S_d·E).

    Parameters
    ----------
    reflectance
        Diffuse spectral reflectance S_d(λ), 0–1.
    light
        Illuminant E(λ): a :class:`Spectrum`, a colour-science name or a CSV path.
    adaptation
        ``"Bradford"`` (von Kries with the Bradford matrix, from the illuminant's white to
        D65) or ``None`` (no adaptation). See the module docstring.
    grid_nm
        Integration grid; the paper's 400–700 nm at 5 nm by default.
    """
    light_sd = _as_spectrum(light)
    grid = np.asarray(grid_nm, dtype=np.float64)
    cmfs = _cmfs_on(grid)
    power = resample(light_sd, grid)
    XYZ = _integrate(resample(reflectance, grid), power, cmfs)
    adapted = XYZ
    if adaptation is not None:
        colour = _colour()
        white = _integrate(np.ones_like(power), power, cmfs)
        cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(
            white, _rec709_white_XYZ(), transform=adaptation)
        adapted = np.asarray(cat, dtype=np.float64) @ XYZ
    rgb = _xyz_to_linear_rec709(adapted)
    return ColourResult(tuple(float(v) for v in rgb), tuple(float(v) for v in XYZ), light_sd.name,
                        adaptation, (float(grid[0]), float(grid[-1]), float(grid[1] - grid[0])))


def light_rgb(light: Spectrum | str | Path = "D65", *,
              grid_nm: np.ndarray = PAPER_GRID_NM) -> ColourResult:
    """Light colour for Blender from E(λ): Rec.709 linear with luminance Y = 1, no adaptation."""
    light_sd = _as_spectrum(light)
    grid = np.asarray(grid_nm, dtype=np.float64)
    cmfs = _cmfs_on(grid)
    power = resample(light_sd, grid)
    XYZ = _integrate(np.ones_like(power), power, cmfs)
    rgb = _xyz_to_linear_rec709(XYZ)
    return ColourResult(tuple(float(v) for v in rgb), tuple(float(v) for v in XYZ), light_sd.name,
                        None, (float(grid[0]), float(grid[-1]), float(grid[1] - grid[0])))
