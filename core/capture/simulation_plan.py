"""The simulation plan: which light-transport effects a capture needs, as explicit data.

A photo of a highlight measures one thing, the specular lobe of the surface under one
light. Rendering it with every effect on (12 bounces, caustics, denoiser, Gaussian filter,
the whole frame) costs time and adds noise and bias that the fit would mistake for
roughness. :func:`make_plan` decides, from the scene and the measurement, what to simulate
and records *why* for every decision (``reasons``); ``addon.render.apply_plan`` configures
Cycles from it, and the CLI prints it with ``--json``.

Decisions
---------
* **Bounces.** One light + a convex object: a camera ray that hits the object sees the
  light directly or not at all, so direct light only (0 bounces). If any face's mirror
  direction (of the view or the light direction) hits the mesh again, light can reach the
  camera via a second glossy reflection (grooves, the inside of a cup or bowl): glossy
  bounces on — decided by the faces the camera sees inside the fit border when one is given
  (:func:`mirror_paths`), since paths elsewhere do not change the fitted pixels.
* **Diffuse** only where the measured profile has a diffuse floor (the material keeps its
  diffuse term and the fit models it); otherwise the material is purely specular.
* **Caustics, volumes, transparency, subsurface, transmission**: off, a dielectric
  coating seen in reflection has none of them.
* **Denoiser, motion blur**: off (a denoiser smooths the lobe, i.e. biases m upward).
* **Pixel filter**: box of 1 px, which is what a camera pixel integrates (Cycles' default,
  a 1.5 px Blackman–Harris, widens the highlight).
* **Passes**: Combined for fitting; Normal, Position and Diffuse Direct (light visibility)
  for the analytic method's one geometry render.
* **Render border**: the highlight's bounding box plus a margin.
* **Light radius**: the capture's (0 = point light).
* **Samples** from a noise target: the single-sample variance of a pixel is estimated from
  the image gradient (sub-pixel position and light-sample jitter, see
  :func:`single_sample_variance`), and ``spp = ⌈max σ² / (τ · peak)²⌉``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from .description import Capture
from ..util.errors import UrushiInputError
from .mesh import Mesh
from .mirror_paths import MirrorPaths, mirror_interreflection_fraction, mirror_paths, project_to_pixels  # noqa: F401
from .raycast import RayCaster
from ..util.results import ResultMixin

#: Glossy bounces used when the plan finds glossy interreflection (two wall-to-wall hits
#: cover a groove seen from above; a third changes the grooved test scene by < 0.1 %).
INTERREFLECTION_GLOSSY_BOUNCES = 2

#: Bounces of every kind in :func:`all_effects_plan`, the reference "simulate everything".
ALL_EFFECTS_BOUNCES = 12

GEOMETRY_PASSES: tuple[str, ...] = ("combined", "normal", "position", "diffuse_direct")


@dataclass(frozen=True)
class SimulationPlan(ResultMixin):
    """How Cycles renders one capture; every decision has its reason in ``reasons``.

    Attributes
    ----------
    max_bounces, diffuse_bounces, glossy_bounces, transmission_bounces, volume_bounces, transparent_bounces
        Cycles' light-path limits.
    caustics_reflective, caustics_refractive
        Cycles' caustics switches.
    diffuse
        Whether the object's material keeps a diffuse (base colour) term.
    denoise, motion_blur
        Always False in a measurement plan.
    pixel_filter, filter_width_px
        Cycles' pixel filter (``BOX``) and its width [px].
    passes
        Render passes to write (``combined``, ``normal``, ``position``, ``diffuse_direct``).
    border_px
        ``(x0, y0, x1, y1)`` pixel rectangle to render (row 0 at the top, x1/y1 exclusive),
        or None for the whole frame.
    light_radius_m
        Sphere-light radius [m]; 0 = point light.
    samples
        Samples per pixel.
    noise_target
        Target standard deviation of a pixel, relative to the highlight peak.
    concave_fraction
        Fraction of tested faces whose mirror directions hit the mesh again.
    reasons
        Decision name → one sentence explaining it.
    """

    max_bounces: int
    diffuse_bounces: int
    glossy_bounces: int
    transmission_bounces: int
    volume_bounces: int
    transparent_bounces: int
    caustics_reflective: bool
    caustics_refractive: bool
    diffuse: bool
    denoise: bool
    motion_blur: bool
    pixel_filter: str
    filter_width_px: float
    passes: tuple[str, ...]
    border_px: Optional[tuple[int, int, int, int]]
    light_radius_m: float
    samples: int
    noise_target: float
    concave_fraction: float
    reasons: dict = field(default_factory=dict)

    def with_changes(self, **changes) -> "SimulationPlan":
        """A copy with fields changed (e.g. more samples, other passes)."""
        import dataclasses

        return dataclasses.replace(self, **changes)


def single_sample_variance(image: np.ndarray, capture: Capture) -> np.ndarray:
    """Per-pixel variance of one Cycles sample of a box-filtered pixel, from the image gradient.

    A sample lands uniformly in the pixel (variance 1/12 px² per axis) and, for a sphere
    light, on a uniformly chosen point of the light's disc (variance r²/4 per axis, r the
    disc's radius in image pixels of the mirror image, ``r_l / ((d_c + d_l) tan(deg_per_px))``,
    which is exact for a flat mirror and an upper bound on a convex one). To first order the
    sample's value varies with the image gradient, so ``σ² ≈ |∇I|² (1/12 + r²/4)``.

    Parameters
    ----------
    image
        (H, W) prediction of the pixel values (e.g. the analytic model at a first guess of m).
    capture
        The capture (light radius and distances).
    """
    img = np.asarray(image, dtype=np.float64)
    gy, gx = np.gradient(img)
    r_px = capture.light_radius_m / ((capture.camera_distance_mm + capture.light_distance_mm) * 1e-3
                                     * math.tan(math.radians(capture.effective_deg_per_px())))
    return (gx * gx + gy * gy) * (1.0 / 12.0 + 0.25 * r_px * r_px)


def samples_for_noise(variance: np.ndarray | float, peak: float, noise_target: float,
                      min_samples: int = 4, max_samples: int = 4096) -> int:
    """Samples per pixel so that the worst pixel's standard deviation is ``noise_target · peak``.

    ``spp = ⌈max σ² / (τ peak)²⌉`` for independent samples (Cycles' stratified samples do
    better, so this is a safe upper bound), clamped to [min_samples, max_samples].
    """
    if not 0 < noise_target < 1:
        raise UrushiInputError(f"noise target {noise_target}: must lie in (0, 1) (relative to the peak)")
    if not peak > 0:
        raise UrushiInputError("the predicted highlight has no positive peak; check the geometry (is the highlight in view?)")
    worst = float(np.max(variance))
    spp = math.ceil(worst / (noise_target * peak) ** 2)
    return int(min(max(spp, min_samples), max_samples))


def border_from_mask(mask: np.ndarray, margin_px: int = 4) -> tuple[int, int, int, int]:
    """Bounding box ``(x0, y0, x1, y1)`` of a boolean mask (row 0 at the top) grown by a margin."""
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        raise UrushiInputError("the highlight mask is empty; lower the threshold or check the image")
    h, w = mask.shape
    return (max(0, int(xs.min()) - margin_px), max(0, int(ys.min()) - margin_px),
            min(w, int(xs.max()) + 1 + margin_px), min(h, int(ys.max()) + 1 + margin_px))


def make_plan(capture: Capture, mesh: Optional[Mesh] = None, *, concave: Optional[bool] = None,
              has_diffuse_floor: bool = False, noise_target: float = 0.01,
              variance: Optional[np.ndarray] = None, peak: Optional[float] = None,
              highlight_sigma_px: float = 3.0, border_px: Optional[Sequence[int]] = None,
              geometry_passes: bool = False, caster: Optional[RayCaster] = None) -> SimulationPlan:
    """Decide what Cycles must simulate for this capture and measurement (see module docstring).

    Parameters
    ----------
    capture
        The capture description.
    mesh
        The object (for the concavity test); or give ``concave`` directly (an existing
        Blender object, or to override).
    has_diffuse_floor
        Whether the measured profile has a diffuse floor around the highlight.
    noise_target
        Target per-pixel standard deviation relative to the highlight peak.
    variance, peak
        Per-pixel single-sample variance (:func:`single_sample_variance`) and the peak of
        the predicted image. Without them a Gaussian highlight of ``highlight_sigma_px`` is
        assumed (max gradient ``e^-1/2 / σ`` of the peak).
    border_px
        ``(x0, y0, x1, y1)`` render region around the highlight, or None for the whole frame.
    geometry_passes
        Also write Normal, Position and Diffuse Direct (the analytic method's geometry render).
    caster
        Ray queries against ``mesh`` for the concavity test (:func:`mirror_paths`); default a NumPy BVH.
    """
    reasons: dict[str, str] = {}
    concave, fraction, glossy = _glossy_bounces(capture, mesh, concave, border_px, caster, reasons)
    diffuse_bounces = 0
    reasons["diffuse"] = ("the profile has a diffuse floor: the material keeps its diffuse term and the fit "
                          "models it" if has_diffuse_floor else
                          "no diffuse floor in the profile: purely specular material, no diffuse term")
    if has_diffuse_floor and concave:
        diffuse_bounces = 1
        reasons["diffuse"] += "; concave and diffuse, so 1 diffuse bounce for the light the walls exchange"
    reasons["caustics"] = "a reflecting dielectric coating has no caustic paths worth their noise: off"
    reasons["volumes_transparency_transmission"] = "opaque coating seen in reflection: 0 bounces, off"
    reasons["denoise"] = "a denoiser smooths the lobe (biases m upwards): off"
    reasons["motion_blur"] = "static capture: off"
    reasons["pixel_filter"] = ("box of 1 px integrates exactly what a camera pixel does; "
                               "Cycles' default 1.5 px Blackman-Harris would widen the highlight")
    passes = GEOMETRY_PASSES if geometry_passes else ("combined",)
    reasons["passes"] = ("Combined for the fit, Normal/Position/Diffuse Direct for the analytic geometry"
                         if geometry_passes else "only Combined: the fit compares pixel values")
    border = _render_border(capture, border_px, reasons)
    reasons["light_radius"] = ("point light, as in the capture" if capture.light_radius_mm == 0 else
                               f"sphere light of radius {capture.light_radius_mm:g} mm, as in the capture")
    samples = _samples(variance, peak, noise_target, highlight_sigma_px, reasons)
    return SimulationPlan(
        max_bounces=max(glossy, diffuse_bounces), diffuse_bounces=diffuse_bounces, glossy_bounces=glossy,
        transmission_bounces=0, volume_bounces=0, transparent_bounces=0,
        caustics_reflective=False, caustics_refractive=False, diffuse=has_diffuse_floor,
        denoise=False, motion_blur=False, pixel_filter="BOX", filter_width_px=1.0, passes=passes,
        border_px=border, light_radius_m=capture.light_radius_m, samples=samples, noise_target=noise_target,
        concave_fraction=fraction, reasons=reasons)


def _glossy_bounces(capture: Capture, mesh: Optional[Mesh], concave: Optional[bool],
                    border_px: Optional[Sequence[int]], caster: Optional[RayCaster],
                    reasons: dict[str, str]) -> tuple[bool, float, int]:
    """(concave, fraction of tested faces with a mirror path, glossy bounces), with the reason."""
    if concave is None:
        if mesh is None:
            raise UrushiInputError("the plan needs the mesh or an explicit `concave` flag to decide on bounces")
        found = mirror_paths(mesh, capture.camera_position_m(), capture.light_position_m(), capture=capture,
                             border_px=border_px, caster=caster)
        fraction = found.fraction
        how = (f"{found.hits} of {found.tested} lit, visible faces tested ({100 * fraction:.1f} %) reflect the view "
               "or light direction onto the mesh")
        if border_px is not None and found.tested_in_border:
            # Paths outside the fitted region do not change the photo the fit sees.
            concave = found.hits_in_border > 0
            how += f", {found.hits_in_border} of the {found.tested_in_border} inside the fit border"
        else:
            concave = found.hits > 0
    else:
        fraction = float("nan")
        how = "concavity given by the caller"
    if concave:
        glossy = INTERREFLECTION_GLOSSY_BOUNCES
        reasons["bounces"] = (f"{how}: light reaches the camera via a second glossy reflection, "
                              f"so {glossy} glossy bounces")
    elif fraction > 0.0:
        glossy = 0
        reasons["bounces"] = (f"{how}: the second glossy reflections land outside the fitted region, "
                              "so 0 bounces (direct light only)")
    else:
        glossy = 0
        reasons["bounces"] = (f"{how}: one light and a convex object, every visible path is direct, "
                              "so 0 bounces (direct light only)")
    return bool(concave), fraction, glossy


def _render_border(capture: Capture, border_px: Optional[Sequence[int]],
                   reasons: dict[str, str]) -> Optional[tuple[int, int, int, int]]:
    """The checked render region around the highlight (None: the whole frame), with the reason."""
    if border_px is not None:
        bx = tuple(int(b) for b in border_px)
        if not (0 <= bx[0] < bx[2] <= capture.width and 0 <= bx[1] < bx[3] <= capture.height):
            raise UrushiInputError(f"render border {bx} lies outside the {capture.width} x {capture.height} image")
        frac = (bx[2] - bx[0]) * (bx[3] - bx[1]) / (capture.width * capture.height)
        reasons["border"] = f"render only the highlight's box {bx} ({100 * frac:.1f} % of the frame)"
        return bx  # type: ignore[return-value]
    reasons["border"] = "highlight position unknown: whole frame"
    return None


def _samples(variance: Optional[np.ndarray], peak: Optional[float], noise_target: float, highlight_sigma_px: float,
             reasons: dict[str, str]) -> int:
    """Samples per pixel for the noise target, from the predicted variance or a Gaussian highlight."""
    if variance is not None and peak is not None:
        samples = samples_for_noise(variance, peak, noise_target)
        worst = math.sqrt(float(np.max(variance))) / peak
        reasons["samples"] = (f"worst single-sample std {worst:.3g} of the peak (image gradient x pixel and light "
                              f"jitter) for a target {noise_target:g}: {samples} spp")
    else:
        g = math.exp(-0.5) / highlight_sigma_px
        var = g * g * (1.0 / 12.0)
        samples = samples_for_noise(var, 1.0, noise_target)
        reasons["samples"] = (f"no prediction yet: a Gaussian highlight of sigma {highlight_sigma_px:g} px "
                              f"(max gradient {g:.3g} of the peak per px) for a target {noise_target:g}: {samples} spp")
    return samples


def all_effects_plan(capture: Capture, samples: int, *, diffuse: bool = False) -> SimulationPlan:
    """The reference "simulate everything": 12 bounces of every kind, caustics on, the whole frame.

    The material (``diffuse``) and the pixel filter (box, 1 px) stay those of the
    measurement, because they describe the object and the camera, not light transport;
    so the difference between this and a plan's render is what the plan switched off.
    """
    b = ALL_EFFECTS_BOUNCES
    return SimulationPlan(
        max_bounces=b, diffuse_bounces=b, glossy_bounces=b, transmission_bounces=b, volume_bounces=b,
        transparent_bounces=b, caustics_reflective=True, caustics_refractive=True, diffuse=diffuse,
        denoise=False, motion_blur=False, pixel_filter="BOX", filter_width_px=1.0,
        passes=("combined",), border_px=None, light_radius_m=capture.light_radius_m, samples=samples,
        noise_target=float("nan"), concave_fraction=float("nan"),
        reasons={"all": "reference render: every light path up to 12 bounces and caustics, whole frame"})
