"""The calibration line m = c0 + c1·R (paper §5, eq. 13) as a value: predictions both ways.

:class:`Calibration` is what :func:`urushi.core.calibration.regression.fit` returns and
what a calibration JSON file holds; :class:`Prediction` is one use of it:

* :meth:`Calibration.predict_m` — m at a given R with its confidence interval (of the
  mean m of all samples with that R) and prediction interval (of one new sample).
* :meth:`Calibration.predict_R` — classical inverse calibration: R from an observed m,
  with Fieller intervals (the set of R whose prediction interval contains that m).
* :meth:`Calibration.band` — the line and both bands at many R, for plots.

Negative roughness policy
-------------------------
With the paper's c0 = −0.0023 every R < −c0/c1 ≈ 0.0277 predicts m < 0, which no
renderer accepts. By default (``negative="clamp"``) a predicted m below :data:`M_FLOOR`
(and a predicted R below 0) is raised to that floor, and the result says so: ``clamped``
is true and ``warnings`` holds a sentence with the unclamped value (``value_unclamped``).
Interval bounds below the floor are raised likewise (``interval_clamped``, with a warning).
``negative="raise"`` raises :class:`~urushi.core.util.errors.UrushiInputError` instead. A
negative value is never returned.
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

#: Smallest Beckmann m Urushi hands to a renderer (docs/design.md: valid m is at least 1e-5 … 1).
M_FLOOR: float = 1e-5
#: Smallest R: the standard deviation of surface normals cannot be negative.
R_FLOOR: float = 0.0
#: Policies for a prediction below the floor (see the module docstring).
NEGATIVE_POLICIES: tuple[str, ...] = ("clamp", "raise")
#: ``format`` and ``version`` of a calibration JSON file (docs/calibration.md).
FILE_FORMAT = "urushi-calibration"
FILE_VERSION = 1


def _t_quantile(level: float, dof: int) -> float:
    """Two-sided Student-t quantile t_{dof, (1+level)/2}."""
    from scipy import stats

    return float(stats.t.ppf(0.5 * (1.0 + level), dof))


def _check_level(level: float) -> float:
    level = float(level)
    if not 0.0 < level < 1.0:
        raise UrushiInputError(f"interval level {level} is not between 0 and 1; use e.g. 0.95")
    return level


def _check_given(name: str, value: float, level: float, negative: str) -> tuple[float, float]:
    """The given R (>= 0) or m (> 0) and the interval level as floats, after checking them and the policy."""
    value = float(value)
    level = _check_level(level)
    if negative not in NEGATIVE_POLICIES:
        raise UrushiInputError(f"negative policy {negative!r} unknown; use one of {NEGATIVE_POLICIES}")
    if name == "R" and not (math.isfinite(value) and value >= 0):
        raise UrushiInputError(f"R = {value} is not a non-negative number; give the laser roughness R >= 0")
    if name == "m" and not (math.isfinite(value) and value > 0):
        raise UrushiInputError(f"m = {value} is not a positive number; give the Beckmann roughness m > 0")
    return value, level


def _float_or_nan(value: Any) -> float:
    return math.nan if value is None else float(value)  # JSON has no NaN: unknown numbers are null


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _optional_range(value: Any) -> tuple[float, float] | None:
    return None if value is None else (float(value[0]), float(value[1]))


#: How :meth:`Calibration.from_dict` reads each field that is not a number (null → NaN).
_FROM_JSON: dict[str, Any] = {
    "n": int, "dof": int, "method": str, "source": str, "note": str, "intervals_available": bool,
    "calibrated_R_range": _optional_range, "deming_ratio": _optional_float,
}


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

        >>> from urushi.core.calibration.regression import PAPER
        >>> b = PAPER.band([0.1, 0.3])
        >>> b["m"].round(5).tolist(), bool(np.isnan(b["prediction_low"]).all())
        ([0.00601, 0.02263], True)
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

    def _prediction(self, quantity: str, given: float, raw: float, intervals: list, *, level: float,
                    negative: str, context: str, note: str, R_label: str) -> Prediction:
        """The :class:`Prediction` of ``quantity`` from ``given``: floor policy, range check, warnings.

        ``intervals`` is ``[prediction, confidence]``; ``R_label`` names R in the range warning.
        """
        value, (pred, conf), clamped, iv_clamped, warnings = self._apply_floor(
            quantity, raw, intervals, negative, context)
        R_at = given if quantity == "m" else raw
        extrapolated = self._extrapolated(R_at)
        if extrapolated:
            lo, hi = self.calibrated_R_range  # type: ignore[misc]
            warnings.append(f"{R_label} = {R_at:.6g} is outside the calibrated range {lo:.6g} … {hi:.6g}: "
                            "extrapolated")
        R, m = (given, value) if quantity == "m" else (value, given)
        return Prediction(quantity=quantity, R=R, m=m, value_unclamped=raw, interval=pred,
                          confidence_interval=conf, level=level,
                          intervals_available=self.intervals_available, note=note,
                          extrapolated=extrapolated, calibrated_R_range=self.calibrated_R_range,
                          clamped=clamped, interval_clamped=iv_clamped, warnings=tuple(warnings),
                          method=self.method, calibration_source=self.source)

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

        Example
        -------
        >>> from urushi.core.calibration.regression import PAPER
        >>> round(PAPER.predict_m(0.256).m, 4)
        0.019
        >>> PAPER.predict_m(0.01).clamped  # eq. 13 gives m < 0 below R = 0.0277
        True
        """
        R, level = _check_given("R", R, level, negative)
        b = self.band(np.array([R]), level)
        conf = pred = None
        if self.intervals_available:
            conf = (float(b["confidence_low"][0]), float(b["confidence_high"][0]))
            pred = (float(b["prediction_low"][0]), float(b["prediction_high"][0]))
        return self._prediction("m", R, float(b["m"][0]), [pred, conf], level=level, negative=negative,
                                context=f"R = {R:.6g} (m = {self.c0:.6g} + {self.c1:.6g}·R)",
                                note=self.note, R_label="R")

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

        Example
        -------
        >>> from urushi.core.calibration.regression import PAPER
        >>> p = PAPER.predict_R(0.030)  # the towel holder's curved front (§6.2)
        >>> round(p.R, 4), p.interval  # the paper's line has no intervals
        (0.3887, None)
        """
        m, level = _check_given("m", m, level, negative)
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
        return self._prediction("R", m, R_raw, [pred, conf], level=level, negative=negative,
                                context=f"m = {m:.6g} (R = (m − {self.c0:.6g}) / {self.c1:.6g})",
                                note=note, R_label="predicted R")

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
                if f.metadata.get("json", True):
                    # deming_ratio came later (files without it are Deming-free); every other key is required.
                    value = d[f.name] if f.name != "deming_ratio" else d.get(f.name)
                    kwargs[f.name] = _FROM_JSON.get(f.name, _float_or_nan)(value)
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
