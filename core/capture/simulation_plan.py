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
from .raycast import RayCaster, make_caster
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


def _unit_normals(tri: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals of (F, 3, 3) triangles from their corner order (0 for degenerate ones)."""
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1, keepdims=True)
    return np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)


def _candidate_faces(mesh: Mesh, rel_tol: float = 1e-3, max_vertices: int = 1500,
                     max_hull_points: int = 8192, max_faces: int = 65_536) -> np.ndarray:
    """Faces whose mirror rays might hit the mesh: off the convex hull, or on it but facing inwards.

    A face on the hull whose normal points out of the hull cannot send a ray back onto the
    mesh (the whole mesh lies behind its plane). Faces with a vertex inside the hull by more
    than ``rel_tol`` of the size, and hull faces that face the hull's inside (the visible side
    of an open bowl: every vertex of a hemisphere is on its hull, issue 21), are candidates.
    Interreflection is scale-free (a 0.2 mm V-groove on a 16 cm plate reflects like a 2 cm
    one), so the size is capped by the mesh's own detail: 20 × the median shortest edge of
    a face; a scanner's noise, well below its edge length, stays below the tolerance.
    The ray test uses a few hundred candidates, so a mesh of more than ``max_faces`` faces is
    judged on a seeded subset of them (a scan of 1 M faces: 65k, 16× less work).
    """
    from scipy.spatial import ConvexHull, QhullError

    v = mesh.vertices
    rng = np.random.default_rng(0)
    faces = np.arange(mesh.n_faces) if mesh.n_faces <= max_faces else \
        np.sort(rng.choice(mesh.n_faces, max_faces, replace=False))
    corners = mesh.faces[faces]
    tri = v[corners]
    shortest = np.min(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    size = min(float(np.linalg.norm(np.ptp(v, axis=0))), 20.0 * float(np.median(shortest)))
    # A scan's hull has as many facets as it has vertices (a 1 M-face cup: 500k): the hull of a seeded
    # subset (with each axis' extremes) lies inside the true one and decides the same at scanner detail.
    pool = np.arange(len(v)) if len(v) <= max_hull_points else np.unique(np.concatenate(
        [rng.choice(len(v), max_hull_points, replace=False), np.argmin(v, axis=0), np.argmax(v, axis=0)]))
    centred = v[pool] - v[pool].mean(axis=0)
    if np.linalg.svd(centred, compute_uv=False)[-1] <= rel_tol * size * math.sqrt(len(pool)):
        return np.zeros(0, dtype=np.int64)  # (nearly) planar: a flat sample is convex
    try:
        hull = ConvexHull(v[pool])
    except QhullError:
        return np.zeros(0, dtype=np.int64)
    # Hull vertices are on the hull; test a seeded subset of the others (enough to decide,
    # and the ray test only needs some of the concave faces).
    on_hull = pool[hull.vertices]
    off_hull = np.zeros(len(v), dtype=bool)
    off_hull[corners] = True  # the vertices of the faces judged
    off_hull[on_hull] = False
    others = np.flatnonzero(off_hull)
    if others.size > max_vertices:
        others = rng.choice(others, max_vertices, replace=False)
    depth = np.concatenate([-np.max(v[k] @ hull.equations[:, :3].T + hull.equations[:, 3], axis=1)  # ≥ 0 inside
                            for k in np.array_split(others, max(1, others.size // 128))]) if others.size else others
    inside = np.zeros(len(v), dtype=bool)
    inside[others[depth > rel_tol * size]] = True
    # Facing inwards: the face normal points towards the hull's centre (beyond the tolerance).
    centre = v[on_hull].mean(axis=0)
    inward = np.sum(_unit_normals(tri) * (centre - tri.mean(axis=1)), axis=1) > rel_tol * size
    return faces[inside[corners].any(axis=1) | inward]


def project_to_pixels(points: np.ndarray, capture: Capture) -> np.ndarray:
    """(N, 2) pixel coordinates (x = column, y = row from the top) of world points [m] in the capture camera."""
    from .geometry import camera_basis

    cam = capture.camera_position_m()
    right, up, fwd = camera_basis(cam)
    d = np.asarray(points, dtype=np.float64) - cam
    depth = d @ fwd
    f = capture.focal_px()
    with np.errstate(divide="ignore", invalid="ignore"):
        x = f * (d @ right) / depth + 0.5 * (capture.width - 1)
        y = 0.5 * (capture.height - 1) - f * (d @ up) / depth
    return np.stack([x, y], axis=1)


@dataclass(frozen=True)
class MirrorPaths(ResultMixin):
    """What the mirror-path test found: faces tested, how many send the view or light direction
    onto the mesh again, and of those, how many the camera sees inside the fit border."""

    tested: int
    hits: int
    tested_in_border: int
    hits_in_border: int

    @property
    def fraction(self) -> float:
        return self.hits / self.tested if self.tested else 0.0


def mirror_paths(mesh: Mesh, camera: np.ndarray, light: np.ndarray, *, capture: Optional[Capture] = None,
                 border_px: Optional[Sequence[int]] = None, max_faces: int = 512, chunk: int = 64,
                 seed: int = 0, caster: Optional[RayCaster] = None) -> MirrorPaths:
    """Ray-test the mirror directions of lit, seen candidate faces (:func:`_candidate_faces`).

    Up to ``max_faces`` faces (seeded random order; those whose centre projects inside
    ``border_px`` first, when a capture and a border are given) are tested in chunks, stopping
    after the first chunk with a hit inside the border (or anywhere, without one). A hit means
    light can reach the camera after two glossy reflections. ``caster`` answers the ray queries
    (:mod:`~urushi.core.capture.raycast`; Blender's BVH inside Blender); by default a NumPy BVH
    is built, only when there are candidate faces.
    """
    candidates = _candidate_faces(mesh)
    if candidates.size == 0:
        return MirrorPaths(0, 0, 0, 0)
    caster = caster if caster is not None else make_caster(mesh)
    tri = mesh.vertices[mesh.faces[candidates]]
    n = _unit_normals(tri)
    c = tri.mean(axis=1)
    v = camera[None, :] - c
    l = light[None, :] - c
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    l /= np.linalg.norm(l, axis=1, keepdims=True)
    nv = np.sum(n * v, axis=1)
    nl = np.sum(n * l, axis=1)
    keep = np.random.default_rng(seed).permutation(np.flatnonzero((nv > 0) & (nl > 0)))
    in_border = np.zeros(candidates.size, bool)
    if capture is not None and border_px is not None:
        x0, y0, x1, y1 = border_px
        xy = project_to_pixels(c, capture)
        in_border = (xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)
        keep = np.concatenate([keep[in_border[keep]], keep[~in_border[keep]]])
    keep = keep[:max_faces]
    scale = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    hits = tested = hits_b = tested_b = 0
    for s in range(0, keep.size, chunk):
        k = keep[s:s + chunk]
        mirror_v = 2.0 * nv[k, None] * n[k] - v[k]
        mirror_l = 2.0 * nl[k, None] * n[k] - l[k]
        hit = caster.cast(np.vstack([c[k], c[k]]), np.vstack([mirror_v, mirror_l]),
                          skip_faces=np.concatenate([candidates[k], candidates[k]]), t_min=1e-9 * scale).hit
        hit = hit[:k.size] | hit[k.size:]
        hits += int(np.count_nonzero(hit))
        tested += k.size
        hits_b += int(np.count_nonzero(hit & in_border[k]))
        tested_b += int(np.count_nonzero(in_border[k]))
        if hits_b or (hits and not in_border.any()):
            break
    return MirrorPaths(tested, hits, tested_b, hits_b)


def mirror_interreflection_fraction(mesh: Mesh, camera: np.ndarray, light: np.ndarray,
                                    max_faces: int = 512, chunk: int = 32, seed: int = 0) -> float:
    """Fraction of tested faces (lit, seen, candidates) whose mirror direction of the view or of
    the light hits the mesh again; 0 for a convex mesh (:func:`mirror_paths` without a border)."""
    return mirror_paths(mesh, camera, light, max_faces=max_faces, chunk=chunk, seed=seed).fraction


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
    if border_px is not None:
        bx = tuple(int(b) for b in border_px)
        if not (0 <= bx[0] < bx[2] <= capture.width and 0 <= bx[1] < bx[3] <= capture.height):
            raise UrushiInputError(f"render border {bx} lies outside the {capture.width} x {capture.height} image")
        border: Optional[tuple[int, int, int, int]] = bx  # type: ignore[assignment]
        frac = (bx[2] - bx[0]) * (bx[3] - bx[1]) / (capture.width * capture.height)
        reasons["border"] = f"render only the highlight's box {bx} ({100 * frac:.1f} % of the frame)"
    else:
        border = None
        reasons["border"] = "highlight position unknown: whole frame"
    reasons["light_radius"] = ("point light, as in the capture" if capture.light_radius_mm == 0 else
                               f"sphere light of radius {capture.light_radius_mm:g} mm, as in the capture")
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
    return SimulationPlan(
        max_bounces=max(glossy, diffuse_bounces), diffuse_bounces=diffuse_bounces, glossy_bounces=glossy,
        transmission_bounces=0, volume_bounces=0, transparent_bounces=0,
        caustics_reflective=False, caustics_refractive=False, diffuse=has_diffuse_floor,
        denoise=False, motion_blur=False, pixel_filter="BOX", filter_width_px=1.0, passes=passes,
        border_px=border, light_radius_m=capture.light_radius_m, samples=samples, noise_target=noise_target,
        concave_fraction=fraction, reasons=reasons)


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
