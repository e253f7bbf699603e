"""``make_maps``: a height map → the texture maps of a measured material (issue 19; docs/maps.md).

Order: form removal (``plane`` by default: the maps keep every wavelength the scan holds, the
window W decides which of them are normals and which are roughness) → holes filled → tileable
transform (:mod:`.tiling`) → normals (the estimators of ``urushi roughness``; on a tileable
map their neighbourhoods wrap around) → scale separation (:mod:`.separation`) → m and Cycles'
Roughness input (:mod:`.encode`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from ..calibration.load import load_calibration
from ..heightmap import detrend as _detrend
from ..heightmap import normals as _normals
from ..heightmap.model import HeightMap
from ..util.errors import UrushiInputError
from ..util.limits import check_memory
from ..util.progress import ProgressCallback, report
from ..util.results import ResultMixin
from . import encode, separation, tiling

#: Peak bytes per point of the tile (normals, 9 moment maps, the output maps, temporaries; float64): 330 B
#: measured with tracemalloc at 251² and 501², periodic and mirror alike (docs/maps.md), rounded up.
BYTES_PER_POINT = 400
#: Form removal allowed before the maps: a filter detrend would take the mesoscale away.
FORMS = ("none", "plane", "poly:")


@dataclass(frozen=True)
class MapSet(ResultMixin):
    """The maps of one scan and what they mean. Arrays: row j = y = j·dy (not in ``to_dict()``)."""

    pitch_m: tuple[float, float]
    shape: tuple[int, int]            #: (ny, nx) of the maps (twice the scan's with ``mirror``)
    size_m: tuple[float, float]       #: (nx·dx, ny·dy): the physical size one tile covers
    tileable: str
    settings: dict[str, Any]
    separation: dict[str, Any]        #: window, R_total, R_meso, R_micro, conservation
    statistics: dict[str, Any]        #: min, mean, max of the R, m and roughness maps; floored points
    height: np.ndarray = field(default=None, metadata={"json": False}, repr=False)    #: metres
    normals: np.ndarray = field(default=None, metadata={"json": False}, repr=False)   #: (ny, nx, 3) mesoscale
    R: np.ndarray = field(default=None, metadata={"json": False}, repr=False)
    m: np.ndarray = field(default=None, metadata={"json": False}, repr=False)
    roughness: np.ndarray = field(default=None, metadata={"json": False}, repr=False)
    anisotropy: np.ndarray = field(default=None, metadata={"json": False}, repr=False)  #: R_u, R_v, angle°


def _form(spec: str) -> str:
    if not (spec in FORMS or spec.startswith("poly:")):
        raise UrushiInputError(f"--detrend {spec!r}: maps remove only a form (none, plane, poly:N); the window "
                               "--window-um separates the scales instead of a filter")
    return spec


def _wrapped_normals(z: np.ndarray, pitch: tuple[float, float], estimator: str, k: int,
                     wrap: bool) -> tuple[np.ndarray, np.ndarray]:
    """Normals of a full grid; on a repeating tile, estimated on a wrapped border and cut back."""
    if not wrap:
        return _normals.estimate(z, np.ones(z.shape, bool), pitch, estimator, k)
    pad = int(np.abs(_normals.stencil(estimator, pitch, k)).max()) + 1
    big = np.pad(z, pad, mode="wrap")
    n, ok = _normals.estimate(big, np.ones(big.shape, bool), pitch, estimator, k)
    return n[pad:-pad, pad:-pad], ok[pad:-pad, pad:-pad]


def _stats(a: np.ndarray) -> dict[str, float]:
    return {"min": float(a.min()), "mean": float(a.mean()), "max": float(a.max())}


def make_maps(hm: HeightMap, *, window_m: float = separation.DEFAULT_WINDOW_M, tileable: str = "periodic",
              detrend: str = "plane", normals: str = "pca", k: int = 6, m_from: str = "calibration",
              calibration: Optional[str] = None, builder: str = "cook-torrance", coat_m: float = 0.0,
              progress: Optional[ProgressCallback] = None) -> MapSet:
    """Normal, height, R, m and roughness maps of a height map (module docstring; docs/maps.md).

    Parameters
    ----------
    hm
        The scan (:func:`urushi.core.heightmap.load`).
    window_m
        Window W of the scale separation, metres (default: the paper's 102 µm base window).
    tileable
        ``periodic`` (default, as ``urushi maps``), ``mirror`` or ``none`` (:data:`.tiling.TILE_METHODS`).
    detrend
        Form removed first: ``none``, ``plane`` (default) or ``poly:N``.
    normals, k
        Normal estimator and its neighbours, as ``urushi roughness``.
    m_from
        ``calibration`` (eq. 13) or ``geometric`` (:data:`.encode.M_FROM_R`).
    calibration
        Calibration file for ``m_from="calibration"`` (None: the paper's eq. 13).
    builder
        Material builder whose Roughness input the roughness map holds.
    coat_m
        Roughness below the scan's pitch, added to the m map in quadrature (default 0).

    Examples
    --------
    >>> from urushi.core.heightmap import make_heightmap
    >>> from urushi.core.synthetic.surfaces import random_surface
    >>> s = random_surface((48, 48), (2e-6, 2e-6), 0.05, 6e-6)
    >>> ms = make_maps(make_heightmap(s.z, s.pitch), window_m=30e-6, tileable="periodic", m_from="geometric")
    >>> ms.normals.shape, round(ms.size_m[0] * 1e6, 1)
    ((48, 48, 3), 96.0)
    """
    method = tiling.tile_method(tileable)
    cal = load_calibration(calibration) if encode.m_from_method(m_from).uses_calibration else None
    encode.check_builder(builder)
    factor = 4 if tileable == "mirror" else 1
    check_memory(BYTES_PER_POINT * factor * hm.z.size, f"maps of the {hm.shape[1]} x {hm.shape[0]} height map")
    report(progress, 0.05, "removing the form")
    det = _detrend.detrend(hm.z, hm.mask, hm.pitch, _form(detrend), "keep")
    z = method.transform(tiling.fill_invalid(det.deviation, det.mask))
    z = z - z.mean()
    report(progress, 0.2, f"normals ({normals})")
    n_map, ok = _wrapped_normals(z, hm.pitch, normals, k, method.wraps)
    report(progress, 0.6, "separating the scales")
    sep = separation.separate(n_map, ok, hm.pitch, window_m, method.wraps)
    m, floored = encode.m_map(sep.R_map, m_from, cal, coat_m)
    rough = encode.roughness_map(m, builder)
    ny, nx = z.shape
    report(progress, 1.0, f"R_meso = {sep.R_meso:.4g}, R_micro = {sep.R_micro:.4g}")
    return MapSet(
        pitch_m=hm.pitch, shape=(ny, nx), size_m=(nx * hm.pitch[0], ny * hm.pitch[1]), tileable=tileable,
        settings={"detrend": detrend, "normals": normals, "k": k if normals == "pca" else None, "m_from": m_from,
                  "m_from_about": encode.M_FROM_R[m_from].about,
                  "coat_m": coat_m, "builder": builder, "tileable_about": method.about,
                  "calibration": None if cal is None else {"source": calibration or "paper", "c0": cal.c0,
                                                           "c1": cal.c1, "method": cal.method},
                  "source": hm.source},
        separation=sep.to_dict(),
        statistics={"R": _stats(sep.R_map), "m": _stats(m), "roughness": _stats(rough), "m_floored_points": floored,
                    "m_floor": encode.M_FLOOR, "points_without_normal": int(np.count_nonzero(~ok))},
        height=z, normals=sep.meso_normals, R=sep.R_map, m=m, roughness=rough,
        anisotropy=np.stack([sep.R_u_map, sep.R_v_map, sep.angle_map_deg], axis=-1))
