"""The sample library: measured (R, m) samples in a versioned JSON file (docs/library.md).

A library is a list of :class:`Sample` records — name, kind, R with its settings and the
input file's SHA-256, m with its fit settings, F0/IOR, colour, notes, dates and source —
that Urushi reads (:func:`load`, :func:`from_csv`), checks (:func:`validate`), writes
atomically (:func:`save`, :func:`to_csv`), merges without losing entries (:func:`merge`) and
calibrates from (:func:`calibrate`). :func:`presets` gives the paper's samples, each marked
``source = "from the paper"``.

This module is the library's one entry point: the records and their checks
(:mod:`~urushi.core.calibration.library_records`) and the CSV table
(:mod:`~urushi.core.calibration.library_csv`) are re-exported here, so callers write
``library.Sample``, ``library.from_csv``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_json
from ..util.results import ResultMixin
from . import finishes, regression
from .library_csv import CSV_COLUMNS, from_csv, from_csv_text, to_csv, to_csv_text
from .library_records import (FORMAT, KINDS, SOURCES, VERSION, Library, Sample, check_unique_names,
                              make_sample, now_iso, sample_from_dict)

__all__ = ["FORMAT", "VERSION", "SOURCES", "KINDS", "CSV_COLUMNS", "Sample", "Library", "MergeResult",
           "now_iso", "sha256_file", "sample_from_dict", "make_sample", "validate", "load", "save",
           "merge", "to_csv_text", "to_csv", "from_csv_text", "from_csv", "read_any",
           "calibration_samples", "calibrate", "presets"]


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (for ``R_input_sha256`` / ``m_input_sha256``)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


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
    check_unique_names(out, origin)
    return Library(samples=out, version=VERSION, created=str(d.get("created", "")),
                   modified=str(d.get("modified", "")))


def load(path: str | os.PathLike) -> Library:
    """Read and validate a library JSON file."""
    d = read_json(path, "fix the file or export it again")
    return validate(d, origin=str(path))


def save(library: Library, path: str | os.PathLike) -> Path:
    """Write the library as JSON, atomically (the old file stays intact on failure)."""
    return write_text_atomic(path, json.dumps(library.to_file_dict(), indent=2, ensure_ascii=False) + "\n")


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


# -- files of either kind ---------------------------------------------------------------------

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
              require_intervals: bool = False) -> regression.Calibration:
    """Fit eq. 13 to the library's samples (:func:`urushi.core.calibration.regression.fit`).

    ``weighted`` uses each sample's ``m_stderr``; ``deming`` uses ``ratio`` or the samples'
    ``R_stderr`` and ``m_stderr``. A sample lacking a needed standard error is an error.
    """
    how = regression.regression_method(method)
    used = calibration_samples(library)
    if len(used) < 2:
        raise UrushiInputError(f"the library has {len(used)} sample(s) with both R and m (and use_in_calibration); "
                               "a calibration needs at least 2 (3 or more for intervals)")

    def sigmas(key: str) -> list[float] | None:
        values = [getattr(s, key) for s in used]
        missing = [s.name for s, v in zip(used, values) if v is None]
        if missing and (how.weighted_by_sigma_m and key == "m_stderr" or how.errors_in_R and ratio is None):
            raise UrushiInputError(f"samples {', '.join(map(repr, missing))} have no {key}; method {method!r} "
                                   "needs it for every sample (or use method 'ols')")
        return None if missing else values  # type: ignore[return-value]

    sR = sigmas("R_stderr") if how.errors_in_R else None
    sm = sigmas("m_stderr") if how.weighted_by_sigma_m or how.errors_in_R else None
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

