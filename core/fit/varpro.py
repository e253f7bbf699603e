"""Variable projection for one nonlinear width parameter: the estimator shared by every fit.

A highlight model is linear in its amplitudes (specular amplitude, diffuse weight, offset)
and nonlinear only in the roughness. For a trial roughness the linear coefficients have a
closed form (weighted linear least squares, :func:`solve_linear`), so the fit reduces to a
1-D search over the roughness, done on its logarithm (the residual is far more parabolic in
ln m than in m, and m spans decades): :func:`minimize_log`.

Used by the flat fit (:mod:`urushi.core.fit.flat`, paper §4.2, eq. 10–12) and by the
curved-object fit (:mod:`urushi.core.fit.curved`, §6.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from scipy import optimize

from ..util.errors import UrushiInputError


@dataclass(frozen=True)
class Linear:
    """Closed-form linear part of one evaluation.

    Attributes
    ----------
    coef
        (k,) coefficients of the free columns, in the order given.
    prediction
        Model values: ``fixed + Σ coef_k column_k``.
    rss
        Weighted residual sum of squares ``Σ w (y − prediction)²``.
    """

    coef: np.ndarray
    prediction: np.ndarray
    rss: float


def solve_linear(y: np.ndarray, columns: Sequence[np.ndarray], weights: Optional[np.ndarray] = None,
                 fixed: Optional[np.ndarray] = None) -> Linear:
    """Weighted least squares ``y ≈ fixed + Σ c_k columns[k]`` in closed form.

    The normal equations are solved on columns scaled to unit weighted norm (so an offset
    column of ones and a lobe of peak 1e3 are equally conditioned) with a pseudo-inverse:
    a column that is identically zero (a lobe that underflowed) gets coefficient 0 and the
    others are fitted alone, instead of an exception.

    Parameters
    ----------
    y
        (n,) data.
    columns
        The k free columns, each (n,); may be empty.
    weights
        (n,) non-negative weights (inverse variances), or None for 1.
    fixed
        (n,) part of the model with a known coefficient (e.g. a fixed amplitude times the
        lobe), subtracted before fitting, or None.
    """
    y = np.asarray(y, dtype=np.float64)
    w = np.ones_like(y) if weights is None else np.asarray(weights, dtype=np.float64)
    target = y if fixed is None else y - fixed
    base = np.zeros_like(y) if fixed is None else np.asarray(fixed, dtype=np.float64)
    if len(columns) == 0:
        coef = np.zeros(0)
        prediction = base
    else:
        X = np.stack([np.asarray(c, dtype=np.float64) for c in columns], axis=1)
        norm = np.sqrt(np.einsum("ik,ik,i->k", X, X, w))
        scale = np.where(norm > 0, 1.0 / np.where(norm > 0, norm, 1.0), 0.0)
        Xs = X * scale
        gram = (Xs * w[:, None]).T @ Xs
        rhs = (Xs * w[:, None]).T @ target
        coef = (np.linalg.pinv(gram, rcond=1e-12) @ rhs) * scale
        prediction = base + X @ coef
    r = y - prediction
    return Linear(coef=coef, prediction=prediction, rss=float(np.sum(w * r * r)))


def minimize_log(objective: Callable[[float], float], lo: float, hi: float, xatol: float = 2e-3) -> float:
    """Minimize ``objective(m)`` over ``[lo, hi]`` by bounded Brent search on u = ln m.

    Brent's bounded method is golden-section search with parabolic steps; ``xatol`` is the
    tolerance on ln m (2e-3 = 0.2 % of m). Returns the minimizing m.
    """
    if not 0 < lo < hi:
        raise UrushiInputError(f"m bounds ({lo}, {hi}): need 0 < low < high")
    res = optimize.minimize_scalar(lambda u: objective(math.exp(u)), bounds=(math.log(lo), math.log(hi)),
                                   method="bounded", options={"xatol": xatol})
    return float(math.exp(float(res.x)))
