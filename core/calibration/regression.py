"""Calibration between the laser roughness R and the Beckmann roughness m (paper §5, eq. 13).

The paper fits ``m = c0 + c1·R`` (eq. 13) by least squares to ten (R, m) pairs and uses
it both ways: R → m to render an object whose roughness was only scanned (the sake cup,
§6.1) and m → R to state the physical roughness of a curved object whose m came from a
render fit (the towel holder, §6.2). This module fits the line, with the uncertainty the
paper leaves out:

* :func:`fit` — ordinary least squares (``"ols"``, the paper's method), weighted least
  squares with the per-sample standard error of m (``"weighted"``), or Deming regression
  with errors in both R and m (``"deming"``), each an entry of :data:`REGRESSION_METHODS`
  (weights, slope, covariance of the line). The result, :class:`Calibration`
  (:mod:`~urushi.core.calibration.line`, re-exported here), carries c0 and c1 with
  standard errors, r = corr(R, m), r², the residual standard deviation, n, the method and
  the calibrated range of R, and predicts both ways (``predict_m``, ``predict_R``, with
  the negative-roughness policy described in :mod:`~urushi.core.calibration.line`).
* :data:`PAPER` — the paper's published calibration, the default when a user has none.
  The paper does not publish its ten pairs, so :data:`PAPER` has no intervals.

All statistics are float64 and computed from centred, scaled data, so that near-collinear
data, large offsets and values spanning many decades keep their precision.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple, Sequence

import numpy as np

from ..util.errors import UrushiInputError
# The line and its file format live in .line; callers import them from here.
from .line import (FILE_FORMAT, FILE_VERSION, M_FLOOR, NEGATIVE_POLICIES, R_FLOOR, Calibration,
                   Prediction)

__all__ = ["METHODS", "REGRESSION_METHODS", "RegressionMethod", "regression_method", "PAPER", "fit",
           "Calibration", "Prediction", "M_FLOOR", "R_FLOOR", "NEGATIVE_POLICIES", "FILE_FORMAT", "FILE_VERSION"]

# Two R that differ by less than this fraction of their magnitude are equal as far as the
# data can tell (a few hundred float64 ulps): fitting a slope to them is fitting noise.
_EQUAL_RTOL = 1e-13


def _clean_sigma(name: str, sigma: Sequence[float] | None, n: int) -> np.ndarray | None:
    if sigma is None:
        return None
    s = np.asarray(sigma, dtype=np.float64).reshape(-1)
    if s.shape != (n,):
        raise UrushiInputError(f"{name} has {s.size} values for {n} samples; give one per sample")
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        bad = int(np.flatnonzero(~(np.isfinite(s) & (s > 0)))[0])
        raise UrushiInputError(f"{name}[{bad}] = {s[bad]} is not a positive number; "
                               "give every sample's standard error, or use method 'ols'")
    return s


def _clean_pairs(R: Sequence[float], m: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    R = np.asarray(R, dtype=np.float64).reshape(-1)
    m = np.asarray(m, dtype=np.float64).reshape(-1)
    if R.shape != m.shape:
        raise UrushiInputError(f"{R.size} values of R but {m.size} of m; give one m per R")
    for name, values in (("R", R), ("m", m)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise UrushiInputError(f"{name}[{int(bad[0])}] is {values[bad[0]]}; remove or fix the "
                                   f"{bad.size} non-finite value(s) before calibrating")
    if np.any(R < 0):
        i = int(np.flatnonzero(R < 0)[0])
        raise UrushiInputError(f"R[{i}] = {R[i]} is negative; R is a standard deviation of normals (>= 0)")
    if np.any(m <= 0):
        i = int(np.flatnonzero(m <= 0)[0])
        raise UrushiInputError(f"m[{i}] = {m[i]} is not positive; Beckmann m must be > 0")
    if R.size < 2:
        raise UrushiInputError(f"{R.size} (R, m) pair(s); a calibration line needs at least 2 "
                               "(3 or more for intervals)")
    spread = float(np.ptp(R))
    if spread <= _EQUAL_RTOL * float(np.max(np.abs(R))) or spread == 0.0:
        raise UrushiInputError(f"all {R.size} samples have the same R = {R[0]:.6g}; a calibration "
                               "needs samples of different roughness")
    if float(np.ptp(m)) <= _EQUAL_RTOL * float(np.max(np.abs(m))):
        raise UrushiInputError(f"all {m.size} samples have the same m = {m[0]:.6g}; m does not depend "
                               "on R in these data, so no calibration line can be inverted")
    return R, m


def _ols(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[float, float, float, float]:
    """Weighted least squares of centred, scaled data: (c1, Sxx, Syy, Sxy), all with weights w."""
    sxx = float(np.sum(w * x * x))
    syy = float(np.sum(w * y * y))
    sxy = float(np.sum(w * x * y))
    return sxy / sxx, sxx, syy, sxy


def _deming_slope(x: np.ndarray, y: np.ndarray, lam: float) -> float:
    """Deming slope of centred data (closed form), lam = var(error y) / var(error x)."""
    sxx, syy, sxy = float(np.dot(x, x)), float(np.dot(y, y)), float(np.dot(x, y))
    if sxy == 0.0:
        raise UrushiInputError("R and m are uncorrelated (covariance 0): the Deming slope is undefined")
    q = syy - lam * sxx
    s = math.hypot(q, 2.0 * math.sqrt(lam) * sxy)
    # Two algebraically equal forms; take the one without cancellation.
    return (q + s) / (2.0 * sxy) if q >= 0 else 2.0 * lam * sxy / (s - q)


class _Frame(NamedTuple):
    """The pairs centred and scaled to unit spread: R = R_bar + ex + kx·x, m = m_bar + ey + ky·y."""

    x: np.ndarray
    y: np.ndarray
    w: np.ndarray     #: relative weights (max 1)
    W: float          #: their sum
    R_bar: float
    m_bar: float
    ex: float
    ey: float
    kx: float
    ky: float


def _frame(R: np.ndarray, m: np.ndarray, w: np.ndarray) -> _Frame:
    # Centre in two passes (the rounded mean, then the mean of the deviations from it: the
    # corrected two-pass algorithm), then scale to unit spread, so that large offsets,
    # near-equal R and values spanning many decades keep their precision.
    W = float(np.sum(w))
    R_bar, m_bar = float(np.sum(w * R) / W), float(np.sum(w * m) / W)
    dx, dy = R - R_bar, m - m_bar
    ex, ey = float(np.sum(w * dx) / W), float(np.sum(w * dy) / W)  # the true means are R_bar + ex, m_bar + ey
    kx, ky = float(np.max(np.abs(dx - ex))), float(np.max(np.abs(dy - ey)))
    return _Frame((dx - ex) / kx, (dy - ey) / ky, w, W, R_bar, m_bar, ex, ey, kx, ky)


def _deming_ratio(ratio: float | None, sR: np.ndarray | None, sm: np.ndarray | None) -> float:
    """Deming's λ = var(error of m) / var(error of R): given, or mean(σ_m²) / mean(σ_R²)."""
    if ratio is None:
        if sR is None or sm is None:
            raise UrushiInputError("method 'deming' needs ratio (var of m error / var of R error) or "
                                   "both sigma_R and sigma_m; give them or use method 'ols'")
        ratio = float(np.mean(sm ** 2) / np.mean(sR ** 2))
    ratio = float(ratio)
    if not (math.isfinite(ratio) and ratio > 0):
        raise UrushiInputError(f"Deming ratio {ratio} is not a positive number; give var(m error)/var(R error) > 0")
    return ratio


class _Spread(NamedTuple):
    """The line's uncertainty (scaled back to R and m units), or NaN without degrees of freedom."""

    residual_sd: float
    R_center: float             #: where the line's variance is smallest
    var_center: float
    c1_var: float
    new_var: float              #: variance of one new sample about the line
    intervals_available: bool
    note: str


def _jackknife(f: _Frame, lam: float) -> tuple[float, float, float]:
    """Jackknife (var a, var b, cov ab) of the Deming (line at R_bar, slope), scaled units."""
    n = f.x.size
    thetas = np.empty((n, 2))
    for i in range(n):  # each leave-one-out fit is centred on its own mean
        keep = np.arange(n) != i
        xi, yi = f.x[keep], f.y[keep]
        xm, ym = float(xi.mean()), float(yi.mean())
        bi = _deming_slope(xi - xm, yi - ym, lam)
        thetas[i] = (ym + bi * (0.0 - xm), bi)
    dev = thetas - thetas.mean(axis=0)
    cov = (n - 1) / n * (dev.T @ dev)
    return cov[0, 0], cov[1, 1], cov[0, 1]


def _unit_weights(sm: np.ndarray | None, n: int) -> np.ndarray:
    return np.ones(n)


def _inverse_variance_weights(sm: np.ndarray | None, n: int) -> np.ndarray:
    if sm is None:
        raise UrushiInputError("method 'weighted' needs sigma_m (each sample's m standard error); "
                               "give it or use method 'ols'")
    w = 1.0 / sm ** 2
    return w / np.max(w)  # only relative weights matter; this keeps sums in range


def _least_squares_slope(f: _Frame, lam: float) -> float:
    return _ols(f.x, f.y, f.w)[0]


def _deming_frame_slope(f: _Frame, lam: float) -> float:
    return _deming_slope(f.x, f.y, lam)


def _least_squares_covariance(f: _Frame, resid: np.ndarray, sxx: float, lam: float,
                              dof: int) -> tuple[float, float, float, float]:
    s2 = float(np.sum(f.w * resid * resid)) / dof  # scaled units, weighted
    # At the (weighted) mean, a and b are uncorrelated. A new sample: OLS → s² (mean(1/w) = 1);
    # weighted → the calibration samples' mean variance, scaled by χ²_red.
    return s2 / f.W, s2 / sxx, 0.0, s2 * f.ky ** 2 * float(np.mean(1.0 / f.w))


def _jackknife_covariance(f: _Frame, resid: np.ndarray, sxx: float, lam: float,
                          dof: int) -> tuple[float, float, float, float]:
    v_a, v_b, c_ab = _jackknife(f, lam)
    return v_a, v_b, c_ab, float(np.dot(resid, resid)) * f.ky ** 2 / dof


class RegressionMethod(NamedTuple):
    """One way of fitting eq. 13's line: an entry of :data:`REGRESSION_METHODS`.

    ``weights(sigma_m, n)`` gives the relative weights, ``slope(frame, lam)`` the slope of the
    centred, scaled pairs, ``covariance(frame, residuals, Sxx, lam, dof)`` the variances of the
    line at the weighted mean and of its slope, their covariance (scaled units) and the
    variance of one new sample about the line (m²).
    """

    title: str
    weighted_by_sigma_m: bool       #: reads each sample's σ_m as weights 1/σ_m²
    errors_in_R: bool               #: errors in R too (Deming): needs λ, from ``ratio`` or σ_R and σ_m
    weights: Callable[[np.ndarray | None, int], np.ndarray]
    slope: Callable[[_Frame, float], float]
    covariance: Callable[[_Frame, np.ndarray, float, float, int], tuple[float, float, float, float]]


#: The regression methods of :func:`fit`, by name (the CLI's ``calibrate --method``).
REGRESSION_METHODS: dict[str, RegressionMethod] = {
    "ols": RegressionMethod("ordinary least squares (the paper's)", False, False, _unit_weights,
                            _least_squares_slope, _least_squares_covariance),
    "weighted": RegressionMethod("weighted least squares, weights 1/σ_m² (covariance scaled by χ²_red)",
                                 True, False, _inverse_variance_weights, _least_squares_slope,
                                 _least_squares_covariance),
    "deming": RegressionMethod("Deming regression, errors in R and m (jackknife standard errors)", False,
                               True, _unit_weights, _deming_frame_slope, _jackknife_covariance),
}
#: Names of :data:`REGRESSION_METHODS`.
METHODS: tuple[str, ...] = tuple(REGRESSION_METHODS)


def regression_method(name: str) -> RegressionMethod:
    """The entry of :data:`REGRESSION_METHODS` called ``name`` (UrushiInputError naming the others).

    >>> regression_method("deming").errors_in_R
    True
    """
    if name not in REGRESSION_METHODS:
        raise UrushiInputError(f"regression method {name!r} unknown; use one of {', '.join(METHODS)}")
    return REGRESSION_METHODS[name]


def _spread(method: RegressionMethod, f: _Frame, b: float, sxx: float, lam: float) -> _Spread:
    n = f.x.size
    dof = n - 2
    if dof <= 0:
        return _Spread(math.nan, f.R_bar + f.ex, math.nan, math.nan, math.nan, False,
                       f"n = {n} < 3: no degrees of freedom left for standard errors or intervals")
    resid = f.y - b * f.x
    v_a, v_b, c_ab, new_var = method.covariance(f, resid, sxx, lam, dof)
    sse_plain = float(np.dot(resid, resid)) * f.ky ** 2
    # Move the centre to where the line's variance is smallest (a and b uncorrelated there).
    shift = -c_ab / v_b if v_b > 0 else 0.0
    var_center = (v_a - c_ab ** 2 / v_b if v_b > 0 else v_a) * f.ky ** 2
    return _Spread(math.sqrt(sse_plain / dof), f.R_bar + (f.ex + shift * f.kx), var_center,
                   v_b * (f.ky / f.kx) ** 2, new_var, True, "")


def fit(R: Sequence[float], m: Sequence[float], *, method: str = "ols",
        sigma_R: Sequence[float] | None = None, sigma_m: Sequence[float] | None = None,
        ratio: float | None = None, labels: Sequence[str] | None = None,
        require_intervals: bool = False) -> Calibration:
    """Fit the calibration line m = c0 + c1·R (eq. 13) to measured pairs.

    Parameters
    ----------
    R, m
        Laser roughness (eq. 7, >= 0) and Beckmann m (eq. 10, > 0) of the same samples.
    method
        ``"ols"`` (default; the paper's least squares), ``"weighted"`` (weights 1/σ_m²;
        needs ``sigma_m``; covariance scaled by the reduced χ², as ``numpy.polyfit(cov=True)``)
        or ``"deming"`` (errors in both; needs ``ratio`` or both ``sigma_R`` and
        ``sigma_m``; standard errors by the jackknife).
    sigma_R, sigma_m
        Per-sample standard errors of R and m (dimensionless).
    ratio
        Deming's λ = var(error of m) / var(error of R); default mean(σ_m²) / mean(σ_R²).
    labels
        Sample names, kept for plots.
    require_intervals
        Raise instead of returning a calibration without intervals when n < 3.

    Raises
    ------
    UrushiInputError
        NaN or infinite values, negative R, m <= 0, fewer than 2 pairs, all R equal, all m
        equal, an unknown method or missing standard errors.

    Example
    -------
    >>> cal = fit([0.03, 0.06, 0.10], [0.002, 0.004, 0.008])
    >>> round(cal.c1, 4), cal.n, cal.intervals_available
    (0.0865, 3, True)
    """
    how = regression_method(method)
    R, m = _clean_pairs(R, m)
    n = R.size
    if require_intervals and n < 3:
        raise UrushiInputError(f"{n} (R, m) pairs leave no degrees of freedom for intervals; measure at least 3 samples")
    sR = _clean_sigma("sigma_R", sigma_R, n)
    sm = _clean_sigma("sigma_m", sigma_m, n)
    labels_t = tuple(str(v) for v in labels) if labels is not None else ()
    if labels_t and len(labels_t) != n:
        raise UrushiInputError(f"{len(labels_t)} labels for {n} samples; give one label per sample")
    f = _frame(R, m, how.weights(sm, n))
    deming_ratio = _deming_ratio(ratio, sR, sm) if how.errors_in_R else None
    lam = deming_ratio * f.kx ** 2 / f.ky ** 2 if deming_ratio is not None else math.nan  # λ, scaled
    _, sxx, syy, sxy = _ols(f.x, f.y, f.w)
    b = how.slope(f, lam)
    r = float(np.clip(sxy / math.sqrt(sxx * syy), -1.0, 1.0))
    c1 = b * f.ky / f.kx
    s = _spread(how, f, b, sxx, lam)
    # The line passes through the true means (R_bar + ex, m_bar + ey).
    m_center = f.m_bar + (f.ey + c1 * (s.R_center - f.R_bar - f.ex))
    ok = s.intervals_available
    return Calibration(
        c0=m_center - c1 * s.R_center, c1=c1,
        c0_stderr=math.sqrt(s.var_center + s.c1_var * s.R_center ** 2) if ok else math.nan,
        c1_stderr=math.sqrt(s.c1_var) if ok else math.nan,
        c0_c1_cov=-s.R_center * s.c1_var if ok else math.nan,
        r=r, r2=r * r, residual_sd=s.residual_sd, n=n, dof=n - 2, method=method, source="fit",
        calibrated_R_range=(float(R.min()), float(R.max())), intervals_available=ok,
        note=s.note, R_center=s.R_center, m_center=m_center, var_center=s.var_center,
        new_observation_variance=s.new_var, deming_ratio=deming_ratio, R_data=tuple(R.tolist()),
        m_data=tuple(m.tolist()), labels=labels_t)


def _paper() -> Calibration:
    """The paper's eq. 13 as published (§5): c0, c1, r, r² and n only."""
    c1, r, n = 0.0831, 0.9654, 10
    # For least squares, t(c1) = r·sqrt(n−2)/sqrt(1−r²) exactly, so the slope's standard error
    # follows from the published r and n; c0's and the intervals need the unpublished data.
    c1_stderr = c1 * math.sqrt(1.0 - r * r) / (r * math.sqrt(n - 2))
    return Calibration(
        c0=-0.0023, c1=c1, c0_stderr=math.nan, c1_stderr=c1_stderr, c0_c1_cov=math.nan,
        r=r, r2=0.9320, residual_sd=math.nan, n=n, dof=n - 2, method="ols", source="paper",
        calibrated_R_range=None, intervals_available=False,
        note=("the paper (Tominaga, Doi & Sakai 2025, §5, eq. 13) publishes c0, c1, r and n but not its "
              "ten (R, m) pairs, so intervals, c0's standard error and the calibrated R range are "
              "unknown; c1_stderr is derived from r and n; the coefficients are rounded (R = 0.2560 "
              "gives m = 0.0190 here, the paper prints 0.0193)"),
        R_center=0.0, m_center=-0.0023, var_center=math.nan, new_observation_variance=math.nan)


#: The paper's calibration m = −0.0023 + 0.0831·R (n = 10, r = 0.9654, r² = 0.9320).
PAPER: Calibration = _paper()
