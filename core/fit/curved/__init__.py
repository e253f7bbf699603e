"""Beckmann roughness m from a photo of a curved object (paper §6.2), two ways.

The paper renders the scanned object with varying m and keeps the m whose highlight
profile, taken orthogonally to the highlight line (Fig. 19), matches the photo. Here:

``render`` (the paper's method)
    A bounded Brent search (golden section with parabolic steps) on log m; every
    evaluation is one Cycles render (``render_fn(m)``, supplied by ``addon``). Every
    render's m and error are reported.
``analytic``
    The geometry is rendered once (shading normals, positions and light visibility per
    sub-pixel sample, :class:`Geometry`); the Cook–Torrance specular term (eq. 14,
    :func:`urushi.core.optics.microfacet.cook_torrance_specular`) is then evaluated in numpy for
    any m, box-averaged over each pixel, and fitted with the same search; one full render
    at the final m verifies it (done by the caller, compared by :func:`verify`).

Both fit ``photo ≈ A · S(m) + B · L + C`` on the fit region, where S is the specular
image, L the Lambertian image of the same scene (the diffuse colour around the highlight,
so that it cannot bias m) and C an optional offset; for each m the linear coefficients
come in closed form (variable projection, :mod:`urushi.core.fit.varpro`, the flat fit's
estimator), so the search is 1-D. ``amplitude="free"`` (default)
fits A, so any linear HDR photo works; ``"absolute"`` fixes A to the photo's units when it
was normalized by a white Lambertian reference (``A = 1 / L_white``, :func:`white_reference`).

Pixel values of the model are in the units of a Cycles render whose point light has
radiant intensity 1 W/sr (``addon.scenes.LIGHT_POWER_W``): ``L = f_s (n·l) V / r²``.

The package, by job: :mod:`.quadrature` (sub-pixel samples → pixel averages),
:mod:`.geometry` (one render's normals, positions, visibility), :mod:`.specular` (the
specular image as a function of m), :mod:`.interreflection` (the rendered indirect term of
concave objects and the ``auto`` method choice), :mod:`.measurement` (the photo, its fit region and
profile), :mod:`.search` (the 1-D fit), :mod:`.result` (:class:`CurvedFit`) and
:mod:`.plot`. ``from urushi.core.fit import curved; curved.X`` reaches every public name.
"""

from .geometry import Geometry, geometry_from_passes, white_reference
from .interreflection import (INDIRECT_RERENDER, INDIRECT_ROUNDS, Correction, WithIndirect, choose_method, converged,
                              correction_samples,
                              indirect_share, render_noise, stderr_with_render_noise)
from .measurement import (LUMA, PROFILES, Measurement, ProfileSampler, highlight_centre, luminance,
                          make_sampler, prepare)
from .plot import plot_profiles
from .quadrature import QUADRATURE_BIAS_K, pixel_footprint, pixel_weights, supersample_for
from .result import METHODS, CurvedFit, RenderRecord, calibration_R, make_result, verify
from .search import (AMPLITUDES, BACKGROUNDS, BRACKET_STEP, M_BOUNDS, Evaluation, ProfileFit, bracket_log_m,
                     fit_profile, search_log_m)
from .specular import SpecularModel

__all__ = ["AMPLITUDES", "BACKGROUNDS", "BRACKET_STEP", "INDIRECT_RERENDER", "INDIRECT_ROUNDS", "LUMA", "METHODS",
           "M_BOUNDS", "PROFILES", "QUADRATURE_BIAS_K", "Correction", "CurvedFit", "Evaluation", "Geometry",
           "Measurement", "ProfileFit", "ProfileSampler", "RenderRecord", "SpecularModel", "WithIndirect",
           "choose_method", "converged", "correction_samples", "indirect_share", "render_noise", "stderr_with_render_noise",
           "bracket_log_m", "calibration_R", "fit_profile", "geometry_from_passes", "highlight_centre", "luminance",
           "make_result", "make_sampler", "pixel_footprint", "pixel_weights", "plot_profiles", "prepare",
           "search_log_m", "supersample_for", "verify", "white_reference"]
