"""Exposure time, ISO and aperture of a RAW file, and the user's per-file overrides.

rawpy ≥ 0.27 exposes LibRaw's ``other`` (shutter, ISO, aperture); it reports ISO 0 for some DNGs
(tag 34855 in IFD0 is ignored), so every missing value is looked up in the EXIF tags with exifread.
An exposure time that neither source gives is an error: a merge never guesses it. Where both
give a time and they agree, the exact EXIF rational is kept (LibRaw stores float32).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Iterable, Mapping

from ..util.errors import UrushiInputError


@dataclass(frozen=True)
class Exposure:
    """Capture settings of one frame.

    ``iso`` and ``f_number`` are ``None`` when the file does not say (a merge then requires that
    no frame says, and treats them as equal). ``source`` names where the exposure time came from:
    ``"override"``, ``"rawpy"`` or ``"exif"``.
    """

    time_s: float
    iso: float | None
    f_number: float | None
    source: str
    make: str = ""
    model: str = ""


#: Plausible ranges (inclusive) of the capture settings. A value outside is no information: a
#: corrupt tag, or an override such as 1e-320 s that would turn every pixel into +inf.
EXPOSURE_RANGE_S = (1e-7, 1e6)
ISO_RANGE = (1.0, 1e7)
F_NUMBER_RANGE = (0.3, 1000.0)


def _positive(value: object, bounds: tuple[float, float]) -> float | None:
    """``value`` as a float where it is a finite number within ``bounds``, else None."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return None
    return v if bounds[0] <= v <= bounds[1] else None


def _exif_number(tags: Mapping[str, object], bounds: tuple[float, float], *names: str) -> float | None:
    for name in names:
        tag = tags.get(name)
        values = getattr(tag, "values", None)
        if not values:
            continue
        first = values[0] if isinstance(values, (list, tuple)) else values
        num, den = getattr(first, "num", None), getattr(first, "den", None)
        value = _positive(num / den if num is not None and den else first, bounds)
        if value is not None:
            return value
    return None


def read_exif(path: Path) -> dict[str, object]:
    """EXIF tags of ``path`` via exifread (an empty dict where the file has none).

    exifread logs "File format not recognized." and "Possibly corrupted field ..." as warnings, which
    Python prints on stderr beside Urushi's one line: its logger is muted while it reads (LibRaw,
    not exifread, decides whether a file is a readable RAW).
    """
    import exifread

    logger = logging.getLogger("exifread")
    muted = logger.disabled
    logger.disabled = True
    try:
        with open(path, "rb") as handle:
            return dict(exifread.process_file(handle, details=False))
    except OSError:
        raise
    except Exception:  # exifread raises assorted errors on foreign data; LibRaw decides validity
        return {}
    finally:
        logger.disabled = muted


def read_exposure(path: Path, other: object, override_s: float | None = None,
                  required: bool = True) -> Exposure | None:
    """Combine an override, rawpy's ``other`` (or None) and the EXIF tags into an :class:`Exposure`.

    Returns None when no exposure time is known and ``required`` is false.

    Raises
    ------
    UrushiInputError
        When no exposure time is known and ``required``.
    """
    tags = read_exif(path)
    rawpy_time = _positive(getattr(other, "shutter_speed", None), EXPOSURE_RANGE_S)
    exif_time = _exif_number(tags, EXPOSURE_RANGE_S, "EXIF ExposureTime", "Image ExposureTime")
    if override_s is not None:
        time_s, source = override_s, "override"
    elif rawpy_time is not None:
        # LibRaw stores the time as float32; the EXIF rational is exact where it agrees.
        exact = exif_time is not None and abs(exif_time / rawpy_time - 1.0) < 1e-6
        time_s, source = (exif_time, "exif") if exact else (rawpy_time, "rawpy")
    elif exif_time is not None:
        time_s, source = exif_time, "exif"
    elif not required:
        return None
    else:
        raise UrushiInputError(f"{path.name}: no exposure time in the file's metadata (none from "
                               f"{EXPOSURE_RANGE_S[0]:g} to {EXPOSURE_RANGE_S[1]:g} s); "
                               f"give it with --exposure {path.name}=SECONDS")
    iso = _positive(getattr(other, "iso_speed", None), ISO_RANGE) or _exif_number(
        tags, ISO_RANGE, "EXIF ISOSpeedRatings", "Image ISOSpeedRatings", "EXIF PhotographicSensitivity",
        "Image PhotographicSensitivity")
    f_number = (_positive(getattr(other, "aperture", None), F_NUMBER_RANGE)
                or _exif_number(tags, F_NUMBER_RANGE, "EXIF FNumber", "Image FNumber"))
    return Exposure(time_s=float(time_s), iso=iso, f_number=f_number, source=source,
                    make=str(tags.get("Image Make", "")).strip(), model=str(tags.get("Image Model", "")).strip())


def parse_overrides(items: Iterable[str] | Mapping[str, float] | None) -> dict[str, float]:
    """Parse ``FILE=SECONDS`` strings (``1/250`` allowed; the command line's ``--exposure``) or a
    mapping (the API, Blender's Exposure Override) into ``{file: seconds}``.

    Keys are matched against a frame's full path and its file name (see :func:`override_for`).

    Raises
    ------
    UrushiInputError
        A value that is not a number of seconds within :data:`EXPOSURE_RANGE_S`.
    """
    if not items:
        return {}
    given = isinstance(items, Mapping)
    pairs = items.items() if given else (_split(item) for item in items)  # type: ignore[union-attr]
    result = {}
    lo, hi = EXPOSURE_RANGE_S
    for name, value in pairs:
        seconds = _seconds(value)
        if seconds is None:
            what = f"exposure override of {name}: {value!r}" if given else f"--exposure {name}={value}"
            raise UrushiInputError(f"{what}: exposure must be a number of seconds > 0, from {lo:g} to {hi:g} "
                                   f"(e.g. {name}=0.004 or {name}=1/250)")
        result[str(name)] = seconds
    return result


def _split(item: str) -> tuple[str, str]:
    name, sep, value = str(item).rpartition("=")
    if not sep or not name:
        raise UrushiInputError(f"--exposure {item}: expected FILE=SECONDS, e.g. IMG_0001.ARW=1/250")
    return name, value


def _seconds(value: object) -> float | None:
    if isinstance(value, str):
        try:
            value = Fraction(value.strip())
        except (ValueError, ZeroDivisionError):
            return None
    return _positive(value, EXPOSURE_RANGE_S)


def override_for(path: Path, overrides: Mapping[str, float]) -> float | None:
    """The override of ``path`` by full path, as given, or by file name; ``None`` if there is none."""
    for key in (str(path), os.fspath(path.resolve()), path.name):
        if key in overrides:
            return overrides[key]
    resolved = {os.fspath(Path(k).resolve()): v for k, v in overrides.items()}
    return resolved.get(os.fspath(path.resolve()))
