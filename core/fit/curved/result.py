"""The curved fit's result (``fit-curved --json``), its calibration to R and the verification."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ...util.results import ResultMixin
from .search import Evaluation, ProfileFit

#: ``auto`` (the plan decides: ``interreflection`` where it finds glossy interreflection, else
#: ``analytic``), ``analytic`` (direct light in numpy), ``interreflection`` (analytic direct light +
#: rendered indirect light, :mod:`.interreflection`), ``render`` (a Cycles render per step, the paper's).
METHODS = ("auto", "analytic", "interreflection", "render")

@dataclass(frozen=True)
class RenderRecord(ResultMixin):
    """One Cycles render of a fit: what it was for, at which m, with how many samples, how long.

    ``kind``: ``geometry`` (normals, positions, visibility at ``supersample``² samples per pixel),
    ``lambert`` (white diffuse image), ``specular`` (a render-method evaluation at ``m``),
    ``all paths`` (the interreflection method's render with the plan's bounces at ``m``) or
    ``verification`` (the analytic method's check at the final m).
    """

    kind: str
    m: Optional[float]
    samples: int
    seconds: float
    supersample: int = 1


@dataclass(frozen=True)
class CurvedFit(ResultMixin):
    """Result of fitting m to a photo of a curved object (``fit-curved --json`` keys).

    Attributes
    ----------
    m, m_stderr
        Fitted Beckmann m and its standard error (from the curvature of the residual sum
        of squares in log m, amplitudes profiled out; pixel noise assumed independent).
    R, R_interval
        Laser roughness from the calibration (inverse of eq. 13) and its prediction interval.
    method, amplitude, background, profile
        How it was fitted.
    rmse, rmse_rel
        Residual RMS (photo units) and relative to the highlight amplitude.
    amplitude_fit, diffuse_fit, offset_fit
        The linear coefficients at the final m.
    renders, evaluations
        Cycles renders used; every search evaluation (m, error).
    misalignment_px
        Highlight centre of photo minus model (dx, dy) [px]; ``shift_applied`` if corrected.
    verify_rmse_rel
        Analytic method: RMS of (verification render − analytic model) over the amplitude
        (None when the verification render was skipped).
    seconds
        Wall time of the fit, renders included.
    seconds_verify
        Of ``seconds``, the analytic method's verification render (0 for ``render``).
    supersample
        Analytic: samples per pixel axis of the geometry the fit used (0 for ``render``).
    plan
        The simulation plan used (dict).
    warnings
        What the user should know.
    render_log
        Every render of the fit (:class:`RenderRecord`), in order; ``renders`` is its length.
    search
        How m was searched: ``brent`` (bounded Brent over the interval), ``bracket`` (the render
        method's 4 renders around the analytic m) or ``bracket, then brent`` (the bracket did not hold).
    method_reason
        Why this method ran (``auto``: the plan's bounce decision).
    indirect_share
        Interreflection method: share of the model's light in the fitted region that arrived after
        more than one reflection (None for the other methods).
    """

    m: float
    m_stderr: float
    R: Optional[float]
    R_interval: Optional[tuple[float, float]]
    method: str
    amplitude: str
    background: str
    profile: str
    rmse: float
    rmse_rel: float
    amplitude_fit: float
    diffuse_fit: float
    offset_fit: float
    renders: int
    evaluations: tuple[Evaluation, ...]
    misalignment_px: tuple[float, float]
    shift_applied: bool
    verify_rmse_rel: Optional[float]
    seconds: float
    plan: dict
    warnings: tuple[str, ...]
    seconds_verify: float = 0.0
    supersample: int = 0
    render_log: tuple[RenderRecord, ...] = ()
    search: str = "brent"
    method_reason: str = ""
    indirect_share: Optional[float] = None
    profile_offsets_px: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    profile_photo: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    profile_model: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={"json": False})


def verify(render_image: np.ndarray, model_image: np.ndarray) -> float:
    """RMS of (render − analytic model) at the final m relative to the model's peak."""
    peak = float(np.max(np.abs(model_image))) or 1.0
    return float(np.sqrt(np.mean((np.asarray(render_image) - np.asarray(model_image)) ** 2)) / peak)


def calibration_R(m: float, calibration=None) -> tuple[Optional[float], Optional[tuple[float, float]], list[str]]:
    """R from m via the calibration (default: the paper's, eq. 13) with its prediction interval."""
    from ...calibration import regression

    cal = calibration if calibration is not None else regression.PAPER
    pred = cal.predict_R(m)
    return float(pred.R), (tuple(float(v) for v in pred.interval) if pred.interval else None), list(pred.warnings)


def make_result(fit: ProfileFit, *, method: str, amplitude: str, renders: int, seconds: float, plan: dict,
                verify_rmse_rel: Optional[float] = None, calibration=None, warnings: Sequence[str] = (),
                seconds_verify: float = 0.0, supersample: int = 0, render_log: Sequence[RenderRecord] = (),
                search: str = "brent", method_reason: str = "", indirect_share: Optional[float] = None) -> CurvedFit:
    """Assemble :class:`CurvedFit` from :func:`~.search.fit_profile`'s :class:`~.search.ProfileFit`."""
    R, interval, cal_warn = calibration_R(fit.m, calibration)
    c = fit.coefficients
    return CurvedFit(
        m=fit.m, m_stderr=fit.m_stderr, R=R, R_interval=interval, method=method, amplitude=amplitude,
        background=fit.background, profile=fit.profile, rmse=fit.rmse, rmse_rel=fit.rmse_rel,
        amplitude_fit=c["A"], diffuse_fit=c["B"], offset_fit=c["C"],
        renders=int(renders), evaluations=fit.evaluations, misalignment_px=tuple(fit.misalignment_px),
        shift_applied=fit.shift_applied, verify_rmse_rel=verify_rmse_rel, seconds=float(seconds), plan=dict(plan),
        warnings=tuple(list(fit.warnings) + list(warnings) + cal_warn), seconds_verify=float(seconds_verify),
        supersample=int(supersample), render_log=tuple(render_log), search=search, method_reason=method_reason,
        indirect_share=indirect_share,
        profile_offsets_px=np.asarray(fit.offsets_px),
        profile_photo=np.asarray(fit.profile_photo), profile_model=np.asarray(fit.profile_model),
        residuals=np.asarray(fit.residuals))
