"""Spectra → Blender colours: colour-science's published values, resampling, CSV parsing."""

from __future__ import annotations

import numpy as np
import pytest

import colour  # a required dependency (pyproject): missing it must fail, not skip

from urushi.core.optics import spectra  # noqa: E402
from urushi.core.util.errors import UrushiInputError  # noqa: E402
from urushi.core.synthetic import spectra as synthetic  # noqa: E402

# colour-science's README / examples/plotting: ColorChecker N Ohta "dark skin" under D65 → sRGB.
DARK_SKIN_SRGB_PUBLISHED = np.array([0.45675795, 0.30986982, 0.24861924])


def _dark_skin() -> spectra.Spectrum:
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["dark skin"]
    return spectra.Spectrum(np.asarray(sd.wavelengths, float), np.asarray(sd.values, float), "dark skin")


def test_colorchecker_dark_skin_reproduces_colour_science_published_srgb():
    # Over colour-science's own range (380–780 nm) and without adaptation, our integration and
    # Rec.709 matrix give its published sRGB to 3e-5 (its sRGB uses the IEC matrix, ours the
    # one derived from the Rec.709 primaries).
    full = spectra.reflectance_to_rgb(_dark_skin(), "D65", adaptation=None, grid_nm=np.arange(380.0, 781.0, 5.0))
    srgb = colour.cctf_encoding(np.array(full.rgb), function="sRGB")
    np.testing.assert_allclose(srgb, DARK_SKIN_SRGB_PUBLISHED, atol=5e-5)
    # The paper's 400–700 nm grid changes it by < 1e-3, and Bradford adaptation of D65 to
    # the Rec.709 white is a near-identity.
    paper = spectra.reflectance_to_rgb(_dark_skin(), "D65")
    np.testing.assert_allclose(colour.cctf_encoding(np.array(paper.rgb), function="sRGB"),
                               DARK_SKIN_SRGB_PUBLISHED, atol=1.5e-3)
    assert paper.grid_nm == (400.0, 700.0, 5.0) and paper.adaptation == "Bradford"


def test_white_is_white_under_any_illuminant_with_adaptation():
    white = spectra.Spectrum(np.array([380.0, 780.0]), np.array([1.0, 1.0]), "white")
    for name in ("D65", "A", "LED-B3", "FL2"):
        np.testing.assert_allclose(spectra.reflectance_to_rgb(white, name).rgb, 1.0, atol=1e-9)
    unadapted = spectra.reflectance_to_rgb(white, "A", adaptation=None).rgb
    assert unadapted[0] > 1.2 and unadapted[2] < 0.5   # tungsten light seen by a D65 observer


def test_light_colour_has_unit_luminance_and_the_right_hue():
    d65 = spectra.light_rgb("D65")
    np.testing.assert_allclose(d65.rgb, 1.0, atol=3e-3)
    a = spectra.light_rgb("A")
    assert a.XYZ[1] == pytest.approx(1.0) and a.rgb[0] > a.rgb[1] > a.rgb[2]


def test_resampling_any_sampling_is_linear_and_checks_coverage():
    coarse = spectra.Spectrum(np.array([390.0, 450.0, 710.0]), np.array([0.1, 0.4, 0.9]), "coarse")
    res = spectra.resample(coarse)
    assert res.shape == (61,)
    assert res[0] == pytest.approx(0.1 + 0.3 * 10 / 60)
    assert res[10] == pytest.approx(0.4)     # 450 nm
    assert res[-1] == pytest.approx(0.4 + 0.5 * 250 / 260)
    with pytest.raises(UrushiInputError, match="must cover 400–700"):
        spectra.resample(spectra.Spectrum(np.array([420.0, 700.0]), np.array([0.1, 0.2]), "short"))


def test_csv_parsing_formats(tmp_path):
    s = synthetic.red_urushi(step_nm=7.0)
    p = tmp_path / "red.csv"
    p.write_text(synthetic.to_csv_text(s))
    back = spectra.read_spectrum_csv(p)
    np.testing.assert_allclose(back.values, s.values, atol=1e-6)
    # percent, semicolons, a comment, unsorted rows, whitespace-separated all parse
    q = tmp_path / "pct.csv"
    q.write_text("# measured\nnm;R%\n700;40\n400;5\n550;10\n")
    pct = spectra.read_spectrum_csv(q)
    np.testing.assert_allclose(pct.wavelength_nm, [400, 550, 700])
    np.testing.assert_allclose(pct.values, [0.05, 0.10, 0.40])
    r = tmp_path / "ws.txt"
    r.write_text("400 0.2\n700 0.3\n")
    assert spectra.read_spectrum_csv(r).values.tolist() == [0.2, 0.3]
    red = spectra.reflectance_to_rgb(back, "D65").rgb
    assert red[0] > 4 * red[1] and red[0] > 4 * red[2]


@pytest.mark.parametrize("text, message", [
    ("", "no data rows"),
    ("400,0.1\n", "at least two"),
    ("400,0.1\n500,abc\n", "not numeric"),
    ("400,0.1\n400,0.2\n", "duplicate"),
    ("400,0.1\n500,-0.2\n", "negative"),
    ("400\n500\n", "column"),
    ("400,nan\n500,0.1\n", "NaN"),
])
def test_bad_csvs_are_reported(text, message):
    with pytest.raises(UrushiInputError, match=message):
        spectra.parse_spectrum_csv(text, "bad.csv")


def test_reflectance_over_100_percent_is_refused(tmp_path):
    p = tmp_path / "lamp.csv"
    p.write_text("400,50\n700,250\n")
    with pytest.raises(UrushiInputError, match="illuminant"):
        spectra.read_spectrum_csv(p)
    assert spectra.read_spectrum_csv(p, kind="illuminant").values.max() == 250


def test_illuminants_by_name_and_csv(tmp_path):
    assert spectra.illuminant("d65").name == "D65"
    assert "LED-B1" in spectra.illuminant_names()
    with pytest.raises(UrushiInputError, match="unknown illuminant"):
        spectra.illuminant("D66")
    p = tmp_path / "led.csv"
    p.write_text("wavelength,power\n380,1\n780,1\n")
    flat = spectra.light_rgb(p)
    e = spectra.light_rgb("E")
    np.testing.assert_allclose(flat.rgb, e.rgb, atol=1e-9)


def test_default_urushi_ior():
    from urushi.core.optics.microfacet import f0_from_ior

    assert spectra.URUSHI_IOR == 1.5
    assert float(f0_from_ior(spectra.URUSHI_IOR)) == pytest.approx(0.04)


def test_a_csv_that_is_not_text_is_one_input_error(tmp_path):
    # Found by the fuzzer (spectrum-csv): a non-UTF-8 byte was a UnicodeDecodeError traceback.
    bad = tmp_path / "s.csv"
    bad.write_bytes(b"wavelength_nm,value\n400,0.1\n\xff500,0.2\n")
    for read in (spectra.read_spectrum_csv, spectra.illuminant):
        with pytest.raises(UrushiInputError, match=r"s\.csv: not a text file \(not UTF-8 at byte 28\)"):
            read(bad)
    bom = tmp_path / "bom.csv"
    bom.write_bytes("\ufeffwavelength_nm,value\n400,0.1\n500,0.2\n600,0.3\n".encode("utf-8"))
    assert spectra.read_spectrum_csv(bom).values.tolist() == [0.1, 0.2, 0.3]
