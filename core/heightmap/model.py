"""Data types of the height-map workflow: :class:`HeightMap`, :class:`RoughnessResult`, units.

Everything is SI inside (metres); a unit only appears where a number enters or leaves
(file readers, the command line, plots). Height maps are rows of heights: row ``j`` is
``y = j·dy``, column ``i`` is ``x = i·dx`` (docs/design.md: x runs along a row).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..util.errors import UrushiInputError
from ..util.results import ResultMixin

#: Metres per unit, for heights and lateral lengths.
UNITS: dict[str, float] = {"nm": 1e-9, "um": 1e-6, "µm": 1e-6, "mm": 1e-3, "m": 1.0}


def unit_factor(unit: str, what: str) -> float:
    """Metres per ``unit`` (``nm``, ``um``, ``mm``, ``m``); ``what`` names the option in errors."""
    try:
        return UNITS[str(unit).strip()]
    except KeyError:
        raise UrushiInputError(f"{what}: unknown unit {unit!r}; use one of nm, um, mm, m") from None


@dataclasses.dataclass(frozen=True)
class HeightMap(ResultMixin):
    """A height map on a regular grid.

    Attributes
    ----------
    z
        Heights in metres, float64, shape ``(ny, nx)``; invalid points hold NaN.
    pitch
        ``(dx, dy)`` in metres: spacing along a row (x) and between rows (y).
    mask
        ``True`` where the height is valid (finite and not flagged by the file).
    source
        Where the map came from: file, format, units as read, offsets, notes.
    """

    z: np.ndarray = dataclasses.field(metadata={"json": False})
    pitch: tuple[float, float]
    mask: np.ndarray = dataclasses.field(metadata={"json": False})
    source: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return tuple(self.z.shape)  # type: ignore[return-value]

    @property
    def n_valid(self) -> int:
        """Number of valid heights."""
        return int(np.count_nonzero(self.mask))


#: Largest |height| accepted, metres: far beyond the range of areal surface instruments (~0.1 m), and
#: far below where squared heights overflow; what is larger is a unit mistake or an invalid-value marker.
MAX_ABS_HEIGHT_M = 10.0


def make_heightmap(z: Any, pitch: Any, mask: Any = None, source: dict[str, Any] | None = None,
                   what: str = "height map") -> HeightMap:
    """Validate and build a :class:`HeightMap` (float64 copy, NaN where ``mask`` is False).

    Raises
    ------
    UrushiInputError
        Not 2-D, fewer than 3 × 3 points, no valid point, a height beyond
        :data:`MAX_ABS_HEIGHT_M`, or a pitch that is not two positive finite numbers.
    """
    try:
        arr = np.array(z, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise UrushiInputError(f"{what}: heights are not numbers ({exc}); pass a 2-D numeric array") from None
    if arr.ndim != 2:
        raise UrushiInputError(f"{what}: heights have shape {arr.shape}, need a 2-D grid (rows of heights); "
                               "reshape the data or read it as an XYZ list")
    if arr.shape[0] < 3 or arr.shape[1] < 3:
        raise UrushiInputError(f"{what}: {arr.shape[0]} x {arr.shape[1]} grid (rows x columns), need at least "
                               "3 x 3 points to estimate normals; check the delimiter or the crop")
    valid = np.isfinite(arr)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != arr.shape:
            raise UrushiInputError(f"{what}: mask shape {mask.shape} differs from heights {arr.shape}; pass a matching mask")
        valid &= mask
    if not valid.any():
        raise UrushiInputError(f"{what}: no valid height (all NaN or masked); check the file and its invalid-value marker")
    arr[~valid] = np.nan
    # fmax/fmin reductions skip NaN without the two full-size temporaries of abs(arr[valid])
    largest = float(max(np.fmax.reduce(arr, axis=None), -np.fmin.reduce(arr, axis=None)))
    if largest > MAX_ABS_HEIGHT_M:
        raise UrushiInputError(f"{what}: heights up to {largest:.3g} m are implausible for a surface scan (limit "
                               f"{MAX_ABS_HEIGHT_M:g} m); check the height unit, and mark invalid points as NaN "
                               f"rather than with an invalid-value marker such as {largest:.3g}")
    p = np.asarray(pitch, dtype=np.float64).ravel()
    if p.size == 1:
        p = np.repeat(p, 2)
    if p.size != 2 or not np.all(np.isfinite(p)) or np.any(p <= 0):
        raise UrushiInputError(f"{what}: pitch {pitch!r} must be one or two positive lengths (dx, dy)")
    return HeightMap(z=arr, pitch=(float(p[0]), float(p[1])), mask=valid, source=dict(source or {}))


@dataclasses.dataclass(frozen=True)
class RoughnessResult(ResultMixin):
    """Roughness of a height map: the standard deviation of its surface normals (paper eqs. 1–7).

    Attributes
    ----------
    R
        √J, J = mean sin²θᵢ, θᵢ the angle between normal nᵢ and the normalized mean normal n0
        (eqs. 5–7), dimensionless, 0 ≤ R ≤ 1.
    Sdq
        ISO 25178-2 root-mean-square gradient √⟨z_x² + z_y²⟩ of the detrended surface, from
        central differences (dimensionless).
    n_valid
        Number of normals that entered R.
    asin_R_deg
        asin(R) in degrees: the RMS angular spread for small spreads.
    mean_tilt_deg, mean_tilt_azimuth_deg
        Angle of n0 from +z and its azimuth from +x towards +y, degrees.
    n0
        The mean normal (unit vector).
    Sq_m, Sa_m
        RMS and mean absolute deviation of the detrended heights from their mean, metres.
    noise_sigma_m
        Estimated height noise σz in metres (see ``noise_source``), or None.
    noise_source
        ``"local-quadratic-residuals"`` (upper bound: relief at the pitch scale counts as
        noise), ``"reference-scan"`` (R of a flat reference with the same settings),
        ``"given"`` (σz stated by the user), or ``"none"``.
    R_noise_floor
        The R that the noise alone gives with this estimator and pitch (first order).
    R_noise_corrected
        √max(R² − R_noise_floor², 0): an estimate, labelled as such, not a measurement.
    n_points, n_invalid_heights, n_border_dropped, n_without_normal
        Grid points after the crop; points without a valid height; valid points dropped
        at the border by the detrending filter; valid points where no normal could be
        estimated (too few valid neighbours).
    R_u, R_v
        Anisotropic R (issue 19): with (u, v) the tangent basis of n0 (u along the scan's +x
        projected), aᵢ = nᵢ·u, bᵢ = nᵢ·v, the eigenvalues λ1 ≥ λ2 of C = mean [aᵢ bᵢ]ᵀ[aᵢ bᵢ]
        give R_u = √λ1, R_v = √λ2; R² = R_u² + R_v².
    anisotropy_angle_deg
        Direction of the R_u axis from u (the scan's +x), towards v, in [0°, 180°).
    anisotropy
        R_u / R_v (≥ 1; infinite when R_v = 0, e.g. a 1-D profile).
    anisotropy_stderr
        Standard error of ``anisotropy`` (delete-one-block jackknife over 4 × 4 tiles), or None.
    isotropic
        True when ``anisotropy − 1 ≤ 2 · anisotropy_stderr`` (the ratio is within its uncertainty,
        two standard errors, of 1); None without an error estimate.
    R_tie_range
        ``[min, max]`` of R over every equally near choice of the k-th PCA neighbours (k = 6 on a
        square grid: the four diagonals), a systematic uncertainty of R; None without a tie
        (other estimators, or k whose shell is whole). See :mod:`.ties` (estimated on a row
        subsample of large maps; ``settings["tie"]`` has every choice and the step).
    R_tie_choice
        The neighbour choice used for R (``(+1,+1)``: the +x+y diagonal), or None.
    settings
        Everything needed to reproduce R: estimator, k, neighbour offsets, pitch, detrend
        and its cutoff, border handling, crop, region, recipe, units, source.
    warnings
        Implausible combinations (e.g. units) and other caveats, one sentence each.
    normals, deviation, normal_mask
        Arrays (not in ``to_dict()``): unit normals ``(ny, nx, 3)`` (NaN where invalid), the
        detrended heights in metres (NaN where invalid) and the mask of points in R.
    """

    R: float
    Sdq: float
    n_valid: int
    asin_R_deg: float
    mean_tilt_deg: float
    mean_tilt_azimuth_deg: float
    n0: tuple[float, float, float]
    Sq_m: float
    Sa_m: float
    noise_sigma_m: float | None
    noise_source: str
    R_noise_floor: float | None
    R_noise_corrected: float | None
    n_points: int
    n_invalid_heights: int
    n_border_dropped: int
    n_without_normal: int
    R_u: float
    R_v: float
    anisotropy_angle_deg: float
    anisotropy: float
    anisotropy_stderr: float | None
    isotropic: bool | None
    R_tie_range: list[float] | None
    R_tie_choice: str | None
    settings: dict[str, Any]
    warnings: tuple[str, ...] = ()
    normals: np.ndarray | None = dataclasses.field(default=None, metadata={"json": False}, repr=False)
    deviation: np.ndarray | None = dataclasses.field(default=None, metadata={"json": False}, repr=False)
    normal_mask: np.ndarray | None = dataclasses.field(default=None, metadata={"json": False}, repr=False)
