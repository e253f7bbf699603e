"""``roughness()``: crop → detrend → normals → R (paper §3), with every setting recorded."""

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
from .model import UNITS, HeightMap, RoughnessResult, make_heightmap, unit_factor

#: RMS slopes outside this range are implausible for a laser scan of a glossy surface. The low end is
#: 300x below the smoothest sample of the paper (Sdq ~ 0.03), so a pitch given in um that was in mm
#: (slopes 1000x too small) is named.
PLAUSIBLE_SDQ = (1e-4, 1.0)
#: Peak memory of ``roughness`` per grid point (the normals are computed in bands of rows): 155 B
#: measured with tracemalloc for pca at 2000 x 2000 (docs/reliability.md), rounded up.
BYTES_PER_POINT = 200


def crop_map(hm: HeightMap, crop: Optional[Sequence[int]]) -> HeightMap:
    """The region ``(x0, y0, width, height)`` in grid points (column, row); None keeps all."""
    if crop is None:
        return hm
    try:
        x0, y0, w, h = (int(v) for v in crop)
    except (TypeError, ValueError):
        raise UrushiInputError(f"crop {crop!r}: need four integers X0 Y0 W H (grid points)") from None
    ny, nx = hm.shape
    if x0 < 0 or y0 < 0 or w < 3 or h < 3 or x0 + w > nx or y0 + h > ny:
        raise UrushiInputError(f"crop {x0} {y0} {w} {h} does not fit the {nx} x {ny} map (or is under 3 x 3); "
                               f"use 0 <= X0, X0+W <= {nx}, 0 <= Y0, Y0+H <= {ny}")
    return HeightMap(z=hm.z[y0:y0 + h, x0:x0 + w], pitch=hm.pitch, mask=hm.mask[y0:y0 + h, x0:x0 + w],
                     source=hm.source)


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
    hint = (f" (heights declared in {declared}; in {fits[0]} Sdq would be "
            f"{sdq * UNITS[fits[0]] / scale:.3g})" if fits else "")
    return [what + hint + "; check --height-unit and --pitch-um"]


def roughness(hm_or_z: Union[HeightMap, np.ndarray, Sequence[Sequence[float]]], pitch: Any = None, *,
              height_unit: str = "m", pitch_unit: str = "m", mask: Any = None, crop: Optional[Sequence[int]] = None,
              detrend: str = "plane", border: str = "drop", normals: str = "pca", k: int = 6,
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
        ``(x0, y0, width, height)`` in grid points, applied first.
    detrend
        ``none``, ``plane`` (default), ``poly:N``, ``moving-average:W``, ``gaussian:λc`` (see
        :mod:`.detrend`).
    border
        ``drop`` (default) or ``keep``: points within the filter's half window of the border.
    normals
        ``pca`` (default, k nearest neighbours as MATLAB pcnormals), ``gradient``, ``plane3x3``.
    k
        Neighbours for ``pca`` (the query point counts), default 6.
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
    """
    if isinstance(hm_or_z, HeightMap):
        if pitch is not None or mask is not None:
            raise UrushiInputError("roughness: a HeightMap carries its pitch and mask; do not pass pitch or mask")
        hm = hm_or_z
    else:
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
        hm = make_heightmap(z.astype(np.float64) * zscale, p, mask,
                            {"format": "array", "height_unit": height_unit, "dtype": str(z.dtype)}, "roughness")
    n_total = int(np.prod(hm.shape))
    hm = crop_map(hm, crop)
    ny, nx = hm.shape
    n_points = ny * nx
    n_invalid = n_points - hm.n_valid
    if hm.n_valid == 0:
        raise UrushiInputError("roughness: the crop holds no valid height; move or enlarge the crop")
    check_memory(BYTES_PER_POINT * n_points, f"roughness of the {nx} x {ny} height map ({normals} normals)")
    report(progress, 0.02, "detrending")
    det = _detrend.detrend(hm.z, hm.mask, hm.pitch, detrend, border)
    report(progress, 0.1, f"normals ({normals})")
    zx, zy = _normals.central_slopes(det.deviation, det.mask, hm.pitch)
    n_map, n_ok = _normals.estimate(det.deviation, det.mask, hm.pitch, normals, k,
                                    None if progress is None else (lambda f, m: report(progress, 0.1 + 0.8 * f, m)),
                                    slopes=(zx, zy))
    used = n_ok & det.mask
    sp = _stats.spread(n_map[used])
    sdq = _stats.sdq(zx, zy, det.mask)
    sq, sa = _stats.height_stats(det.deviation, det.mask)
    tilt, azimuth = _stats.tilt_deg(sp.n0)
    warnings = _unit_warnings(sdq, hm)
    if sq == 0.0:
        warnings.append("all valid heights are equal after detrending (R = 0); check that the file holds heights")

    stencil = _normals.stencil(normals, hm.pitch, k)
    gain = _normals.noise_gain(stencil, hm.pitch)
    if noise_reference is not None:
        ref = roughness(noise_reference, crop=None, detrend=detrend, border=border, normals=normals, k=k,
                        noise_sigma=0.0, keep_arrays=False)
        if tuple(ref.settings["pitch_m"]) != hm.pitch:
            warnings.append(f"the noise reference has pitch {ref.settings['pitch_m']} m, the map {list(hm.pitch)} m: "
                            "its noise floor does not transfer exactly")
        floor, sigma, source = ref.R, ref.R / math.sqrt(gain), "reference-scan"
    elif noise_sigma is not None:
        sigma, source = float(noise_sigma), "given"
        floor = sigma * math.sqrt(gain)
    else:
        sigma, n_fit = _stats.noise_sigma_from_residuals(det.deviation, det.mask)
        source = "local-quadratic-residuals" if n_fit else "none"
        floor = sigma * math.sqrt(gain) if n_fit else float("nan")
    corrected = math.sqrt(max(sp.R ** 2 - floor ** 2, 0.0)) if math.isfinite(floor) else None
    if corrected is not None and floor >= sp.R > 0:
        warnings.append(f"the noise floor R_noise = {floor:.3g} reaches R = {sp.R:.3g}: R is dominated by height "
                        "noise at this pitch; measure at a coarser pitch or use a smoother estimator (larger k)")

    settings = {
        "estimator": normals, "k": k if normals == "pca" else None,
        "stencil_offsets": stencil.tolist(), "pitch_m": list(hm.pitch), "shape": [ny, nx],
        "crop": None if crop is None else [int(v) for v in crop], "map_points_before_crop": n_total,
        **det.settings,
        "n0": "normalized vector mean of +z-oriented unit normals (eqs. 2-3)",
        "R_formula": "sqrt(mean |n_i x n0|^2) = sqrt(1 - n0' T n0) (eqs. 5-7), no cancellation",
        "Sdq_method": "central differences (one-sided next to invalid points) of the detrended heights",
        "Sq_Sa_reference": "mean of the detrended valid heights",
        "noise_gain": gain,
        "noise_model": "R_noise^2 = gain * sigma_z^2, gain = trace((X'X)^-1) of the stencil (white noise, first order)",
        "source": hm.source, "urushi": __version__,
    }
    report(progress, 1.0, f"R = {sp.R:.5g}")
    return RoughnessResult(
        R=sp.R, Sdq=sdq, n_valid=sp.n, asin_R_deg=math.degrees(math.asin(min(sp.R, 1.0))),
        mean_tilt_deg=tilt, mean_tilt_azimuth_deg=azimuth, n0=sp.n0, Sq_m=sq, Sa_m=sa,
        noise_sigma_m=sigma if math.isfinite(sigma) else None, noise_source=source,
        R_noise_floor=floor if math.isfinite(floor) else None, R_noise_corrected=corrected,
        n_points=n_points, n_invalid_heights=n_invalid, n_border_dropped=det.n_border_dropped,
        n_without_normal=int(np.count_nonzero(det.mask & ~n_ok)), settings=settings, warnings=tuple(warnings),
        normals=n_map if keep_arrays else None, deviation=det.deviation if keep_arrays else None,
        normal_mask=used if keep_arrays else None)
