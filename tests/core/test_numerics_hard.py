"""Hard numerical cases of issue 11 that the owners' suites do not already cover.

Already covered elsewhere (not repeated here): microfacet finiteness over m ∈ [1e-5, 1] and the
log-domain Beckmann peak (test_microfacet.py); fit invariance to scale, offset, flips and transposes
and the narrow / wide / border refusals (test_fit.py); bit-identical merges for any frame order
(test_hdr.py); R of rotated *normals*, R ∈ [0, 1], tilted planes → R < 1e-12 (test_heightmap_properties.py);
regression with huge / tiny scales and near-collinear data against exact rationals (test_regression.py).

Added here: accuracy of the microfacet functions against a 50-digit reference (Python's ``decimal``;
mpmath is not in the environments), the fit at both ends of the valid m range, R invariant to
rotating and tilting the *height map* itself, and exact zeros for perfectly flat scans.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from urushi.core import fit, heightmap
from urushi.core.optics import microfacet as mf
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic.highlight import flat_highlight

DIGITS = 50
PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
M_RANGE = st.floats(min_value=1e-5, max_value=1.0)
#: tan²φ for φ ∈ [0, π/2): log-uniform over 1e-14 … 1e8 (φ up to 89.994°), plus exact zero.
TAN2 = st.one_of(st.just(0.0), st.floats(min_value=-14.0, max_value=8.0).map(lambda e: 10.0 ** e))


# --------------------------------------------------------------------------- 50-digit references


def _d(x: float) -> Decimal:
    return Decimal(x)  # exact: every float is a finite binary fraction


def ref_beckmann_paper(t: float, m: float) -> Decimal:
    """eq. 10 as exp(−t/m²)(1 + t)²/m² (1/cos⁴ = (1 + tan²)²), in 50 digits."""
    with localcontext() as c:
        c.prec = DIGITS
        T, M = _d(t), _d(m)
        return (-(T / (M * M))).exp() * (1 + T) ** 2 / (M * M)


def ref_ggx_paper(t: float, m: float) -> Decimal:
    """eq. 11: m²(1 + t)² / (m² + t)²."""
    with localcontext() as c:
        c.prec = DIGITS
        T, M = _d(t), _d(m)
        return M * M * (1 + T) ** 2 / (M * M + T) ** 2


def _erfc(x: Decimal) -> Decimal:
    """erfc for x ≥ 0: the Taylor series of erf below 3, Lentz's continued fraction above."""
    if x < 3:
        term, total, n = x, x, 0
        eps = Decimal(10) ** (-DIGITS - 5)
        while abs(term) > eps:
            n += 1
            term = -term * x * x / n
            total += term / (2 * n + 1)
        return 1 - 2 * total / PI.sqrt()
    # erfc(x) = exp(−x²)/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …)))), evaluated bottom-up.
    tail = x
    for k in range(400, 0, -1):
        tail = x + Decimal(k) / 2 / tail
    return (-(x * x)).exp() / PI.sqrt() / tail


def ref_smith_lambda_beckmann(t: float, m: float) -> Decimal:
    """Λ = exp(−a²)/(2a√π) − erfc(a)/2, a = 1/(m√t): the cancellation is harmless in 50 digits."""
    with localcontext() as c:
        c.prec = DIGITS + 20
        a = 1 / (_d(m) * _d(t).sqrt())
        return (-(a * a)).exp() / (2 * a * PI.sqrt()) - _erfc(a) / 2


def ref_smith_lambda_ggx(t: float, m: float) -> Decimal:
    with localcontext() as c:
        c.prec = DIGITS
        return ((1 + _d(m) ** 2 * _d(t)).sqrt() - 1) / 2


def assert_close(value: float, ref: Decimal, rel: float) -> None:
    """``value`` within ``rel`` of ``ref``; where ``ref`` underflows float64, ``value`` must too (≥ 0)."""
    assert math.isfinite(value) and value >= 0.0
    if ref < Decimal("1e-300"):
        assert value <= 1e-290
    else:
        assert abs(Decimal(value) / ref - 1) <= Decimal(rel), (value, ref)


def test_erfc_reference_itself() -> None:
    with localcontext() as c:
        c.prec = DIGITS
        for x in (0.0, 0.5, 2.0, 2.999, 3.0, 7.5):
            assert float(_erfc(_d(x))) == pytest.approx(math.erfc(x), rel=1e-14)


@settings(max_examples=300, deadline=None)
@given(t=TAN2, m=M_RANGE)
def test_ndfs_match_50_digit_references(t: float, m: float) -> None:
    # 1e-12: the exponent t/m² reaches ~700 before underflow, so its last-bit rounding costs ~1e-13.
    assert_close(float(mf.beckmann_paper(t, m)), ref_beckmann_paper(t, m), 1e-12)
    assert_close(float(mf.ggx_paper(t, m)), ref_ggx_paper(t, m), 1e-13)


@settings(max_examples=300, deadline=None)
@given(t=TAN2.filter(lambda t: t > 0), m=M_RANGE)
def test_smith_lambdas_match_50_digit_references(t: float, m: float) -> None:
    assert_close(float(mf.smith_lambda_beckmann(t, m)), ref_smith_lambda_beckmann(t, m), 1e-9)
    assert_close(float(mf.smith_lambda_ggx(t, m)), ref_smith_lambda_ggx(t, m), 1e-13)
    g1 = float(mf.smith_g1_beckmann(t, m))
    assert 0.0 <= g1 <= 1.0


@pytest.mark.parametrize("m", [1e-5, 1e-3, 0.3, 1.0])
def test_grazing_and_normal_incidence_limits(m: float) -> None:
    """φ = 0 and φ = 90° (tan² = inf): finite, non-negative, the right limits."""
    assert float(mf.beckmann_paper(0.0, m)) == pytest.approx(1.0 / m ** 2, rel=1e-15)
    assert float(mf.beckmann_paper(np.inf, m)) == 0.0
    assert float(mf.ggx_paper(np.inf, m)) == pytest.approx(m * m, rel=1e-12)  # m²(1+t)²/(m²+t)² → m²
    assert float(mf.smith_lambda_beckmann(0.0, m)) == 0.0 and float(mf.smith_g1_beckmann(0.0, m)) == 1.0
    assert float(mf.smith_lambda_beckmann(np.inf, m)) == np.inf and float(mf.smith_g1_beckmann(np.inf, m)) == 0.0
    assert float(mf.smith_g1_ggx(np.inf, m)) == 0.0
    # φ from the components of a unit half-vector at exactly 90°: no NaN from 0/0
    t = float(mf.tan2_from_components(1.0, 0.0, 0.0))
    assert t == np.inf and float(mf.beckmann_paper(t, m)) == 0.0


# --------------------------------------------------------------------------- the fit at both ends


@pytest.mark.parametrize("m,deg_per_px", [
    (1e-5, 0.0003),   # the low end of the valid range: half width ~2 px with a long lens
    (1.0, 5.0),       # the high end: a wide-angle view
])
def test_fit_recovers_m_at_both_ends_of_the_valid_range(m: float, deg_per_px: float) -> None:
    img = flat_highlight(m, width=128, height=128, deg_per_px=deg_per_px)
    res = fit.fit_flat(img, deg_per_px, compare=False)
    assert res.m == pytest.approx(m, rel=2e-3)


@pytest.mark.parametrize("m,deg_per_px,words", [
    (1e-4, 0.0246, "narrower than a pixel"),     # the paper's camera cannot resolve m = 1e-4 (0.2 px)
    (1e-5, 0.0246, "no highlight"),              # m = 1e-5 falls between the pixels: nothing to see
    (1.0, 1.0, "wider than the image"),         # nor see the whole lobe of m = 1 at 1°/px
])
def test_fit_refuses_what_the_camera_cannot_determine(m: float, deg_per_px: float, words: str) -> None:
    img = flat_highlight(m, width=128, height=128, deg_per_px=deg_per_px)
    with pytest.raises(UrushiInputError, match=words):
        fit.fit_flat(img, deg_per_px, compare=False)


# --------------------------------------------------------------------------- R of the height map


def sinusoid_field(shape: tuple[int, int], pitch: float, angle: float, seed: int = 3) -> np.ndarray:
    """A sum of plane waves in all directions (metres), sampled on a grid rotated by ``angle``."""
    rng = np.random.default_rng(seed)
    ny, nx = shape
    y, x = np.mgrid[0:ny, 0:nx].astype(np.float64) * pitch
    x, y = x - x.mean(), y - y.mean()
    c, s = math.cos(angle), math.sin(angle)
    xr, yr = c * x - s * y, s * x + c * y
    z = np.zeros(shape)
    for _ in range(12):
        direction = rng.uniform(0, 2 * math.pi)
        k = 2 * math.pi / rng.uniform(25, 60) / pitch  # wavelengths 25–60 pitches: well resolved
        amp = 0.02 / k  # slope amplitude 0.02 per wave
        z += amp * np.sin(k * (math.cos(direction) * xr + math.sin(direction) * yr) + rng.uniform(0, 2 * math.pi))
    return z


@pytest.mark.parametrize("normals", ["gradient", "plane3x3", "pca"])
def test_R_is_invariant_to_90_degree_rotations_and_flips_of_the_map(normals: str) -> None:
    z = sinusoid_field((61, 47), 2e-6, 0.0)
    pitch = (2e-6, 3e-6)
    ref = heightmap.roughness(z, pitch, normals=normals, keep_arrays=False).R
    turned = heightmap.roughness(np.rot90(z), pitch[::-1], normals=normals, keep_arrays=False).R
    flipped = heightmap.roughness(z[::-1], pitch, normals=normals, keep_arrays=False).R
    # gradient and plane3x3 use symmetric stencils: the same numbers in another order
    tol = 1e-12 if normals != "pca" else 0.02  # pca's k = 6 stencil has one diagonal: not symmetric
    assert turned == pytest.approx(ref, rel=tol) and flipped == pytest.approx(ref, rel=tol)


@settings(max_examples=8, deadline=None)
@given(angle=st.floats(0.0, math.pi / 2))
def test_R_is_invariant_to_rotating_the_surface_by_any_angle(angle: float) -> None:
    """The same continuous surface sampled at another orientation: R agrees to the sampling error."""
    ref = heightmap.roughness(sinusoid_field((96, 96), 1e-6, 0.0), 1e-6, normals="gradient", keep_arrays=False).R
    rot = heightmap.roughness(sinusoid_field((96, 96), 1e-6, angle), 1e-6, normals="gradient", keep_arrays=False).R
    assert rot == pytest.approx(ref, rel=0.03)


@settings(max_examples=15, deadline=None)
@given(tilt_x=st.floats(-1.0, 1.0), tilt_y=st.floats(-1.0, 1.0), offset=st.floats(-5e-3, 5e-3),
       normals=st.sampled_from(["pca", "gradient", "plane3x3"]))
def test_R_is_invariant_to_a_tilt_with_plane_detrend(tilt_x, tilt_y, offset, normals) -> None:
    """Slopes up to 45° and a 5 mm offset on a 40 nm relief: the plane detrend removes them."""
    z = sinusoid_field((40, 40), 2e-6, 0.0)
    y, x = np.mgrid[0:40, 0:40] * 2e-6
    ref = heightmap.roughness(z, 2e-6, normals=normals, keep_arrays=False).R
    tilted = heightmap.roughness(z + offset + tilt_x * x + tilt_y * y, 2e-6, normals=normals, keep_arrays=False).R
    # the 5 mm offset costs log10(5e-3 / 4e-8) ≈ 5 of float64's 16 digits
    assert tilted == pytest.approx(ref, rel=1e-6)


@pytest.mark.parametrize("value", [0.0, 1e-3, -2.5, 9.0])
@pytest.mark.parametrize("normals", ["pca", "gradient", "plane3x3"])
def test_perfectly_flat_scan_gives_exactly_zero(value: float, normals: str) -> None:
    res = heightmap.roughness(np.full((9, 11), value), 2e-6, normals=normals, keep_arrays=False)
    assert res.R == 0.0 and res.Sdq == 0.0 and res.asin_R_deg == 0.0
    assert res.R_noise_corrected in (0.0, None)


@settings(max_examples=20, deadline=None)
@given(amp=st.floats(1e-18, 1e-12), seed=st.integers(0, 1000))
def test_R_tends_to_zero_without_going_negative_or_nan(amp: float, seed: int) -> None:
    """Relief of an atom's width or less: R ≥ 0, finite, and shrinking with the relief."""
    z = amp * np.random.default_rng(seed).standard_normal((12, 12))
    res = heightmap.roughness(z, 2e-6, detrend="plane", keep_arrays=False)
    assert 0.0 <= res.R <= 10 * amp / 2e-6 and math.isfinite(res.Sdq)
