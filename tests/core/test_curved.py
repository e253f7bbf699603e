"""core.fit.curved: the analytic method on synthetic photos made with the exact model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from urushi.core.capture import description as capture
from urushi.core.fit import curved
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import shapes

CAP = capture.preset("sake-cup", width=128, height=128)


def _photo(shape: str, m: float, *, amplitude: float = 3.0, diffuse: float = 0.0, noise: float = 0.003,
           shift=(0.0, 0.0), seed: int = 0):
    g = shapes.exact_geometry(CAP, shape, 0.02, 4)
    spec, lam = g.specular(m), g.lambert()
    photo = amplitude * spec + diffuse * spec.max() / lam.max() * lam
    if shift != (0.0, 0.0):
        from scipy import ndimage
        photo = ndimage.shift(photo, (shift[1], shift[0]), order=3)
    return photo + np.random.default_rng(seed).normal(0.0, noise * photo.max(), photo.shape)


def _fit(photo, shape, **kw):
    meas = curved.prepare(photo)
    g = shapes.exact_geometry(CAP, shape, 0.02, 4, meas.border_px)
    return meas, curved.fit_profile(meas, lambda m: g.specular(m), lambert=g.lambert(), **kw)


@pytest.mark.parametrize("shape, profile, m_true", [("sphere", "line", 0.01), ("sphere", "mask", 0.03),
                                                     ("cylinder", "line", 0.03), ("cylinder", "mask", 0.01)])
def test_analytic_fit_recovers_m(shape, profile, m_true) -> None:
    _, fit = _fit(_photo(shape, m_true), shape, profile=profile)
    assert fit.m == pytest.approx(m_true, rel=0.01)
    assert 0 < fit.m_stderr < 0.01 * m_true
    assert fit.coefficients["A"] == pytest.approx(3.0, rel=0.03)


def test_diffuse_colour_does_not_bias_m() -> None:
    photo = _photo("sphere", 0.02, diffuse=0.2)
    meas, fit = _fit(photo, "sphere")
    assert meas.has_diffuse_floor and fit.background == "diffuse"
    assert fit.m == pytest.approx(0.02, rel=0.01)
    # Ignoring the floor biases the fit: the test would catch a fit that does not model it.
    _, naive = _fit(photo, "sphere", background="none")
    assert abs(naive.m / 0.02 - 1) > 3 * abs(fit.m / 0.02 - 1)


def test_absolute_amplitude_with_a_white_reference() -> None:
    white = curved.white_reference(CAP)
    photo = _photo("sphere", 0.02, amplitude=1.0 / white)
    _, fit = _fit(photo, "sphere", amplitude="absolute", white=white)
    assert fit.m == pytest.approx(0.02, rel=0.01)
    assert fit.coefficients["A"] == pytest.approx(1.0 / white)
    with pytest.raises(UrushiInputError, match="white reference"):
        _fit(photo, "sphere", amplitude="absolute")


def test_misalignment_is_reported_and_optionally_corrected() -> None:
    photo = _photo("sphere", 0.02, shift=(1.5, -1.0))
    _, fit = _fit(photo, "sphere")
    dx, dy = fit.misalignment_px
    assert dx == pytest.approx(1.5, abs=0.3) and dy == pytest.approx(-1.0, abs=0.3)
    assert any("px apart" in w for w in fit.warnings)
    _, fixed = _fit(photo, "sphere", register=True)
    assert fixed.shift_applied
    assert abs(fixed.m / 0.02 - 1) < 0.03
    assert abs(fixed.m / 0.02 - 1) < abs(fit.m / 0.02 - 1)


def test_result_dataclass_plot_and_calibration(tmp_path) -> None:
    from urushi.core.calibration import regression

    _, fit = _fit(_photo("cylinder", 0.02), "cylinder")
    assert isinstance(fit, curved.ProfileFit) and fit.profile == "line"
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.m = 1.0
    assert set(fit.coefficients) == {"A", "B", "C"} and fit.coefficients["C"] == 0.0
    assert "coef" not in fit.to_dict() and fit.to_dict()["m"] == fit.m
    res = curved.make_result(fit, method="analytic", amplitude="free", renders=2, seconds=0.1, plan={})
    assert res.amplitude_fit == fit.coefficients["A"] and res.profile == fit.profile
    d = res.to_dict()
    assert {"m", "m_stderr", "R"} <= set(d)
    # R from the paper's calibration, inverse of eq. 13: m = -0.0023 + 0.0831 R (no intervals published)
    assert d["R"] == pytest.approx((res.m + 0.0023) / 0.0831, rel=1e-3)
    R = np.linspace(0.05, 0.4, 8)
    cal = regression.fit(R, 0.001 + 0.08 * R + np.random.default_rng(0).normal(0, 1e-3, 8))
    withcal = curved.make_result(fit, method="analytic", amplitude="free", renders=2, seconds=0.1, plan={},
                                 calibration=cal)
    assert withcal.R_interval[0] < withcal.R < withcal.R_interval[1]
    out = tmp_path / "profile.png"
    curved.plot_profiles(res, out)
    import matplotlib.image

    png = matplotlib.image.imread(out)[..., :3]
    assert png.shape == (572, 704, 3)  # 6.4 × 5.2 in at 110 dpi
    r, g, b = png[..., 0], png[..., 1], png[..., 2]
    # each series is drawn: the red fit line, the black photo points, the blue residuals
    assert np.count_nonzero((r > 0.8) & (g < 0.2) & (b < 0.2)) > 200
    assert np.count_nonzero(png.max(axis=-1) < 0.1) > 200
    assert np.count_nonzero((b > 0.8) & (r < 0.2) & (g < 0.2)) > 50


def test_geometry_from_passes_recovers_visibility() -> None:
    g = shapes.exact_geometry(CAP, "sphere", 0.02, 1, (50, 50, 60, 60))
    light = CAP.light_position_m()
    to_l = light - g.position
    r2 = np.sum(to_l ** 2, axis=-1)
    dd = np.sum(g.normal * to_l, axis=-1) / np.sqrt(r2) / (np.pi * r2)
    dd[:, :5] *= 0.25                                   # a partly shadowed strip
    back = curved.geometry_from_passes(g.normal, g.position, dd, g.coverage.astype(float), CAP, 1, g.border_px)
    assert np.allclose(back.visibility[:, :5], 0.25) and np.allclose(back.visibility[:, 5:], 1.0)


def test_prepare_errors() -> None:
    with pytest.raises(UrushiInputError, match="no highlight"):
        curved.prepare(np.ones((20, 20)))
    with pytest.raises(UrushiInputError, match="no valid pixels"):
        curved.prepare(np.ones((20, 20)), np.zeros((20, 20), bool))


def _reference_samples(g, m: float, lobe: str = "beckmann") -> np.ndarray:
    """Per-sample f_s (n·l) V / r² straight from core.optics.microfacet.cook_torrance_specular."""
    from urushi.core.optics import microfacet as mf

    l, v, r2, nl = g._directions()
    fs = mf.cook_torrance_specular(g.normal, l, v, m, 1.5, distribution=lobe)
    return np.where(g.coverage, fs * np.maximum(nl, 0.0) * g.visibility / r2, 0.0)


@pytest.mark.parametrize("lobe", ["beckmann", "ggx"])
@pytest.mark.parametrize("m", [0.003, 0.02, 1.5])   # 1.5: the Smith term is far from 1
def test_specular_model_equals_cook_torrance(m, lobe) -> None:
    g = shapes.exact_geometry(CAP, "sphere", 0.02, 3, (50, 50, 70, 70))
    ref = g.pixel_mean(_reference_samples(g, m, lobe))
    assert np.max(np.abs(g.specular_model(lobe=lobe)(m) - ref)) <= 1e-12 * ref.max()


def test_curved_fit_runs_with_ggx() -> None:
    # A GGX photo: the GGX model recovers its m; the Beckmann model (the default) does not fit it as well.
    g = shapes.exact_geometry(CAP, "sphere", 0.02, 4)
    photo = 3.0 * g.specular(0.02, lobe="ggx")
    photo = photo + np.random.default_rng(1).normal(0.0, 0.003 * photo.max(), photo.shape)
    meas = curved.prepare(photo)
    local = shapes.exact_geometry(CAP, "sphere", 0.02, 4, meas.border_px)
    ggx = curved.fit_profile(meas, local.specular_model(lobe="ggx"))
    beckmann = curved.fit_profile(meas, local.specular_model())
    assert ggx.m == pytest.approx(0.02, rel=0.01) and local.specular_model(lobe="ggx").lobe == "ggx"
    assert ggx.rmse < 0.5 * beckmann.rmse
    with pytest.raises(ValueError, match="not a microfacet"):
        local.specular_model(lobe="phong")


def test_restricted_model_computes_only_its_pixels() -> None:
    model = shapes.exact_geometry(CAP, "cylinder", 0.02, 4, (50, 50, 70, 70)).specular_model()
    keep = np.zeros(model.shape_px, bool)
    keep[5:9, 2:17] = True
    full, part = model(0.01), model.restrict(keep)
    assert part.tan2_h.size < model.tan2_h.size / 3
    assert np.array_equal(part(0.01)[keep], full[keep]) and not part(0.01)[~keep].any()


def test_pixel_quadrature_is_fourth_order() -> None:
    # Box average over each pixel of a Gaussian narrower than a pixel (σ = 0.3 px), exact by erf.
    from scipy.special import erf

    n_px, c, sig = 6, 2.37, 0.3
    edges = np.arange(n_px + 1.0)
    exact = np.diff(0.5 * erf((edges - c) / (np.sqrt(2) * sig)))
    errs = {}
    for s in (4, 8):
        x = (np.arange(n_px * s) + 0.5) / s
        f = np.exp(-0.5 * ((x - c) / sig) ** 2) / (np.sqrt(2 * np.pi) * sig)
        corrected = curved.pixel_weights(n_px, s) @ f
        midpoint = f.reshape(n_px, s).mean(axis=1)
        errs[s] = np.abs(corrected - exact).max()
        assert errs[s] < 0.2 * np.abs(midpoint - exact).max()
    assert errs[4] / errs[8] > 10          # ~2⁴ = 16; the midpoint rule gives 2² = 4


def test_supersample_from_the_highlight_width_meets_its_bias() -> None:
    # m = 0.005 under 0.0246°/px is narrower than a pixel (ρ ≈ 2.2); truth: 48² samples per pixel.
    cap = capture.preset("sake-cup", width=256, height=256)
    m_true = 0.005
    meas0 = curved.prepare(shapes.exact_geometry(cap, "sphere", 0.02, 4).specular(m_true))
    x0, y0, x1, y1 = meas0.border_px
    photo = np.zeros((cap.height, cap.width))
    photo[y0:y1, x0:x1] = shapes.exact_geometry(cap, "sphere", 0.02, 48, meas0.border_px).specular(m_true)
    meas = curved.prepare(photo)
    coarse = shapes.exact_geometry(cap, "sphere", 0.02, 4, meas.border_px)
    rho = curved.pixel_footprint(coarse, m_true)
    assert 1.8 < rho < 2.6
    errors = {}
    for bias in (1e-2, 1e-3):
        s = curved.supersample_for(rho, bias)
        g = shapes.exact_geometry(cap, "sphere", 0.02, s, meas.border_px)
        fit = curved.fit_profile(meas, g.specular_model(), xatol=1e-5)
        errors[bias] = abs(fit.m / m_true - 1)
        assert errors[bias] < bias, (s, errors[bias])
    assert errors[1e-3] < errors[1e-2]


def test_interreflection_pieces() -> None:
    """issue 21: auto's choice, the rendered correction (fixed, then linear in ln m) and its noise."""
    assert curved.choose_method("auto", 2, "x: glossy")[0] == "interreflection"
    assert curved.choose_method("auto", 0, "convex")[0] == "analytic"
    assert curved.choose_method("render", 2, "x") == ("render", "--method render given")
    g = shapes.exact_geometry(CAP, "sphere", 0.02, 2, (50, 50, 70, 70))
    spec = g.specular_model()
    extra = 0.1 * spec(0.02)
    one = curved.Correction(((0.02, extra, 0.01),))
    model = curved.WithIndirect(spec, one)
    keep = np.zeros(spec.shape_px, bool)
    keep[5:10, 5:10] = True
    assert np.allclose(model(0.021), spec(0.021) + extra)
    assert np.allclose(model.restrict(keep)(0.021)[keep], model(0.021)[keep])
    assert curved.indirect_share(extra, spec(0.02)) == pytest.approx(0.1 / 1.1)
    assert one.noise(0.03) == 0.01
    # Two renders: exact at both, linear in ln m between and beyond; the noise grows when extrapolating.
    two = curved.Correction(((0.02, extra, 0.01), (0.022, 2 * extra, 0.01)))
    assert np.allclose(two(0.02), extra) and np.allclose(two(0.022), 2 * extra)
    assert np.allclose(two(0.02 * (1.1 ** 0.5)), 1.5 * extra)
    assert two.noise(0.021) < 0.01 < two.noise(0.025)
    # Renders closer than MIN_SLOPE_SPAN give no slope: the last one holds.
    close = curved.Correction(((0.02, extra, 0.01), (0.02 * 1.001, 2 * extra, 0.01)))
    assert np.allclose(close(0.025), 2 * extra)
    assert curved.converged(0.02004, 1e-6, [0.018, 0.02]) and not curved.converged(0.0201, 1e-6, [0.02])
    assert curved.converged(0.0201, 2e-4, [0.02])          # moved less than σ(m)
    # The renders' samples: the plan's where one sample scatters little, more for texture below a pixel.
    assert curved.correction_samples(np.zeros(4), 1.0, 0.01, 35) == 35
    assert curved.correction_samples(np.array([0.0, 0.32]), 1.0, 0.01, 35) == 400
    assert curved.render_noise(np.full(4, 0.04), 100) == pytest.approx(0.02)
    # The scatter of one sample within a pixel: zero for a pixel of equal sub-samples, the sub-samples'
    # variance otherwise (exact sphere, 2x2 sub-samples per pixel).
    var = spec.sample_variance(0.02)
    assert var.shape == spec.shape_px and np.all(var >= 0) and var.max() > 0
    # σ(m) grows with the rendered correction's noise, not at all without it.
    assert curved.stderr_with_render_noise(1e-4, 0.01, 0.0) == 1e-4
    assert curved.stderr_with_render_noise(1e-4, 0.01, 0.02) == pytest.approx(1e-4 * 5 ** 0.5)


def test_bracket_from_a_close_start_takes_four_evaluations_else_falls_back() -> None:
    """issue 17: the render method's search from the analytic m."""
    import math

    calls = []

    def objective(m):
        calls.append(m)
        return (math.log(m / 0.0203)) ** 2 + 0.3 * (math.log(m / 0.0203)) ** 3

    m, why = curved.bracket_log_m(objective, 0.02, curved.M_BOUNDS)
    assert why is None and len(calls) == 4 and m == pytest.approx(0.0203, rel=2e-3)
    calls.clear()
    m, why = curved.bracket_log_m(objective, 0.01, curved.M_BOUNDS)   # 70 % off: the bracket cannot hold
    assert "steps of 4 %" in why and len(calls) > 4 and m == pytest.approx(0.0203, rel=5e-3)


def test_towel_holder_shape() -> None:
    """issue 21: a closed panel with outward faces, grooves cut into the concave front, a smooth convex back."""
    from urushi.core.util.errors import UrushiInputError

    for side in ("front", "back"):
        m = shapes.towel_holder(side=side)
        v, f = m.vertices, m.faces
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        volume = np.sum(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0     # > 0: outward faces, closed
        shell = (0.066 ** 2 - 0.06 ** 2) / 2 * np.radians(60.0) * 0.12         # annulus sector × length
        grooves = 3 * 0.12 * (0.006 ** 2 * np.arccos(4 / 6) - 4e-3 * np.sqrt(0.006 ** 2 - 0.004 ** 2))
        assert volume == pytest.approx(shell - grooves, rel=0.02), side
    front = shapes.towel_holder(n_profile=101)
    centre = front.vertices[np.abs(front.vertices[:, 0]) < 1e-12, 2]
    assert sorted({round(float(z), 6) for z in centre}) == [-0.006, -0.002]   # back, centre groove bottom
    back = shapes.towel_holder(side="back", n_profile=101)
    assert back.vertices[:, 2].max() == pytest.approx(0.0, abs=1e-12)        # the convex crest at z = 0
    with pytest.raises(UrushiInputError):
        shapes.towel_holder(groove_depth=0.01)
