"""``roughness()``: crop → detrend → normals → R over the analysis region (paper §3), every setting recorded.

Order of operations (the paper's, §3.2): ``crop`` cuts the map *before* anything else (the
detrend then sees only the crop); the detrend's base surface is computed over what is left;
normals are estimated over the whole detrended map; R, Sdq, Sq and Sa are then evaluated on
the analysis ``region`` only (default: the whole map). A region therefore changes which
points count, not the base surface nor the neighbours a normal sees.

Recipes (:data:`RECIPES`) bundle a detrend, border rule and region under one name:

``paper``
    The paper's measurement: a 251 × 251 scan at 2 µm, the base surface a moving average over
    the whole scan, R on a 201 × 101 subset. The window is not stated in the paper; Urushi uses
    W = 51 points (102 µm at 2 µm), the largest odd window whose dropped border (25 points per
    side) still leaves the paper's 201-point width of a 251-point scan, so the 201 × 101 region
    (centred, unless ``region`` is given) lies entirely where the moving average is exact.
"""

from __future__ import annotations

import math
from typing import Any, Optional, Sequence, Union

import numpy as np

from ..version import __version__
from ..util.errors import UrushiInputError
from ..util.limits import check_memory
from ..util.progress import ProgressCallback, report
from . import detrend as _detrend
from . import normals as _normals
from . import statistics as _stats
from . import ties as _ties
from .formats import FORMATS, UNITS_FROM_FILE
from .model import UNITS, HeightMap, RoughnessResult, make_heightmap, unit_factor

#: RMS slopes outside this range are implausible for a laser scan of a glossy surface. The low end is
#: 300x below the smoothest sample of the paper (Sdq ~ 0.03), so a pitch given in um that was in mm
#: (slopes 1000x too small) is named.
PLAUSIBLE_SDQ = (1e-4, 1.0)
#: Peak memory of ``roughness`` per grid point (normals in bands of rows, one banded statistics pass): 39-93 B
#: measured with tracemalloc for pca and gradient from 501^2 to 2001^2 (docs/benchmarks.md), rounded up.
BYTES_PER_POINT = 100
#: Named recipes: detrend, border rule and the default region size (W, H) in points, centred.
RECIPES: dict[str, dict[str, Any]] = {
    "paper": {"detrend": "moving-average:51", "border": "drop", "region_size": (201, 101),
              "about": "Tominaga et al. 2025 §3.2: moving average (W = 51) over the whole scan, R on a 201 x 101 "
                       "region (centred unless --region is given)"},
}


def _box(values: Optional[Sequence[int]], flag: str, shape: tuple[int, int]) -> Optional[tuple[int, int, int, int]]:
    """Validate ``(x0, y0, width, height)`` grid points against a map of ``shape`` (ny, nx)."""
    if values is None:
        return None
    try:
        x0, y0, w, h = (int(v) for v in values)
    except (TypeError, ValueError):
        raise UrushiInputError(f"{flag} {values!r}: need four integers X0 Y0 W H (grid points)") from None
    ny, nx = shape
    if x0 < 0 or y0 < 0 or w < 3 or h < 3 or x0 + w > nx or y0 + h > ny:
        raise UrushiInputError(f"{flag} {x0} {y0} {w} {h} does not fit the {nx} x {ny} map (or is under 3 x 3); "
                               f"use 0 <= X0, X0+W <= {nx}, 0 <= Y0, Y0+H <= {ny}")
    return x0, y0, w, h


def crop_map(hm: HeightMap, crop: Optional[Sequence[int]]) -> HeightMap:
    """The region ``(x0, y0, width, height)`` in grid points (column, row); None keeps all."""
    box = _box(crop, "--crop", hm.shape)
    if box is None:
        return hm
    x0, y0, w, h = box
    return HeightMap(z=hm.z[y0:y0 + h, x0:x0 + w], pitch=hm.pitch, mask=hm.mask[y0:y0 + h, x0:x0 + w],
                     source=hm.source)


def region_mask(shape: tuple[int, int], region: Optional[Sequence[int]]) -> np.ndarray:
    """Boolean mask of the analysis region ``(x0, y0, width, height)`` (grid points); None: all.

    Examples
    --------
    >>> int(region_mask((5, 6), (1, 1, 3, 3)).sum())
    9
    """
    box = _box(region, "--region", shape)
    inside = np.zeros(shape, dtype=bool)
    if box is None:
        inside[:] = True
    else:
        x0, y0, w, h = box
        inside[y0:y0 + h, x0:x0 + w] = True
    return inside


def resolve_recipe(recipe: Optional[str], detrend: Optional[str], border: Optional[str],
                   region: Optional[Sequence[int]], shape: tuple[int, int]) -> tuple[str, str, Optional[tuple], dict]:
    """Detrend, border and region after applying ``recipe`` (see the module docstring).

    Raises
    ------
    UrushiInputError
        Unknown recipe, a detrend or border given beside a recipe, or a map too small for the
        recipe's region.
    """
    if recipe is None:
        return detrend or "plane", border or "drop", None if region is None else tuple(region), {}
    if recipe not in RECIPES:
        raise UrushiInputError(f"--recipe {recipe!r} unknown; use one of {', '.join(RECIPES)}")
    spec = RECIPES[recipe]
    if detrend is not None or border is not None:
        raise UrushiInputError(f"--recipe {recipe} sets --detrend {spec['detrend']} and --border {spec['border']}; "
                               "do not pass --detrend or --border with it")
    if region is None:
        ny, nx = shape
        (w, h), half = spec["region_size"], int(spec["detrend"].rsplit(":", 1)[1]) // 2
        if nx - 2 * half < w or ny - 2 * half < h:
            raise UrushiInputError(f"--recipe {recipe}: the {nx} x {ny} map is too small for a centred {w} x {h} "
                                   f"region inside the {half}-point border of the moving average (need "
                                   f"{w + 2 * half} x {h + 2 * half}); give --region X0 Y0 W H")
        region = ((nx - w) // 2, (ny - h) // 2, w, h)
    return spec["detrend"], spec["border"], tuple(region), {"recipe": recipe, "recipe_about": spec["about"]}


def _unit_warnings(sdq: float, hm: HeightMap) -> list[str]:
    """Name the likely unit mistake when the RMS slope is implausible."""
    if not math.isfinite(sdq) or sdq == 0.0:
        return []
    low, high = PLAUSIBLE_SDQ
    if low <= sdq <= high:
        return []
    declared = hm.source.get("height_unit", "m")
    order = ["nm", "um", "mm", "m"]
    scale = UNITS.get(declared, 1.0)
    # Which other height unit would make the slopes plausible? (Slopes scale with it.) Name the
    # one closest, on a log scale, to a typical glossy-surface slope of 0.05.
    fits = sorted((u for u in order if u != declared and low <= sdq * UNITS[u] / scale <= high),
                  key=lambda u: abs(math.log10(sdq * UNITS[u] / scale / 0.05)))[:1]
    angle = math.degrees(math.atan(sdq))
    if sdq > high:
        what = (f"RMS slope Sdq = {sdq:.3g} ({angle:.1f}°) is implausible for a laser scan of a glossy surface: "
                "the heights are probably in a smaller unit than declared or the pitch in a larger one")
    else:
        what = (f"RMS slope Sdq = {sdq:.3g} is implausibly small: the heights are probably in a larger unit than "
                "declared or the pitch in a smaller one")
    fmt = FORMATS.get(str(hm.source.get("format")))
    if fmt is not None and fmt.units == UNITS_FROM_FILE:  # the unit options are refused for this file
        return [what.replace("than declared", "than the file says") +
                f"; the {fmt.name} file sets its own scale: check the instrument's export settings"]
    hint = (f" (heights declared in {declared}; in {fits[0]} Sdq would be "
            f"{sdq * UNITS[fits[0]] / scale:.3g})" if fits else "")
    return [what + hint + "; check --height-unit and --pitch-um"]


def _as_heightmap(hm_or_z: Any, pitch: Any, height_unit: str, pitch_unit: str, mask: Any) -> HeightMap:
    """A :class:`HeightMap` as given, or built from an array of heights in ``height_unit``."""
    if isinstance(hm_or_z, HeightMap):
        if pitch is not None or mask is not None:
            raise UrushiInputError("roughness: a HeightMap carries its pitch and mask; do not pass pitch or mask")
        return hm_or_z
    if pitch is None:
        raise UrushiInputError("roughness: an array of heights needs pitch=(dx, dy) (and pitch_unit)")
    zscale, pscale = unit_factor(height_unit, "height_unit"), unit_factor(pitch_unit, "pitch_unit")
    try:
        p = np.asarray(pitch, dtype=np.float64) * pscale
    except (TypeError, ValueError):
        raise UrushiInputError(f"roughness: pitch {pitch!r} is not one or two numbers") from None
    # Scale in float64: a float32 input is widened before anything is subtracted.
    z = np.asarray(hm_or_z)
    if z.dtype.kind not in "fiu":
        raise UrushiInputError(f"roughness: heights of dtype {z.dtype} are not numbers; pass a numeric array")
    return make_heightmap(z.astype(np.float64) * zscale, p, mask,
                          {"format": "array", "height_unit": height_unit, "dtype": str(z.dtype)}, "roughness")


def _noise(det: _detrend.Detrended, inside: np.ndarray, hm: HeightMap, gain: float, R: float, opts: dict[str, Any],
           noise_sigma: Optional[float], noise_reference: Optional[HeightMap],
           warnings: list[str]) -> tuple[float, float, str]:
    """(σz, R_noise floor, source): from a reference scan, a given σz, or local quadratic residuals."""
    if noise_reference is not None:
        ref = roughness(noise_reference, **opts, noise_sigma=0.0, keep_arrays=False)
        if tuple(ref.settings["pitch_m"]) != hm.pitch:
            warnings.append(f"the noise reference has pitch {ref.settings['pitch_m']} m, the map {list(hm.pitch)} m: "
                            "its noise floor does not transfer exactly")
        return ref.R / math.sqrt(gain), ref.R, "reference-scan"
    if noise_sigma is not None:
        return float(noise_sigma), float(noise_sigma) * math.sqrt(gain), "given"
    sigma, n_fit = _stats.noise_sigma_from_residuals(det.deviation, inside)
    if not n_fit:
        return sigma, float("nan"), "none"
    return sigma, sigma * math.sqrt(gain), "local-quadratic-residuals"


def roughness(hm_or_z: Union[HeightMap, np.ndarray, Sequence[Sequence[float]]], pitch: Any = None, *,
              height_unit: str = "m", pitch_unit: str = "m", mask: Any = None, crop: Optional[Sequence[int]] = None,
              region: Optional[Sequence[int]] = None, recipe: Optional[str] = None, detrend: Optional[str] = None,
              border: Optional[str] = None, normals: str = "pca", k: int = 6, sdq_differences: str = "central",
              noise_sigma: Optional[float] = None, noise_reference: Optional[HeightMap] = None,
              keep_arrays: bool = True, progress: Optional[ProgressCallback] = None) -> RoughnessResult:
    """Roughness R of a height map: the standard deviation of its surface normals (paper §3, eqs. 1–7).

    Parameters
    ----------
    hm_or_z
        A :class:`HeightMap` (from :func:`load`), or a 2-D array of heights in ``height_unit``
        (NaN marks invalid points).
    pitch
        ``(dx, dy)`` or one number, in ``pitch_unit``; required for arrays, None for a
        HeightMap (the map carries its pitch).
    height_unit, pitch_unit
        ``nm``, ``um``, ``mm`` or ``m`` (default metres, SI) for array input.
    mask
        Optional boolean array, False marks invalid points (array input only).
    crop
        ``(x0, y0, width, height)`` in grid points, applied first (before detrending).
    region
        ``(x0, y0, width, height)`` in grid points of the (cropped) map: the analysis region,
        applied after detrending and normal estimation (module docstring).
    recipe
        A name from :data:`RECIPES` (``paper``): sets ``detrend``, ``border`` and a default region.
    detrend
        ``none``, ``plane`` (default), ``poly:N``, ``moving-average:W``, ``gaussian:λc`` (see
        :mod:`.detrend`).
    border
        ``drop`` (default) or ``keep``: points within the filter's half window of the border.
    normals
        A name from :data:`.normals.NORMAL_METHODS`: ``pca`` (default, k nearest neighbours as
        MATLAB pcnormals), ``gradient``, ``plane3x3``.
    k
        Neighbours for ``pca`` (the query point counts), default 6.
    sdq_differences
        ``central`` (default) or ``forward`` (surfalize's Sdq), see :data:`.statistics.SDQ_METHODS`.
    noise_sigma
        Height noise σz in metres, if known; else it is estimated (see ``noise_reference``).
    noise_reference
        A scan of a flat reference with the same instrument: its R with the same settings
        is taken as the noise floor.
    keep_arrays
        Keep normals and deviation arrays on the result (for plots).
    progress
        Optional callback ``(fraction, message)``.

    Returns
    -------
    RoughnessResult
        R, Sdq, n_valid, angles, Sq, Sa, noise floor and noise-corrected R (labelled),
        counts and settings.

    Examples
    --------
    >>> z = 1e-7 * np.sin(np.arange(40)[None, :] / 3.0) * np.ones((40, 1))
    >>> round(roughness(z, 1e-6, normals="gradient", region=(5, 5, 30, 30)).R, 4)
    0.0217
    """
    hm = _as_heightmap(hm_or_z, pitch, height_unit, pitch_unit, mask)
    n_total = int(np.prod(hm.shape))
    hm = crop_map(hm, crop)
    detrend, border, region, recipe_settings = resolve_recipe(recipe, detrend, border, region, hm.shape)
    given = {"crop": None if crop is None else [int(v) for v in crop], "map_points_before_crop": n_total,
             "region": None if region is None else [int(v) for v in region], **recipe_settings}
    return _measure(hm, region, dict(detrend=detrend, border=border, normals=normals, k=k), sdq_differences,
                    noise_sigma, noise_reference, keep_arrays, progress, given)


#: What the numbers of a result mean, recorded in its settings.
FORMULAS = {
    "n0": "normalized vector mean of +z-oriented unit normals (eqs. 2-3)",
    "R_formula": "sqrt(mean |n_i x n0|^2) = sqrt(1 - n0' T n0) (eqs. 5-7), no cancellation",
    "Sq_Sa_reference": "mean of the detrended valid heights",
    "anisotropy_basis": "u = scan +x projected onto the plane normal to n0, v = n0 x u; angle of R_u from u",
    "noise_model": "R_noise^2 = gain * sigma_z^2, gain = trace((X'X)^-1) of the stencil (white noise, first order)",
}


def _measure(hm: HeightMap, region: Optional[tuple], opts: dict[str, Any], sdq_differences: str,
             noise_sigma: Optional[float], noise_reference: Optional[HeightMap], keep_arrays: bool,
             progress: Optional[ProgressCallback], given: dict[str, Any]) -> RoughnessResult:
    """Detrend → normals → statistics over the analysis region of an already cropped map."""
    normals, k = opts["normals"], opts["k"]
    ny, nx = hm.shape
    inside = region_mask(hm.shape, region)
    n_points = int(np.count_nonzero(inside))
    n_invalid = n_points - int(np.count_nonzero(hm.mask & inside))
    if n_invalid == n_points:
        raise UrushiInputError("roughness: the crop/region holds no valid height; move or enlarge --crop or --region")
    check_memory(BYTES_PER_POINT * ny * nx, f"roughness of the {nx} x {ny} height map ({normals} normals)")
    report(progress, 0.02, "detrending")
    det = _detrend.detrend(hm.z, hm.mask, hm.pitch, opts["detrend"], opts["border"])
    inside &= det.mask
    report(progress, 0.1, f"normals ({normals})")
    _stats.sdq_method(sdq_differences)
    n_map = n_ok = None
    if normals != "gradient":  # gradient normals are made band by band in the statistics pass
        n_map, n_ok = _normals.estimate(det.deviation, det.mask, hm.pitch, normals, k,
                                        None if progress is None else (lambda f, m: report(progress, 0.1 + 0.8 * f, m)))
    # One banded pass: (gradient normals,) R, central Sdq, Sq and Sa, no full-size slope maps (issue 17).
    bands = _stats.band_statistics(det.deviation, det.mask, inside, hm.pitch, n_map, n_ok,
                                   sdq_central=sdq_differences == "central")
    n_map, n_ok, sp = bands.normals, bands.valid, bands.spread
    sdq = bands.sdq_central if sdq_differences == "central" else _stats.sdq(det.deviation, inside, hm.pitch,
                                                                              sdq_differences)
    used = n_ok & inside
    tie = (_ties.tie_range(det.deviation, det.mask, hm.pitch, k, n_map, used, inside, sp.R)
           if normals == "pca" else None)
    ratio = sp.R_u / sp.R_v if sp.R_v > 0 else math.inf
    ratio_se = _stats.anisotropy_stderr(n_map, used, sp.n0)
    sq, sa = bands.sq, bands.sa
    tilt, azimuth = _stats.tilt_deg(sp.n0)
    warnings = _unit_warnings(sdq, hm)
    if sq == 0.0:
        warnings.append("all valid heights are equal after detrending (R = 0); check that the file holds heights")
    stencil = _normals.stencil(normals, hm.pitch, k)
    gain = _normals.noise_gain(stencil, hm.pitch)
    sigma, floor, source = _noise(det, inside, hm, gain, sp.R, dict(opts, crop=None, region=None, recipe=None),
                                  noise_sigma, noise_reference, warnings)
    corrected = math.sqrt(max(sp.R ** 2 - floor ** 2, 0.0)) if math.isfinite(floor) else None
    if corrected is not None and floor >= sp.R > 0:
        warnings.append(f"the noise floor R_noise = {floor:.3g} reaches R = {sp.R:.3g}: R is dominated by height "
                        "noise at this pitch; measure at a coarser pitch or use a smoother estimator (larger k)")
    settings = {
        "estimator": normals, "k": k if normals == "pca" else None, "stencil_offsets": stencil.tolist(),
        "pitch_m": list(hm.pitch), "shape": [ny, nx], **given, **det.settings, **FORMULAS,
        "sdq_differences": sdq_differences, "Sdq_method": _stats.SDQ_METHODS[sdq_differences][1],
        "tie": tie, "noise_gain": gain, "source": hm.source, "urushi": __version__,
    }
    report(progress, 1.0, f"R = {sp.R:.5g}")
    return RoughnessResult(
        R=sp.R, Sdq=sdq, n_valid=sp.n, asin_R_deg=math.degrees(math.asin(min(sp.R, 1.0))),
        mean_tilt_deg=tilt, mean_tilt_azimuth_deg=azimuth, n0=sp.n0, Sq_m=sq, Sa_m=sa,
        noise_sigma_m=sigma if math.isfinite(sigma) else None, noise_source=source,
        R_noise_floor=floor if math.isfinite(floor) else None, R_noise_corrected=corrected,
        n_points=n_points, n_invalid_heights=n_invalid, n_border_dropped=det.n_border_dropped,
        n_without_normal=int(np.count_nonzero(inside & ~n_ok)),
        R_u=sp.R_u, R_v=sp.R_v, anisotropy_angle_deg=sp.angle_deg,
        anisotropy=ratio, anisotropy_stderr=ratio_se if math.isfinite(ratio_se) else None,
        isotropic=bool(ratio - 1.0 <= 2.0 * ratio_se) if math.isfinite(ratio_se) else None,
        R_tie_range=None if tie is None else tie["range"], R_tie_choice=None if tie is None else tie["choice"],
        settings=settings, warnings=tuple(warnings),
        normals=n_map if keep_arrays else None, deviation=det.deviation if keep_arrays else None,
        normal_mask=used if keep_arrays else None)
