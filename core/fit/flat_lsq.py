"""The flat fit's weighted least-squares problem: shape parameter by a 1-D search, linear part in closed form.

``I ≈ A · f(p) + c`` on fixed samples (profile bins or pixels), with the amplitude A and
the offset c solved for each p (variable projection, :mod:`urushi.core.fit.varpro`); the
search runs on the log of the Beckmann-equivalent width, so every model
(:data:`urushi.core.fit.model.MODELS`) is searched alike.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ..optics import microfacet as mf
from . import model as fm
from . import varpro
from .profile import RadialProfile


class Problem:
    """Weighted least squares ``I ≈ A · f(p) + c`` on fixed samples, p by variable projection."""

    def __init__(self, data: np.ndarray, weights: np.ndarray, tables: fm.Tables, model: str,
                 amplitude_mode: str, offset: bool, white_reflectance: float):
        self.data, self.w, self.tables, self.model = data, weights, tables, model
        self.paper = amplitude_mode == "paper"
        self.physical = amplitude_mode == "physical"
        self.offset, self.white = offset, white_reflectance
        self.w_norm = weights / weights.mean()
        self.n_linear = (0 if self.paper else 1) + (1 if offset else 0)
        # The lobe's m-free logs, once: each evaluation is then one multiply-add and exp per entry.
        self.m_free = mf.get_lobe(model).m_free(tables.tan2_h)
        self._last: Optional[Tuple[float, np.ndarray]] = None

    def shape(self, p: float, derivative: bool = False):
        if not derivative and self._last is not None and self._last[0] == p:
            return self._last[1], None  # the fit asks again at its optimum (E, σ, prediction)
        out = fm.evaluate(self.model, self.tables, p, self.physical, self.white, derivative, self.m_free)
        self._last = (p, out[0])
        return out

    def solve(self, p: float) -> Tuple[float, float, float, np.ndarray, np.ndarray]:
        """Amplitude, offset, E = Σ w̃ r², shape values and prediction at parameter p."""
        return self.solve_shape(self.shape(p)[0])

    def grid_energies(self, inverse_m: np.ndarray) -> np.ndarray:
        """E at m = 1/i for consecutive integers i (eq. 12); Beckmann without the physical factor by the
        two-multiply recurrence of :func:`urushi.core.fit.model.beckmann_integer_grid`."""
        if self.model == "beckmann" and not self.physical:
            return np.array([self.solve_shape(s)[2]
                             for s in fm.beckmann_integer_grid(self.tables, inverse_m, self.m_free)])
        return np.array([self.solve(1.0 / i)[2] for i in inverse_m])

    def solve_shape(self, s: np.ndarray) -> Tuple[float, float, float, np.ndarray, np.ndarray]:
        """:meth:`solve` given the shape values ``s`` of one parameter."""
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
        return self.covariance_of([a * ds], s, e)

    def covariance_of(self, nonlinear: list, s: np.ndarray, e: float) -> Tuple[np.ndarray, float]:
        """Covariance of (nonlinear parameters, [A], [c]) from the Jacobian columns ``nonlinear`` (∂model/∂θ
        at the optimum, amplitude included) and the lobe ``s``, with the reduced χ² of the energy ``e``."""
        cols = list(nonlinear)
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


def minimize_width(problem: "WidthProblem", lo: float, hi: float, xatol: float = 1e-9) -> float:
    """The Beckmann-equivalent width in [lo, hi] minimizing E (bounded Brent on its log)."""
    return varpro.minimize_log(lambda m: problem.energy(math.log(m)), lo, hi, xatol)


#: Where the width search may go: a factor 2 beyond the valid range 1e-5 … 1 (docs/design.md) on both
#: sides, so that an m at either end of that range is an interior minimum, not "ran to the bound".
M_SEARCH = (5e-6, 2.0)


def coarse_then_brent(problem: Problem, m_lo: float, m_hi: float, n: int = 25,
                       hard: Tuple[float, float] = M_SEARCH, scout: Optional[Problem] = None
                       ) -> Tuple[float, np.ndarray, np.ndarray]:
    """Geometric scan of the Beckmann-equivalent width, widened until the minimum is
    interior, then Brent between the scan neighbours. Returns (m, scan m, scan E).

    ``scout``: a cheaper problem on the same samples (fewer light points) that does the scan;
    Brent then runs on ``problem`` over two scan steps either side of the scout's minimum, so
    that the scout's small bias of m (its coarser light rule) cannot leave the bracket.
    """
    scan = scout if scout is not None else problem
    param = lambda m: float(fm.width_to_param(problem.model, m))  # noqa: E731
    ms_all, es_all = [], []
    for _ in range(6):
        ms = np.geomspace(m_lo, m_hi, n)
        es = np.array([scan.solve(param(m))[2] for m in ms])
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
        raise AtBound(float(ms_cat[k]))
    reach = 1 if scout is None else 2
    lo, hi = float(ms_cat[max(k - reach, 0)]), float(ms_cat[min(k + reach, ms_cat.size - 1)])
    return minimize_width(WidthProblem(problem), lo, hi), ms_cat, es_cat


class WidthProblem:
    """E as a function of log of the Beckmann-equivalent width (for every model alike)."""

    def __init__(self, problem: Problem):
        self.problem = problem

    def energy(self, log_m: float) -> float:
        return self.problem.solve(float(fm.width_to_param(self.problem.model, math.exp(log_m))))[2]


class AtBound(Exception):
    """The width search ended at the end of its range (m is not determined)."""

    def __init__(self, m: float):
        super().__init__(m)
        self.m = m


def integer_grid(problem: Problem, m_cont: float, half_width: int, full: Optional[Tuple[int, int]]
                  ) -> Tuple[int, float, np.ndarray, np.ndarray]:
    """The paper's grid m = 1/i: E at integers around 1/m_cont (or over ``full``), argmin."""
    i_c = 1.0 / m_cont
    if full is not None:
        ii = np.arange(full[0], full[1] + 1)
    else:
        ii = np.arange(max(1, int(math.floor(i_c)) - half_width), int(math.ceil(i_c)) + half_width + 1)
    es = problem.grid_energies(ii)
    k = int(np.argmin(es))
    return int(ii[k]), float(es[k]), ii, es


def compare_models(prof: RadialProfile, tables: fm.Tables, offset: bool,
                   m_ref: float) -> Tuple[List[Dict[str, Any]], Dict[str, np.ndarray]]:
    """Fit every model to the profile with a free amplitude; RMSE, AIC, ΔAIC."""
    rows: List[Dict[str, Any]] = []
    fits: Dict[str, np.ndarray] = {}
    point_tables = fm.Tables(tan2_h=tables.tan2_h, weights=tables.weights)
    for name in fm.MODELS:
        prob = Problem(prof.mean, prof.weight, point_tables, name, "free", offset, 1.0)
        try:
            m_eq, _, _ = coarse_then_brent(prob, m_ref / 3.0, m_ref * 3.0, n=15, hard=(m_ref / 100, m_ref * 100))
        except AtBound as exc:
            m_eq = exc.m
        p = float(fm.width_to_param(name, m_eq))
        _, _, e, _, pred = prob.solve(p)
        n = prof.mean.size
        k = 1 + prob.n_linear
        rmse = math.sqrt(e / float(np.sum(prob.w_norm)))
        aic = n * math.log(max(e, 1e-300) / n) + 2 * k
        rows.append({"model": name, "parameter": p, "parameter_name": mf.LOBES[name].parameter_name, "rmse": rmse, "aic": aic})
        fits[name] = pred
    best = min(r["aic"] for r in rows)
    for r in rows:
        r["delta_aic"] = r["aic"] - best
    return rows, fits
