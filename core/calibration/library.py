"""The sample library: measured (R, m) samples in a versioned JSON file (docs/library.md).

A library is a list of :class:`Sample` records — name, kind, R with its settings and the
input file's SHA-256, m with its fit settings, F0/IOR, colour, notes, dates and source —
that Urushi reads (:func:`load`, :func:`from_csv`), checks (:func:`validate`), writes
atomically (:func:`save`, :func:`to_csv`), merges without losing entries (:func:`merge`) and
calibrates from (:func:`calibrate`). :func:`presets` gives the paper's samples, each marked
``source = "from the paper"``.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import hashlib
import io
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json, read_text
from ..util.results import ResultMixin
from . import finishes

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


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (for ``R_input_sha256`` / ``m_input_sha256``)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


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

    def content(self) -> dict[str, Any]:
        """The record without its dates (two samples with equal content are the same sample)."""
        d = self.to_dict()
        d.pop("created")
        d.pop("modified")
        return d


_NUMBER_FIELDS = ("R", "R_stderr", "m", "m_stderr", "ior", "F0")
_POSITIVE = {"m": "Beckmann m", "m_stderr": "a standard error", "R_stderr": "a standard error", "ior": "an IOR"}


#: Upper bounds of dimensionless fields: R is a standard deviation of unit vectors (eq. 7).
_AT_MOST = {"R": 1.0, "R_stderr": 1.0, "m": 10.0, "m_stderr": 10.0}


def _err(origin: str, where: str, what: str) -> UrushiInputError:
    return UrushiInputError(f"{origin}: {where}: {what}")


def _number(origin: str, where: str, value: Any) -> float | None:
    if value is None or value == "":
        return None
    if isinstance(value, bool):
        raise _err(origin, where, f"{value!r} is not a number; write a number or null")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _err(origin, where, f"{value!r} is not a number; write a number or null") from None
    if not math.isfinite(v):
        raise _err(origin, where, f"{value!r} is not finite; write a number or null")
    return v


def _color(origin: str, where: str, value: Any) -> dict | None:
    if value is None or value == {}:
        return None
    if not isinstance(value, Mapping) or len(value) != 1 or not ({"rgb", "spectrum"} & set(value)):
        raise _err(origin, where, 'colour must be {"rgb": [r, g, b]} or {"spectrum": {...}}')
    if "rgb" in value:
        rgb = value["rgb"]
        if not isinstance(rgb, (list, tuple)) or len(rgb) != 3:
            raise _err(origin, where + ".rgb", "needs three numbers [r, g, b]")
        out = [_number(origin, f"{where}.rgb[{i}]", c) for i, c in enumerate(rgb)]
        if any(c is None or c < 0 for c in out):
            raise _err(origin, where + ".rgb", "components must be numbers >= 0 (linear RGB)")
        return {"rgb": out}
    spec = value["spectrum"]
    if not isinstance(spec, Mapping) or not {"wavelength_nm", "reflectance"} <= set(spec):
        raise _err(origin, where + ".spectrum", "needs wavelength_nm and reflectance lists")
    wl = [_number(origin, f"{where}.spectrum.wavelength_nm[{i}]", v) for i, v in enumerate(spec["wavelength_nm"])]
    rf = [_number(origin, f"{where}.spectrum.reflectance[{i}]", v) for i, v in enumerate(spec["reflectance"])]
    if len(wl) != len(rf) or len(wl) < 2 or any(v is None for v in wl + rf):
        raise _err(origin, where + ".spectrum", "wavelength_nm and reflectance need the same length (>= 2), no nulls")
    if any(b <= a for a, b in zip(wl, wl[1:])):
        raise _err(origin, where + ".spectrum.wavelength_nm", "must increase strictly")
    return {"spectrum": {"wavelength_nm": wl, "reflectance": rf}}


def sample_from_dict(d: Any, origin: str = "library", where: str = "sample") -> Sample:
    """Check one record (a JSON object) and return it as a :class:`Sample`.

    Raises :class:`UrushiInputError` naming the file, the record and the field.
    """
    if not isinstance(d, Mapping):
        raise _err(origin, where, "must be a JSON object")
    known = {f.name for f in dataclasses.fields(Sample)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise _err(origin, where, f"unknown field(s) {', '.join(unknown)}; see docs/library.md")
    name = d.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _err(origin, where + ".name", "every sample needs a non-empty name")
    where = f"{where} {name!r}"
    kw: dict[str, Any] = {"name": name.strip()}
    for key in _NUMBER_FIELDS:
        if isinstance(d.get(key), str) and d[key] != "":  # JSON: "0.0246" is a typo, not a number
            raise _err(origin, f"{where}.{key}", f"{d[key][:40]!r} is text, not a number; write it without quotes")
        v = _number(origin, f"{where}.{key}", d.get(key))
        if v is not None and key in _AT_MOST and v > _AT_MOST[key]:
            raise _err(origin, f"{where}.{key}", f"{v:g} exceeds {_AT_MOST[key]:g} ({key} is dimensionless, "
                       "not in % or degrees)")
        if v is not None and key in _POSITIVE and v <= 0:
            raise _err(origin, f"{where}.{key}", f"{v} must be positive ({_POSITIVE[key]})")
        if v is not None and key in ("R", "F0") and v < 0:
            raise _err(origin, f"{where}.{key}", f"{v} must not be negative")
        kw[key] = v
    if kw["F0"] is not None and kw["F0"] >= 1:
        raise _err(origin, f"{where}.F0", f"{kw['F0']} must be below 1 (a reflectance)")
    for key in ("kind", "source", "notes", "created", "modified"):
        v = d.get(key, "" if key != "source" else "measured")
        if not isinstance(v, str):
            raise _err(origin, f"{where}.{key}", f"{v!r} must be text")
        kw[key] = v
    kw["kind"] = kw["kind"] or "other"
    if kw["source"] not in SOURCES:
        raise _err(origin, f"{where}.source", f"{kw['source']!r} is not one of {', '.join(map(repr, SOURCES))}")
    for key in ("R_settings", "m_settings"):
        v = d.get(key) or {}
        if not isinstance(v, Mapping):
            raise _err(origin, f"{where}.{key}", "must be a JSON object of settings")
        kw[key] = json.loads(json.dumps(v))  # plain JSON types, a private copy
    for key in ("R_input_sha256", "m_input_sha256"):
        v = d.get(key) or None
        if v is not None and (not isinstance(v, str) or not _SHA256.match(v.lower())):
            raise _err(origin, f"{where}.{key}", f"{v!r} is not a hex SHA-256 (64 hex digits)")
        kw[key] = v.lower() if v else None
    kw["color"] = _color(origin, f"{where}.color", d.get("color"))
    use = d.get("use_in_calibration", True)
    if not isinstance(use, bool):
        raise _err(origin, f"{where}.use_in_calibration", "must be true or false")
    kw["use_in_calibration"] = use
    return Sample(**kw)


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
        return [s.name for s in self.samples]

    def get(self, name: str) -> Sample:
        """The sample called ``name`` (UrushiInputError listing the names if there is none)."""
        for s in self.samples:
            if s.name == name:
                return s
        raise UrushiInputError(f"no sample named {name!r}; the library has: {', '.join(self.names()) or 'none'}")

    def to_file_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "created": self.created or now_iso(),
                "modified": now_iso(), "samples": [s.to_dict() for s in self.samples]}


def validate(d: Any, origin: str = "library") -> Library:
    """Check a parsed library JSON object and return the :class:`Library` (clear errors otherwise)."""
    if not isinstance(d, Mapping):
        raise UrushiInputError(f"{origin}: a library file is one JSON object; see docs/library.md")
    if d.get("format") != FORMAT:
        raise UrushiInputError(f"{origin}: format is {d.get('format')!r}, not {FORMAT!r}; "
                               "is this an Urushi sample library? (see docs/library.md)")
    version = d.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise UrushiInputError(f"{origin}: version {version!r} must be a positive integer")
    if version > VERSION:
        raise UrushiInputError(f"{origin}: library version {version} is newer than this Urushi reads "
                               f"({VERSION}); update Urushi")
    samples = d.get("samples")
    if not isinstance(samples, list):
        raise UrushiInputError(f"{origin}: 'samples' must be a list of sample objects")
    out = tuple(sample_from_dict(s, origin, f"samples[{i}]") for i, s in enumerate(samples))
    names = [s.name for s in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UrushiInputError(f"{origin}: sample name(s) {', '.join(map(repr, dup))} appear more than once; "
                               "names must be unique")
    return Library(samples=out, version=VERSION, created=str(d.get("created", "")),
                   modified=str(d.get("modified", "")))


def load(path: str | os.PathLike) -> Library:
    """Read and validate a library JSON file."""
    d = read_json(path, "fix the file or export it again")
    return validate(d, origin=str(path))


def save(library: Library, path: str | os.PathLike) -> Path:
    """Write the library as JSON, atomically (the old file stays intact on failure)."""
    return write_text_atomic(path, json.dumps(library.to_file_dict(), indent=2, ensure_ascii=False) + "\n")


def _stamp(s: Sample) -> Sample:
    if s.created and s.modified:
        return s
    t = now_iso()
    return dataclasses.replace(s, created=s.created or t, modified=s.modified or t)


def make_sample(name: str, **fields: Any) -> Sample:
    """A validated :class:`Sample` from keyword fields, with created/modified set to now if absent."""
    return _stamp(sample_from_dict({"name": name, **fields}, "sample"))


# -- merge -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class MergeResult(ResultMixin):
    """What :func:`merge` did: every entry of both inputs is in ``library``."""

    library: Library
    added: tuple[str, ...]                     #: names from ``other`` new to ``base``
    identical: tuple[str, ...]                 #: same name and content in both: kept once
    renamed: tuple[tuple[str, str], ...]       #: (name in other, name given) for conflicts


def _unique_name(name: str, taken: set[str]) -> str:
    k = 2
    while f"{name} ({k})" in taken:
        k += 1
    return f"{name} ({k})"


def merge(base: Library, other: Library) -> MergeResult:
    """Merge ``other`` into ``base`` without losing an entry.

    Samples of ``base`` keep their names and order; samples of ``other`` follow. A sample
    of ``other`` with the name of one in ``base`` is dropped only when its content (all
    fields but the dates) is identical; otherwise it is kept under the next free name
    ``"NAME (2)"``, ``"NAME (3)"``, … with a line appended to its notes.
    """
    by_name = {s.name: s for s in base.samples}
    taken = set(by_name)
    out = list(base.samples)
    added, identical, renamed = [], [], []
    for s in other.samples:
        mine = by_name.get(s.name)
        if mine is None:
            out.append(s)
            taken.add(s.name)
            added.append(s.name)
        elif mine.content() == s.content():
            identical.append(s.name)
        else:
            new = _unique_name(s.name, taken)
            note = (s.notes + "\n" if s.notes else "") + f"renamed from {s.name!r} on merge (name conflict)"
            out.append(dataclasses.replace(s, name=new, notes=note))
            taken.add(new)
            renamed.append((s.name, new))
    lib = Library(samples=tuple(out), created=base.created or other.created, modified=now_iso())
    return MergeResult(library=lib, added=tuple(added), identical=tuple(identical), renamed=tuple(renamed))


# -- CSV ---------------------------------------------------------------------------------------

#: Columns of the CSV export, in order. Settings and spectra are JSON text in one cell.
CSV_COLUMNS: tuple[str, ...] = (
    "name", "kind", "source", "R", "R_stderr", "m", "m_stderr", "ior", "F0",
    "color_r", "color_g", "color_b", "color_spectrum", "R_settings", "m_settings",
    "R_input_sha256", "m_input_sha256", "use_in_calibration", "notes", "created", "modified",
)


def to_csv_text(library: Library) -> str:
    """The library as CSV text (header :data:`CSV_COLUMNS`); see :func:`from_csv`."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for s in library.samples:
        row: dict[str, Any] = {k: "" for k in CSV_COLUMNS}
        for k in ("name", "kind", "source", "notes", "created", "modified"):
            row[k] = getattr(s, k)
        for k in _NUMBER_FIELDS:
            v = getattr(s, k)
            row[k] = "" if v is None else repr(float(v))
        rgb = (s.color or {}).get("rgb")
        if rgb:
            row["color_r"], row["color_g"], row["color_b"] = (repr(float(c)) for c in rgb)
        if s.color and "spectrum" in s.color:
            row["color_spectrum"] = json.dumps(s.color["spectrum"])
        row["R_settings"] = json.dumps(s.R_settings) if s.R_settings else ""
        row["m_settings"] = json.dumps(s.m_settings) if s.m_settings else ""
        row["R_input_sha256"] = s.R_input_sha256 or ""
        row["m_input_sha256"] = s.m_input_sha256 or ""
        row["use_in_calibration"] = "true" if s.use_in_calibration else "false"
        writer.writerow(row)
    return buf.getvalue()


def to_csv(library: Library, path: str | os.PathLike) -> Path:
    """Write the library as CSV, atomically."""
    return write_text_atomic(path, to_csv_text(library))


def from_csv_text(text: str, origin: str = "CSV") -> Library:
    """Read samples from CSV text with a header row.

    Only the columns ``R`` and ``m`` are required (a plain PAIRS.csv); every other column
    of :data:`CSV_COLUMNS` is optional and unknown columns are ignored. Rows without a
    ``name`` are called ``"row N"`` (N = line number). Empty cells mean "not measured".
    """
    try:
        dialect = csv.Sniffer().sniff(text[:4096], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    reader = csv.DictReader(io.StringIO(text), dialect=dialect)
    header = [h.strip() for h in (reader.fieldnames or [])]
    if not {"R", "m"} <= set(header):
        raise UrushiInputError(f"{origin}: the header row {header} lacks the columns 'R' and 'm'; "
                               "the first line must name the columns, e.g. name,R,m")
    reader.fieldnames = header
    samples = []
    for row in _rows(reader, origin):
        line_no = reader.line_num  # csv skips blank lines, so count the reader's lines
        row = {k: (v or "").strip() for k, v in row.items() if k is not None}
        if not any(row.values()):
            continue
        d: dict[str, Any] = {"name": row.get("name") or f"row {line_no}"}
        where = f"line {line_no}"
        for k in ("kind", "notes", "created", "modified"):
            if row.get(k):
                d[k] = row[k]
        d["source"] = row.get("source") or "measured"
        for k in _NUMBER_FIELDS:
            d[k] = _number(origin, f"{where} column {k}", row.get(k))
        rgb = [row.get(f"color_{c}", "") for c in "rgb"]
        if any(rgb):
            d["color"] = {"rgb": [_number(origin, f"{where} column color_{c}", v) for c, v in zip("rgb", rgb)]}
        for k, target in (("color_spectrum", "color"), ("R_settings", "R_settings"), ("m_settings", "m_settings")):
            if row.get(k):
                try:
                    value = json.loads(row[k])
                except json.JSONDecodeError:
                    raise _err(origin, f"{where} column {k}", "is not valid JSON") from None
                d[target] = {"spectrum": value} if k == "color_spectrum" else value
        for k in ("R_input_sha256", "m_input_sha256"):
            if row.get(k):
                d[k] = row[k]
        if row.get("use_in_calibration"):
            flag = row["use_in_calibration"].lower()
            if flag not in ("true", "false", "1", "0", "yes", "no"):
                raise _err(origin, f"{where} column use_in_calibration", f"{flag!r} is not true/false")
            d["use_in_calibration"] = flag in ("true", "1", "yes")
        samples.append(_stamp(sample_from_dict(d, origin, where)))
    names = [s.name for s in samples]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UrushiInputError(f"{origin}: sample name(s) {', '.join(map(repr, dup))} appear on several rows; "
                               "names must be unique")
    return Library(samples=tuple(samples), created=now_iso(), modified=now_iso())


def _rows(reader: csv.DictReader, origin: str):
    """The reader's rows; a CSV-level failure (a field over 128 KiB, a NUL byte) is bad input."""
    try:
        yield from reader
    except csv.Error as exc:
        raise UrushiInputError(f"{origin}: line {reader.line_num}: {exc}; is this a CSV table of samples?") from None


def from_csv(path: str | os.PathLike) -> Library:
    """Read a CSV file (see :func:`from_csv_text`)."""
    text = read_text(path, "give a CSV table with a header row (e.g. name,R,m)")
    return from_csv_text(text.removeprefix("\ufeff"), origin=str(path))


def read_any(path: str | os.PathLike) -> Library:
    """A library from ``.json`` (the library format) or ``.csv`` (columns as :func:`from_csv`)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        return load(path)
    if suffix in (".csv", ".tsv", ".txt"):
        return from_csv(path)
    raise UrushiInputError(f"{path}: unknown file type {suffix!r}; give a .json library or a .csv table")


# -- calibration -------------------------------------------------------------------------------

def calibration_samples(library: Library) -> list[Sample]:
    """Samples that enter a calibration: both R and m measured and ``use_in_calibration``."""
    return [s for s in library.samples if s.R is not None and s.m is not None and s.use_in_calibration]


def calibrate(library: Library, *, method: str = "ols", ratio: float | None = None,
              require_intervals: bool = False):
    """Fit eq. 13 to the library's samples (:func:`urushi.core.calibration.regression.fit`).

    ``weighted`` uses each sample's ``m_stderr``; ``deming`` uses ``ratio`` or the samples'
    ``R_stderr`` and ``m_stderr``. A sample lacking a needed standard error is an error.
    """
    from . import regression

    used = calibration_samples(library)
    if len(used) < 2:
        raise UrushiInputError(f"the library has {len(used)} sample(s) with both R and m (and use_in_calibration); "
                               "a calibration needs at least 2 (3 or more for intervals)")

    def sigmas(key: str) -> list[float] | None:
        values = [getattr(s, key) for s in used]
        missing = [s.name for s, v in zip(used, values) if v is None]
        if missing and (method == "weighted" and key == "m_stderr" or method == "deming" and ratio is None):
            raise UrushiInputError(f"samples {', '.join(map(repr, missing))} have no {key}; method {method!r} "
                                   "needs it for every sample (or use method 'ols')")
        return None if missing else values  # type: ignore[return-value]

    sR = sigmas("R_stderr") if method == "deming" else None
    sm = sigmas("m_stderr") if method != "ols" else None
    return regression.fit([s.R for s in used], [s.m for s in used], method=method, sigma_R=sR,
                          sigma_m=sm, ratio=ratio, labels=[s.name for s in used],
                          require_intervals=require_intervals)


# -- presets -----------------------------------------------------------------------------------

_PAPER_REF = "Tominaga, Doi & Sakai 2025, J. Imaging (docs/design.md reference table)"

_PRESETS: tuple[dict[str, Any], ...] = (
    {"name": "lacquer C", "kind": "lacquer", "R": 0.0554, "m": 0.00287, "finish": "black lacquer",
     "notes": "glossy painted lacquer finish (test plate C); m grid minimum i = 349 → 0.002865, E = 0.001997"},
    {"name": "lacquer D", "kind": "lacquer", "R": 0.1062, "m": 0.011236, "finish": "black lacquer",
     "notes": "30 % glossy black lacquer painted finish (test plate D)"},
    {"name": "acrylic", "kind": "plastic", "R": 0.0310, "m": 0.002288, "finish": "black acrylic",
     "notes": "black acrylic board"},
    {"name": "PVC", "kind": "plastic", "R": 0.0740, "m": 0.002222, "finish": "black PVC",
     "notes": "black PVC board"},
    {"name": "towel holder (flat)", "kind": "lacquer", "m": 0.01859,
     "notes": "lacquer towel holder, flat part; R not published (§6.1, Fig. 15); colour not stated"},
    {"name": "sake cup", "kind": "lacquer", "R": 0.2560, "finish": "red lacquer",
     "notes": "red lacquer sake cup, flat bottom (§6.1); the paper derives m = 0.0193 from eq. 13 "
              "(its rounded coefficients give 0.0190); m is left empty because it was not measured"},
    {"name": "towel holder curved front", "kind": "lacquer", "m": 0.030,
     "notes": "concave front, render fit (§6.2); the paper derives R = 0.3887 from eq. 13"},
    {"name": "towel holder curved back", "kind": "lacquer", "m": 0.025,
     "notes": "convex back, render fit (§6.2); the paper derives R = 0.3285 from eq. 13"},
)


def _preset(p: dict[str, Any]) -> Sample:
    fields = {key: value for key, value in p.items() if key != "finish"}
    notes = [p["notes"], _PAPER_REF]
    if "finish" in p:
        finish = finishes.FINISHES[p["finish"]]
        fields.update(finish.fields())
        notes.append(finish.note())
    return make_sample(source="from the paper", **{**fields, "notes": "; ".join(notes)})


def presets() -> Library:
    """The paper's samples (docs/design.md table), each with ``source = "from the paper"``.

    Only measured quantities are filled in: values the paper derived through eq. 13 are in
    the notes, not in R or m, so that calibrating from the presets is not circular. Colour
    and IOR are documented stand-ins (:mod:`urushi.core.calibration.finishes`), said so in
    the notes; the towel holder's colour is not stated in the paper and stays empty.
    """
    samples = tuple(_preset(p) for p in _PRESETS)
    return Library(samples=samples, created=now_iso(), modified=now_iso())

