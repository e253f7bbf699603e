"""The 1-D search on ln m with the linear coefficients in closed form, and its σ."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
from scipy import ndimage

from ...util.errors import UrushiInputError
from ...util.progress import ProgressCallback, report
from ...util.results import ResultMixin
from .. import varpro
from .measurement import Measurement, highlight_centre, make_sampler

AMPLITUDES = ("free", "absolute")
BACKGROUNDS = ("auto", "diffuse", "offset", "none")

#: Default search interval of m (the paper's curved objects: 0.025-0.030).
M_BOUNDS = (1e-3, 0.3)


@dataclass(frozen=True)
class Evaluation(ResultMixin):
    """One evaluation of the search: m, the residual RMS and its linear coefficients."""

    m: float
    rmse: float
    amplitude: float
    diffuse: float
    offset: float
    seconds: float


@dataclass
class _Search:
    """The least-squares objective of one fit: y ≈ A S(m) + B L + C on the sampled profile."""

    y: np.ndarray
    lambert: Optional[np.ndarray]
    offset: bool
    fixed_amplitude: Optional[float]
    model: Callable[[float], np.ndarray]
    evaluations: list = field(default_factory=list)
    cache: dict = field(default_factory=dict)

    def solve(self, m: float) -> tuple[float, np.ndarray, np.ndarray]:
        key = float(m)
        if key in self.cache:
            return self.cache[key]
        started = time.perf_counter()
        s = self.model(m)
        cols = [] if self.fixed_amplitude is not None else [s]
        if self.lambert is not None:
            cols.append(self.lambert)
        if self.offset:
            cols.append(np.ones_like(self.y))
        # Amplitudes in closed form (variable projection, shared with the flat fit).
        fixed = None if self.fixed_amplitude is None else self.fixed_amplitude * s
        lin = varpro.solve_linear(self.y, cols, fixed=fixed)
        coef, resid, rss = lin.coef, self.y - lin.prediction, lin.rss
        full = coef if self.fixed_amplitude is None else np.concatenate([[self.fixed_amplitude], coef])
        names = ["A"] + (["B"] if self.lambert is not None else []) + (["C"] if self.offset else [])
        c = dict(zip(names, full))
        self.evaluations.append(Evaluation(m=key, rmse=math.sqrt(rss / resid.size), amplitude=float(c.get("A", 0.0)),
                                           diffuse=float(c.get("B", 0.0)), offset=float(c.get("C", 0.0)),
                                           seconds=time.perf_counter() - started))
        self.cache[key] = (rss, full, resid)
        return self.cache[key]

    @property
    def n_linear(self) -> int:
        return (self.fixed_amplitude is None) + (self.lambert is not None) + self.offset


def search_log_m(objective: Callable[[float], float], bounds: tuple[float, float], xatol: float = 2e-3,
                 progress: Optional[ProgressCallback] = None, expected_steps: int = 20) -> float:
    """Minimize ``objective(m)`` over ``bounds`` on u = ln m, reporting each evaluation.

    The search is the flat fit's (:func:`urushi.core.fit.varpro.minimize_log`: bounded
    Brent, golden section with parabolic steps); ``xatol`` is the tolerance on ln m
    (2e-3 = 0.2 % of m).
    """
    count = [0]

    def f(m: float) -> float:
        count[0] += 1
        report(progress, min(0.95, count[0] / expected_steps), f"evaluation {count[0]}: m = {m:.5g}")
        return objective(m)

    return varpro.minimize_log(f, bounds[0], bounds[1], xatol)


#: Render method started from the analytic m: three renders at m₀·e^(−δ), m₀, m₀·e^(+δ) (δ in ln m),
#: a parabola through their RSS, one render at its vertex. 4 % steps: wide enough for the Monte-Carlo
#: noise of 64-spp renders not to swamp the curvature, narrow enough for RSS(ln m) to be a parabola.
BRACKET_STEP = 0.04


def bracket_log_m(objective: Callable[[float], float], start: float, bounds: tuple[float, float],
                  step: float = BRACKET_STEP, xatol: float = 2e-3,
                  progress: Optional[ProgressCallback] = None) -> tuple[float, Optional[str]]:
    """Minimize ``objective(m)`` with 4 evaluations from a good start (the analytic m), else Brent.

    Evaluates ``start·e^(−step)``, ``start``, ``start·e^(+step)``, fits a parabola in u = ln m and
    evaluates its vertex. When the parabola opens downwards or its vertex lies more than two steps
    from ``start`` (the start was not close), falls back to :func:`search_log_m` over ``bounds``.

    Returns
    -------
    (m, why)
        ``why`` is None when the bracket held, else the reason for the fallback.

    Examples
    --------
    >>> m, why = bracket_log_m(lambda m: (math.log(m / 0.021)) ** 2, 0.02, (1e-3, 0.3))
    >>> round(m, 6), why
    (0.021, None)
    """
    lo, hi = math.log(bounds[0]), math.log(bounds[1])
    u0 = min(max(math.log(start), lo + step), hi - step)
    us = np.array([u0 - step, u0, u0 + step])
    rss = []
    for k, u in enumerate(us):
        report(progress, 0.2 * (k + 1), f"evaluation {k + 1} of 4: m = {math.exp(u):.5g}")
        rss.append(objective(math.exp(u)))
    a, b, _ = np.polyfit(us - u0, np.array(rss), 2)
    if not a > 0:
        why = "the residual is not convex around the analytic m"
    elif abs(b / (2.0 * a)) > 2.0 * step:
        why = f"the minimum is {abs(b / (2.0 * a)) / step:.1f} steps of {100 * step:g} % from the analytic m"
    else:
        u_hat = min(max(u0 - b / (2.0 * a), lo), hi)
        report(progress, 0.8, f"evaluation 4 of 4: m = {math.exp(u_hat):.5g} (vertex)")
        objective(math.exp(u_hat))
        return math.exp(u_hat), None
    return search_log_m(objective, bounds, xatol, progress), why


def _stderr_from_curvature(points: list[tuple[float, float]], m_hat: float, rss_min: float, dof: int) -> float:
    """σ_m from a parabola fitted to (ln m, RSS) near the minimum: σ_u² = 2 s² / RSS''(u)."""
    u_hat = math.log(m_hat)
    pts = sorted(points, key=lambda p: abs(math.log(p[0]) - u_hat))[:5]
    if len(pts) < 3 or dof <= 0:
        return float("nan")
    u = np.array([math.log(p[0]) for p in pts]) - u_hat
    r = np.array([p[1] for p in pts])
    if np.ptp(u) <= 0:
        return float("nan")
    curv = 2.0 * np.polyfit(u, r, 2)[0]
    if not curv > 0:
        return float("nan")
    s2 = rss_min / dof
    return float(m_hat * math.sqrt(2.0 * s2 / curv))


@dataclass(frozen=True)
class ProfileFit(ResultMixin):
    """What :func:`fit_profile` found (assembled into :class:`~.result.CurvedFit` by :func:`~.result.make_result`).

    Attributes
    ----------
    m, m_stderr
        Fitted Beckmann m and its standard error (curvature of the RSS in ln m).
    rmse, rmse_rel
        Residual RMS (photo units) and relative to ``amplitude_peak``.
    coef
        The linear coefficients at m, in the order A, then B (``diffuse``) or C (``offset``).
    background, profile
        The background model used (``auto`` resolved) and the profile kind (``line``/``mask``).
    evaluations
        Every evaluation of the search.
    misalignment_px, shift_applied
        Highlight centre of photo minus model (dx, dy) [px]; whether the photo was shifted.
    offsets_px, profile_photo, profile_model, residuals
        The compared profile: positions [px] (or pixel indices for ``mask``), photo, model, photo − model.
    warnings
        What the user should know.
    amplitude_peak
        Peak of ``A·S(m)`` on the profile (photo units).
    """

    m: float
    m_stderr: float
    rmse: float
    rmse_rel: float
    coef: np.ndarray = field(metadata={"json": False})
    background: str
    profile: str
    evaluations: tuple[Evaluation, ...]
    misalignment_px: tuple[float, float]
    shift_applied: bool
    offsets_px: np.ndarray = field(metadata={"json": False})
    profile_photo: np.ndarray = field(metadata={"json": False})
    profile_model: np.ndarray = field(metadata={"json": False})
    residuals: np.ndarray = field(metadata={"json": False})
    warnings: tuple[str, ...]
    amplitude_peak: float

    @property
    def coefficients(self) -> dict[str, float]:
        """``{"A": …, "B": …, "C": …}``: the coefficients the background uses, 0 for the others."""
        names = ["A"] + (["B"] if self.background == "diffuse" else []) + (["C"] if self.background == "offset" else [])
        return {"A": 0.0, "B": 0.0, "C": 0.0} | {k: float(v) for k, v in zip(names, self.coef)}


def _resolve_background(measurement: Measurement, lambert: Optional[np.ndarray], amplitude: str, background: str,
                        white: Optional[float]) -> str:
    """Check the options and resolve ``background="auto"`` (see :func:`fit_profile`)."""
    if amplitude not in AMPLITUDES:
        raise UrushiInputError(f"amplitude {amplitude!r}: use one of {', '.join(AMPLITUDES)}")
    if background not in BACKGROUNDS:
        raise UrushiInputError(f"background {background!r}: use one of {', '.join(BACKGROUNDS)}")
    if background == "auto":
        background = ("diffuse" if lambert is not None else "offset") if measurement.has_diffuse_floor else "none"
    if background == "diffuse" and lambert is None:
        raise UrushiInputError("background 'diffuse' needs the Lambertian image of the scene; use 'offset'")
    if amplitude == "absolute" and not (white and white > 0):
        raise UrushiInputError("absolute amplitude needs the white reference value (photo normalized by a white standard)")
    return background


def _shifted(measurement: Measurement, shift_xy: Optional[tuple[float, float]]) -> Measurement:
    """The measurement with the photo moved by ``-shift_xy`` (onto the model's highlight)."""
    if shift_xy is None:
        return measurement
    back = (-shift_xy[1], -shift_xy[0])
    image = ndimage.shift(np.where(measurement.valid, measurement.image, 0.0), back, order=1, mode="nearest")
    valid = ndimage.shift(measurement.valid.astype(float), back, order=0, mode="constant") > 0.5
    return dataclasses.replace(measurement, image=image, valid=valid)


def _profile_sampler(meas: Measurement, profile: str, warnings: list[str]):
    """The profile sampler; a line that crosses invalid (clipped) pixels falls back to the mask."""
    sampler = make_sampler(meas, profile)
    if sampler.kind == "line":
        ok_line = ndimage.map_coordinates(meas.valid.astype(float), sampler.points.reshape(-1, 2).T, order=0)
        if ok_line.min() < 0.5:
            warnings.append("the profile line crosses invalid (clipped) pixels; fitting every valid pixel instead")
            sampler = make_sampler(meas, "mask")
    return sampler


def _memoized(model: Callable[[float], np.ndarray]) -> Callable[[float], np.ndarray]:
    """A render-method model that renders each m once (the search, the misalignment and the
    amplitude all ask for the final m); a :class:`~.specular.SpecularModel` (anything that restricts) is cheap
    and returned as is."""
    if hasattr(model, "restrict"):
        return model
    images: dict[float, np.ndarray] = {}

    def cached(m: float) -> np.ndarray:
        if float(m) not in images:
            images[float(m)] = model(m)
        return images[float(m)]
    return cached


def _m_stderr(search: _Search, m_hat: float, rss: float, curvature_step: Optional[float]) -> float:
    """σ_m from three cheap evaluations around m̂ (``curvature_step`` in ln m) or the search's own."""
    n = search.y.size
    if curvature_step:
        points = [(m_hat * math.exp(k * curvature_step), search.solve(m_hat * math.exp(k * curvature_step))[0])
                  for k in (-1, 1)] + [(m_hat, rss)]
    else:
        points = [(e.m, e.rmse ** 2 * n) for e in search.evaluations]
    return _stderr_from_curvature(points, m_hat, rss, n - search.n_linear - 1)


def fit_profile(measurement: Measurement, model: Callable[[float], np.ndarray], *,
                lambert: Optional[np.ndarray] = None, amplitude: str = "free", background: str = "auto",
                profile: str = "line", white: Optional[float] = None, bounds: tuple[float, float] = M_BOUNDS,
                xatol: float = 2e-3, register: bool = False, curvature_step: Optional[float] = 0.03,
                start: Optional[float] = None, progress: Optional[ProgressCallback] = None) -> ProfileFit:
    """Fit m: search ln m with the linear coefficients in closed form (see :mod:`urushi.core.fit.curved`).

    Parameters
    ----------
    measurement
        From :func:`~.measurement.prepare`.
    model
        ``model(m)`` → (H, W) predicted specular image on the measurement's crop (photo
        pixels, light of 1 W/sr): numpy (analytic) or a render (render method).
    lambert
        (H, W) white-Lambertian image of the same crop (diffuse term), or None.
    amplitude
        ``free`` or ``absolute`` (photo normalized by a white reference; needs ``white``).
    background
        ``diffuse`` (fit B·L, needs ``lambert``), ``offset`` (fit C), ``none``, or ``auto``
        (``diffuse`` if the photo has a diffuse floor and ``lambert`` is given, else
        ``offset`` if it has a floor, else ``none``).
    profile
        ``line`` (orthogonal to the highlight line, Fig. 19) or ``mask`` (every pixel).
    register
        Shift the photo onto the model's highlight position before fitting (the
        misalignment is measured and reported either way).
    curvature_step
        Step in ln m for the σ estimate from extra evaluations (analytic: cheap); None uses
        the search's own evaluations (render method).
    start
        A close first guess of m (the render method's analytic m): the search is then
        :func:`bracket_log_m` (4 evaluations), falling back to Brent with a warning.

    Returns
    -------
    ProfileFit

    Examples
    --------
    >>> fit = fit_profile(prepare(photo), geometry.specular_model())   # doctest: +SKIP
    >>> fit.m, fit.m_stderr, fit.coefficients["A"]                      # doctest: +SKIP
    """
    warnings: list[str] = []
    background = _resolve_background(measurement, lambert, amplitude, background, white)
    model = _memoized(model)

    def run(shift_xy: Optional[tuple[float, float]]):
        meas = _shifted(measurement, shift_xy)
        sampler = _profile_sampler(meas, profile, warnings)
        # A SpecularModel evaluates only the pixels the profile reads (the line's few dozen).
        local = model.restrict(sampler.pixels_used()) if hasattr(model, "restrict") else model
        search = _Search(y=sampler(meas.image),
                         lambert=None if background != "diffuse" else sampler(lambert),
                         offset=background == "offset", fixed_amplitude=None if amplitude == "free" else 1.0 / white,
                         model=lambda m: sampler(local(m)))
        objective = lambda m: search.solve(m)[0]  # noqa: E731
        if start is None:
            return sampler, search, search_log_m(objective, bounds, xatol, progress)
        m_hat, why = bracket_log_m(objective, start, bounds, xatol=xatol, progress=progress)
        if why:
            warnings.append(f"{why}: searched the whole interval instead ({len(search.evaluations)} evaluations)")
        return sampler, search, m_hat

    sampler, search, m_hat = run(None)
    # Misalignment: highlight centres of photo and model at the fitted m.
    px, py = highlight_centre(measurement.image, measurement.valid)
    mx, my = highlight_centre(model(m_hat))
    offset_xy = (px - mx, py - my)
    shifted = bool(register and math.hypot(*offset_xy) > 0.05)
    if shifted:
        first = search.evaluations
        sampler, search, m_hat = run(offset_xy)
        search.evaluations[:0] = first
    elif math.hypot(*offset_xy) > 1.0:
        warnings.append(f"photo and model highlights are {math.hypot(*offset_xy):.1f} px apart "
                        f"(dx {offset_xy[0]:+.1f}, dy {offset_xy[1]:+.1f}); check the capture geometry or "
                        "use --register to shift the photo")
    y = search.y
    rss, coef, resid = search.solve(m_hat)
    if m_hat <= bounds[0] * 1.01 or m_hat >= bounds[1] / 1.01:
        warnings.append(f"m = {m_hat:.4g} is at the edge of the search interval {bounds}; widen --m-min/--m-max")
    m_stderr = _m_stderr(search, m_hat, rss, curvature_step)
    amp = float(np.max(np.abs(coef[0] * search.model(m_hat)))) or 1.0
    rmse = math.sqrt(rss / y.size)
    return ProfileFit(m=m_hat, m_stderr=m_stderr, rmse=rmse, rmse_rel=rmse / amp, coef=np.asarray(coef),
                      background=background, profile=sampler.kind, evaluations=tuple(search.evaluations),
                      misalignment_px=offset_xy, shift_applied=shifted,
                      offsets_px=sampler.offsets_px if sampler.kind == "line" else np.arange(y.size, dtype=float),
                      profile_photo=y, profile_model=y - resid, residuals=resid, warnings=tuple(warnings),
                      amplitude_peak=amp)
