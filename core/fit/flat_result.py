"""The flat fit's result, :class:`FlatFit`, its fields grouped by what they describe.

``FlatFit.to_dict()`` is the ``fit-flat --json`` object: the groups are flattened into it,
so its keys (and their order) are those of the flat result before the grouping.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Dict, Optional, Tuple

import numpy as np

from ..util.results import ResultMixin, to_jsonable
from .profile import RadialProfile

if TYPE_CHECKING:
    from .flat_aniso import AnisotropicFit

#: Metadata of a group field: its fields go into the parent's ``to_dict()`` as top-level keys.
_FLATTEN = {"flatten": True}


@dataclasses.dataclass(frozen=True)
class GridSearch(ResultMixin):
    """The paper's grid (eq. 12) and whether m was refined beyond it.

    Attributes
    ----------
    E_min, grid_i, grid_m
        Minimum of E(i) = Σ w̃ (I − f)² over integers i with m = 1/i (weights w̃ normalized
        to mean 1), the minimizing i and 1/i. ``None`` for Phong and Gaussian, whose
        parameter is not an m.
    refined
        Whether ``m`` is the continuous optimum (else m = grid_m).
    curve_i, curve_E
        E(i) over the evaluated integers (for the plot of Fig. 12; not in the JSON).
    """

    E_min: Optional[float]
    grid_i: Optional[int]
    grid_m: Optional[float]
    refined: bool
    curve_i: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})
    curve_E: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})


@dataclasses.dataclass(frozen=True)
class LinearParameters(ResultMixin):
    """The linear part ``I ≈ amplitude · f + offset`` and its goodness of fit.

    Attributes
    ----------
    amplitude, amplitude_stderr, offset, offset_stderr
        Paper mode: amplitude = 1 (stderr None); no offset fitted: offset 0 (stderr None).
    implied_f0, implied_ior
        Physical mode: the amplitude is F0 (image normalized by a white reference of
        reflectance ``white_reflectance``), and the IOR that gives it.
    chi2_reduced
        ``Σ w r² / (n − k)``: ≈ 1 when the weights are true inverse variances.
    """

    amplitude: float
    amplitude_stderr: Optional[float]
    offset: float
    offset_stderr: Optional[float]
    implied_f0: Optional[float]
    implied_ior: Optional[float]
    chi2_reduced: float


@dataclasses.dataclass(frozen=True)
class DataUsed(ResultMixin):
    """How many samples the fit used: profile bins (or pixels for ``2d``), pixels, weights."""

    n_points: int
    n_pixels: int
    weighted_by_variance: bool


@dataclasses.dataclass(frozen=True)
class FitRegion(ResultMixin):
    """Where the fit looked: the sub-pixel peak [px], how it was found, its half width and the fitted disc."""

    peak_x: float
    peak_y: float
    peak_source: str
    hwhm_px: float
    fit_radius_px: float


@dataclasses.dataclass(frozen=True)
class FitSetup(ResultMixin):
    """The capture and forward model the fit assumed (angles in degrees, lengths in metres).

    ``quadrature``: the orders of the light and pixel-footprint quadratures
    (:func:`urushi.core.fit.model.quadrature_orders`).
    """

    deg_per_px: float
    distance_m: float
    light_radius_m: float
    light_model: bool
    footprint: bool
    quadrature: Dict[str, int]
    channel: str


@dataclasses.dataclass(frozen=True)
class FitCurves:
    """Curves for the plots (never in the JSON): the radial profile, its angle φ [rad], the
    fitted model on it and each compared model's fit."""

    profile: Optional[RadialProfile] = None
    profile_phi: Optional[np.ndarray] = None
    profile_fit: Optional[np.ndarray] = None
    comparison_fits: Optional[Dict[str, np.ndarray]] = None


@dataclasses.dataclass(frozen=True)
class FlatFit(ResultMixin):
    """Result of :func:`urushi.core.fit.flat.fit_flat`. Angles in radians unless named ``_deg``.

    Attributes
    ----------
    m, m_stderr
        Fitted roughness of ``model`` (for Beckmann and GGX: the paper's m; for Phong the
        exponent of eq. 8; for Gaussian the m of eq. 9) and its standard error (Jacobian,
        scaled by the reduced χ²).
    rmse
        Weighted RMS residual per pixel, image units: ``√(Σ w r² / Σ w)``.
    grid
        The paper's grid m = 1/i (:class:`GridSearch`).
    model, amplitude_mode, method
        The lobe, the amplitude mode (``free``/``paper``/``physical``) and ``profile``/``2d``.
    linear
        Amplitude, offset, implied F0 and χ² (:class:`LinearParameters`).
    data, region, setup
        :class:`DataUsed`, :class:`FitRegion`, :class:`FitSetup`.
    comparison
        For each model: parameter, RMSE, AIC and ΔAIC (free amplitude, same offset).
    light_bias_estimate
        With a known light radius but the light model off: the expected relative bias of m
        from the light's blur (``√(1 + b²/σ²) − 1`` with b² = r_h²/4); else ``None``.
    warnings
        What the user should know.
    curves
        :class:`FitCurves` for the plots.
    anisotropic
        The anisotropic Beckmann fit (:class:`urushi.core.fit.flat_aniso.AnisotropicFit`) when
        asked for (``fit_flat(..., anisotropic=True)``), else ``None`` (and not in the JSON).

    Examples
    --------
    >>> res = fit_flat(image, 0.0246)                          # doctest: +SKIP
    >>> res.m, res.grid.grid_i, res.region.hwhm_px             # doctest: +SKIP
    >>> res.to_dict()["grid_i"] == res.grid.grid_i             # doctest: +SKIP
    True
    """

    m: float
    m_stderr: float
    rmse: float
    grid: GridSearch = dataclasses.field(metadata=_FLATTEN)
    model: str
    amplitude_mode: str
    linear: LinearParameters = dataclasses.field(metadata=_FLATTEN)
    method: str
    data: DataUsed = dataclasses.field(metadata=_FLATTEN)
    region: FitRegion = dataclasses.field(metadata=_FLATTEN)
    setup: FitSetup = dataclasses.field(metadata=_FLATTEN)
    comparison: Tuple[Dict[str, Any], ...]
    light_bias_estimate: Optional[float]
    warnings: Tuple[str, ...]
    curves: FitCurves = dataclasses.field(default_factory=FitCurves, metadata={"json": False})
    anisotropic: Optional["AnisotropicFit"] = dataclasses.field(default=None, metadata={"omit_none": True})

    def to_dict(self) -> dict[str, Any]:
        """The ``fit-flat --json`` object: top-level fields with each group's fields in its place."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.metadata.get("omit_none"):
                continue  # the isotropic fit's JSON stays as it was without --anisotropic
            if f.metadata.get("flatten"):
                out.update(value.to_dict())
            elif f.metadata.get("json", True):
                out[f.name] = to_jsonable(value)
        return out
