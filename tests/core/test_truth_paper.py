"""The paper's printed numbers against eq. 13 (docs/calibration.md): what can and cannot follow."""

from __future__ import annotations

import itertools

import pytest

from urushi.core.calibration.regression import PAPER


def test_no_coefficients_that_round_to_the_printed_ones_give_0_0193() -> None:
    # c0 = −0.0023 and c1 = 0.0831 as printed (4 decimals): the true values lie in half-open
    # boxes of ±0.00005; m(R) is linear in both, so its extremes are at the corners.
    corners = [c0 + c1 * 0.2560 for c0, c1 in itertools.product((-0.00235, -0.00225), (0.08305, 0.08315))]
    assert max(corners) == pytest.approx(0.0190364, abs=1e-7)
    assert max(corners) < 0.01905 < 0.0193
    assert PAPER.predict_m(0.2560).m == pytest.approx(0.018974, abs=1e-6)


def test_the_printed_inverse_predictions_are_the_rounded_coefficients_exactly() -> None:
    # §6.2: m = 0.030 → R = 0.3887, m = 0.025 → R = 0.3285, to the 4 printed digits
    assert round(PAPER.predict_R(0.030).R, 4) == 0.3887
    assert round(PAPER.predict_R(0.025).R, 4) == 0.3285
