"""One path from (m | R | sample) to a material's numbers (core/calibration/resolve.py)."""

from __future__ import annotations

import pytest

from urushi.core.calibration import library as core_library
from urushi.core.calibration import regression
from urushi.core.calibration.resolve import DEFAULT_BASE_COLOR, resolve_m
from urushi.core.optics.spectra import URUSHI_IOR
from urushi.core.util.errors import UrushiInputError

R_VALUES = (0.05, 0.1, 0.2, 0.3)


def _own_calibration() -> regression.Calibration:
    return regression.fit(list(R_VALUES), [0.001 + 0.05 * R for R in R_VALUES])


def test_m_is_taken_as_given() -> None:
    inputs = resolve_m(m=0.0193)
    assert inputs.m == 0.0193 and inputs.R is None and inputs.calibration == ""
    assert inputs.ior == URUSHI_IOR and inputs.base_color == DEFAULT_BASE_COLOR and inputs.name == "Urushi m=0.0193"


def test_R_goes_through_the_given_calibration_not_the_papers() -> None:
    cal = _own_calibration()
    inputs = resolve_m(R=0.256, calibration=cal, calibration_label="scene calibration")
    assert inputs.m == pytest.approx(0.001 + 0.05 * 0.256, rel=1e-9)
    assert inputs.calibration.startswith("scene calibration: m = ") and "eq. 13" in inputs.calibration
    paper = resolve_m(R=0.256)
    assert paper.m == pytest.approx(regression.PAPER.predict_m(0.256).m) and paper.m != pytest.approx(inputs.m)


def test_sample_gives_its_m_else_its_R_through_the_calibration_and_its_ior_and_colour() -> None:
    lib = core_library.Library(samples=(
        core_library.make_sample("measured", m=0.004, R=0.3, ior=1.6, color={"rgb": [0.5, 0.1, 0.05]}),
        core_library.make_sample("scanned", R=0.2)))
    measured = resolve_m(sample="measured", library=lib, library_file="lib.json")
    assert measured.m == 0.004 and measured.R is None and measured.ior == 1.6
    assert measured.base_color == (0.5, 0.1, 0.05) and measured.source_files == ("lib.json",)
    scanned = resolve_m(sample="scanned", library=lib, calibration=_own_calibration(), calibration_file="cal.json")
    assert scanned.m == pytest.approx(0.001 + 0.05 * 0.2) and scanned.R == 0.2 and scanned.sample == "scanned"
    assert scanned.source_files == ("cal.json",)


def test_default_library_is_the_papers_presets() -> None:
    assert resolve_m(sample="sake cup").sample == "sake cup"


@pytest.mark.parametrize("kwargs, message", [
    ({}, "exactly one of m, R"),
    ({"m": 0.01, "R": 0.2}, "exactly one of m, R"),
    ({"R": 5.54}, "exceeds 1"),
    ({"m": 2.0}, "outside"),
    ({"sample": "no such"}, "no sample named 'no such'"),
    ({"m": 0.01, "base_color": (1.0, -1.0, 0.0)}, "base colour"),
])
def test_bad_input_is_one_clear_error(kwargs, message) -> None:
    with pytest.raises(UrushiInputError, match=message):
        resolve_m(**kwargs)
