"""The sample library's records: :class:`Sample` and :class:`Library`, and the checks of a sample.

A sample is one measured (or published) surface: R (eq. 7) and m (eq. 10) with their
settings and input hashes, F0/IOR, colour, notes and dates (docs/library.md lists the
fields). :func:`sample_from_dict` is the one place a record from a file (JSON or a CSV row)
becomes a :class:`Sample`: every field is checked for type and range, and a bad one is an
:class:`~urushi.core.util.errors.UrushiInputError` naming the file, the record and the field.
The file formats are in :mod:`~urushi.core.calibration.library` (JSON) and
:mod:`~urushi.core.calibration.library_csv` (CSV).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from ..util.errors import UrushiInputError
from ..util.results import ResultMixin

#: ``format`` of a library JSON file.
FORMAT = "urushi-sample-library"
#: Version of the JSON format written; files of this or an older version are read.
VERSION = 1
#: Values of :attr:`Sample.source`.
SOURCES: tuple[str, ...] = ("measured", "from the paper", "synthetic")
#: Suggested kinds (any non-empty text is accepted).
KINDS: tuple[str, ...] = ("lacquer", "plastic", "paint", "other")

_SHA256 = re.compile(r"^[0-9a-f]{64}$")


def now_iso() -> str:
    """The current UTC time as ISO 8601 with a ``Z`` suffix, to the second."""
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


@dataclass(frozen=True)
class Sample(ResultMixin):
    """One sample of the library. Numbers are dimensionless; ``None`` means not measured.

    ``color`` is ``None``, ``{"rgb": [r, g, b]}`` (linear scene-referred, 0…1) or
    ``{"spectrum": {"wavelength_nm": [...], "reflectance": [...]}}``.
    """

    name: str
    kind: str = "other"
    source: str = "measured"
    R: float | None = None                     #: laser roughness (eq. 7)
    R_stderr: float | None = None
    R_settings: dict = field(default_factory=dict)   #: roughness options (detrend, normals, pitch, …)
    R_input_sha256: str | None = None          #: SHA-256 of the height-map file
    m: float | None = None                     #: Beckmann roughness (eq. 10)
    m_stderr: float | None = None
    m_settings: dict = field(default_factory=dict)   #: fit options (model, amplitude, deg/px, …)
    m_input_sha256: str | None = None          #: SHA-256 of the HDR image
    ior: float | None = None                   #: refractive index
    F0: float | None = None                    #: normal-incidence Fresnel reflectance
    color: dict | None = None
    notes: str = ""
    created: str = ""
    modified: str = ""
    use_in_calibration: bool = True
    maps_dir: str = ""                         #: folder of ``urushi maps`` for this sample ("" = none)
    maps_sha256: str | None = None             #: SHA-256 of that folder's maps.json when it was recorded

    def content(self) -> dict[str, Any]:
        """The record without its dates (two samples with equal content are the same sample)."""
        d = self.to_dict()
        d.pop("created")
        d.pop("modified")
        return d


#: The numeric fields of a sample (dimensionless; None: not measured).
NUMBER_FIELDS = ("R", "R_stderr", "m", "m_stderr", "ior", "F0")
_POSITIVE = {"m": "Beckmann m", "m_stderr": "a standard error", "R_stderr": "a standard error", "ior": "an IOR"}


#: Upper bounds of dimensionless fields: R is a standard deviation of unit vectors (eq. 7).
_AT_MOST = {"R": 1.0, "R_stderr": 1.0, "m": 10.0, "m_stderr": 10.0}


def field_error(origin: str, where: str, what: str) -> UrushiInputError:
    """The error for one bad field: ``"<origin>: <where>: <what>"``."""
    return UrushiInputError(f"{origin}: {where}: {what}")


def number(origin: str, where: str, value: Any) -> float | None:
    """A finite float from a number or numeric text; None for None or ``""`` (not measured).

    >>> number("lib.csv", "line 2 column R", "0.05"), number("lib.csv", "line 2 column m", "")
    (0.05, None)
    """
    if value is None or value == "":
        return None
    if isinstance(value, bool):
        raise field_error(origin, where, f"{value!r} is not a number; write a number or null")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise field_error(origin, where, f"{value!r} is not a number; write a number or null") from None
    if not math.isfinite(v):
        raise field_error(origin, where, f"{value!r} is not finite; write a number or null")
    return v


def _color(origin: str, where: str, value: Any) -> dict | None:
    if value is None or value == {}:
        return None
    if not isinstance(value, Mapping) or len(value) != 1 or not ({"rgb", "spectrum"} & set(value)):
        raise field_error(origin, where, 'colour must be {"rgb": [r, g, b]} or {"spectrum": {...}}')
    if "rgb" in value:
        rgb = value["rgb"]
        if not isinstance(rgb, (list, tuple)) or len(rgb) != 3:
            raise field_error(origin, where + ".rgb", "needs three numbers [r, g, b]")
        out = [number(origin, f"{where}.rgb[{i}]", c) for i, c in enumerate(rgb)]
        if any(c is None or c < 0 for c in out):
            raise field_error(origin, where + ".rgb", "components must be numbers >= 0 (linear RGB)")
        return {"rgb": out}
    spec = value["spectrum"]
    if not isinstance(spec, Mapping) or not {"wavelength_nm", "reflectance"} <= set(spec):
        raise field_error(origin, where + ".spectrum", "needs wavelength_nm and reflectance lists")
    wl = [number(origin, f"{where}.spectrum.wavelength_nm[{i}]", v) for i, v in enumerate(spec["wavelength_nm"])]
    rf = [number(origin, f"{where}.spectrum.reflectance[{i}]", v) for i, v in enumerate(spec["reflectance"])]
    if len(wl) != len(rf) or len(wl) < 2 or any(v is None for v in wl + rf):
        raise field_error(origin, where + ".spectrum", "wavelength_nm and reflectance need the same length (>= 2), no nulls")
    if any(b <= a for a, b in zip(wl, wl[1:])):
        raise field_error(origin, where + ".spectrum.wavelength_nm", "must increase strictly")
    return {"spectrum": {"wavelength_nm": wl, "reflectance": rf}}


def sample_from_dict(d: Any, origin: str = "library", where: str = "sample") -> Sample:
    """Check one record (a JSON object) and return it as a :class:`Sample`.

    Raises :class:`UrushiInputError` naming the file, the record and the field.

    Example
    -------
    >>> sample_from_dict({"name": "acrylic", "R": 0.031, "m": 0.002288}).m
    0.002288
    >>> sample_from_dict({"name": "x", "R": 5}, "lib.json", "samples[0]")
    Traceback (most recent call last):
    ...
    urushi.core.util.errors.UrushiInputError: lib.json: samples[0] 'x'.R: 5 exceeds 1 (R is dimensionless, not in % or degrees)
    """
    if not isinstance(d, Mapping):
        raise field_error(origin, where, "must be a JSON object")
    known = {f.name for f in dataclasses.fields(Sample)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise field_error(origin, where, f"unknown field(s) {', '.join(unknown)}; see docs/library.md")
    name = d.get("name")
    if not isinstance(name, str) or not name.strip():
        raise field_error(origin, where + ".name", "every sample needs a non-empty name")
    where = f"{where} {name!r}"
    kw: dict[str, Any] = {"name": name.strip()}
    for key in NUMBER_FIELDS:
        if isinstance(d.get(key), str) and d[key] != "":  # JSON: "0.0246" is a typo, not a number
            raise field_error(origin, f"{where}.{key}", f"{d[key][:40]!r} is text, not a number; write it without quotes")
        v = number(origin, f"{where}.{key}", d.get(key))
        if v is not None and key in _AT_MOST and v > _AT_MOST[key]:
            raise field_error(origin, f"{where}.{key}", f"{v:g} exceeds {_AT_MOST[key]:g} ({key} is dimensionless, "
                       "not in % or degrees)")
        if v is not None and key in _POSITIVE and v <= 0:
            raise field_error(origin, f"{where}.{key}", f"{v} must be positive ({_POSITIVE[key]})")
        if v is not None and key in ("R", "F0") and v < 0:
            raise field_error(origin, f"{where}.{key}", f"{v} must not be negative")
        kw[key] = v
    if kw["F0"] is not None and kw["F0"] >= 1:
        raise field_error(origin, f"{where}.F0", f"{kw['F0']} must be below 1 (a reflectance)")
    for key in ("kind", "source", "notes", "created", "modified"):
        v = d.get(key, "" if key != "source" else "measured")
        if not isinstance(v, str):
            raise field_error(origin, f"{where}.{key}", f"{v!r} must be text")
        kw[key] = v
    kw["kind"] = kw["kind"] or "other"
    if kw["source"] not in SOURCES:
        raise field_error(origin, f"{where}.source", f"{kw['source']!r} is not one of {', '.join(map(repr, SOURCES))}")
    for key in ("R_settings", "m_settings"):
        v = d.get(key) or {}
        if not isinstance(v, Mapping):
            raise field_error(origin, f"{where}.{key}", "must be a JSON object of settings")
        kw[key] = json.loads(json.dumps(v))  # plain JSON types, a private copy
    for key in ("R_input_sha256", "m_input_sha256", "maps_sha256"):
        v = d.get(key) or None
        if v is not None and (not isinstance(v, str) or not _SHA256.match(v.lower())):
            raise field_error(origin, f"{where}.{key}", f"{v!r} is not a hex SHA-256 (64 hex digits)")
        kw[key] = v.lower() if v else None
    kw["color"] = _color(origin, f"{where}.color", d.get("color"))
    use = d.get("use_in_calibration", True)
    if not isinstance(use, bool):
        raise field_error(origin, f"{where}.use_in_calibration", "must be true or false")
    kw["use_in_calibration"] = use
    kw["maps_dir"] = _maps_dir(origin, where, d.get("maps_dir") or "", kw["maps_sha256"])
    return Sample(**kw)


def _maps_dir(origin: str, where: str, value: Any, sha: str | None) -> str:
    """The optional maps folder: text; its maps.json hash needs the folder it belongs to."""
    if not isinstance(value, str):
        raise field_error(origin, f"{where}.maps_dir", f"{value!r} must be text (a folder of urushi maps)")
    if sha and not value.strip():
        raise field_error(origin, f"{where}.maps_sha256", "is given without maps_dir; give the maps folder too")
    return value.strip()


@dataclass(frozen=True)
class Library(ResultMixin):
    """An ordered collection of samples with unique names."""

    samples: tuple[Sample, ...] = ()
    version: int = VERSION
    created: str = ""
    modified: str = ""

    def __post_init__(self) -> None:
        seen: set[str] = set()
        for s in self.samples:
            if s.name in seen:
                raise UrushiInputError(f"library: two samples are named {s.name!r}; names must be unique "
                                       "(rename one, or merge with urushi.core.calibration.library.merge)")
            seen.add(s.name)

    def names(self) -> list[str]:
        """The samples' names, in order."""
        return [s.name for s in self.samples]

    def get(self, name: str) -> Sample:
        """The sample called ``name`` (UrushiInputError listing the names if there is none)."""
        for s in self.samples:
            if s.name == name:
                return s
        raise UrushiInputError(f"no sample named {name!r}; the library has: {', '.join(self.names()) or 'none'}")

    def to_file_dict(self) -> dict[str, Any]:
        """The library JSON file's object (docs/library.md), ``modified`` set to now."""
        return {"format": FORMAT, "version": VERSION, "created": self.created or now_iso(),
                "modified": now_iso(), "samples": [s.to_dict() for s in self.samples]}


def check_unique_names(samples: Sequence[Sample], origin: str, where: str = "appear more than once") -> None:
    """Refuse samples that share a name (``where`` says how they were found, for the message)."""
    names = [s.name for s in samples]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UrushiInputError(f"{origin}: sample name(s) {', '.join(map(repr, dup))} {where}; "
                               "names must be unique")


def stamp(s: Sample) -> Sample:
    """``s`` with ``created`` and ``modified`` set to now where they are empty."""
    if s.created and s.modified:
        return s
    t = now_iso()
    return dataclasses.replace(s, created=s.created or t, modified=s.modified or t)


def make_sample(name: str, **fields: Any) -> Sample:
    """A validated :class:`Sample` from keyword fields, with created/modified set to now if absent."""
    return stamp(sample_from_dict({"name": name, **fields}, "sample"))

