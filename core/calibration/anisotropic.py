"""Per-axis calibration: eq. 13 along the two tangent axes of an anisotropic sample (issue 19).

An anisotropic sample has ``R_u ≥ R_v`` (``urushi roughness``: the square roots of the
eigenvalues of the tangent second moments, ``R² = R_u² + R_v²``) and ``m_u ≥ m_v``
(``fit-flat --anisotropic``). Two ways to turn one into the other, and the result says which
(:attr:`AxisCalibration.source`):

``per-axis``
    eq. 13 fitted on the (R_u, m_u) pairs and on the (R_v, m_v) pairs separately
    (:func:`urushi.core.calibration.regression.fit`, with its intervals), from a pairs CSV
    with the columns ``R_u, m_u, R_v, m_v`` on every row.
``isotropic line per axis``
    only isotropic pairs (R, m): the isotropic line is applied to each axis at the R of an
    isotropic surface with that axis's slope spread, ``R_eq = √2 · R_axis`` (an isotropic
    surface has ``R_u = R_v = R/√2``), so ``m_axis = c0 + c1 √2 R_axis`` and an isotropic
    sample gets ``m_u = m_v = m`` exactly. For a Beckmann surface in the small-slope limit
    R_axis = m_axis/√2, so the per-axis use is exact for a line through the origin; the
    intercept c0 breaks the conservation of the total spread, and the prediction reports that
    error: ``isotropic_consistency`` = √((m_u² + m_v²)/2) / m(R) − 1, with R = √(R_u² + R_v²)
    (0 when c0 = 0; +6.0 % for the paper's line at R_u = 0.06, R_v = 0.03).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json, read_text
from ..util.results import ResultMixin
from . import regression

SOURCES = ("per-axis", "isotropic line per axis")
AXIS_COLUMNS = ("R_u", "m_u", "R_v", "m_v")
_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class AxisPrediction(ResultMixin):
    """m along one axis from that axis's R (or the reverse), with the interval of eq. 13's prediction."""

    axis: str                                   #: "u" or "v"
    R: float                                    #: R_u or R_v (given or predicted)
    m: float                                    #: m_u or m_v (given or predicted)
    interval: Optional[tuple[float, float]]     #: prediction interval of the predicted quantity
    clamped: bool
    extrapolated: Optional[bool]
    warnings: tuple[str, ...]


@dataclass(frozen=True)
class AxesPrediction(ResultMixin):
    """Both axes' predictions, the calibration's kind and the error its kind implies."""

    quantity: str                               #: "m" (from R_u, R_v) or "R" (from m_u, m_v)
    source: str                                 #: one of :data:`SOURCES`
    u: AxisPrediction
    v: AxisPrediction
    isotropic_consistency: Optional[float]      #: see the module docstring; None for ``per-axis``
    note: str


@dataclass(frozen=True)
class AxisCalibration(ResultMixin):
    """eq. 13 per axis: two fitted lines (``per-axis``) or the isotropic line used on both axes."""

    source: str
    u: regression.Calibration
    v: regression.Calibration
    note: str

    def predict_m(self, R_u: float, R_v: float, *, level: float = 0.95, negative: str = "clamp") -> AxesPrediction:
        """m_u, m_v from R_u, R_v (each ≥ 0).

        Examples
        --------
        >>> cal = isotropic_per_axis(regression.PAPER)
        >>> p = cal.predict_m(0.06, 0.03)
        >>> round(p.u.m, 6), round(p.v.m, 6), round(p.isotropic_consistency, 3)
        (0.004751, 0.001226, 0.06)
        """
        _check_order("R", R_u, R_v)
        k = 1.0 if self.source == "per-axis" else _SQRT2
        preds = [cal.predict_m(k * R, level=level, negative=negative) for cal, R in ((self.u, R_u), (self.v, R_v))]
        u, v = (_axis(name, p, k, "m") for name, p in zip("uv", preds))
        consistency = None
        if self.source != "per-axis":
            m_iso = self.u.predict_m(math.hypot(R_u, R_v), level=level, negative=negative).m
            consistency = math.sqrt(0.5 * (u.m * u.m + v.m * v.m)) / m_iso - 1.0
        return AxesPrediction("m", self.source, u, v, consistency, self.note)

    def predict_R(self, m_u: float, m_v: float, *, level: float = 0.95, negative: str = "clamp") -> AxesPrediction:
        """R_u, R_v from m_u, m_v (each > 0); the inverse of :meth:`predict_m`."""
        _check_order("m", m_u, m_v)
        k = 1.0 if self.source == "per-axis" else _SQRT2
        preds = [cal.predict_R(m, level=level, negative=negative) for cal, m in ((self.u, m_u), (self.v, m_v))]
        u, v = (_axis(name, p, k, "R") for name, p in zip("uv", preds))
        consistency = None
        if self.source != "per-axis":
            m_iso = self.u.predict_m(math.hypot(u.R, v.R), level=level, negative=negative).m
            consistency = math.sqrt(0.5 * (m_u * m_u + m_v * m_v)) / m_iso - 1.0
        return AxesPrediction("R", self.source, u, v, consistency, self.note)


def _check_order(name: str, a: float, b: float) -> None:
    if not (math.isfinite(a) and math.isfinite(b)):
        raise UrushiInputError(f"{name}_u = {a}, {name}_v = {b}: give two finite numbers")
    if a < b:
        raise UrushiInputError(f"{name}_u = {a:g} < {name}_v = {b:g}: u is the rougher axis ({name}_u ≥ {name}_v); "
                               "swap them (and turn the angle by 90°)")


def _axis(name: str, p: regression.Prediction, k: float, quantity: str) -> AxisPrediction:
    """One axis's prediction, R scaled back from the isotropic-equivalent ``k·R_axis`` when k ≠ 1."""
    interval = p.interval
    if quantity == "R" and interval is not None:
        interval = (interval[0] / k, interval[1] / k)
    return AxisPrediction(name, p.R / k, p.m, interval, p.clamped, p.extrapolated, p.warnings)


def isotropic_per_axis(cal: regression.Calibration) -> AxisCalibration:
    """The isotropic line applied per axis at ``R_eq = √2 R_axis`` (see the module docstring)."""
    note = ("isotropic line per axis: m_axis = c0 + c1·√2·R_axis; exact for a line through the origin, the "
            f"intercept c0 = {cal.c0:.3g} makes √((m_u² + m_v²)/2) differ from m(R) by isotropic_consistency")
    return AxisCalibration("isotropic line per axis", cal, cal, note)


def fit_per_axis(R_u: Sequence[float], m_u: Sequence[float], R_v: Sequence[float], m_v: Sequence[float], *,
                 labels: Optional[Sequence[str]] = None) -> AxisCalibration:
    """eq. 13 by ordinary least squares on the (R_u, m_u) pairs and on the (R_v, m_v) pairs.

    Ordinary least squares only: the pairs CSV carries no per-axis standard errors for the
    weighted or Deming fits.

    Examples
    --------
    >>> cal = fit_per_axis([0.02, 0.04, 0.06], [0.001, 0.003, 0.005], [0.01, 0.02, 0.03], [0.0005, 0.0012, 0.002])
    >>> cal.source, round(cal.u.c1, 6), round(cal.v.c1, 6)
    ('per-axis', 0.1, 0.075)
    """
    u = regression.fit(R_u, m_u, labels=labels)
    v = regression.fit(R_v, m_v, labels=labels)
    return AxisCalibration("per-axis", u, v, "per-axis: eq. 13 fitted (ols) on the (R_u, m_u) and (R_v, m_v) pairs")


def axis_pairs_from_csv(path: str | os.PathLike) -> Optional[dict[str, Any]]:
    """The per-axis columns of a pairs CSV (``R_u, m_u, R_v, m_v`` on every non-empty row), or None without them.

    Rows are those of :func:`urushi.core.calibration.library.from_csv` (same header, same
    names ``row N`` where there is no ``name``); a row with only some of the four columns is bad input.
    """
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".tsv", ".txt"):
        return None
    text = read_text(p, "give a CSV table with a header row (e.g. name,R,m,R_u,m_u,R_v,m_v)").removeprefix("\ufeff")
    try:
        dialect = csv.Sniffer().sniff(text[:4096], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    reader = csv.DictReader(io.StringIO(text), dialect=dialect)
    reader.fieldnames = [h.strip() for h in (reader.fieldnames or [])]
    if not set(AXIS_COLUMNS) <= set(reader.fieldnames):
        return None
    out: dict[str, list] = {k: [] for k in AXIS_COLUMNS + ("labels",)}
    for row in reader:
        row = {k: (v or "").strip() for k, v in row.items() if k is not None}
        if not any(row.values()):
            continue
        for k in AXIS_COLUMNS:
            try:
                out[k].append(float(row[k]))
            except (KeyError, ValueError):
                raise UrushiInputError(f"{p}: line {reader.line_num} column {k}: {row.get(k)!r} is not a number; "
                                       "give R_u, m_u, R_v and m_v on every row (or leave all four columns out)"
                                       ) from None
        out["labels"].append(row.get("name") or f"row {reader.line_num}")
    return out


def load_axis_calibration(path: str | os.PathLike | None, isotropic: regression.Calibration) -> AxisCalibration:
    """Per-axis lines from a pairs CSV that has them or a calibration file with ``axes``
    (:func:`save_with_axes`), else the isotropic calibration applied per axis."""
    if path and Path(path).suffix.lower() == ".json":
        d = read_json(Path(path), "give a file written by `urushi calibrate -o`, or a sample library")
        axes = d.get("axes") if isinstance(d, dict) else None
        if not isinstance(axes, dict):
            return isotropic_per_axis(isotropic)
        try:
            u, v = (regression.Calibration.from_dict(axes[k], origin=f"{path} (axes.{k})") for k in "uv")
        except (KeyError, AttributeError):
            raise UrushiInputError(f"{path}: axes must hold the calibrations u and v; recreate it with "
                                   "`urushi calibrate PAIRS.csv -o FILE`") from None
        return AxisCalibration("per-axis", u, v, str(axes.get("note", "")))
    pairs = axis_pairs_from_csv(path) if path else None
    if pairs is None:
        return isotropic_per_axis(isotropic)
    return fit_per_axis(pairs["R_u"], pairs["m_u"], pairs["R_v"], pairs["m_v"], labels=pairs["labels"])


def save_with_axes(isotropic: regression.Calibration, axes: AxisCalibration, path: str | os.PathLike) -> Path:
    """The calibration file of ``isotropic`` (as :meth:`~urushi.core.calibration.regression.Calibration.save`)
    with the per-axis lines under ``axes`` (``source``, ``note``, ``u``, ``v``), written atomically.

    Readers that know only the isotropic line ignore ``axes``.
    """
    d = isotropic.to_file_dict()
    d["axes"] = {"source": axes.source, "note": axes.note, "u": axes.u.to_file_dict(), "v": axes.v.to_file_dict()}
    return write_text_atomic(path, json.dumps(d, indent=2) + "\n")
