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
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..capture import geometry as geo
from ..optics import microfacet as mf
from ..util.errors import UrushiInputError
from .profile import Peak, RadialProfile, find_peak, radial_profile
from ..util.progress import ProgressCallback, report
from ..util.results import ResultMixin
from . import model as fm
from . import varpro

AMPLITUDE_MODES = ("free", "paper", "physical")
METHODS = ("profile", "2d")
CHANNELS = {"Y": (0.2126, 0.7152, 0.0722), "R": (1.0, 0.0, 0.0), "G": (0.0, 1.0, 0.0),
            "B": (0.0, 0.0, 1.0), "mean": (1 / 3, 1 / 3, 1 / 3)}

#: Directions (radians) at which a profile bin's radius is placed on the image to evaluate the
#: model. Four diagonals: the set maps onto itself under flips and transposition, so the fit is
#: exactly invariant to them, and it averages the slight anisotropy of an off-centre peak.
_PROFILE_DIRECTIONS = np.radians([45.0, 135.0, 225.0, 315.0])

_SQRT_2LN2 = math.sqrt(2.0 * math.log(2.0))


@dataclasses.dataclass(frozen=True)
class FlatFit(ResultMixin):
    """Result of :func:`fit_flat`. Angles in radians unless named ``_deg``; lengths in metres.

    Attributes
    ----------
    m, m_stderr
        Fitted roughness of ``model`` (for Beckmann and GGX: the paper's m; for Phong the
        exponent of eq. 8; for Gaussian the m of eq. 9) and its standard error (Jacobian,
        scaled by the reduced χ²).
    rmse
        Weighted RMS residual per pixel, image units: ``√(Σ w r² / Σ w)``.
    E_min, grid_i, grid_m
        The paper's grid (eq. 12): minimum of E(i) = Σ w̃ (I − f)² over integers i with
        m = 1/i (weights w̃ normalized to mean 1), the minimizing i and 1/i. ``None`` for
        Phong and Gaussian, whose parameter is not an m.
    refined
        Whether ``m`` is the continuous optimum (else m = grid_m).
    amplitude, amplitude_stderr, offset, offset_stderr
        Linear parameters: ``I ≈ amplitude · f + offset``. Paper mode: amplitude = 1.
    implied_f0, implied_ior
        Physical mode: the amplitude is F0 (image normalized by a white reference of
        reflectance ``white_reflectance``), and the IOR that gives it.
    chi2_reduced
        ``Σ w r² / (n − k)``: ≈ 1 when the weights are true inverse variances.
    comparison
        For each model: parameter, RMSE, AIC and ΔAIC (free amplitude, same offset).
    light_bias_estimate
        With a known light radius but the light model off: the expected relative bias of m
        from the light's blur (``√(1 + b²/σ²) − 1`` with b² = r_h²/4); else ``None``.
    """

    m: float
    m_stderr: float
    rmse: float
    E_min: Optional[float]
    grid_i: Optional[int]
    grid_m: Optional[float]
    refined: bool
    model: str
    amplitude_mode: str
    amplitude: float
    amplitude_stderr: Optional[float]
    offset: float
    offset_stderr: Optional[float]
    implied_f0: Optional[float]
    implied_ior: Optional[float]
    chi2_reduced: float
    method: str
    n_points: int
    n_pixels: int
    weighted_by_variance: bool
    peak_x: float
    peak_y: float
    peak_source: str
    hwhm_px: float
    fit_radius_px: float
    deg_per_px: float
    distance_m: float
    light_radius_m: float
    light_model: bool
    footprint: bool
    quadrature: Dict[str, int]
    channel: str
    comparison: Tuple[Dict[str, Any], ...]
    light_bias_estimate: Optional[float]
    warnings: Tuple[str, ...]
    # Curves for plots (not in the JSON): the profile, the fitted model on it, E(i).
    profile: Optional[RadialProfile] = dataclasses.field(default=None, metadata={"json": False})
    profile_phi: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})
    profile_fit: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})
    comparison_fits: Optional[Dict[str, np.ndarray]] = dataclasses.field(default=None, metadata={"json": False})
    grid_curve_i: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})
    grid_curve_E: Optional[np.ndarray] = dataclasses.field(default=None, metadata={"json": False})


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


# --------------------------------------------------------------------------- the least-squares problem

class _Problem:
    """Weighted least squares ``I ≈ A · f(p) + c`` on fixed samples, p by variable projection."""

    def __init__(self, data: np.ndarray, weights: np.ndarray, tables: fm.Tables, model: str,
                 amplitude_mode: str, offset: bool, white_reflectance: float):
        self.data, self.w, self.tables, self.model = data, weights, tables, model
        self.paper = amplitude_mode == "paper"
        self.physical = amplitude_mode == "physical"
        self.offset, self.white = offset, white_reflectance
        self.w_norm = weights / weights.mean()
        self.n_linear = (0 if self.paper else 1) + (1 if offset else 0)

    def shape(self, p: float, derivative: bool = False):
        return fm.evaluate(self.model, self.tables, p, self.physical, self.white, derivative)

    def solve(self, p: float) -> Tuple[float, float, float, np.ndarray, np.ndarray]:
        """Amplitude, offset, E = Σ w̃ r², shape values and prediction at parameter p."""
        s, _ = self.shape(p)
        ones = [np.ones_like(s)] if self.offset else []
        if self.paper:
            lin = varpro.solve_linear(self.data, ones, self.w_norm, fixed=s)
            a, c = 1.0, (float(lin.coef[0]) if self.offset else 0.0)
        else:
            lin = varpro.solve_linear(self.data, [s] + ones, self.w_norm)
            a, c = float(lin.coef[0]), (float(lin.coef[1]) if self.offset else 0.0)
        return a, c, lin.rss, s, lin.prediction

    def covariance(self, p: float, a: float, e: float) -> Tuple[np.ndarray, float]:
        """Covariance of (p, [A], [c]) and the reduced χ² (in the caller's weight units)."""
        _, ds = self.shape(p, derivative=True)
        s, _ = self.shape(p)
        cols = [a * ds]
        if not self.paper:
            cols.append(s)
        if self.offset:
            cols.append(np.ones_like(s))
        jac = np.stack(cols, axis=1)
        dof = self.data.size - jac.shape[1]
        # E uses weights normalized to mean 1; the true weights are w = w̃ · mean(w).
        scale = self.w.mean()
        chi2 = e * scale / dof if dof > 0 else math.nan
        jtj = (jac * (self.w_norm * scale)[:, None]).T @ jac
        try:
            cov = np.linalg.inv(jtj) * chi2
        except np.linalg.LinAlgError:
            cov = np.full((jac.shape[1], jac.shape[1]), np.nan)
        return cov, chi2


def _minimize_log(problem: "_WidthProblem", lo: float, hi: float, xatol: float = 1e-9) -> float:
    return varpro.minimize_log(lambda m: problem.energy(math.log(m)), lo, hi, xatol)


#: Where the width search may go: a factor 2 beyond the valid range 1e-5 … 1 (docs/design.md) on both
#: sides, so that an m at either end of that range is an interior minimum, not "ran to the bound".
M_SEARCH = (5e-6, 2.0)


def _coarse_then_brent(problem: _Problem, m_lo: float, m_hi: float, n: int = 25,
                       hard: Tuple[float, float] = M_SEARCH) -> Tuple[float, np.ndarray, np.ndarray]:
    """Geometric scan of the Beckmann-equivalent width, widened until the minimum is
    interior, then Brent between the scan neighbours. Returns (m, scan m, scan E)."""
    param = lambda m: float(fm.width_to_param(problem.model, m))  # noqa: E731
    ms_all, es_all = [], []
    for _ in range(6):
        ms = np.geomspace(m_lo, m_hi, n)
        es = np.array([problem.solve(param(m))[2] for m in ms])
        ms_all.append(ms)
        es_all.append(es)
        k = int(np.argmin(es))
        if 0 < k < n - 1:
            break
        if k == 0 and m_lo > hard[0] * 1.0001:
            m_lo, m_hi = max(m_lo / 8.0, hard[0]), ms[1]
        elif k == n - 1 and m_hi < hard[1] * 0.9999:
            m_lo, m_hi = ms[-2], min(m_hi * 8.0, hard[1])
        else:
            break
    ms_cat, es_cat = np.concatenate(ms_all), np.concatenate(es_all)
    order = np.argsort(ms_cat)
    ms_cat, es_cat = ms_cat[order], es_cat[order]
    k = int(np.argmin(es_cat))
    if k == 0 or k == ms_cat.size - 1:
        raise _AtBound(float(ms_cat[k]))
    return _minimize_log(_WidthProblem(problem), float(ms_cat[k - 1]), float(ms_cat[k + 1])), ms_cat, es_cat


class _WidthProblem:
    """E as a function of log of the Beckmann-equivalent width (for every model alike)."""

    def __init__(self, problem: _Problem):
        self.problem = problem

    def energy(self, log_m: float) -> float:
        return self.problem.solve(float(fm.width_to_param(self.problem.model, math.exp(log_m))))[2]


class _AtBound(Exception):
    def __init__(self, m: float):
        super().__init__(m)
        self.m = m


def _integer_grid(problem: _Problem, m_cont: float, half_width: int, full: Optional[Tuple[int, int]]
                  ) -> Tuple[int, float, np.ndarray, np.ndarray]:
    """The paper's grid m = 1/i: E at integers around 1/m_cont (or over ``full``), argmin."""
    i_c = 1.0 / m_cont
    if full is not None:
        ii = np.arange(full[0], full[1] + 1)
    else:
        ii = np.arange(max(1, int(math.floor(i_c)) - half_width), int(math.ceil(i_c)) + half_width + 1)
    es = np.array([problem.solve(1.0 / i)[2] for i in ii])
    k = int(np.argmin(es))
    return int(ii[k]), float(es[k]), ii, es


# --------------------------------------------------------------------------- the fit

def fit_flat(image: Any, deg_per_px: float, *, distance_m: float = 1.16, light_radius_m: float = 0.0,
             light_shape: str = "disk", light_position_m: Optional[Sequence[float]] = None,
             light_model: Optional[bool] = None, footprint: bool = True, model: str = "beckmann",
             amplitude: str = "free", offset: bool = False, method: str = "profile", refine: bool = True,
             compare: bool = True, weights: str = "auto", channel: str = "Y",
             peak: Optional[Tuple[float, float]] = None, fit_radius_px: Optional[float] = None,
             bin_px: Optional[float] = None, ior: float = 1.5, white_reflectance: float = 1.0,
             grid_full: bool = False, progress: Optional[ProgressCallback] = None) -> FlatFit:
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
    warnings: List[str] = []
    report(progress, 0.0, "reading image")
    intensity, valid, variance = load_intensity(image, channel)
    h, w = intensity.shape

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
    var_used = variance if use_var else None

    report(progress, 0.1, "finding the specular peak")
    pk = find_peak(intensity, valid, peak=peak)
    _check_peak(pk, w, h, peak is not None)

    light_on = (light_radius_m > 0) if light_model is None else bool(light_model and light_radius_m > 0)
    capture = fm.Capture(w, h, deg_per_px, distance_m, light_radius_m if light_on else 0.0, light_shape,
                         tuple(light_position_m) if light_position_m is not None else None)
    blur_px = fm.Capture(w, h, deg_per_px, distance_m, light_radius_m, light_shape,
                         capture.light_position_m).light_blur_px()
    sigma_obs = pk.hwhm_px / _SQRT_2LN2
    blur_var = (blur_px ** 2 / 4.0 if light_on else 0.0) + (1.0 / 12.0 if footprint else 0.0)
    sigma_int = math.sqrt(max(sigma_obs ** 2 - blur_var, (0.25 * sigma_obs) ** 2))
    light_bias = None
    if light_radius_m > 0 and not light_on:
        light_bias = math.sqrt(1.0 + blur_px ** 2 / 4.0 / sigma_int ** 2) - 1.0
        warnings.append(f"light model off: m is biased high by about {100 * light_bias:.2g} % "
                        f"by the {1000 * light_radius_m:g} mm light's blur")
    quad = fm.quadrature_orders(sigma_int, blur_px, footprint, light_on)

    r_avail = min(pk.x, w - 1 - pk.x, pk.y, h - 1 - pk.y) + 0.5
    r_fit = float(fit_radius_px) if fit_radius_px is not None else max(5.0 * pk.hwhm_px, 6.0)
    if r_fit > r_avail:
        if fit_radius_px is not None:
            warnings.append(f"fit radius {fit_radius_px:g} px reaches past the image border; using {r_avail:.1f} px")
        r_fit = r_avail
    bin_w = float(bin_px) if bin_px is not None else float(np.clip(pk.hwhm_px / 12.0, 0.05, 2.0))

    rad = capture.rad_per_px
    normal = geo.normal_from_peak(w, h, deg_per_px, distance_m, (pk.x, pk.y),
                                  None if capture.light_position_m is None else capture.light_center)
    physical = amplitude == "physical"
    report(progress, 0.2, "building the model tables")
    prof = radial_profile(intensity, (pk.x, pk.y), valid, var_used, r_fit, bin_w)
    rho = np.sqrt(prof.r2_mean)
    px = pk.x + rho[:, None] * np.cos(_PROFILE_DIRECTIONS)[None, :]
    py = pk.y + rho[:, None] * np.sin(_PROFILE_DIRECTIONS)[None, :]
    tables = fm.build_tables(capture, px, py, normal, quad, physical, ior)
    problem = _Problem(prof.mean, prof.weight, tables, model, amplitude, offset, white_reflectance)

    m0 = math.sqrt(2.0) * sigma_int * rad
    report(progress, 0.3, "grid search (eq. 12)")
    try:
        m_prof, scan_m, _ = _coarse_then_brent(problem, max(m0 / 4.0, M_SEARCH[0]), min(4.0 * m0, M_SEARCH[1]))
    except _AtBound as exc:
        raise UrushiInputError(
            f"the fit ran to m = {exc.m:.3g}, the end of the searchable range: the highlight does not determine m "
            f"(observed half width {pk.hwhm_px:.2f} px); check --deg-per-px and the light radius") from None
    grid_i = E_min = grid_m = None
    curve_i = curve_E = None
    if model in ("beckmann", "ggx"):
        full = None
        if grid_full:
            full = (max(1, int(math.floor(1.0 / scan_m[-1]))), int(math.ceil(1.0 / scan_m[0])))
        grid_i, E_min, curve_i, curve_E = _integer_grid(problem, m_prof, 12, full)
        grid_m = 1.0 / grid_i

    report(progress, 0.6, "refining")
    if method == "2d":
        samples_y, samples_x = np.nonzero(valid)
        d2 = (samples_x - pk.x) ** 2 + (samples_y - pk.y) ** 2
        inside = d2 <= r_fit * r_fit
        if var_used is not None:
            inside &= np.isfinite(var_used[samples_y, samples_x]) & (var_used[samples_y, samples_x] > 0)
        sx, sy = samples_x[inside].astype(np.float64), samples_y[inside].astype(np.float64)
        data = intensity[samples_y[inside], samples_x[inside]]
        wts = 1.0 / var_used[samples_y[inside], samples_x[inside]] if var_used is not None else np.ones(data.size)
        tables2 = fm.build_tables(capture, sx, sy, normal, quad, physical, ior)
        fit_problem = _Problem(data, wts, tables2, model, amplitude, offset, white_reflectance)
        n_pixels = int(data.size)
    else:
        fit_problem = problem
        n_pixels = int(prof.count.sum())

    p_prof = float(fm.width_to_param(model, m_prof))
    if refine:
        if method == "2d":
            m_fit = _minimize_log(_WidthProblem(fit_problem), m_prof / 1.1, m_prof * 1.1)
            p_fit = float(fm.width_to_param(model, m_fit))
        else:
            p_fit = p_prof
    elif grid_m is not None:
        p_fit = grid_m
    else:
        p_fit = p_prof
    a, c, e, _, _ = fit_problem.solve(p_fit)
    cov, chi2 = fit_problem.covariance(p_fit, a, e)
    p_err = float(math.sqrt(cov[0, 0])) if cov[0, 0] >= 0 else math.nan
    k = 1
    a_err = c_err = None
    if not fit_problem.paper:
        a_err = float(math.sqrt(max(cov[k, k], 0.0)))
        k += 1
    if offset:
        c_err = float(math.sqrt(max(cov[k, k], 0.0)))
    if model in ("beckmann", "ggx"):
        _check_determined(p_fit, p_err, pk, rad)
    if not a > 0:
        raise UrushiInputError(f"the fitted amplitude is {a:.3g} (not positive): the image does not look like a "
                               "highlight; check the channel and that the peak is the specular reflection")
    # E and Σw̃ share the normalization, so this is √(Σ w r² / Σ w).
    rmse = math.sqrt(e / float(np.sum(fit_problem.w_norm)))

    comparison: List[Dict[str, Any]] = []
    comp_fits: Dict[str, np.ndarray] = {}
    if compare:
        report(progress, 0.8, "comparing models")
        comparison, comp_fits = _compare(prof, tables, offset, m_prof, model, p_prof)

    implied_f0 = implied_ior = None
    if physical:
        implied_f0 = float(a)
        implied_ior = float(mf.ior_from_f0(a)) if 0 < a < 1 else None
        if implied_ior is None:
            warnings.append(f"implied F0 = {a:.3g} is not a dielectric's (0 < F0 < 1); check the white normalization")

    _, _, _, _, prof_pred = problem.solve(p_fit)
    report(progress, 1.0, "done")
    return FlatFit(
        m=float(p_fit), m_stderr=p_err, rmse=rmse, E_min=E_min, grid_i=grid_i, grid_m=grid_m,
        refined=bool(refine), model=model, amplitude_mode=amplitude, amplitude=float(a),
        amplitude_stderr=a_err, offset=float(c), offset_stderr=c_err, implied_f0=implied_f0,
        implied_ior=implied_ior, chi2_reduced=float(chi2), method=method,
        n_points=int(fit_problem.data.size), n_pixels=n_pixels, weighted_by_variance=use_var,
        peak_x=pk.x, peak_y=pk.y, peak_source=pk.source, hwhm_px=pk.hwhm_px, fit_radius_px=r_fit,
        deg_per_px=float(deg_per_px), distance_m=float(distance_m), light_radius_m=float(light_radius_m),
        light_model=light_on, footprint=bool(footprint), quadrature=dataclasses.asdict(quad), channel=channel,
        comparison=tuple(comparison), light_bias_estimate=light_bias, warnings=tuple(warnings),
        profile=prof, profile_phi=np.arctan(rho / geo.focal_px_from_deg_per_px(deg_per_px)),
        profile_fit=prof_pred, comparison_fits=comp_fits, grid_curve_i=curve_i, grid_curve_E=curve_E)


def _compare(prof: RadialProfile, tables: fm.Tables, offset: bool, m_ref: float, primary: str, p_primary: float
             ) -> Tuple[List[Dict[str, Any]], Dict[str, np.ndarray]]:
    """Fit every model to the profile with a free amplitude; RMSE, AIC, ΔAIC."""
    rows: List[Dict[str, Any]] = []
    fits: Dict[str, np.ndarray] = {}
    point_tables = fm.Tables(tan2_h=tables.tan2_h, weights=tables.weights)
    for name in fm.MODELS:
        prob = _Problem(prof.mean, prof.weight, point_tables, name, "free", offset, 1.0)
        try:
            m_eq, _, _ = _coarse_then_brent(prob, m_ref / 3.0, m_ref * 3.0, n=15, hard=(m_ref / 100, m_ref * 100))
        except _AtBound as exc:
            m_eq = exc.m
        p = float(fm.width_to_param(name, m_eq))
        _, _, e, _, pred = prob.solve(p)
        n = prof.mean.size
        k = 1 + prob.n_linear
        rmse = math.sqrt(e / float(np.sum(prob.w_norm)))
        aic = n * math.log(max(e, 1e-300) / n) + 2 * k
        rows.append({"model": name, "parameter": p, "parameter_name": _PARAM_NAMES[name], "rmse": rmse, "aic": aic})
        fits[name] = pred
    best = min(r["aic"] for r in rows)
    for r in rows:
        r["delta_aic"] = r["aic"] - best
    return rows, fits


_PARAM_NAMES = {"beckmann": "m (eq. 10)", "ggx": "m (eq. 11)", "phong": "exponent m (eq. 8)",
                "gaussian": "m (eq. 9), 1/rad²"}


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
