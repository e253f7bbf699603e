"""Every real height-map file in ``tests/data/realdata/heightmaps/`` through the real CLI.

The rows live in ``table_*.py`` beside this file (``ROWS`` lists, documented in
``table_x3p.py``); a file without a row, or a row without a file, fails.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from urushi.cli import main

HERE = Path(__file__).resolve().parent
DATA = HERE.parent / "data" / "realdata" / "heightmaps"


def _tables() -> list[dict]:
    rows = []
    for path in sorted(HERE.glob("table_*.py")):
        spec = importlib.util.spec_from_file_location(f"realdata_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rows += [dict(row, table=path.name) for row in module.ROWS]
    return rows


ROWS = _tables()


def _id(row: dict) -> str:
    return " ".join([row["file"], *row["args"]])


def test_every_file_has_a_row_and_every_row_a_file() -> None:
    files = {p.name for p in DATA.iterdir() if p.is_file()}
    named = {row["file"] for row in ROWS}
    assert files == named, f"files without a row: {files - named}; rows without a file: {named - files}"
    sources = (DATA.parent / "SOURCES.md").read_text(encoding="utf-8")
    assert all(f"`{name}`" in sources for name in files), "every copied file is named in SOURCES.md"


@pytest.mark.parametrize("row", ROWS, ids=_id)
def test_real_file_gives_its_expected_outcome(row: dict, capfd: pytest.CaptureFixture) -> None:
    code = main(["roughness", str(DATA / row["file"]), "--json", *row["args"]])
    out, err = capfd.readouterr()
    assert "Traceback" not in err
    warnings = [line for line in err.splitlines() if line.startswith("urushi: warning: ")]
    if "refused" in row:
        errors = [line for line in err.splitlines() if line.startswith("urushi: error: ")]
        assert code == 2 and len(errors) == 1, err
        assert re.search(row["refused"], errors[0]), errors[0]
        return
    assert code == 0, err
    result = json.loads(out)
    for key, want in row["expect"].items():
        if isinstance(want, float):
            assert result[key] == pytest.approx(want, rel=row.get("rel", 1e-9), abs=0), key
        else:
            assert result[key] == want, key
    wanted = row.get("warnings", [])
    assert len(warnings) == len(wanted) and all(re.search(w, line) for w, line in zip(wanted, warnings)), warnings
