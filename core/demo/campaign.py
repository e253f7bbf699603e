"""The demo's measurements as a campaign file (``out/demo/campaign.toml``, docs/campaign.md).

``urushi batch out/demo/campaign.toml -o OUT`` then measures the same files with the same
options through the command line, one process per step, and gives the same R and m as the
demo's own library.json (tests/core/test_campaign.py checks it to the last bit).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..util.atomic import write_text_atomic


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))  # a JSON string is a TOML basic string


def _table(header: str, values: dict[str, Any]) -> list[str]:
    return [f"[{header}]", *(f"{k} = {_toml_value(v)}" for k, v in values.items()), ""]


def write_campaign(run: Any, roughness: dict[str, Any], fit_flat: dict[str, Any],
                   path: str | os.PathLike | None = None) -> Path:
    """Write ``campaign.toml`` (default: in the demo's folder) for the flat samples of a demo run,
    with paths relative to it.

    ``roughness`` and ``fit_flat`` are the demo's options as ``urushi roughness`` and
    ``urushi fit-flat`` flags (names without ``--``).
    """
    path = Path(path) if path is not None else Path(run.out) / "campaign.toml"
    rel = lambda p: os.path.relpath(Path(p), path.parent).replace(os.sep, "/")  # noqa: E731
    lines = ["# Urushi campaign written by `urushi demo`: the demo's flat samples, measured again",
             "# by `urushi batch campaign.toml -o OUT` (docs/campaign.md). SYNTHETIC data.", ""]
    lines += _table("campaign", {"name": "Urushi demo (synthetic)", "calibration": "fit"})
    lines += _table("defaults.roughness", roughness)
    lines += _table("defaults.fit_flat", fit_flat)
    for s in run.samples:
        lines += ["[[sample]]", *(f"{k} = {_toml_value(v)}" for k, v in {
            "name": s.sample.name, "kind": s.sample.kind, "ior": 1.5, "color_rgb": list(s.sample.base_color),
            "scans": [rel(s.scan_file)], "bracket": [rel(p) for p in s.raw_files],
            "white": [rel(p) for p in run.white_files]}.items()), ""]
    return write_text_atomic(path, "\n".join(lines))
