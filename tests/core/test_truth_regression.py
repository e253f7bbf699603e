"""Calibration numbers that `make mutate` found unguarded, against independent code (issue 23).

Deming's slope from its closed form and its jackknife standard errors computed here directly
(leave-one-out fits in the original units), the paper's c1 standard error from the published
r and n, and the checks that name the offending sample.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core.calibration import regression
from urushi.core.util.errors import UrushiInputError

R = np.array([0.031, 0.055, 0.074, 0.106, 0.12, 0.15, 0.2, 0.26])
M = np.array([0.0024, 0.0029, 0.0042, 0.0112, 0.0079, 0.0101, 0.0150, 0.0190])


def deming_slope(x: np.ndarray, y: np.ndarray, lam: float) -> float:
    """Closed form, λ = var(error of y) / var(error of x) (Deming 1943; e.g. Linnet 1993)."""
    sxx, syy = np.var(x), np.var(y)
    sxy = np.mean((x - x.mean()) * (y - y.mean()))
    d = syy - lam * sxx
    return float((d + math.sqrt(d * d + 4.0 * lam * sxy * sxy)) / (2.0 * sxy))


@pytest.mark.parametrize("lam", [0.05, 1.0, 20.0])
def test_deming_slope_and_jackknife_errors_match_a_direct_computation(lam):
    cal = regression.fit(R, M, method="deming", ratio=lam)
    assert cal.c1 == pytest.approx(deming_slope(R, M, lam), rel=1e-9)
    n = R.size
    slopes, intercepts = [], []
    for i in range(n):
        keep = np.arange(n) != i
        b = deming_slope(R[keep], M[keep], lam)
        slopes.append(b)
        intercepts.append(M[keep].mean() - b * R[keep].mean())
    slopes, intercepts = np.array(slopes), np.array(intercepts)
    jack = lambda t: math.sqrt((n - 1) / n * np.sum((t - t.mean()) ** 2))  # noqa: E731
    assert cal.c1_stderr == pytest.approx(jack(slopes), rel=1e-8)
    assert cal.c0_stderr == pytest.approx(jack(intercepts), rel=1e-8)
    # a new sample's residual variance: the fit's residual variance (SSE / (n − 2))
    resid = M - (cal.c0 + cal.c1 * R)
    assert cal.new_observation_variance == pytest.approx(np.sum(resid ** 2) / (n - 2), rel=1e-8)


def test_paper_slope_standard_error_is_0_0079() -> None:
    # docs/calibration.md: c1·√(1 − r²)/(r·√(n − 2)) with the published c1, r and n = 10
    want = 0.0831 * math.sqrt(1 - 0.9654 ** 2) / (0.9654 * math.sqrt(8))
    assert regression.PAPER.c1_stderr == pytest.approx(want, rel=1e-12)
    assert round(regression.PAPER.c1_stderr, 4) == 0.0079


def test_checks_name_the_first_bad_sample_and_count_labels() -> None:
    with pytest.raises(UrushiInputError, match=r"R\[2\] = -0\.2 is negative"):
        regression.fit([0.1, 0.2, -0.2, 0.3], [0.01, 0.02, 0.03, 0.04])
    with pytest.raises(UrushiInputError, match=r"sigma_m\[1\] = 0\.0 is not a positive"):
        regression.fit(R[:3], M[:3], method="weighted", sigma_m=[1e-4, 0.0, 2e-4])
    with pytest.raises(UrushiInputError, match="2 labels for 3 samples"):
        regression.fit(R[:3], M[:3], labels=["a", "b"])
    assert regression.fit(R[:4], M[:4], require_intervals=True).intervals_available
    with pytest.raises(UrushiInputError, match="no degrees of freedom"):
        regression.fit(R[:2], M[:2], require_intervals=True)
