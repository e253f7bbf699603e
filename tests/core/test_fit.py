"""fit_flat against synthetic images rendered from the exact forward model (known truth)."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from urushi.core import fit
from urushi.core.util.errors import UrushiInputError
from urushi.core.fit import model as fm
from urushi.core.synthetic.highlight import flat_highlight

DEG = 0.0246
PAPER_M = [0.0015, 0.002222, 0.00287, 0.011236, 0.03]
LIGHT = 0.004  # 4 mm LED at 1160 mm


@functools.lru_cache(maxsize=None)
def image(m, size=512, **kw):
    return flat_highlight(m, width=size, height=size, deg_per_px=DEG, **dict(kw))


def cached(m, size=512, **kw):
    return image(m, size, **{k: (tuple(v) if isinstance(v, list) else v) for k, v in kw.items()})


def rel(a, b):
    return abs(a / b - 1)


@pytest.mark.parametrize("m", PAPER_M)
def test_recovers_m_noiseless_and_grid(m):
    res = fit.fit_flat(cached(m), DEG, compare=False)
    assert rel(res.m, m) < 0.005, res.m
    assert abs(res.grid.grid_i - 1 / m) <= 1.0
    assert res.m_stderr < 0.005 * m and res.grid.refined


@pytest.mark.parametrize("m", PAPER_M)
def test_recovers_m_with_noise_and_offset(m):
    img = cached(m, amplitude=1.0, offset=0.002 / m**2, noise_rel=0.003, seed=7)
    res = fit.fit_flat(img, DEG, offset=True, compare=False)
    assert rel(res.m, m) < 0.005, res.m
    # the standard error is honest: the error is within a few σ
    assert abs(res.m - m) < 5 * res.m_stderr + 1e-4 * m
    assert abs(res.linear.offset - 0.002 / m**2) < 5 * res.linear.offset_stderr


@pytest.mark.parametrize("m", [0.0015, 0.00287, 0.011236])
def test_light_model_within_one_percent_and_bias_reported_without(m):
    img = cached(m, light_radius_m=LIGHT)
    on = fit.fit_flat(img, DEG, distance_m=1.16, light_radius_m=LIGHT, compare=False)
    assert on.setup.light_model and rel(on.m, m) < 0.01, on.m
    off = fit.fit_flat(img, DEG, distance_m=1.16, light_radius_m=LIGHT, light_model=False, compare=False)
    assert not off.setup.light_model and off.light_bias_estimate > 0
    assert any("light model off" in w for w in off.warnings)
    assert off.m > on.m  # the blur widens the lobe: m biased high
    if m < 0.003:
        assert rel(off.m, m) > 0.05  # large bias for the narrow lobes, as the issue warns


def test_grid_only_is_one_over_i_and_full_grid_agrees():
    img = cached(0.00287)
    g = fit.fit_flat(img, DEG, refine=False, compare=False)
    assert g.m == 1.0 / g.grid.grid_i and not g.grid.refined
    full = fit.fit_flat(img, DEG, refine=False, compare=False, grid_full=True)
    assert full.grid.grid_i == g.grid.grid_i
    assert full.grid.curve_i.size > 100 and full.grid.E_min == pytest.approx(full.grid.curve_E.min())


def test_invariances():
    base = np.asarray(cached(0.00287, size=256, offset=0.0).rgb)[..., 0].astype(np.float64)
    ref = fit.fit_flat(base, DEG, offset=True, compare=False).m
    variants = {"scaled": 1000.0 * base, "shifted": base + 37.0, "flip_lr": base[:, ::-1],
                "flip_ud": base[::-1], "transposed": base.T}
    for name, img in variants.items():
        m = fit.fit_flat(np.ascontiguousarray(img), DEG, offset=True, compare=False).m
        assert rel(m, ref) < 1e-6, name


def test_paper_amplitude_absolute_eq10():
    img = cached(0.002222)  # amplitude 1: the image is eq. 10 itself
    res = fit.fit_flat(img, DEG, amplitude="paper", compare=False)
    assert res.linear.amplitude == 1.0 and res.linear.amplitude_stderr is None
    assert rel(res.m, 0.002222) < 0.005


def test_physical_amplitude_gives_f0():
    img = cached(0.00287, size=256, physical=True, amplitude=0.04, ior=1.5)
    res = fit.fit_flat(img, DEG, amplitude="physical", compare=False)
    assert rel(res.m, 0.00287) < 0.005
    assert res.linear.implied_f0 == pytest.approx(0.04, rel=0.005)
    assert res.linear.implied_ior == pytest.approx(1.5, rel=0.005)


def test_variance_weights_and_invalid_pixels():
    m = 0.00287
    img = cached(m, noise_gain=2e-3 / m**2, noise_rel=1e-4, seed=3, clip=0.8 / m**2)
    assert not img.valid.all()
    res = fit.fit_flat(img, DEG, compare=False)
    assert res.data.weighted_by_variance
    assert rel(res.m, m) < 0.005
    assert 0.6 < res.linear.chi2_reduced < 1.6
    assert res.data.n_pixels < np.pi * res.region.fit_radius_px**2  # the clipped core was left out


def test_direct_2d_fit():
    res = fit.fit_flat(cached(0.00287, light_radius_m=LIGHT), DEG, light_radius_m=LIGHT, method="2d", compare=False)
    assert res.method == "2d" and rel(res.m, 0.00287) < 0.01
    assert res.data.n_points == res.data.n_pixels > 500


def test_tilted_sample_and_offset_light():
    tilted = cached(0.00287, normal=(0.002, -0.001, 1.0))
    res = fit.fit_flat(tilted, DEG, compare=False)
    assert abs(res.region.peak_x - 255.5) > 3 and rel(res.m, 0.00287) < 0.005
    pos = (0.03, 0.0, 1.16)
    side = cached(0.00287, light_position_m=pos)
    res2 = fit.fit_flat(side, DEG, light_position_m=pos, compare=False)
    assert rel(res2.m, 0.00287) < 0.005


def test_model_comparison_prefers_the_true_model():
    b = fit.fit_flat(cached(0.011236, size=256), DEG).comparison
    g = fit.fit_flat(cached(0.011236, size=256, model="ggx"), DEG).comparison
    aic = lambda rows: {r["model"]: r["delta_aic"] for r in rows}  # noqa: E731
    # GGX's long tail is told apart; Phong with θ = 2φ equals Beckmann to O(m²) near the peak,
    # so on noiseless Beckmann data the two tie (ΔAIC < 2) and either may come first.
    assert aic(b)["beckmann"] < 2.0 and aic(b)["ggx"] > 100 and aic(b)["gaussian"] > 10
    assert aic(g)["ggx"] == 0.0 and aic(g)["beckmann"] > 100
    assert {r["model"] for r in b} == set(fm.MODELS)


def test_fit_ggx_model_and_phong():
    res = fit.fit_flat(cached(0.011236, size=256, model="ggx"), DEG, model="ggx", compare=False)
    assert res.model == "ggx" and rel(res.m, 0.011236) < 0.005
    ph = fit.fit_flat(cached(0.011236, size=256), DEG, model="phong", compare=False)
    assert ph.grid.grid_i is None and ph.m == pytest.approx(0.5 / 0.011236**2, rel=0.1)


def test_input_forms_and_exr_round_trip(tmp_path):
    img = cached(0.00287, size=256)
    ref = fit.fit_flat(img, DEG, compare=False).m
    rgba = img.rgba()
    assert rel(fit.fit_flat(rgba, DEG, compare=False).m, ref) < 1e-9
    assert rel(fit.fit_flat(rgba[..., 1], DEG, compare=False).m, ref) < 1e-9
    path = img.write(tmp_path / "flat.exr")
    res = fit.fit_flat(path, DEG)
    assert rel(res.m, ref) < 1e-6
    d = json.loads(json.dumps(res.to_dict()))
    assert {"m", "m_stderr", "rmse", "grid_i", "E_min", "comparison"} <= set(d)
    assert "profile" not in d and "grid_curve_E" not in d
    # The grouped result flattens to the fit-flat --json keys of before the grouping, in their order.
    assert list(d) == JSON_KEYS
    assert d["grid_i"] == res.grid.grid_i and d["hwhm_px"] == res.region.hwhm_px and d["channel"] == res.setup.channel


JSON_KEYS = ["m", "m_stderr", "rmse", "E_min", "grid_i", "grid_m", "refined", "model", "amplitude_mode", "amplitude",
             "amplitude_stderr", "offset", "offset_stderr", "implied_f0", "implied_ior", "chi2_reduced", "method",
             "n_points", "n_pixels", "weighted_by_variance", "peak_x", "peak_y", "peak_source", "hwhm_px",
             "fit_radius_px", "deg_per_px", "distance_m", "light_radius_m", "light_model", "footprint", "quadrature",
             "channel", "comparison", "light_bias_estimate", "warnings"]


@pytest.mark.parametrize("case,match", [
    ("noise", "no highlight"), ("border", "border"), ("narrow", "narrower than a pixel"), ("wide", "wider than the image"),
])
def test_refuses_data_that_cannot_determine_m(case, match):
    rng = np.random.default_rng(0)
    if case == "noise":
        img = rng.normal(1.0, 0.1, (128, 128))
    elif case == "border":
        img = np.asarray(cached(0.00287, size=128, normal=(0.025, 0.0, 1.0)).rgb)
    elif case == "narrow":
        img = np.asarray(cached(1e-4, size=128).rgb)
    else:
        img = np.asarray(cached(0.2, size=128).rgb)
    with pytest.raises(UrushiInputError, match=match):
        fit.fit_flat(img, DEG, compare=False)


def test_bad_options_are_input_errors():
    img = np.asarray(cached(0.00287, size=128).rgb)
    for kw in ({"amplitude": "x"}, {"model": "cook"}, {"method": "3d"}, {"channel": "Z"},
               {"amplitude": "physical", "model": "phong"}, {"weights": "variance"}):
        with pytest.raises(UrushiInputError):
            fit.fit_flat(img, DEG, **kw)
    with pytest.raises(UrushiInputError):
        fit.fit_flat(img, -1.0)


@settings(max_examples=60, deadline=None)
@given(m=st.floats(1e-5, 1.0), radius=st.sampled_from([0.0, 0.004, 0.02]), rho=st.floats(0.0, 400.0),
       model=st.sampled_from(fm.MODELS))
def test_forward_model_finite_everywhere(m, radius, rho, model):
    cap = fm.FlatGeometry(512, 512, DEG, 1.16, radius)
    quad = fm.quadrature_orders(m / math.sqrt(2) / cap.rad_per_px, cap.light_blur_px(), True, radius > 0)
    t = fm.build_tables(cap, np.array([255.5 + rho]), np.array([255.5]), (0, 0, 1), quad,
                        physical=model in ("beckmann", "ggx"))
    p = float(fm.width_to_param(model, m))
    val, dval = fm.evaluate(model, t, p, physical=model in ("beckmann", "ggx"), with_derivative=True)
    assert np.all(np.isfinite(val)) and np.all(val >= 0) and np.all(np.isfinite(dval))


PAPER_GRID = dict(amplitude="paper", refine=False, footprint=False, compare=False)


@pytest.mark.parametrize("i_paper", [349, 89, 437])
def test_paper_grid_procedure_reproduces_the_papers_i(i_paper):
    """docs/fit.md: --amplitude paper --grid-only --no-footprint is the paper's eq. 12 procedure."""
    m = 1.0 / i_paper
    own_model = cached(m, 256, footprint=False)          # the paper's model: the lobe at pixel centres
    assert fit.fit_flat(own_model, DEG, **PAPER_GRID).grid.grid_i == i_paper
    assert 1e-4 < rel(fit.fit_flat(own_model, DEG, compare=False).m, m) < 4e-3   # the default differs
    camera = cached(m, 256)                              # pixel-area integration
    assert rel(fit.fit_flat(camera, DEG, compare=False).m, m) < 5e-4
    assert abs(fit.fit_flat(camera, DEG, **PAPER_GRID).grid.grid_i - i_paper) <= 1


def test_paper_grid_procedure_is_biased_by_a_finite_light():
    m = 1.0 / 437
    img = cached(m, light_radius_m=LIGHT, noise_rel=0.002, seed=1)
    paper = fit.fit_flat(img, DEG, light_radius_m=LIGHT, light_model=False, **PAPER_GRID)
    default = fit.fit_flat(img, DEG, light_radius_m=LIGHT, compare=False)
    assert rel(default.m, m) < 1e-3 and paper.m / m - 1 > 0.10
