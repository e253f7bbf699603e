"""Calibration between the laser roughness R and the Beckmann roughness m (paper §5, eq. 13).

The paper fits ``m = c0 + c1·R`` (eq. 13) by least squares to ten (R, m) pairs and uses
it both ways: R → m to render an object whose roughness was only scanned (the sake cup,
§6.1) and m → R to state the physical roughness of a curved object whose m came from a
render fit (the towel holder, §6.2). This module does the same, with the uncertainty the
paper leaves out:

* :func:`fit` — ordinary least squares (``"ols"``, the paper's method), weighted least
  squares with the per-sample standard error of m (``"weighted"``), or Deming regression
  with errors in both R and m (``"deming"``). The result, :class:`Calibration`, carries
  c0 and c1 with standard errors, r = corr(R, m), r², the residual standard deviation,
  n, the method and the calibrated range of R.
* :meth:`Calibration.predict_m` — m at a given R with its confidence interval (of the
  mean m of all samples with that R) and prediction interval (of one new sample).
* :meth:`Calibration.predict_R` — classical inverse calibration: R from an observed m,
  with Fieller intervals (the set of R whose prediction interval contains that m).
* :data:`PAPER` — the paper's published calibration, the default when a user has none.
  The paper does not publish its ten pairs, so :data:`PAPER` has no intervals.

Negative roughness policy
-------------------------
With the paper's c0 = −0.0023 every R < −c0/c1 ≈ 0.0277 predicts m < 0, which no
renderer accepts. By default (``negative="clamp"``) a predicted m below :data:`M_FLOOR`
(and a predicted R below 0) is raised to that floor, and the result says so: ``clamped``
is true and ``warnings`` holds a sentence with the unclamped value (``value_unclamped``).
Interval bounds below the floor are raised likewise (``interval_clamped``, with a warning). ``negative="raise"`` raises
:class:`~urushi.core.util.errors.UrushiInputError` instead. A negative value is never returned.

All statistics are float64 and computed from centred, scaled data, so that near-collinear
data, large offsets and values spanning many decades keep their precision.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json
from ..util.results import ResultMixin

#: Regression methods of :func:`fit`.
METHODS: tuple[str, ...] = ("ols", "weighted", "deming")
#: Smallest Beckmann m Urushi hands to a renderer (docs/design.md: valid m is at least 1e-5 … 1).
M_FLOOR: float = 1e-5
#: Smallest R: the standard deviation of surface normals cannot be negative.
R_FLOOR: float = 0.0
#: Policies for a prediction below the floor (see the module docstring).
NEGATIVE_POLICIES: tuple[str, ...] = ("clamp", "raise")
#: ``format`` and ``version`` of a calibration JSON file (docs/calibration.md).
FILE_FORMAT = "urushi-calibration"
FILE_VERSION = 1

# Two R that differ by less than this fraction of their magnitude are equal as far as the
# data can tell (a few hundred float64 ulps): fitting a slope to them is fitting noise.
_EQUAL_RTOL = 1e-13


def _t_quantile(level: float, dof: int) -> float:
    """Two-sided Student-t quantile t_{dof, (1+level)/2}."""
    from scipy import stats

    return float(stats.t.ppf(0.5 * (1.0 + level), dof))


def _check_level(level: float) -> float:
    level = float(level)
    if not 0.0 < level < 1.0:
        raise UrushiInputError(f"interval level {level} is not between 0 and 1; use e.g. 0.95")
    return level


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


@dataclass(frozen=True)
class Prediction(ResultMixin):
    """One prediction of m from R (:meth:`Calibration.predict_m`) or of R from m (:meth:`Calibration.predict_R`).

    ``R`` and ``m`` are both present: the given one and the predicted one (``quantity``
    names the predicted one). Both are dimensionless.
    """

    quantity: str                                     #: "m" or "R": which one was predicted
    R: float                                          #: R, given or predicted (dimensionless)
    m: float                                          #: Beckmann m, given or predicted (dimensionless)
    value_unclamped: float                            #: eq. 13's value before the negative policy
    interval: tuple[float, float] | None              #: prediction interval of one new sample at ``level``
    confidence_interval: tuple[float, float] | None   #: confidence interval of the line at ``level``
    level: float                                      #: two-sided probability of both intervals
    intervals_available: bool
    note: str                                         #: why there are no (or unbounded) intervals
    extrapolated: bool | None                         #: R outside the calibrated range; None if unknown
    calibrated_R_range: tuple[float, float] | None
    clamped: bool                                     #: the value was raised to the floor
    interval_clamped: bool                            #: an interval's lower bound was raised to the floor
    warnings: tuple[str, ...]
    method: str
    calibration_source: str

    @property
    def value(self) -> float:
        """The predicted quantity (``m`` for :meth:`~Calibration.predict_m`, ``R`` for :meth:`~Calibration.predict_R`)."""
        return self.m if self.quantity == "m" else self.R


@dataclass(frozen=True)
class Calibration(ResultMixin):
    """A calibration line m = c0 + c1·R (eq. 13) with its uncertainty.

    The line is stored as m = a + c1·(R − R_center), where R_center is the R at which
    the line's uncertainty is smallest, so that the variance of the line at R is
    ``var_center + c1_stderr²·(R − R_center)²`` without cancellation. The variance of one
    new sample about the line is ``new_observation_variance``.
    """

    c0: float                                 #: intercept of eq. 13 (dimensionless, like m)
    c1: float                                 #: slope of eq. 13 (m per unit R)
    c0_stderr: float
    c1_stderr: float
    c0_c1_cov: float                          #: covariance of c0 and c1
    r: float                                  #: corr(R, m) (weighted correlation for "weighted")
    r2: float                                 #: r² (the paper's coefficient of determination)
    residual_sd: float                        #: sqrt(Σ (m − m̂)² / (n − 2)), unweighted
    n: int
    dof: int                                  #: n − 2
    method: str                               #: "ols", "weighted" or "deming"
    source: str                               #: "fit" (from data) or "paper"
    calibrated_R_range: tuple[float, float] | None   #: min and max R of the data; None if unknown
    intervals_available: bool
    note: str
    R_center: float
    m_center: float                           #: the line's m at R_center
    var_center: float
    new_observation_variance: float
    deming_ratio: float | None = None         #: λ = var(error of m) / var(error of R), Deming only
    R_data: tuple[float, ...] = field(default=(), metadata={"json": False})
    m_data: tuple[float, ...] = field(default=(), metadata={"json": False})
    labels: tuple[str, ...] = field(default=(), metadata={"json": False})

    # -- forward: m from R ------------------------------------------------------------
    def _line(self, R: np.ndarray) -> np.ndarray:
        return self.m_center + self.c1 * (R - self.R_center)

    def band(self, R: Sequence[float] | np.ndarray, level: float = 0.95) -> dict[str, np.ndarray]:
        """The line and its bands at many R (vectorized, no negative policy; for plots).

        Returns ``m``, ``confidence_low/high`` and ``prediction_low/high`` arrays (NaN when
        intervals are unavailable).
        """
        R = np.asarray(R, dtype=np.float64)
        level = _check_level(level)
        m = self._line(R)
        if not self.intervals_available:
            nan = np.full_like(m, np.nan)
            return {"m": m, "confidence_low": nan, "confidence_high": nan,
                    "prediction_low": nan, "prediction_high": nan}
        t = _t_quantile(level, self.dof)
        var_line = self.var_center + self.c1_stderr ** 2 * (R - self.R_center) ** 2
        half_c = t * np.sqrt(var_line)
        half_p = t * np.sqrt(var_line + self.new_observation_variance)
        return {"m": m, "confidence_low": m - half_c, "confidence_high": m + half_c,
                "prediction_low": m - half_p, "prediction_high": m + half_p}

    def _extrapolated(self, R: float) -> bool | None:
        if self.calibrated_R_range is None:
            return None
        lo, hi = self.calibrated_R_range
        return bool(R < lo or R > hi)

    def _apply_floor(self, quantity: str, value: float, intervals: list[tuple[float, float] | None],
                     negative: str, context: str) -> tuple[float, list, bool, bool, list[str]]:
        floor = M_FLOOR if quantity == "m" else R_FLOOR
        warnings: list[str] = []
        clamped = False
        if value < floor:
            if negative == "raise":
                raise UrushiInputError(
                    f"{context} gives {quantity} = {value:.6g}, below the smallest allowed {quantity} "
                    f"= {floor:g}; this sample is smoother than the calibration can describe "
                    f"(use --negative clamp to clamp, or a calibration that covers it)")
            warnings.append(f"{context} gives {quantity} = {value:.6g}; clamped to {floor:g}, the "
                            f"smallest {quantity} Urushi uses (the calibration does not describe "
                            "surfaces this smooth)")
            value = floor
            clamped = True
        out = [iv if iv is None or iv[0] >= floor else (floor, max(iv[1], floor)) for iv in intervals]
        interval_clamped = out != intervals
        if interval_clamped:
            warnings.append(f"lower interval bound(s) of {quantity} below {floor:g} clamped to {floor:g}")
        return value, out, clamped, interval_clamped, warnings

    def predict_m(self, R: float, *, level: float = 0.95, negative: str = "clamp") -> Prediction:
        """Beckmann m at the laser roughness ``R`` (eq. 13), with intervals.

        Parameters
        ----------
        R
            Laser roughness (standard deviation of surface normals, eq. 7), >= 0.
        level
            Two-sided probability of the intervals (0.95 → 95 %).
        negative
            ``"clamp"`` (default) or ``"raise"``: what to do when eq. 13 gives
            m < :data:`M_FLOOR` (see the module docstring).
        """
        R = float(R)
        level = _check_level(level)
        if negative not in NEGATIVE_POLICIES:
            raise UrushiInputError(f"negative policy {negative!r} unknown; use one of {NEGATIVE_POLICIES}")
        if not math.isfinite(R) or R < 0:
            raise UrushiInputError(f"R = {R} is not a non-negative number; give the laser roughness R >= 0")
        b = self.band(np.array([R]), level)
        m_raw = float(b["m"][0])
        conf = pred = None
        if self.intervals_available:
            conf = (float(b["confidence_low"][0]), float(b["confidence_high"][0]))
            pred = (float(b["prediction_low"][0]), float(b["prediction_high"][0]))
        m, (pred, conf), clamped, iv_clamped, warnings = self._apply_floor(
            "m", m_raw, [pred, conf], negative, f"R = {R:.6g} (m = {self.c0:.6g} + {self.c1:.6g}·R)")
        extrapolated = self._extrapolated(R)
        if extrapolated:
            lo, hi = self.calibrated_R_range  # type: ignore[misc]
            warnings.append(f"R = {R:.6g} is outside the calibrated range {lo:.6g} … {hi:.6g}: extrapolated")
        return Prediction(quantity="m", R=R, m=m, value_unclamped=m_raw, interval=pred,
                          confidence_interval=conf, level=level,
                          intervals_available=self.intervals_available, note=self.note,
                          extrapolated=extrapolated, calibrated_R_range=self.calibrated_R_range,
                          clamped=clamped, interval_clamped=iv_clamped, warnings=tuple(warnings),
                          method=self.method,
                          calibration_source=self.source)

    # -- inverse: R from m --------------------------------------------------------------
    def _fieller(self, m: float, t: float, extra_var: float) -> tuple[float, float] | None:
        """R interval {R : |m − line(R)| <= t·sqrt(extra_var + var_line(R))}, or None if unbounded.

        Solving the quadratic in u = R − R_center (Fieller's theorem); it is a bounded
        interval only when the slope differs from zero at this level (c1² > t²·var(c1)).
        """
        d = m - self.m_center
        v_c1 = self.c1_stderr ** 2
        w = extra_var + self.var_center
        a = self.c1 ** 2 - t ** 2 * v_c1
        if not a > 0:
            return None
        disc = t ** 2 * (self.c1 ** 2 * w + v_c1 * d ** 2 - t ** 2 * v_c1 * w)
        root = math.sqrt(max(disc, 0.0))
        u1, u2 = (self.c1 * d - root) / a, (self.c1 * d + root) / a
        return (self.R_center + min(u1, u2), self.R_center + max(u1, u2))

    def predict_R(self, m: float, *, level: float = 0.95, negative: str = "clamp") -> Prediction:
        """Laser roughness R of a sample whose Beckmann m was measured (inverse of eq. 13).

        ``interval`` treats ``m`` as one new sample's measurement (it includes the scatter of
        samples about the line); ``confidence_interval`` treats it as the exact mean m of
        samples with that R. Both are Fieller intervals; they are None (with a note) when
        the slope is not significantly different from zero at ``level``.
        Parameters as for :meth:`predict_m`; a negative R is clamped to 0 or raises.
        """
        m = float(m)
        level = _check_level(level)
        if negative not in NEGATIVE_POLICIES:
            raise UrushiInputError(f"negative policy {negative!r} unknown; use one of {NEGATIVE_POLICIES}")
        if not math.isfinite(m) or m <= 0:
            raise UrushiInputError(f"m = {m} is not a positive number; give the Beckmann roughness m > 0")
        R_raw = self.R_center + (m - self.m_center) / self.c1
        conf = pred = None
        note = self.note
        if self.intervals_available:
            t = _t_quantile(level, self.dof)
            pred = self._fieller(m, t, self.new_observation_variance)
            conf = self._fieller(m, t, 0.0)
            if pred is None:
                note = (f"the slope c1 is not significantly different from 0 at level {level}: "
                        "the R interval is unbounded")
        R, (pred, conf), clamped, iv_clamped, warnings = self._apply_floor(
            "R", R_raw, [pred, conf], negative, f"m = {m:.6g} (R = (m − {self.c0:.6g}) / {self.c1:.6g})")
        extrapolated = self._extrapolated(R_raw)
        if extrapolated:
            lo, hi = self.calibrated_R_range  # type: ignore[misc]
            warnings.append(f"predicted R = {R_raw:.6g} is outside the calibrated range "
                            f"{lo:.6g} … {hi:.6g}: extrapolated")
        return Prediction(quantity="R", R=R, m=m, value_unclamped=R_raw, interval=pred,
                          confidence_interval=conf, level=level,
                          intervals_available=self.intervals_available, note=note,
                          extrapolated=extrapolated, calibrated_R_range=self.calibrated_R_range,
                          clamped=clamped, interval_clamped=iv_clamped, warnings=tuple(warnings),
                          method=self.method,
                          calibration_source=self.source)

    # -- files --------------------------------------------------------------------------
    def to_file_dict(self) -> dict[str, Any]:
        """``to_dict()`` plus ``format``, ``version`` and the data (the calibration JSON file)."""
        d = {"format": FILE_FORMAT, "version": FILE_VERSION, **self.to_dict()}
        d["data"] = {"R": list(self.R_data), "m": list(self.m_data), "labels": list(self.labels)}
        return d

    def save(self, path: str | os.PathLike) -> Path:
        """Write the calibration JSON file atomically (docs/calibration.md)."""
        from ..util.atomic import write_text_atomic

        return write_text_atomic(path, json.dumps(self.to_file_dict(), indent=2) + "\n")

    @classmethod
    def from_dict(cls, d: dict[str, Any], origin: str = "calibration") -> "Calibration":
        """Rebuild a calibration from :meth:`to_file_dict` output (None → NaN)."""
        if d.get("format") != FILE_FORMAT:
            raise UrushiInputError(f"{origin}: not an Urushi calibration (format {d.get('format')!r}); "
                                   "create one with `urushi calibrate ... -o FILE`")
        from .calfile import check_file_dict

        check_file_dict(d, origin)  # types and ranges first: a damaged file is one clear error
        if int(d.get("version", 0)) > FILE_VERSION:
            raise UrushiInputError(f"{origin}: calibration format version {d.get('version')} is newer "
                                   f"than this Urushi reads ({FILE_VERSION}); update Urushi")
        kwargs: dict[str, Any] = {}
        try:
            for f in dataclasses.fields(cls):
                if not f.metadata.get("json", True):
                    continue
                value = d[f.name] if f.name != "deming_ratio" else d.get(f.name)
                if f.name in ("n", "dof"):
                    value = int(value)
                elif f.name == "calibrated_R_range":
                    value = None if value is None else (float(value[0]), float(value[1]))
                elif f.name in ("method", "source", "note"):
                    value = str(value)
                elif f.name == "intervals_available":
                    value = bool(value)
                elif f.name == "deming_ratio":
                    value = None if value is None else float(value)
                else:
                    value = math.nan if value is None else float(value)
                kwargs[f.name] = value
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise UrushiInputError(f"{origin}: calibration field missing or malformed ({exc}); "
                                   "recreate it with `urushi calibrate`") from None
        data = d.get("data") or {}
        kwargs["R_data"] = tuple(float(v) for v in data.get("R", ()))
        kwargs["m_data"] = tuple(float(v) for v in data.get("m", ()))
        kwargs["labels"] = tuple(str(v) for v in data.get("labels", ()))
        return cls(**kwargs)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Calibration":
        """Read a calibration JSON file written by :meth:`save`."""
        d = read_json(path, "give a file written by `urushi calibrate -o`")
        if not isinstance(d, dict):
            raise UrushiInputError(f"{path}: not a calibration object; give a file written by `urushi calibrate -o`")
        return cls.from_dict(d, origin=str(path))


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
    """
    if method not in METHODS:
        raise UrushiInputError(f"regression method {method!r} unknown; use one of {', '.join(METHODS)}")
    R, m = _clean_pairs(R, m)
    n = R.size
    if require_intervals and n < 3:
        raise UrushiInputError(f"{n} (R, m) pairs leave no degrees of freedom for intervals; measure at least 3 samples")
    sR = _clean_sigma("sigma_R", sigma_R, n)
    sm = _clean_sigma("sigma_m", sigma_m, n)
    labels_t = tuple(str(v) for v in labels) if labels is not None else ()
    if labels_t and len(labels_t) != n:
        raise UrushiInputError(f"{len(labels_t)} labels for {n} samples; give one label per sample")

    if method == "weighted":
        if sm is None:
            raise UrushiInputError("method 'weighted' needs sigma_m (each sample's m standard error); "
                                   "give it or use method 'ols'")
        w = 1.0 / sm ** 2
        w = w / np.max(w)  # only relative weights matter; this keeps sums in range
    else:
        w = np.ones(n)
    W = float(np.sum(w))
    # Centre in two passes (the rounded mean, then the mean of the deviations from it: the
    # corrected two-pass algorithm), then scale to unit spread, so that large offsets,
    # near-equal R and values spanning many decades keep their precision.
    R_bar, m_bar = float(np.sum(w * R) / W), float(np.sum(w * m) / W)
    dx, dy = R - R_bar, m - m_bar
    ex, ey = float(np.sum(w * dx) / W), float(np.sum(w * dy) / W)  # the true means are R_bar + ex, m_bar + ey
    kx, ky = float(np.max(np.abs(dx - ex))), float(np.max(np.abs(dy - ey)))
    x, y = (dx - ex) / kx, (dy - ey) / ky
    dof = n - 2

    deming_ratio = None
    if method == "deming":
        if ratio is None:
            if sR is None or sm is None:
                raise UrushiInputError("method 'deming' needs ratio (var of m error / var of R error) or "
                                       "both sigma_R and sigma_m; give them or use method 'ols'")
            ratio = float(np.mean(sm ** 2) / np.mean(sR ** 2))
        ratio = float(ratio)
        if not (math.isfinite(ratio) and ratio > 0):
            raise UrushiInputError(f"Deming ratio {ratio} is not a positive number; give var(m error)/var(R error) > 0")
        deming_ratio = ratio
        lam = ratio * kx ** 2 / ky ** 2  # λ in the scaled coordinates
        b = _deming_slope(x, y, lam)
        _, sxx, syy, sxy = _ols(x, y, w)
    else:
        b, sxx, syy, sxy = _ols(x, y, w)
    r = float(np.clip(sxy / math.sqrt(sxx * syy), -1.0, 1.0))
    resid = y - b * x
    sse_plain = float(np.dot(resid, resid)) * ky ** 2
    c1 = b * ky / kx

    if dof > 0:
        residual_sd = math.sqrt(sse_plain / dof)
        if method == "deming":
            # Jackknife of (line at R_bar, slope); each leave-one-out fit is centred on its own mean.
            thetas = np.empty((n, 2))
            for i in range(n):
                keep = np.arange(n) != i
                xi, yi = x[keep], y[keep]
                xm, ym = float(xi.mean()), float(yi.mean())
                bi = _deming_slope(xi - xm, yi - ym, lam)
                thetas[i] = (ym + bi * (0.0 - xm), bi)
            dev = thetas - thetas.mean(axis=0)
            cov = (n - 1) / n * (dev.T @ dev)
            v_a, v_b, c_ab = cov[0, 0], cov[1, 1], cov[0, 1]
            new_var = sse_plain / dof
        else:
            s2 = float(np.sum(w * resid * resid)) / dof  # scaled units, weighted
            v_b, v_a, c_ab = s2 / sxx, s2 / W, 0.0  # at the (weighted) mean, a and b are uncorrelated
            # A new sample: OLS → s²; weighted → the calibration samples' mean variance, scaled by χ²_red.
            new_var = s2 * ky ** 2 * (float(np.mean(1.0 / w)) if method == "weighted" else 1.0)
        # Move the centre to where the line's variance is smallest (a and b uncorrelated there).
        shift = -c_ab / v_b if v_b > 0 else 0.0
        var_center = (v_a - c_ab ** 2 / v_b if v_b > 0 else v_a) * ky ** 2
        R_center = R_bar + (ex + shift * kx)
        c1_var = v_b * (ky / kx) ** 2
        intervals_available = True
        note = ""
    else:
        residual_sd = math.nan
        var_center = c1_var = new_var = math.nan
        R_center = R_bar + ex
        intervals_available = False
        note = f"n = {n} < 3: no degrees of freedom left for standard errors or intervals"
    # The line passes through the true means (R_bar + ex, m_bar + ey).
    m_center = m_bar + (ey + c1 * (R_center - R_bar - ex))
    c0 = m_center - c1 * R_center
    c1_stderr = math.sqrt(c1_var) if intervals_available else math.nan
    c0_stderr = math.sqrt(var_center + c1_var * R_center ** 2) if intervals_available else math.nan
    return Calibration(
        c0=c0, c1=c1, c0_stderr=c0_stderr, c1_stderr=c1_stderr,
        c0_c1_cov=-R_center * c1_var if intervals_available else math.nan,
        r=r, r2=r * r, residual_sd=residual_sd, n=n, dof=dof, method=method, source="fit",
        calibrated_R_range=(float(R.min()), float(R.max())), intervals_available=intervals_available,
        note=note, R_center=R_center, m_center=m_center, var_center=var_center, new_observation_variance=new_var,
        deming_ratio=deming_ratio, R_data=tuple(R.tolist()), m_data=tuple(m.tolist()), labels=labels_t)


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
