"""The sample library as a CSV table: export, and import of a library or a plain PAIRS.csv.

:func:`to_csv` writes every field of every sample (header :data:`CSV_COLUMNS`; settings and
spectra as JSON text in one cell); :func:`from_csv` reads such a table back, or any table
with at least the columns ``R`` and ``m`` (docs/library.md). Each row goes through
:func:`~urushi.core.calibration.library_records.sample_from_dict`, like a JSON record.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

from ..util.atomic import write_text_atomic
from ..util.errors import UrushiInputError
from ..util.jsonfile import read_text
from .library_records import (NUMBER_FIELDS, Library, check_unique_names, field_error, now_iso, number,
                              sample_from_dict, stamp)

#: Columns of the CSV export, in order. Settings and spectra are JSON text in one cell.
CSV_COLUMNS: tuple[str, ...] = (
    "name", "kind", "source", "R", "R_stderr", "m", "m_stderr", "ior", "F0",
    "color_r", "color_g", "color_b", "color_spectrum", "R_settings", "m_settings",
    "R_input_sha256", "m_input_sha256", "use_in_calibration", "notes", "created", "modified",
    "maps_dir", "maps_sha256",
)


def to_csv_text(library: Library) -> str:
    """The library as CSV text (header :data:`CSV_COLUMNS`); see :func:`from_csv`.

    >>> to_csv_text(Library()).split(",")[:4]
    ['name', 'kind', 'source', 'R']
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for s in library.samples:
        row: dict[str, Any] = {k: "" for k in CSV_COLUMNS}
        for k in ("name", "kind", "source", "notes", "created", "modified"):
            row[k] = getattr(s, k)
        for k in NUMBER_FIELDS:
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
        row["maps_dir"], row["maps_sha256"] = s.maps_dir, s.maps_sha256 or ""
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

    >>> lib = from_csv_text("R,m\\n0.05,0.004\\n0.10,\\n")
    >>> [(s.name, s.R, s.m) for s in lib.samples]
    [('row 2', 0.05, 0.004), ('row 3', 0.1, None)]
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
        if any(row.values()):
            where = f"line {line_no}"
            samples.append(stamp(sample_from_dict(_row_record(row, line_no, origin), origin, where)))
    check_unique_names(samples, origin, "appear on several rows")
    return Library(samples=tuple(samples), created=now_iso(), modified=now_iso())


def _row_record(row: dict[str, str], line_no: int, origin: str) -> dict[str, Any]:
    """One CSV row (stripped cells) as a sample record for :func:`sample_from_dict`."""
    d: dict[str, Any] = {"name": row.get("name") or f"row {line_no}"}
    where = f"line {line_no}"
    for k in ("kind", "notes", "created", "modified"):
        if row.get(k):
            d[k] = row[k]
    d["source"] = row.get("source") or "measured"
    for k in NUMBER_FIELDS:
        d[k] = number(origin, f"{where} column {k}", row.get(k))
    rgb = [row.get(f"color_{c}", "") for c in "rgb"]
    if any(rgb):
        d["color"] = {"rgb": [number(origin, f"{where} column color_{c}", v) for c, v in zip("rgb", rgb)]}
    for k, target in (("color_spectrum", "color"), ("R_settings", "R_settings"), ("m_settings", "m_settings")):
        if row.get(k):
            try:
                value = json.loads(row[k])
            except json.JSONDecodeError:
                raise field_error(origin, f"{where} column {k}", "is not valid JSON") from None
            d[target] = {"spectrum": value} if k == "color_spectrum" else value
    for k in ("R_input_sha256", "m_input_sha256", "maps_dir", "maps_sha256"):
        if row.get(k):
            d[k] = row[k]
    if row.get("use_in_calibration"):
        flag = row["use_in_calibration"].lower()
        if flag not in ("true", "false", "1", "0", "yes", "no"):
            raise field_error(origin, f"{where} column use_in_calibration", f"{flag!r} is not true/false")
        d["use_in_calibration"] = flag in ("true", "1", "yes")
    return d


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
