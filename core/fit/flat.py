"""Beckmann roughness from an HDR image of a flat sample (paper §4.2, eq. 10 and 12).

The method, step by step (docs/fit.md has the details and the measured accuracy):

1. Intensity from the image (Rec. 709 luminance by default), valid mask (A = 0 excluded),
   per-pixel variance when the HDR merge provides it.
2. Sub-pixel specular peak (:func:`core.fit.profile.find_peak`) or a manual position; the
   sample normal is the half-vector at the peak (:func:`core.capture.geometry.normal_from_peak`).
3. Radial profile around the peak (the paper fits 1-D, relying on isotropy), or all the
   pixels for the direct 2-D fit.
4. The paper's grid m = 1/i (eq. 12): E(i) = Σ w (I − f)², the minimizing integer i.
5. Continuous refinement over log m (bounded Brent), with the amplitude and an optional
   constant offset solved in closed form at each m (variable projection).
6. Standard errors from the Jacobian (analytic ∂f/∂m), model comparison (Beckmann, GGX,
   Phong, Gaussian: RMSE and AIC).

The forward model (finite light, pixel footprint) is :mod:`core.fit.model`.
The result, :class:`FlatFit` (fields grouped), is :mod:`core.fit.flat_result`; the
least-squares problem and the searches are :mod:`core.fit.flat_lsq`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from ..capture import geometry as geo
from ..optics import microfacet as mf
from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from . import model as fm
from .flat_lsq import AtBound, M_SEARCH, Problem, WidthProblem, coarse_then_brent, compare_models, integer_grid, \
    minimize_width
from .flat_aniso import check_anisotropic_options, fit_anisotropic
from .flat_result import DataUsed, FitCurves, FitRegion, FitSetup, FlatFit, GridSearch, LinearParameters
from .light_bias import light_off_bias
from .profile import Peak, find_peak, radial_profile

AMPLITUDE_MODES = ("free", "paper", "physical")
METHODS = ("profile", "2d")
CHANNELS = {"Y": (0.2126, 0.7152, 0.0722), "R": (1.0, 0.0, 0.0), "G": (0.0, 1.0, 0.0),
            "B": (0.0, 0.0, 1.0), "mean": (1 / 3, 1 / 3, 1 / 3)}

#: Directions (radians) at which a profile bin's radius is placed on the image to evaluate the
#: model. Four diagonals: the set maps onto itself under flips and transposition, so the fit is
#: exactly invariant to them, and it averages the slight anisotropy of an off-centre peak.
_PROFILE_DIRECTIONS = np.radians([45.0, 135.0, 225.0, 315.0])

_SQRT_2LN2 = math.sqrt(2.0 * math.log(2.0))

#: The light rule of the coarse width scan when the fit's own rule is larger (light model on):
#: one ring of 4 points, which already gets the light blur's variance right (model.quadrature_orders).
SCOUT_QUADRATURE = fm.Quadrature(footprint=2, light_rings=1, light_angles=4)

# --------------------------------------------------------------------------- input

def _combine(arr: Any, coef: Tuple[float, float, float]) -> np.ndarray:
    """``Σ c_k · arr[..., k]`` in float64 (or ``arr`` itself, as float64, when 2-D)."""
    a = np.asarray(arr)
    if a.ndim == 2:
        return a.astype(np.float64)
    return a @ np.asarray(coef, dtype=np.float64)  # float32 @ float64 → float64


def load_intensity(image: Any, channel: str = "Y") -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Intensity (H, W) float64, valid mask and variance (or ``None``) from ``image``.

    ``image``: an EXR path (read with :func:`core.hdr.read`: RGBA, A = 0 invalid, variance
    side file if present), an object with ``.rgb`` / ``.valid`` / ``.variance`` (an
    ``HDRImage``), or an array (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) with A as validity.
    ``channel``: ``Y`` (Rec. 709 luminance), ``R``, ``G``, ``B`` or ``mean``.
    """
    if channel not in CHANNELS:
        raise UrushiInputError(f"channel {channel!r}: use one of {', '.join(CHANNELS)}")
    if isinstance(image, (str, os.PathLike)):
        from .. import hdr

        image = hdr.read(image)
    valid = variance = None
    if hasattr(image, "rgb"):
        rgb = np.asarray(image.rgb)
        valid = getattr(image, "valid", None)
        variance = getattr(image, "variance", None)
    else:
        arr = np.asarray(image)
        if arr.ndim == 3 and arr.shape[2] == 4:
            rgb, valid = arr[..., :3], arr[..., 3] > 0.5
        elif arr.ndim == 3 and arr.shape[2] in (1, 3):
            rgb = arr if arr.shape[2] == 3 else arr[..., 0]
        elif arr.ndim == 2:
            rgb = arr
        else:
            raise UrushiInputError(f"image array of shape {arr.shape}: expected (H, W), (H, W, 3) or (H, W, 4)")
    coef = CHANNELS[channel]
    intensity = _combine(rgb, coef)
    if variance is not None:
        # Channels are independent: Var(Σ c_k x_k) = Σ c_k² Var(x_k).
        variance = _combine(variance, tuple(c * c for c in coef))
    valid = np.ones(intensity.shape, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if intensity.ndim != 2 or min(intensity.shape) < 8:
        raise UrushiInputError(f"image of shape {intensity.shape}: need a 2-D image of at least 8 x 8 pixels")
    return intensity, valid & np.isfinite(intensity), variance


# --------------------------------------------------------------------------- the fit

# --------------------------------------------------------------------------- the fit

def fit_flat(image: Any, deg_per_px: float, *, distance_m: float = 1.16, light_radius_m: float = 0.0,
             light_shape: str = "disk", light_position_m: Optional[Sequence[float]] = None,
             light_model: Optional[bool] = None, footprint: bool = True, model: str = "beckmann",
             amplitude: str = "free", offset: bool = False, method: str = "profile", refine: bool = True,
             compare: bool = True, weights: str = "auto", channel: str = "Y",
             peak: Optional[Tuple[float, float]] = None, fit_radius_px: Optional[float] = None,
             bin_px: Optional[float] = None, ior: float = 1.5, white_reflectance: float = 1.0,
             grid_full: bool = False, anisotropic: bool = False,
             progress: Optional[ProgressCallback] = None) -> FlatFit:
    """Fit the Beckmann roughness m to the highlight of a flat sample (paper §4.2).

    Parameters
    ----------
    image
        EXR path, ``HDRImage``-like object (``.rgb``, ``.valid``, ``.variance``) or array;
        see :func:`load_intensity`.
    deg_per_px
        Angle of the central pixel (degrees); the paper's camera: 0.0246.
    distance_m
        Camera (and co-located light) distance from the sample (m); the paper: 1.16.
    light_radius_m, light_shape
        Radius (m) and shape (``"disk"`` or ``"sphere"``) of the light; 0 = point light.
    light_position_m
        Light centre (m) when it is not at the camera (h ≠ v).
    light_model
        Model the light's area (its blur in half-vector space); default: on when
        ``light_radius_m > 0``.
    footprint
        Integrate the model over each pixel's area (default on).
    model
        ``beckmann`` (eq. 10, default), ``ggx`` (eq. 11), ``phong`` (eq. 8), ``gaussian`` (eq. 9).
    amplitude
        ``free`` (default, amplitude fitted), ``paper`` (f absolute as eq. 10, amplitude 1)
        or ``physical`` (Fresnel and shadowing included; the amplitude is F0).
    offset
        Fit a constant (a diffuse floor) as well.
    method
        ``profile`` (radial profile, default, fast) or ``2d`` (every pixel in the fit disc).
    refine
        Continuous refinement (default); ``False`` gives the paper's m = 1/i.
    compare
        Also fit the other models and report RMSE and AIC.
    weights
        ``auto`` (1/variance when the image carries finite variances, else uniform),
        ``variance`` (require them) or ``none``.
    channel
        ``Y``, ``R``, ``G``, ``B`` or ``mean``.
    peak
        Manual peak position (x = column, y = row) in pixels.
    fit_radius_px
        Radius of the fitted disc around the peak; default 5 × HWHM, within the image.
    bin_px
        Profile bin width; default HWHM/12 (between 0.05 and 2 px).
    ior, white_reflectance
        Physical mode: index used for the Fresnel term's angular shape, and the white
        reference's reflectance.
    grid_full
        Evaluate E(i) at every integer i between the bounds of the coarse scan (the paper's
        exhaustive search) instead of around the optimum.
    anisotropic
        Also fit m_u, m_v and the angle to every pixel of the disc (:mod:`.flat_aniso`,
        ``FlatFit.anisotropic``); the isotropic result is unchanged.
    progress
        Optional progress callback.

    Returns
    -------
    FlatFit

    Raises
    ------
    UrushiInputError
        When the data cannot determine m: no highlight, highlight at the border, lobe
        narrower than a pixel or wider than the image, or m at the limits of its range.
    """
    _check_options(amplitude, model, method, weights, deg_per_px, distance_m, light_radius_m, fit_radius_px)
    if anisotropic:
        check_anisotropic_options(model, amplitude)
    warnings: List[str] = []
    report(progress, 0.0, "reading image")
    intensity, valid, variance = load_intensity(image, channel)
    h, w = intensity.shape
    valid, var_used = _variance_weights(variance, valid, weights)

    report(progress, 0.1, "finding the specular peak")
    pk = find_peak(intensity, valid, peak=peak)
    _check_peak(pk, w, h, peak is not None)
    setup = _forward_setup(pk, w, h, deg_per_px, distance_m, light_radius_m, light_shape, light_position_m,
                           light_model, footprint, warnings)
    r_fit, bin_w = _fit_region(pk, w, h, fit_radius_px, bin_px, warnings)
    capture, physical = setup.capture, amplitude == "physical"
    normal = geo.normal_from_peak(w, h, deg_per_px, distance_m, (pk.x, pk.y),
                                  None if capture.light_position_m is None else capture.light_center)
    report(progress, 0.2, "building the model tables")
    prof = radial_profile(intensity, (pk.x, pk.y), valid, var_used, r_fit, bin_w)
    rho = np.sqrt(prof.r2_mean)
    px = pk.x + rho[:, None] * np.cos(_PROFILE_DIRECTIONS)[None, :]
    py = pk.y + rho[:, None] * np.sin(_PROFILE_DIRECTIONS)[None, :]
    tables = fm.build_tables(capture, px, py, normal, setup.quad, physical, ior)
    problem = Problem(prof.mean, prof.weight, tables, model, amplitude, offset, white_reflectance)

    report(progress, 0.3, "grid search (eq. 12)")
    scout = None
    if setup.quad.light_rings * setup.quad.light_angles > SCOUT_QUADRATURE.light_rings * SCOUT_QUADRATURE.light_angles:
        # Scan with 4 light points (they get the blur's variance right), refine with the full rule.
        scout_tables = fm.build_tables(capture, px, py, normal, dataclasses.replace(SCOUT_QUADRATURE,
                                       footprint=min(setup.quad.footprint, 2)), physical, ior)
        scout = Problem(prof.mean, prof.weight, scout_tables, model, amplitude, offset, white_reflectance)
    m_prof, scan_m = _search_width(problem, math.sqrt(2.0) * setup.sigma_int * capture.rad_per_px, pk, scout)
    grid = _grid_search(problem, m_prof, scan_m, grid_full, refine)

    report(progress, 0.6, "refining")
    pixels = None if method != "2d" and not anisotropic else _pixel_problem(
        intensity, valid, var_used, pk, r_fit, capture, normal, setup.quad, model, amplitude, offset, ior,
        white_reflectance, slopes=anisotropic)
    if method == "2d":
        fit_problem = pixels
        n_pixels = int(fit_problem.data.size)
    else:
        fit_problem, n_pixels = problem, int(prof.count.sum())
    p_prof = float(fm.width_to_param(model, m_prof))
    if refine and method == "2d":
        p_fit = float(fm.width_to_param(model, minimize_width(WidthProblem(fit_problem), m_prof / 1.1, m_prof * 1.1)))
    else:
        p_fit = p_prof if refine or grid.grid_m is None else grid.grid_m
    p_err, linear, rmse = _final_parameters(fit_problem, p_fit, offset, physical, warnings)
    if model in ("beckmann", "ggx"):
        _check_determined(p_fit, p_err, pk, capture.rad_per_px)

    comparison, comp_fits = [], {}
    if compare:
        report(progress, 0.8, "comparing models")
        comparison, comp_fits = compare_models(prof, tables, offset, m_prof)
    prof_pred = problem.solve(p_fit)[4]
    light_bias = _light_bias(setup, m_prof, r_fit, light_radius_m, warnings)
    aniso = fit_anisotropic(pixels, float(p_fit), progress) if anisotropic else None
    report(progress, 1.0, "done")
    return FlatFit(
        m=float(p_fit), m_stderr=p_err, rmse=rmse, grid=grid, model=model, amplitude_mode=amplitude, linear=linear,
        method=method, data=DataUsed(int(fit_problem.data.size), n_pixels, var_used is not None),
        region=FitRegion(pk.x, pk.y, pk.source, pk.hwhm_px, r_fit),
        setup=FitSetup(float(deg_per_px), float(distance_m), float(light_radius_m), setup.light_on, bool(footprint),
                       dataclasses.asdict(setup.quad), channel),
        comparison=tuple(comparison), light_bias_estimate=light_bias, warnings=tuple(warnings),
        curves=FitCurves(prof, np.arctan(rho / geo.focal_px_from_deg_per_px(deg_per_px)), prof_pred, comp_fits),
        anisotropic=aniso)


def _check_options(amplitude: str, model: str, method: str, weights: str, deg_per_px: float, distance_m: float,
                   light_radius_m: float, fit_radius_px: Optional[float]) -> None:
    """Refuse option values :func:`fit_flat` cannot use, naming the remedy."""
    if amplitude not in AMPLITUDE_MODES:
        raise UrushiInputError(f"amplitude {amplitude!r}: use one of {', '.join(AMPLITUDE_MODES)}")
    if model not in fm.MODELS:
        raise UrushiInputError(f"model {model!r}: use one of {', '.join(fm.MODELS)}")
    if method not in METHODS:
        raise UrushiInputError(f"method {method!r}: use one of {', '.join(METHODS)}")
    if weights not in ("auto", "variance", "none"):
        raise UrushiInputError(f"weights {weights!r}: use auto, variance or none")
    if amplitude == "physical" and model not in ("beckmann", "ggx"):
        raise UrushiInputError(f"amplitude 'physical' needs a microfacet model; use --model beckmann or ggx, not {model}")
    if not (deg_per_px > 0 and math.isfinite(deg_per_px)):
        raise UrushiInputError(f"deg_per_px = {deg_per_px}: give the angle of one pixel in degrees (> 0)")
    if not distance_m > 0:
        raise UrushiInputError(f"distance = {distance_m} m: give the camera–sample distance (> 0)")
    if light_radius_m < 0 or light_radius_m >= 0.5 * distance_m:
        raise UrushiInputError(f"light radius {light_radius_m} m: must be ≥ 0 and well below the distance")
    if fit_radius_px is not None and not (fit_radius_px > 0 and math.isfinite(fit_radius_px)):
        raise UrushiInputError(f"fit radius {fit_radius_px} px: give a positive radius in pixels "
                               "(or leave it out: 5 half widths of the highlight)")


def _variance_weights(variance: Optional[np.ndarray], valid: np.ndarray, weights: str
                      ) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """(valid, variance used or None): 1/variance weights when (nearly) every valid pixel has one."""
    use_var = False
    if weights != "none" and variance is not None:
        good = np.isfinite(variance) & (variance > 0)
        frac = float(good[valid].mean()) if valid.any() else 0.0
        use_var = frac >= 0.99 or (weights == "variance" and frac > 0)
        if use_var and frac < 1.0:
            valid = valid & good
    if weights == "variance" and not use_var:
        raise UrushiInputError("weights 'variance' requested but the image has no finite variance; "
                               "merge the HDR with a noise model or use weights 'auto'")
    return valid, (variance if use_var else None)


@dataclasses.dataclass(frozen=True)
class _ForwardSetup:
    """The capture the model uses (light radius 0 when the light model is off), the lobe's
    intrinsic σ [px] with the blurs taken out, the quadrature orders and, when the light model
    is off under a light of finite size, that light's blur radius [px] (else None)."""

    capture: fm.FlatGeometry
    light_on: bool
    sigma_int: float
    quad: fm.Quadrature
    off_blur_px: Optional[float]


def _forward_setup(pk: Peak, w: int, h: int, deg_per_px: float, distance_m: float, light_radius_m: float,
                   light_shape: str, light_position_m: Optional[Sequence[float]], light_model: Optional[bool],
                   footprint: bool, warnings: List[str]) -> _ForwardSetup:
    """The forward model's capture and quadrature, sized from the observed half width."""
    light_on = (light_radius_m > 0) if light_model is None else bool(light_model and light_radius_m > 0)
    capture = fm.FlatGeometry(w, h, deg_per_px, distance_m, light_radius_m if light_on else 0.0, light_shape,
                         tuple(light_position_m) if light_position_m is not None else None)
    blur_px = fm.FlatGeometry(w, h, deg_per_px, distance_m, light_radius_m, light_shape,
                         capture.light_position_m).light_blur_px()
    sigma_obs = pk.hwhm_px / _SQRT_2LN2
    blur_var = (blur_px ** 2 / 4.0 if light_on else 0.0) + (1.0 / 12.0 if footprint else 0.0)
    sigma_int = math.sqrt(max(sigma_obs ** 2 - blur_var, (0.25 * sigma_obs) ** 2))
    quad = fm.quadrature_orders(sigma_int, blur_px, footprint, light_on)
    return _ForwardSetup(capture, light_on, sigma_int, quad, blur_px if light_radius_m > 0 and not light_on else None)


def _light_bias(setup: _ForwardSetup, m_width: float, r_fit: float, light_radius_m: float,
                warnings: List[str]) -> Optional[float]:
    """Bias of a light-off fit from the width it found (:func:`core.fit.light_bias.light_off_bias`)."""
    if setup.off_blur_px is None:
        return None
    bias = light_off_bias(m_width / math.sqrt(2.0) / setup.capture.rad_per_px, setup.off_blur_px, r_fit)
    warnings.append(f"light model off: m is biased high by about {100 * bias:.2g} % "
                    f"by the {1000 * light_radius_m:g} mm light's blur")
    return bias


def _fit_region(pk: Peak, w: int, h: int, fit_radius_px: Optional[float], bin_px: Optional[float],
                warnings: List[str]) -> Tuple[float, float]:
    """Radius of the fitted disc (default 5 HWHM, within the image) and the profile bin width [px]."""
    r_avail = min(pk.x, w - 1 - pk.x, pk.y, h - 1 - pk.y) + 0.5
    r_fit = float(fit_radius_px) if fit_radius_px is not None else max(5.0 * pk.hwhm_px, 6.0)
    if r_fit > r_avail:
        if fit_radius_px is not None:
            warnings.append(f"fit radius {fit_radius_px:g} px reaches past the image border; using {r_avail:.1f} px")
        r_fit = r_avail
    bin_w = float(bin_px) if bin_px is not None else float(np.clip(pk.hwhm_px / 12.0, 0.05, 2.0))
    return r_fit, bin_w


def _search_width(problem: Problem, m0: float, pk: Peak, scout: Optional[Problem] = None) -> Tuple[float, np.ndarray]:
    """Coarse scan (on ``scout`` if given) then Brent around the width guess ``m0``; (m, scanned m)."""
    try:
        m_prof, scan_m, _ = coarse_then_brent(problem, max(m0 / 4.0, M_SEARCH[0]), min(4.0 * m0, M_SEARCH[1]),
                                              scout=scout)
    except AtBound as exc:
        raise UrushiInputError(
            f"the fit ran to m = {exc.m:.3g}, the end of the searchable range: the highlight does not determine m "
            f"(observed half width {pk.hwhm_px:.2f} px); check --deg-per-px and the light radius") from None
    return m_prof, scan_m


def _grid_search(problem: Problem, m_prof: float, scan_m: np.ndarray, grid_full: bool, refine: bool) -> GridSearch:
    """The paper's grid m = 1/i (eq. 12) around the continuous optimum, or over the whole scan."""
    if problem.model not in ("beckmann", "ggx"):
        return GridSearch(None, None, None, bool(refine))
    full = None
    if grid_full:
        full = (max(1, int(math.floor(1.0 / scan_m[-1]))), int(math.ceil(1.0 / scan_m[0])))
    grid_i, E_min, curve_i, curve_E = integer_grid(problem, m_prof, 12, full)
    return GridSearch(E_min, grid_i, 1.0 / grid_i, bool(refine), curve_i, curve_E)


def _pixel_problem(intensity: np.ndarray, valid: np.ndarray, var_used: Optional[np.ndarray], pk: Peak,
                   r_fit: float, capture: fm.FlatGeometry, normal: np.ndarray, quad: fm.Quadrature, model: str,
                   amplitude: str, offset: bool, ior: float, white_reflectance: float, slopes: bool = False) -> Problem:
    """Method ``2d``: every valid pixel (with a usable variance) in the fitted disc (``slopes``: for the anisotropic fit)."""
    samples_y, samples_x = np.nonzero(valid)
    inside = (samples_x - pk.x) ** 2 + (samples_y - pk.y) ** 2 <= r_fit * r_fit
    if var_used is not None:
        inside &= np.isfinite(var_used[samples_y, samples_x]) & (var_used[samples_y, samples_x] > 0)
    sy, sx = samples_y[inside], samples_x[inside]
    data = intensity[sy, sx]
    wts = 1.0 / var_used[sy, sx] if var_used is not None else np.ones(data.size)
    tables = fm.build_tables(capture, sx.astype(np.float64), sy.astype(np.float64), normal, quad,
                             amplitude == "physical", ior, slopes)
    return Problem(data, wts, tables, model, amplitude, offset, white_reflectance)


def _final_parameters(problem: Problem, p_fit: float, offset: bool, physical: bool, warnings: List[str]
                      ) -> Tuple[float, LinearParameters, float]:
    """(σ of p, the linear parameters with their σ and F0, weighted RMSE) at the fitted p."""
    a, c, e, _, _ = problem.solve(p_fit)
    cov, chi2 = problem.covariance(p_fit, a, e)
    p_err = float(math.sqrt(cov[0, 0])) if cov[0, 0] >= 0 else math.nan
    k = 1
    a_err = c_err = None
    if not problem.paper:
        a_err = float(math.sqrt(max(cov[k, k], 0.0)))
        k += 1
    if offset:
        c_err = float(math.sqrt(max(cov[k, k], 0.0)))
    if not a > 0:
        raise UrushiInputError(f"the fitted amplitude is {a:.3g} (not positive): the image does not look like a "
                               "highlight; check the channel and that the peak is the specular reflection")
    # E and Σw̃ share the normalization, so this is √(Σ w r² / Σ w).
    rmse = math.sqrt(e / float(np.sum(problem.w_norm)))
    implied_f0 = implied_ior = None
    if physical:
        implied_f0 = float(a)
        implied_ior = float(mf.ior_from_f0(a)) if 0 < a < 1 else None
        if implied_ior is None:
            warnings.append(f"implied F0 = {a:.3g} is not a dielectric's (0 < F0 < 1); check the white normalization")
    return p_err, LinearParameters(float(a), a_err, float(c), c_err, implied_f0, implied_ior, float(chi2)), rmse


def _check_peak(pk: Peak, w: int, h: int, manual: bool) -> None:
    """Refuse data that cannot determine m, with the reason and the remedy."""
    if not pk.amplitude > 0:  # a constant image: zero noise makes the SNR infinite, so test the peak itself
        raise UrushiInputError("no highlight: no pixel is brighter than the floor (the image is constant); check "
                               "the exposure, the channel and that the light reflects into the camera")
    if not (pk.snr > 8.0):
        raise UrushiInputError(f"no highlight: the brightest spot is only {pk.snr:.1f}× the noise above the floor; "
                               "check the exposure, the channel and that the light reflects into the camera")
    if pk.hwhm_px < 0.75:
        raise UrushiInputError(f"the highlight is narrower than a pixel (half width {pk.hwhm_px:.2f} px): m cannot "
                               "be resolved; use a longer lens (smaller --deg-per-px) or a rougher sample")
    if 2.5 * pk.hwhm_px > 0.5 * min(w, h):
        raise UrushiInputError(f"the highlight (half width {pk.hwhm_px:.0f} px) is wider than the image "
                               f"({w} x {h}); use a wider field of view or crop less")
    edge = min(pk.x, w - 1 - pk.x, pk.y, h - 1 - pk.y)
    if edge < 2.5 * pk.hwhm_px:
        where = "given" if manual else "found"
        raise UrushiInputError(f"the highlight {where} at ({pk.x:.1f}, {pk.y:.1f}) is {edge:.1f} px from the border, "
                               f"less than 2.5 half widths ({2.5 * pk.hwhm_px:.1f} px); centre it in the frame")


def _check_determined(m: float, m_err: float, pk: Peak, rad_per_px: float) -> None:
    hwhm_model = m * math.sqrt(math.log(2.0)) / rad_per_px
    if hwhm_model < 0.5:
        raise UrushiInputError(f"the fitted lobe (m = {m:.3g}, half width {hwhm_model:.2f} px) is narrower than a pixel: "
                               "m cannot be resolved; use a longer lens (smaller --deg-per-px) or a rougher sample")
    if not math.isfinite(m_err) or m_err > 0.5 * m:
        raise UrushiInputError(f"m = {m:.3g} is not determined by the data (standard error {m_err:.2g}); "
                               f"the highlight (half width {pk.hwhm_px:.2f} px) is dominated by the light or "
                               "pixel blur or by noise; check the light radius and the exposure")
