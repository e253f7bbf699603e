"""Anisotropic flat fit: an elliptical highlight → Beckmann m_u, m_v and the angle of u (``fit-flat --anisotropic``).

The isotropic fit (:mod:`urushi.core.fit.flat`) stays the estimate of record; this one fits
the stretched lobe of :mod:`urushi.core.optics.anisotropic` to every pixel of the same disc
with the same forward model (pixel footprint and light-area quadrature tables of
:func:`urushi.core.fit.model.build_tables`, with the half-vector's slope components added):

``I = A · Σ_q w_q f(s_x,q, s_y,q; m_u, m_v, a) + c``

The amplitude (and the offset) are solved in closed form for each trial (variable
projection, :func:`urushi.core.fit.varpro.solve_linear`); ``(ln m_u, ln m_v, a)`` are found by
trust-region least squares started from the isotropic m and the highlight's second moments.
Standard errors come from the full Jacobian (analytic ∂f), and the isotropic lobe is refitted
on the same pixels so that the Akaike criterion ``AIC = n ln(E/n) + 2k`` compares like with
like: anisotropy is *supported* when it lowers the AIC by more than :data:`AIC_SUPPORT`.

Conventions: u is the rougher axis (``m_u ≥ m_v``, as R_u ≥ R_v of the height map), its angle
is measured in the sample plane from world +x (the image's x to the right) towards +y (the
image's *up*), counter-clockwise seen from the camera, in (−90°, 90°].
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

import numpy as np
from scipy import optimize

from ..util.errors import UrushiInputError
from ..util.progress import ProgressCallback, report
from ..util.results import ResultMixin
from . import model as fm
from . import varpro
from .flat_lsq import Problem, WidthProblem, minimize_width

#: ΔAIC (isotropic − anisotropic) above which the data support anisotropy: Burnham & Anderson's
#: "essentially no support" for the worse model (their ΔAIC > 10).
AIC_SUPPORT = 10.0


@dataclasses.dataclass(frozen=True)
class AnisotropicFit(ResultMixin):
    """Result of the anisotropic flat fit (the ``anisotropic`` object of ``fit-flat --anisotropic``).

    Attributes
    ----------
    m_u, m_v, angle_deg
        RMS slopes along u and v (``m_u ≥ m_v``) and the angle of u from +x, degrees.
    m_u_stderr, m_v_stderr, angle_stderr_deg
        Their standard errors (from the Jacobian, scaled by the reduced χ²).
    anisotropy, anisotropy_stderr
        ``m_u / m_v`` and its standard error (first order, with the m_u–m_v covariance).
    amplitude, offset
        The linear parameters (offset 0 unless fitted).
    rmse, n_pixels
        Weighted RMSE and the number of pixels fitted.
    m_isotropic, rmse_isotropic
        The isotropic Beckmann m refitted on the same pixels, and its RMSE.
    aic, aic_isotropic, delta_aic
        ``n ln(E/n) + 2k`` of both fits and ``aic_isotropic − aic``.
    supported
        ``delta_aic > AIC_SUPPORT``: the data support an anisotropic lobe.
    """

    m_u: float
    m_v: float
    angle_deg: float
    m_u_stderr: float
    m_v_stderr: float
    angle_stderr_deg: float
    anisotropy: float
    anisotropy_stderr: float
    amplitude: float
    offset: float
    rmse: float
    n_pixels: int
    m_isotropic: float
    rmse_isotropic: float
    aic: float
    aic_isotropic: float
    delta_aic: float
    supported: bool


def check_anisotropic_options(model: str, amplitude: str) -> None:
    """Refuse what the anisotropic fit cannot do: a lobe other than Beckmann, the physical amplitude
    (its Smith term would need the light's and the view's azimuths in the tables)."""
    if model != "beckmann" or amplitude == "physical":
        raise UrushiInputError("--anisotropic fits the anisotropic Beckmann lobe: use --model beckmann with "
                               f"--amplitude free or paper (not {model}, {amplitude})")


class AnisotropicLobe:
    """The anisotropic lobe (eq. 10 stretched, no 1/π) averaged over fixed quadrature tables, many times.

    ``s_u²/m_u² + s_v²/m_v² = A s_x² + B s_x s_y + C s_y²`` with ``A = c²/m_u² + s²/m_v²``,
    ``B = 2cs (1/m_u² − 1/m_v²)``, ``C = s²/m_u² + c²/m_v²`` (c, s of the angle): the slope
    products and the m-free ``2 log(1 + tan²)`` are computed once, so each trial is one
    multiply-add pass and one exp per table entry (as the isotropic fit's ``Lobe.m_free``).

    Examples
    --------
    >>> t = fm.Tables(tan2_h=np.zeros((1, 1)), weights=np.ones(1), slope_x=np.zeros((1, 1)), slope_y=np.zeros((1, 1)))
    >>> round(float(AnisotropicLobe(t).average(0.1, 0.05, 0.3)[0][0]), 9)    # peak 1/(m_u m_v)
    200.0
    """

    def __init__(self, tables: fm.Tables):
        if tables.slope_x is None or tables.slope_y is None:
            raise ValueError("the anisotropic lobe needs tables with slopes: build_tables(..., slopes=True)")
        sx, sy = tables.slope_x, tables.slope_y
        self.xx, self.xy, self.yy = sx * sx, sx * sy, sy * sy
        self.tan2 = self.xx + self.yy
        self.m_free = 2.0 * np.log1p(self.tan2)
        self.weights = tables.weights
        self._scratch = np.empty_like(self.xx)

    def _quadratic(self, a: float, b: float, c: float, out: np.ndarray) -> np.ndarray:
        """``a·s_x² + b·s_x s_y + c·s_y²`` into ``out`` (one scratch array, no other temporaries)."""
        np.multiply(self.xx, a, out=out)
        out += np.multiply(self.xy, b, out=self._scratch)
        out += np.multiply(self.yy, c, out=self._scratch)
        return out

    def average(self, m_u: float, m_v: float, angle_rad: float, derivative: bool = False
                ) -> Tuple[np.ndarray, Optional[np.ndarray]]:
        """(n,) quadrature averages and, with ``derivative``, their (n, 3) ∂/∂(m_u, m_v, a) (a in radians).

        The derivatives are those of :func:`urushi.core.optics.anisotropic.d_log_beckmann_aniso`
        times f: ``∂f/∂m_u = f (−1/m_u + 2 s_u²/m_u³)``, ``∂f/∂m_v = f (−1/m_v + 2 s_v²/m_v³)``,
        ``∂f/∂a = 2 f s_u s_v (1/m_v² − 1/m_u²)``, each averaged as ``Σ_q w_q f s²``.
        """
        c, s = math.cos(angle_rad), math.sin(angle_rad)
        cc, ss, cs = c * c, s * s, c * s
        iu, iv = 1.0 / (m_u * m_u), 1.0 / (m_v * m_v)
        log_f = self._quadratic(-(cc * iu + ss * iv), -2.0 * cs * (iu - iv), -(ss * iu + cc * iv), np.empty_like(self.xx))
        log_f += self.m_free
        log_f -= math.log(m_u * m_v)
        with np.errstate(under="ignore"):
            g = np.exp(log_f, out=log_f)
        w = self.weights
        val = g @ w
        if not derivative:
            return val, None
        buf = np.empty_like(g)
        g_su2 = (g * self._quadratic(cc, 2.0 * cs, ss, buf)) @ w           # Σ w f s_u²
        g_sv2 = np.multiply(g, self.tan2, out=buf) @ w - g_su2              # s_v² = tan² − s_u²
        g_suv = (g * self._quadratic(-cs, cc - ss, cs, buf)) @ w            # Σ w f s_u s_v
        d_u = -val / m_u + 2.0 * iu / m_u * g_su2
        d_v = -val / m_v + 2.0 * iv / m_v * g_sv2
        return val, np.stack([d_u, d_v, 2.0 * (iv - iu) * g_suv], axis=1)


def _linear(problem: Problem, s: np.ndarray) -> varpro.Linear:
    """Amplitude (unless the paper's absolute scale) and offset for the shape ``s``, in closed form."""
    ones = [np.ones_like(s)] if problem.offset else []
    if problem.paper:
        return varpro.solve_linear(problem.data, ones, problem.w_norm, fixed=s)
    return varpro.solve_linear(problem.data, [s] + ones, problem.w_norm)


def _moments_start(problem: Problem, m_iso: float) -> np.ndarray:
    """Start ``(ln m_u, ln m_v, a)``: axes and ratio from the highlight's slope second moments, scale m_iso.

    A Beckmann lobe is a Gaussian of the slopes with covariance ``diag(m_u², m_v²)/2`` in (u, v);
    the bright core (above a tenth of the peak) gives the orientation and the ratio.
    """
    t = problem.tables
    sx, sy = t.slope_x @ t.weights, t.slope_y @ t.weights
    floor = float(np.min(problem.data))
    w = np.clip(problem.data - floor, 0.0, None)
    w = np.where(w > 0.1 * w.max(), w, 0.0)
    cov = np.cov(np.stack([sx, sy]), aweights=w)
    lam, vec = np.linalg.eigh(cov)
    ratio = math.sqrt(max(lam[1], 1e-30) / max(lam[0], 1e-30))
    angle = math.atan2(vec[1, 1], vec[0, 1])
    return np.array([math.log(m_iso * math.sqrt(ratio)), math.log(m_iso / math.sqrt(ratio)), angle])


class _Projected:
    """Residuals ``√w̃ (I − P(s)) I`` of ``x = (ln m_u, ln m_v, a)`` (variable projection) and their Jacobian.

    The Jacobian is Kaufman's: ``−√w̃ (I − P) A ∂s/∂x``, with ∂s analytic and the projection
    on the linear columns (amplitude, offset) done by the same closed-form solve.
    """

    def __init__(self, problem: Problem, lobe: AnisotropicLobe):
        self.problem, self.lobe = problem, lobe
        self.sqrt_w = np.sqrt(problem.w_norm)

    def _columns(self, s: np.ndarray) -> list:
        cols = [] if self.problem.paper else [s]
        return cols + ([np.ones_like(s)] if self.problem.offset else [])

    def residuals(self, x: np.ndarray) -> np.ndarray:
        s, _ = self.lobe.average(math.exp(x[0]), math.exp(x[1]), x[2])
        return self.sqrt_w * (self.problem.data - _linear(self.problem, s).prediction)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        m_u, m_v = math.exp(x[0]), math.exp(x[1])
        s, ds = self.lobe.average(m_u, m_v, x[2], derivative=True)
        lin = _linear(self.problem, s)
        amp = 1.0 if self.problem.paper else float(lin.coef[0])
        cols = self._columns(s)
        out = np.empty((s.size, 3))
        for k, scale in enumerate((m_u, m_v, 1.0)):  # ∂/∂ln m = m ∂/∂m
            v = amp * scale * ds[:, k]
            if cols:
                v = v - varpro.solve_linear(v, cols, self.problem.w_norm).prediction
            out[:, k] = -self.sqrt_w * v
        return out


def _covariance(problem: Problem, lobe: AnisotropicLobe, p: np.ndarray, amplitude: float, rss: float) -> np.ndarray:
    """Covariance of (m_u, m_v, a) from the full Jacobian (with the linear columns), times the reduced χ²."""
    s, ds = lobe.average(p[0], p[1], p[2], derivative=True)
    cov, _ = problem.covariance_of([amplitude * ds[:, k] for k in range(3)], s, rss)
    return cov[:3, :3]


def _canonical(m_u: float, m_v: float, angle: float) -> Tuple[float, float, float]:
    """(m_u, m_v, a) with m_u ≥ m_v and a in (−π/2, π/2]: the lobe is the same under
    (m_u, m_v, a) → (m_v, m_u, a + π/2) and a → a + π."""
    if m_v > m_u:
        m_u, m_v, angle = m_v, m_u, angle + 0.5 * math.pi
    angle = math.remainder(angle, math.pi)
    if angle <= -0.5 * math.pi:
        angle += math.pi
    return m_u, m_v, angle


def _aic(rss: float, n: int, k: int) -> float:
    return n * math.log(max(rss, 1e-300) / n) + 2 * k


def fit_anisotropic(problem: Problem, m_iso: float, progress: Optional[ProgressCallback] = None) -> AnisotropicFit:
    """Fit m_u, m_v and the angle to every pixel of ``problem`` (a ``2d`` pixel problem with slope tables).

    Parameters
    ----------
    problem
        The isotropic fit's pixel problem (:class:`urushi.core.fit.flat_lsq.Problem`, Beckmann,
        amplitude ``free`` or ``paper``) whose tables carry slopes.
    m_iso
        The isotropic Beckmann m (start value and centre of the isotropic refit on these pixels).
    progress
        Optional progress callback (told once, at 0.9 of the flat fit).

    Returns
    -------
    AnisotropicFit

    Examples
    --------
    >>> res = fit_flat(image, 0.1, anisotropic=True).anisotropic   # doctest: +SKIP
    >>> res.m_u, res.m_v, res.angle_deg, res.supported             # doctest: +SKIP
    """
    report(progress, 0.9, "anisotropic fit")
    n = int(problem.data.size)
    m_2d = minimize_width(WidthProblem(problem), m_iso / 1.5, m_iso * 1.5)
    rss_iso = problem.solve(m_2d)[2]
    x0 = _moments_start(problem, m_2d)
    lobe = AnisotropicLobe(problem.tables)
    proj = _Projected(problem, lobe)
    sol = optimize.least_squares(proj.residuals, x0, jac=proj.jacobian, method="trf", xtol=1e-12, ftol=1e-12,
                                 gtol=1e-12)
    m_u, m_v, angle = _canonical(math.exp(sol.x[0]), math.exp(sol.x[1]), float(sol.x[2]))
    p = np.array([m_u, m_v, angle])
    s, _ = lobe.average(m_u, m_v, angle)
    lin = _linear(problem, s)
    amplitude = 1.0 if problem.paper else float(lin.coef[0])
    offset = float(lin.coef[-1]) if problem.offset else 0.0
    cov = _covariance(problem, lobe, p, amplitude, lin.rss)
    err = np.sqrt(np.maximum(np.diag(cov), 0.0))
    # d(m_u/m_v) = dm_u/m_v − m_u dm_v/m_v²
    grad = np.array([1.0 / m_v, -m_u / (m_v * m_v)])
    ratio_err = float(math.sqrt(max(grad @ cov[:2, :2] @ grad, 0.0)))
    k_lin = problem.n_linear
    aic, aic_iso = _aic(lin.rss, n, 3 + k_lin), _aic(rss_iso, n, 1 + k_lin)
    w_sum = float(np.sum(problem.w_norm))
    return AnisotropicFit(
        m_u=m_u, m_v=m_v, angle_deg=math.degrees(angle), m_u_stderr=float(err[0]), m_v_stderr=float(err[1]),
        angle_stderr_deg=math.degrees(float(err[2])), anisotropy=m_u / m_v, anisotropy_stderr=ratio_err,
        amplitude=amplitude, offset=offset, rmse=math.sqrt(lin.rss / w_sum), n_pixels=n, m_isotropic=float(m_2d),
        rmse_isotropic=math.sqrt(rss_iso / w_sum), aic=aic, aic_isotropic=aic_iso, delta_aic=aic_iso - aic,
        supported=bool(aic_iso - aic > AIC_SUPPORT))
