"""Detrending: separate the form (base surface) from the roughness (deviation = measured − base).

Specifications (the same strings on the command line and in Python):

``none``
    Heights minus their mean.
``plane``
    Least-squares plane over the valid points (``poly:1``).
``poly:N``
    Least-squares 2-D polynomial of total degree N (Legendre basis on scaled coordinates,
    so high degrees stay well conditioned).
``moving-average:W``
    The paper's base surface (§3.2): the mean over a W × W window of points (W odd). ``W``
    may carry a length unit (``moving-average:100um``), converted to the nearest odd number
    of points per axis. Its high-pass reaches 50 % transmission at λ ≈ 1.657·W·pitch
    (1 − sinc(W·pitch/λ) = ½), reported as the equivalent cutoff.
``gaussian:λc``
    The ISO 16610-61 areal Gaussian, weighting exp(−π (r / (α λc))²), α = √(ln 2 / π):
    50 % transmission at λc. A bare number is in micrometres (``gaussian:80``), or give a
    unit (``gaussian:0.08mm``). Kernel truncated at 4σ.

Filters are *normalized over valid points*: base = filter(z·m) / filter(m), so drop-outs
neither pull the base towards zero nor get interpolated. At the grid border the window is
truncated; with ``border="drop"`` (the default) the points closer to the border than the
half window (moving average) or the kernel radius 4σ ≈ 0.75·λc (Gaussian) are dropped from
the statistics, because a truncated window lags a sloping surface and biases the deviation
there (with the whole window inside, a plane is removed exactly). ``border="keep"``
keeps them (normalized filtering only). Polynomial fits have no border effect.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial import legendre
from scipy import ndimage

from ..util.errors import UrushiInputError
from .model import UNITS

BORDERS = ("drop", "keep")
#: σ of the ISO 16610-61 Gaussian in units of λc: λc/π·√(ln 2 / 2).
GAUSS_SIGMA_PER_CUTOFF = math.sqrt(math.log(2) / 2) / math.pi
#: 50 % transmission of the moving-average high-pass at λ = this · window length.
BOX_CUTOFF_PER_WINDOW = 1.0 / 0.6033545644


@dataclass(frozen=True)
class Detrended:
    """Deviation from the base surface and what was done to get it."""

    deviation: np.ndarray   #: metres, NaN where not valid
    mask: np.ndarray        #: valid after detrending (border drop applied)
    n_border_dropped: int
    settings: dict[str, Any]


_LENGTH = re.compile(r"^\s*([0-9.eE+-]+)\s*(nm|um|µm|mm|m)?\s*$")


def _length(text: str, default_unit: str | None, what: str) -> tuple[float, str | None]:
    match = _LENGTH.match(text)
    if not match:
        raise UrushiInputError(f"--detrend: cannot read {what} {text!r}; write a number, optionally with nm, um, "
                               "mm or m")
    try:
        value = float(match.group(1))
    except ValueError:
        raise UrushiInputError(f"--detrend: cannot read {what} {text!r}; write a number") from None
    unit = match.group(2) or default_unit
    if not (value > 0 and math.isfinite(value)):
        raise UrushiInputError(f"--detrend: {what} must be positive, got {text!r}")
    return value, unit


def parse(spec: str) -> tuple[str, Any]:
    """Parse a detrend specification into ``(kind, parameter)``; see the module docstring."""
    text = str(spec).strip().lower()
    kind, _, arg = text.partition(":")
    if kind in ("none", "plane") and not arg:
        return kind, None
    if kind == "poly" and arg:
        if not arg.isdigit() or not 0 <= int(arg) <= 12:
            raise UrushiInputError(f"--detrend: poly degree {arg!r} must be an integer 0..12, e.g. poly:2")
        return kind, int(arg)
    if kind == "moving-average" and arg:
        value, unit = _length(arg, None, "window")
        if unit is None:
            if value != int(value) or int(value) < 3 or int(value) % 2 == 0:
                raise UrushiInputError(f"--detrend: moving-average window {arg!r} must be an odd number of points >= 3 "
                                       "(e.g. moving-average:51) or a length such as moving-average:100um")
            return kind, ("points", int(value))
        return kind, ("length", value * UNITS[unit])
    if kind == "gaussian" and arg:
        value, unit = _length(arg, "um", "cutoff")
        return kind, value * UNITS[unit]
    raise UrushiInputError(f"--detrend: unknown specification {spec!r}; use none, plane, poly:N, "
                           "moving-average:W (points) or gaussian:LC (um)")


def _polynomial(z: np.ndarray, mask: np.ndarray, degree: int) -> "_Separable":
    """Least-squares polynomial of total degree ``degree`` over the valid points (z is 0 elsewhere).

    The Legendre basis is separable, B_ij(r, c) = P_i(u_c)·P_j(v_r), so the normal equations
    come from a few matrix products with the mask instead of a design matrix of every point:
    AᵀA[(i,j),(i',j')] = Σ_r P_j P_j'(v_r) · (M · P_i P_i'(u))_r and Aᵀz = P(v)ᵀ · Z · P(u).
    The base surface P(v) · G · P(u)ᵀ is returned as its two factors.
    """
    ny, nx = z.shape
    u = np.linspace(-1.0, 1.0, nx) if nx > 1 else np.zeros(1)
    v = np.linspace(-1.0, 1.0, ny) if ny > 1 else np.zeros(1)
    terms = [(i, j) for i in range(degree + 1) for j in range(degree + 1 - i)]
    lu = legendre.legvander(u, degree)  # (nx, degree+1)
    lv = legendre.legvander(v, degree)
    pairs_u = (lu[:, :, None] * lu[:, None, :]).reshape(nx, -1)  # P_i P_i' for every (i, i')
    if mask.all():  # a full map: every row weighs the same (no float copy of the mask, no product)
        weight_rows = np.broadcast_to(pairs_u.sum(axis=0), (ny, pairs_u.shape[1]))
    else:
        weight_rows = mask.astype(np.float64) @ pairs_u  # (ny, (d+1)²): Σ_c M[r, c] P_i P_i'(u_c)
    d1 = degree + 1
    ata = np.empty((len(terms), len(terms)))
    for a, (i, j) in enumerate(terms):
        for b, (i2, j2) in enumerate(terms):
            ata[a, b] = np.einsum("r,r,r->", lv[:, j], lv[:, j2], weight_rows[:, i * d1 + i2])
    proj = lv.T @ (z @ lu)  # (d+1, d+1): [j, i] = Σ P_j(v) z P_i(u)
    atz = np.array([proj[j, i] for i, j in terms])
    coef, *_ = np.linalg.lstsq(ata, atz, rcond=None)
    grid = np.zeros((d1, d1))
    for (i, j), cf in zip(terms, coef):
        grid[j, i] = cf
    return _Separable(lv @ grid, lu.T)


class _Separable:
    """A base surface ``rows @ cols`` (a polynomial), subtracted band by band: no full-size base map."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray) -> None:
        self.rows, self.cols = rows, cols

    def subtract_from(self, z: np.ndarray) -> None:
        """``z -= rows @ cols`` in place, 64 rows at a time (the band stays in the cache)."""
        for r0 in range(0, z.shape[0], 64):
            z[r0:r0 + 64] -= self.rows[r0:r0 + 64] @ self.cols


def _normalized(filt, z: np.ndarray, mask: np.ndarray) -> np.ndarray:
    num = filt(np.where(mask, z, 0.0))
    den = filt(mask.astype(np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def _drop_border(mask: np.ndarray, hx: int, hy: int) -> np.ndarray:
    out = mask.copy()
    if hy:
        out[:hy] = False
        out[-hy:] = False
    if hx:
        out[:, :hx] = False
        out[:, -hx:] = False
    return out


def detrend(z: np.ndarray, mask: np.ndarray, pitch: tuple[float, float], spec: str = "none",
            border: str = "drop") -> Detrended:
    """Remove the base surface given by ``spec`` (module docstring) from heights ``z`` (metres).

    Returns
    -------
    Detrended
        ``deviation`` (metres), the mask after border handling, how many valid points the
        border drop removed, and the settings (kind, parameters, equivalent cutoff in metres).
    """
    if border not in BORDERS:
        raise UrushiInputError(f"--border {border!r} unknown; use drop or keep")
    kind, arg = parse(spec)
    dx, dy = pitch
    # Centre first, in float64: filters and sums then never work next to a large offset.
    full = bool(mask.all())
    mean = float(np.mean(z)) if full else float(np.mean(z[mask]))  # no gather for a full map
    zc = z - mean
    if not full:
        zc[~mask] = 0.0
    settings: dict[str, Any] = {"detrend": str(spec), "detrend_kind": kind, "border": border,
                                "edge_handling": "none needed"}
    new_mask = mask
    if kind == "none":
        base = None  # nothing to remove
    elif kind in ("plane", "poly"):
        degree = 1 if kind == "plane" else arg
        base = _polynomial(zc, mask, degree)
        settings["degree"] = degree
    else:
        if kind == "moving-average":
            how, value = arg
            if how == "points":
                wx = wy = value
            else:
                wx = max(3, 2 * int(round(value / dx / 2)) + 1)
                wy = max(3, 2 * int(round(value / dy / 2)) + 1)
            base = _normalized(lambda a: ndimage.uniform_filter(a, size=(wy, wx), mode="constant", cval=0.0),
                               zc, mask)
            hx, hy = wx // 2, wy // 2
            settings.update(window_points=[wx, wy], window_m=[wx * dx, wy * dy],
                            cutoff_m=[BOX_CUTOFF_PER_WINDOW * wx * dx, BOX_CUTOFF_PER_WINDOW * wy * dy])
        else:
            cutoff = arg
            sigma = (GAUSS_SIGMA_PER_CUTOFF * cutoff / dy, GAUSS_SIGMA_PER_CUTOFF * cutoff / dx)
            base = _normalized(lambda a: ndimage.gaussian_filter(a, sigma=sigma, mode="constant", cval=0.0,
                                                                 truncate=4.0), zc, mask)
            # The whole kernel must fit: 4σ ≈ 0.75 λc (ISO's λc/2 would leave a truncated, biased kernel).
            hx, hy = math.ceil(4.0 * sigma[1] - 1e-9), math.ceil(4.0 * sigma[0] - 1e-9)
            settings.update(cutoff_m=[cutoff, cutoff], sigma_points=[sigma[1], sigma[0]])
        settings["edge_handling"] = "normalized filtering over valid points" + (
            f"; border of {hx} x {hy} points (x, y) dropped" if border == "drop" else "; border kept")
        if border == "drop":
            if 2 * hx >= z.shape[1] or 2 * hy >= z.shape[0]:
                raise UrushiInputError(
                    f"detrend: {spec} needs a border of {hx} x {hy} points but the map is {z.shape[1]} x {z.shape[0]}; "
                    "use a smaller window/cutoff, a larger crop, or border keep")
            new_mask = _drop_border(mask, hx, hy)
    deviation = zc
    if isinstance(base, _Separable):
        base.subtract_from(deviation)
    elif base is not None:
        deviation -= base  # in place: zc is this function's own array
    if not (full and new_mask is mask):
        deviation[~new_mask] = np.nan
    return Detrended(deviation=deviation, mask=new_mask,
                     n_border_dropped=int(np.count_nonzero(mask) - np.count_nonzero(new_mask)), settings=settings)
