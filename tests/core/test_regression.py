"""core.calibration.regression: eq. 13 against the paper's numbers, scipy, NIST StRD and analytic truth."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from urushi.core.calibration import regression
from urushi.core.util.errors import UrushiInputError
from urushi.core.calibration.regression import M_FLOOR, PAPER

# NIST/ITL StRD "Norris" (linear least squares, lower difficulty), data and certified values:
# https://www.itl.nist.gov/div898/strd/lls/data/LINKS/DATA/Norris.dat
NORRIS_X = [0.2, 337.4, 118.2, 884.6, 10.1, 226.5, 666.3, 996.3, 448.6, 777.0, 558.2, 0.4, 0.6,
            775.5, 666.9, 338.0, 447.5, 11.6, 556.0, 228.1, 995.8, 887.6, 120.2, 0.3, 0.3, 556.8,
            339.1, 887.2, 999.0, 779.0, 11.1, 118.3, 229.2, 669.1, 448.9, 0.5]
NORRIS_Y = [0.1, 338.8, 118.1, 888.0, 9.2, 228.1, 668.5, 998.5, 449.1, 778.9, 559.2, 0.3, 0.1,
            778.1, 668.8, 339.3, 448.9, 10.8, 557.7, 228.3, 998.0, 888.8, 119.6, 0.3, 0.6, 557.6,
            339.3, 888.0, 998.5, 778.9, 10.2, 117.6, 228.9, 668.4, 449.2, 0.2]


def synthetic(n: int = 10, seed: int = 0, sd: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """Pairs scattered about the paper's line over its R range (m kept positive)."""
    rng = np.random.default_rng(seed)
    R = rng.uniform(0.05, 0.4, n)
    m = -0.0023 + 0.0831 * R + rng.normal(0.0, sd, n)
    return R, np.abs(m) + 1e-4


# -- the paper's calibration ---------------------------------------------------------------

def test_paper_inverse_predictions_match_the_paper() -> None:
    # §6.2: m = 0.030 (front) and 0.025 (back) give R = 0.3887 and 0.3285 through eq. 13.
    assert PAPER.predict_R(0.030).R == pytest.approx(0.3887, abs=5e-5)
    assert PAPER.predict_R(0.025).R == pytest.approx(0.3285, abs=5e-5)


def test_paper_forward_prediction_is_the_rounded_coefficients_value() -> None:
    # §6.1 prints m = 0.0193 for the sake cup's R = 0.2560; c0, c1 as printed give 0.0190.
    p = PAPER.predict_m(0.2560)
    assert p.m == pytest.approx(-0.0023 + 0.0831 * 0.2560, rel=1e-12)
    assert p.m == pytest.approx(0.0190, abs=5e-5)
    assert abs(p.m - 0.0193) > 2e-4


def test_paper_has_no_intervals_and_says_why() -> None:
    p = PAPER.predict_m(0.1)
    assert not PAPER.intervals_available and p.interval is None and p.confidence_interval is None
    assert "not its" in p.note and "ten" in p.note
    assert p.extrapolated is None and PAPER.calibrated_R_range is None
    assert (PAPER.n, PAPER.r, PAPER.r2) == (10, 0.9654, 0.9320)
    assert PAPER.r ** 2 == pytest.approx(PAPER.r2, abs=5e-5)  # the published r and r² agree
    assert math.isnan(PAPER.c0_stderr)


def test_slope_stderr_identity_used_for_paper_holds_for_least_squares() -> None:
    # PAPER.c1_stderr uses se(c1) = c1·sqrt(1 − r²)/(r·sqrt(n − 2)); check it on real fits.
    for seed in range(3):
        cal = regression.fit(*synthetic(10, seed))
        assert cal.c1_stderr == pytest.approx(cal.c1 * math.sqrt(1 - cal.r ** 2) / (cal.r * math.sqrt(8)), rel=1e-10)


# -- against references -----------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(4))
def test_ols_matches_scipy_linregress(seed: int) -> None:
    R, m = synthetic(12, seed)
    cal = regression.fit(R, m)
    ref = stats.linregress(R, m)
    assert cal.c1 == pytest.approx(ref.slope, rel=1e-12)
    assert cal.c0 == pytest.approx(ref.intercept, rel=1e-10, abs=1e-15)
    assert cal.c1_stderr == pytest.approx(ref.stderr, rel=1e-10)
    assert cal.c0_stderr == pytest.approx(ref.intercept_stderr, rel=1e-10)
    assert cal.r == pytest.approx(ref.rvalue, rel=1e-12)


def test_ols_matches_nist_norris_certified_values() -> None:
    cal = regression.fit(NORRIS_X, NORRIS_Y)
    assert cal.c0 == pytest.approx(-0.262323073774029, rel=1e-11)
    assert cal.c1 == pytest.approx(1.00211681802045, rel=1e-12)
    assert cal.c0_stderr == pytest.approx(0.232818234301152, rel=1e-11)
    assert cal.c1_stderr == pytest.approx(0.429796848199937e-03, rel=1e-11)
    assert cal.residual_sd == pytest.approx(0.884796396144373, rel=1e-11)
    assert cal.r2 == pytest.approx(0.999993745883712, rel=1e-13)
    assert cal.c0_c1_cov == pytest.approx(-7.74327536339570e-05, rel=1e-9)  # GSL's test value


def test_intervals_equal_the_textbook_formulas() -> None:
    R, m = synthetic(10, 7)
    cal = regression.fit(R, m)
    n, Rbar = R.size, R.mean()
    sxx = np.sum((R - Rbar) ** 2)
    s = math.sqrt(np.sum((m - (cal.c0 + cal.c1 * R)) ** 2) / (n - 2))
    t = stats.t.ppf(0.975, n - 2)
    for R0 in (0.0, 0.1, 0.3, 0.6):
        p = cal.predict_m(R0)
        yhat = cal.c0 + cal.c1 * R0
        half_c = t * s * math.sqrt(1 / n + (R0 - Rbar) ** 2 / sxx)
        half_p = t * s * math.sqrt(1 + 1 / n + (R0 - Rbar) ** 2 / sxx)
        if yhat - half_p > M_FLOOR:
            assert p.interval == pytest.approx((yhat - half_p, yhat + half_p), rel=1e-10)
            assert p.confidence_interval == pytest.approx((yhat - half_c, yhat + half_c), rel=1e-10)
    assert cal.predict_m(0.6).extrapolated and not cal.predict_m(float(np.median(R))).extrapolated


def test_inverse_interval_is_where_the_prediction_band_meets_m() -> None:
    cal = regression.fit(*synthetic(10, 3))
    m0 = 0.015
    p = cal.predict_R(m0, level=0.9)
    assert cal.predict_m(p.R).m == pytest.approx(m0, rel=1e-12)
    lo, hi = p.interval
    band = cal.band([lo, hi], 0.9)  # positive slope: the upper band crosses m0 at lo, the lower at hi
    assert band["prediction_high"][0] == pytest.approx(m0, rel=1e-9)
    assert band["prediction_low"][1] == pytest.approx(m0, rel=1e-9)
    clo, chi = p.confidence_interval
    assert lo < clo < p.R < chi < hi


def test_interval_coverage_is_nominal() -> None:
    # Monte Carlo: 95 % prediction intervals of m and Fieller intervals of R cover the truth.
    rng = np.random.default_rng(42)
    R = np.linspace(0.1, 0.4, 8)
    trials, hit_m, hit_R = 1500, 0, 0
    for _ in range(trials):
        m = 0.001 + 0.08 * R + rng.normal(0, 0.0015, R.size)
        cal = regression.fit(R, m)
        R0 = 0.25
        m_new = 0.001 + 0.08 * R0 + rng.normal(0, 0.0015)
        lo, hi = cal.predict_m(R0).interval
        hit_m += lo <= m_new <= hi
        iv = cal.predict_R(m_new).interval
        hit_R += iv is not None and iv[0] <= R0 <= iv[1]
    # binomial sd at p = 0.95, n = 1500 is 0.0056
    assert abs(hit_m / trials - 0.95) < 0.02
    assert abs(hit_R / trials - 0.95) < 0.02


def test_weighted_matches_numpy_polyfit() -> None:
    R, m = synthetic(10, 5)
    sigma = np.linspace(0.001, 0.004, 10)
    cal = regression.fit(R, m, method="weighted", sigma_m=sigma)
    coef, cov = np.polyfit(R, m, 1, w=1 / sigma, cov=True)
    assert cal.method == "weighted"
    assert (cal.c1, cal.c0) == pytest.approx(tuple(coef), rel=1e-10)
    assert cal.c1_stderr == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-8)
    assert cal.c0_stderr == pytest.approx(math.sqrt(cov[1, 1]), rel=1e-8)
    assert cal.c0_c1_cov == pytest.approx(cov[0, 1], rel=1e-8)


def test_deming_limits_are_ols_orthogonal_and_inverse_regression() -> None:
    R, m = synthetic(10, 2, sd=0.004)
    ols = regression.fit(R, m)
    assert regression.fit(R, m, method="deming", ratio=1e12).c1 == pytest.approx(ols.c1, rel=1e-6)
    dx, dy = R - R.mean(), m - m.mean()
    assert regression.fit(R, m, method="deming", ratio=1e-12).c1 == pytest.approx(dy @ dy / (dx @ dy), rel=1e-6)
    evals, evecs = np.linalg.eigh(np.cov(R, m))
    major = evecs[:, np.argmax(evals)]
    orth = regression.fit(R, m, method="deming", ratio=1.0)
    assert orth.c1 == pytest.approx(major[1] / major[0], rel=1e-9)
    assert orth.method == "deming" and orth.deming_ratio == 1.0
    assert orth.c1_stderr > 0 and orth.intervals_available


def test_deming_ratio_from_standard_errors() -> None:
    R, m = synthetic(10, 4)
    cal = regression.fit(R, m, method="deming", sigma_R=np.full(10, 0.01), sigma_m=np.full(10, 0.001))
    assert cal.deming_ratio == pytest.approx(0.01)


# -- degenerate input ---------------------------------------------------------------------------

@pytest.mark.parametrize("R, m, words", [
    ([0.1], [0.01], "at least 2"),
    ([0.1, 0.1, 0.1], [0.01, 0.02, 0.03], "same R"),
    ([0.1, 0.2, 0.3], [0.01, 0.01, 0.01], "same m"),
    ([0.1, float("nan"), 0.3], [0.01, 0.02, 0.03], "non-finite"),
    ([0.1, 0.2, 0.3], [0.01, float("inf"), 0.03], "non-finite"),
    ([0.1, 0.2], [0.01, 0.02, 0.03], "one m per R"),
    ([-0.1, 0.2, 0.3], [0.01, 0.02, 0.03], "negative"),
    ([0.1, 0.2, 0.3], [0.0, 0.02, 0.03], "positive"),
])
def test_degenerate_input_raises_a_clear_error(R, m, words) -> None:
    with pytest.raises(UrushiInputError, match=words):
        regression.fit(R, m)


def test_two_pairs_fit_the_line_but_give_no_intervals() -> None:
    cal = regression.fit([0.1, 0.3], [0.006, 0.022])
    assert cal.c1 == pytest.approx(0.08) and cal.c0 == pytest.approx(-0.002)
    assert not cal.intervals_available and "n = 2" in cal.note
    p = cal.predict_m(0.2)
    assert p.m == pytest.approx(0.014) and p.interval is None and not p.intervals_available
    with pytest.raises(UrushiInputError, match="at least 3"):
        regression.fit([0.1, 0.3], [0.006, 0.022], require_intervals=True)


@pytest.mark.parametrize("kwargs, words", [
    ({"method": "huber"}, "unknown"),
    ({"method": "weighted"}, "sigma_m"),
    ({"method": "deming"}, "ratio"),
    ({"method": "weighted", "sigma_m": [0.1, 0.0, 0.1]}, "positive"),
])
def test_bad_options_raise(kwargs, words) -> None:
    with pytest.raises(UrushiInputError, match=words):
        regression.fit([0.1, 0.2, 0.3], [0.01, 0.02, 0.035], **kwargs)


def test_bad_prediction_input_raises() -> None:
    for call in (lambda: PAPER.predict_m(-0.1), lambda: PAPER.predict_m(float("nan")),
                 lambda: PAPER.predict_R(0.0), lambda: PAPER.predict_R(-1e-3),
                 lambda: PAPER.predict_m(0.1, level=1.5), lambda: PAPER.predict_m(0.1, negative="ignore")):
        with pytest.raises(UrushiInputError):
            call()


# -- negative roughness policy --------------------------------------------------------------------

def test_negative_m_is_clamped_with_a_warning_or_raises() -> None:
    p = PAPER.predict_m(0.02)  # below −c0/c1 = 0.0277
    assert p.clamped and p.m == M_FLOOR and p.value_unclamped < 0
    assert any("clamped" in w and f"{p.value_unclamped:.6g}" in w for w in p.warnings)
    with pytest.raises(UrushiInputError, match="below the smallest"):
        PAPER.predict_m(0.02, negative="raise")
    assert not PAPER.predict_m(0.03).clamped


def test_negative_R_is_clamped() -> None:
    cal = regression.fit([0.1, 0.2, 0.3], [0.02, 0.03, 0.041])  # c0 > 0: small m predicts R < 0
    p = cal.predict_R(0.005)
    assert p.clamped and p.R == 0.0 and p.value_unclamped < 0 and p.warnings


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 2.0), st.integers(0, 20))
def test_predicted_m_and_bounds_are_never_below_the_floor(R0: float, seed: int) -> None:
    cal = regression.fit(*synthetic(6, seed, sd=0.01))
    p = cal.predict_m(R0)
    assert p.m >= M_FLOOR
    assert p.interval is None or min(p.interval) >= M_FLOOR
    assert p.interval_clamped == (p.interval is not None and p.interval[0] == M_FLOOR and
                                  any("interval" in w for w in p.warnings))


# -- numerics ----------------------------------------------------------------------------------

@settings(max_examples=50, deadline=None)
@given(st.floats(-60, 60), st.floats(-60, 60), st.integers(0, 50))
def test_scaling_R_and_m_by_huge_or_tiny_factors_scales_the_fit(log_kx: float, log_ky: float, seed: int) -> None:
    # ±60 decades each keeps the variances (squares of c1 ~ ky/kx) inside float64.
    kx, ky = 10.0 ** log_kx, 10.0 ** log_ky
    R, m = synthetic(8, seed)
    base = regression.fit(R, m)
    cal = regression.fit(R * kx, m * ky)
    assert cal.c1 == pytest.approx(base.c1 * ky / kx, rel=1e-9)
    assert cal.c0 == pytest.approx(base.c0 * ky, rel=1e-7, abs=1e-9 * ky * float(np.max(m)))
    assert cal.r == pytest.approx(base.r, rel=1e-12)
    assert cal.c1_stderr == pytest.approx(base.c1_stderr * ky / kx, rel=1e-9)
    assert cal.predict_R(float(m[0] * ky)).R == pytest.approx(base.predict_R(float(m[0])).R * kx, rel=1e-9)


def _exact_ols(R: np.ndarray, m: np.ndarray) -> tuple[Fraction, Fraction]:
    """Least squares of the stored floats in exact rational arithmetic: (c0, c1)."""
    x, y = [Fraction(v) for v in R.tolist()], [Fraction(v) for v in m.tolist()]
    xbar, ybar = sum(x) / len(x), sum(y) / len(y)
    c1 = sum((a - xbar) * (b - ybar) for a, b in zip(x, y)) / sum((a - xbar) ** 2 for a in x)
    return ybar - c1 * xbar, c1


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1e6), st.floats(1e-9, 1.0), st.floats(1e-4, 10.0), st.integers(0, 9))
def test_near_collinear_data_with_large_offset_match_exact_arithmetic(offset: float, rel_spread: float,
                                                                      slope: float, seed: int) -> None:
    # Points almost on a line, R far from 0 compared with its spread: the fit must equal the
    # exact least-squares fit of the very same floats.
    spread = rel_spread * max(offset, 1.0)
    rng = np.random.default_rng(seed)
    R = offset + spread * np.sort(rng.uniform(0.0, 1.0, 7))
    m = slope * (R - offset + spread) * (1.0 + 1e-6 * rng.normal(size=7))
    c0, c1 = _exact_ols(R, m)
    cal = regression.fit(R, m)
    assert cal.c1 == pytest.approx(float(c1), rel=1e-9)
    assert cal.band([R[3]])["m"][0] == pytest.approx(float(c0 + c1 * Fraction(float(R[3]))), rel=1e-9)
    assert cal.r == pytest.approx(1.0, abs=1e-6)


def test_points_exactly_on_a_line_give_zero_residual_and_tight_intervals() -> None:
    R = np.linspace(0.05, 0.35, 6)
    cal = regression.fit(R, 0.002 + 0.08 * R)
    assert cal.residual_sd < 1e-15 and cal.r == pytest.approx(1.0, abs=1e-14)
    lo, hi = cal.predict_R(0.018).interval
    assert hi - lo < 1e-12 and cal.predict_R(0.018).R == pytest.approx(0.2, rel=1e-12)


def test_save_and_load_round_trip(tmp_path) -> None:
    R, m = synthetic(9, 11)
    cal = regression.fit(R, m, labels=[f"s{i}" for i in range(9)])
    cal.save(tmp_path / "cal.json")
    back = regression.Calibration.load(tmp_path / "cal.json")
    assert back == cal
    assert back.predict_R(0.02).to_dict() == cal.predict_R(0.02).to_dict()
    (tmp_path / "bad.json").write_text('{"format": "something-else"}')
    with pytest.raises(UrushiInputError, match="not an Urushi calibration"):
        regression.Calibration.load(tmp_path / "bad.json")


def test_calibration_plot_is_a_png(tmp_path) -> None:
    from urushi.core.calibration.plots import plot_calibration

    cal = regression.fit(*synthetic(10, 1), labels=[f"s{i}" for i in range(10)])
    for name, c in (("fit.png", cal), ("paper.png", PAPER)):
        out = plot_calibration(c, tmp_path / name, extra_points=[("sake cup", 0.256, 0.019)])
        data = out.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.png", "paper.png"]  # no temp files left


@pytest.mark.parametrize("name", list(regression.REGRESSION_METHODS))
def test_every_registered_method_recovers_a_line_and_inverts_it(name: str) -> None:
    """A method added to REGRESSION_METHODS is fitted here with what it needs (σ_R, σ_m)."""
    rng = np.random.default_rng(7)
    R = np.linspace(0.03, 0.35, 9)
    m = -0.0023 + 0.0831 * R + rng.normal(0.0, 2e-4, R.size)
    cal = regression.fit(R, m, method=name, sigma_R=np.full(R.size, 0.002), sigma_m=np.full(R.size, 2e-4))
    assert cal.method == name and cal.intervals_available
    assert cal.c1 == pytest.approx(0.0831, rel=0.02) and cal.c0 == pytest.approx(-0.0023, abs=5e-4)
    forward = cal.predict_m(0.2)
    assert forward.interval[0] < forward.m < forward.interval[1]
    assert cal.predict_R(forward.m).R == pytest.approx(0.2, rel=1e-12)  # the inverse of the same line


def test_an_unknown_method_names_the_registry() -> None:
    with pytest.raises(UrushiInputError, match="ols, weighted, deming"):
        regression.regression_method("lasso")
    assert regression.METHODS == tuple(regression.REGRESSION_METHODS)
