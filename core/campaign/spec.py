"""The campaign file: samples and, per sample, its measurements (docs/campaign.md).

A campaign is a TOML file. Defaults for each step come first (``[defaults.roughness]``,
``[defaults.merge]``, ``[defaults.fit_flat]``, ``[defaults.fit_curved]``), then one
``[[sample]]`` table per sample with its files and per-step overrides::

    [campaign]
    name = "Lacquer panels, December"
    calibration = "fit"              # fit eq. 13 on the campaign; "paper"; or a calibration file

    [defaults.roughness]             # options of `urushi roughness`, flag names without "--"
    detrend = "plane"
    k = 6

    [defaults.fit_flat]
    deg_per_px = 0.0246
    offset = true                    # a flag: true adds it, false leaves it out

    [[sample]]
    name = "lacquer A"
    kind = "lacquer"                 # library fields: kind, ior, color_rgb, notes
    scans = ["laser/A_*.x3p"]        # globs, relative to the campaign file
    bracket = ["raw/A/*.dng"]
    white = ["raw/white/*.dng"]
    [sample.fit_flat]
    distance_mm = 1000.0

Mistakes raise one :class:`~urushi.core.util.errors.UrushiInputError` naming the file and, for
each mistake, its line and what is wrong: all are collected, so one run shows every mistake.
"""

from __future__ import annotations

import glob
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..util.errors import UrushiInputError

#: Step tables a sample may have, and the ``urushi`` command each runs.
STEP_COMMANDS: dict[str, str] = {"roughness": "roughness", "merge": "merge", "fit_flat": "fit-flat",
                                 "fit_curved": "fit-curved"}
#: File lists of a sample (globs) and what they feed.
FILE_KEYS = ("scans", "bracket", "white")
#: Library fields a sample may set (core.calibration.library.Sample).
SAMPLE_FIELDS = {"name": str, "kind": str, "ior": float, "color_rgb": list, "notes": str}
#: Options that name files of fit_curved (resolved like the file lists, not globbed).
CURVED_FILES = ("hdr", "mesh", "capture")
#: Options the campaign sets itself; a campaign file may not set them.
RESERVED_OPTIONS = {"json", "output", "o", "white", "file", "image", "raw", "plot", "quiet"}
MAX_SAMPLES = 10_000

Scalar = str | int | float | bool


@dataclass(frozen=True)
class SampleSpec:
    """One sample of a campaign: its files (resolved, sorted) and its step options."""

    name: str
    line: int
    scans: tuple[Path, ...] = ()
    bracket: tuple[Path, ...] = ()
    white: tuple[Path, ...] = ()
    fields: dict[str, Any] = field(default_factory=dict)         #: kind, ior, color_rgb, notes
    options: dict[str, dict[str, Any]] = field(default_factory=dict)  #: step → option → value


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign file."""

    path: Path
    name: str
    calibration: str                  #: "fit", "paper" or a file path
    samples: tuple[SampleSpec, ...]


def _line_of(text: str, pattern: str, start: int = 1) -> int:
    """Line number (1-based) of the first line from ``start`` matching ``pattern`` (else ``start``)."""
    rx = re.compile(pattern)
    for i, line in enumerate(text.splitlines()[start - 1:], start):
        if rx.search(line):
            return i
    return start


def _check_option(step: str, key: str, value: Any) -> str | None:
    """What is wrong with one step option, or None."""
    if not re.fullmatch(r"[a-z][a-z0-9_]*", key):
        return f"[{step}] option {key!r} is not an option name (lower case, words joined by _)"
    if key in RESERVED_OPTIONS:
        return f"[{step}] option {key!r} is set by the campaign itself"
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, (str, int, float, bool)) and not isinstance(v, dict) for v in values):
        return f"[{step}] {key} = {value!r}: give a number, a string, true/false or a list of them"
    if any(isinstance(v, float) and not math.isfinite(v) for v in values):
        return f"[{step}] {key} = {value!r}: not a finite number"
    if isinstance(value, list) and any(isinstance(v, bool) for v in values):
        return f"[{step}] {key}: a list of true/false is not an option value"
    return None


def _options(table: Any, where: str, errors: list[str], line_of=None) -> dict[str, dict[str, Any]]:
    """Step tables (``{step: {option: value}}``), each option checked; ``line_of(key)`` → its line."""
    out: dict[str, dict[str, Any]] = {}
    for step, opts in (table or {}).items():
        if step not in STEP_COMMANDS:
            errors.append(f"{where}: unknown step [{step}] (known: {', '.join(STEP_COMMANDS)})")
            continue
        if not isinstance(opts, dict):
            errors.append(f"{where}: [{step}] must be a table of options")
            continue
        for key, value in opts.items():
            if (problem := _check_option(step, key, value)) is not None:
                errors.append((f"line {line_of(key)}: " if line_of else "") + f"{where}: {problem}")
        out[step] = dict(opts)
    return out


def _files(base: Path, patterns: Any, what: str, errors: list[str]) -> tuple[Path, ...]:
    if patterns is None:
        return ()
    if isinstance(patterns, str):
        patterns = [patterns]
    if not isinstance(patterns, list) or not all(isinstance(p, str) for p in patterns):
        errors.append(f"{what}: give a file name or a list of them (globs allowed)")
        return ()
    found: list[Path] = []
    for pattern in patterns:
        full = str(base / pattern)
        hits = sorted(glob.glob(full)) if glob.has_magic(pattern) else ([full] if Path(full).exists() else [])
        if not hits:
            errors.append(f"{what}: {pattern!r} matches no file (relative to {base})")
        found += [Path(h).resolve() for h in hits]
    return tuple(dict.fromkeys(found))


def _sample(raw: Any, index: int, base: Path, text: str, defaults: dict, errors: list[str]) -> SampleSpec | None:
    line = _line_of(text, r"^\s*\[\[\s*sample\s*\]\]", 1)
    for _ in range(index):
        line = _line_of(text, r"^\s*\[\[\s*sample\s*\]\]", line + 1)
    if not isinstance(raw, dict):
        errors.append(f"line {line}: [[sample]] must be a table")
        return None
    name = raw.get("name")
    key_line = lambda key: _line_of(text, rf"^\s*{re.escape(key)}\s*=", line)  # noqa: E731
    at = lambda key: f"line {key_line(key)}: sample {name!r}"  # noqa: E731
    where = f"line {line}: sample {name!r}" if isinstance(name, str) else f"line {line}: [[sample]]"
    if not isinstance(name, str) or not name.strip():
        errors.append(f"{where}: needs a name (name = \"...\")")
        return None
    known = set(SAMPLE_FIELDS) | set(FILE_KEYS) | set(STEP_COMMANDS)
    for key in raw:
        if key not in known:
            errors.append(f"{at(key)}: unknown key {key!r} (known: {', '.join(sorted(known))})")
    fields: dict[str, Any] = {}
    for key, kind in SAMPLE_FIELDS.items():
        if key == "name" or key not in raw:
            continue
        value = raw[key]
        ok = isinstance(value, kind) or (kind is float and isinstance(value, int) and not isinstance(value, bool))
        if key == "color_rgb":
            ok = ok and len(value) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                and math.isfinite(v) and 0 <= v <= 1 for v in value)
        if key == "ior":
            ok = ok and math.isfinite(float(value)) and 1.0 < float(value) <= 3.0
        if not ok:
            errors.append(f"{at(key)}: {key} = {value!r} is not valid"
                          + (" (three numbers in 0…1)" if key == "color_rgb" else
                             " (1 < IOR ≤ 3)" if key == "ior" else f" (a {kind.__name__})"))
        else:
            fields[key] = float(value) if kind is float else value
    n_errors = len(errors)
    files = {k: _files(base, raw.get(k), f"{at(k)}: {k}", errors) for k in FILE_KEYS}
    missing_files = len(errors) > n_errors
    options = {step: dict(opts) for step, opts in defaults.items()}
    tables = {s: raw[s] for s in STEP_COMMANDS if s in raw}
    for step, opts in _options(tables, f"sample {name!r}", errors, key_line).items():
        options[step] = {**options.get(step, {}), **opts}
    curved = options.get("fit_curved")
    if curved is not None and "fit_curved" in raw:
        for key in CURVED_FILES:
            if key in curved and isinstance(curved[key], str):
                (path,) = _files(base, curved[key], f"{where}: fit_curved.{key}", errors) or (None,)
                curved[key] = str(path) if path else curved[key]
        if not isinstance(curved.get("hdr"), str) or not isinstance(curved.get("mesh"), str):
            errors.append(f"{where}: [sample.fit_curved] needs hdr = \"PHOTO.exr\" and mesh = \"MESH.obj\"")
    else:
        options.pop("fit_curved", None)  # defaults alone do not make a curved fit
    if files["bracket"] and len(files["bracket"]) < 2:
        errors.append(f"{where}: bracket: an HDR merge needs at least 2 RAW frames")
    if not (files["scans"] or files["bracket"] or curved or missing_files):
        errors.append(f"{where}: has nothing to measure (give scans, a bracket or [sample.fit_curved])")
    return SampleSpec(name=name.strip(), line=line, scans=files["scans"], bracket=files["bracket"],
                      white=files["white"], fields=fields, options=options)


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign file.

    Parameters
    ----------
    path
        The campaign TOML file. Relative file names in it are relative to its folder.

    Returns
    -------
    CampaignSpec

    Raises
    ------
    UrushiInputError
        Every mistake found, one per line, each with its line number.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except OSError as exc:
        raise UrushiInputError(f"{path}: cannot read the campaign file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise UrushiInputError(f"{path}: not a UTF-8 text file; a campaign file is TOML") from None
    except tomllib.TOMLDecodeError as exc:
        raise UrushiInputError(f"{path}: not valid TOML: {exc}") from None
    errors: list[str] = []
    for key in data:
        if key not in ("campaign", "defaults", "sample"):
            where = _line_of(text, r"^\s*\[?\s*" + re.escape(key) + r"\b")
            errors.append(f"line {where}: unknown table or key {key!r} (known: [campaign], [defaults.STEP], [[sample]])")
    head = data.get("campaign", {})
    name = head.get("name", path.stem) if isinstance(head, dict) else path.stem
    calibration = head.get("calibration", "fit") if isinstance(head, dict) else "fit"
    cal_line = _line_of(text, r"^\s*calibration\s*=")
    if not isinstance(calibration, str):
        errors.append(f"line {cal_line}: calibration must be \"fit\", \"paper\" "
                      "or a file name")
        calibration = "fit"
    elif calibration not in ("fit", "paper"):
        resolved = (path.parent / calibration)
        if not resolved.is_file():
            errors.append(f"line {cal_line}: calibration file {calibration!r} not found")
        calibration = str(resolved.resolve())
    defaults = _options(data.get("defaults", {}), "[defaults]", errors)
    raw_samples = data.get("sample", [])
    if not isinstance(raw_samples, list) or not raw_samples:
        errors.append("no samples: add one [[sample]] table per sample")
        raw_samples = []
    if len(raw_samples) > MAX_SAMPLES:
        errors.append(f"{len(raw_samples)} samples: at most {MAX_SAMPLES} per campaign file")
        raw_samples = []
    samples = [s for i, raw in enumerate(raw_samples)
               if (s := _sample(raw, i, path.parent, text, defaults, errors)) is not None]
    seen: dict[str, int] = {}
    for s in samples:
        if s.name in seen:
            errors.append(f"line {s.line}: sample name {s.name!r} is used twice (also line {seen[s.name]})")
        seen.setdefault(s.name, s.line)
    if errors:
        # One line (the CLI's error policy), every mistake in it.
        raise UrushiInputError(f"{path}: " + (errors[0] if len(errors) == 1 else
                                               f"{len(errors)} mistakes: " + "; ".join(errors)))
    return CampaignSpec(path=path.resolve(), name=str(name), calibration=calibration, samples=tuple(samples))
