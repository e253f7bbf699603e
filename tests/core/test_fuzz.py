"""The fuzzer's fixed small seed set (tools/fuzz.py; `make fuzz` runs 200 mutations per format).

Four seeded mutations of every input format run through ``urushi.cli.main`` in forked
children with time and memory limits. A format passes when none of its cases crashes (exit 1,
traceback, MemoryError), hangs, prints more than one error line, modifies an input or leaves a
temporary or partial output behind.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("urushi_tools_fuzz", REPO / "tools" / "fuzz.py")
fuzz = sys.modules.setdefault(_spec.name, importlib.util.module_from_spec(_spec))  # dataclasses look it up
_spec.loader.exec_module(fuzz)

#: Formats whose readers belong to another engineer and still fail on these seeds (issue 15):
#: the test is expected to fail for them, strictly, so that fixing the reader flips it and the
#: entry must be removed. Each names the defect the fuzzer found.
KNOWN_DEFECTS: dict[str, str] = {}
PER_FORMAT = 4


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("fuzz") / "summary.json"
    done = subprocess.run([sys.executable, str(REPO / "tools" / "fuzz.py"), "--per-format", str(PER_FORMAT),
                           "--json", str(out)], capture_output=True, text=True, timeout=600, cwd=str(REPO))
    assert done.returncode in (0, 1), done.stderr  # 1: defects found (checked per format below)
    return json.loads(out.read_text())


@pytest.mark.parametrize("fmt", [pytest.param(f, marks=pytest.mark.xfail(reason=KNOWN_DEFECTS[f], strict=True))
                                 if f in KNOWN_DEFECTS else f for f in sorted(fuzz.FORMATS)])
def test_no_defect_in_the_fixed_seed_set(fmt: str, campaign: dict) -> None:
    counts = campaign["counts"][fmt]
    assert sum(counts.values()) == PER_FORMAT
    defects = [d for d in campaign["defects"] if d["format"] == fmt]
    assert not defects, "\n".join(f"{d['kind']} --format {fmt} --case {d['case']} ({d['mutation']}): {d['line']}"
                                  for d in defects)


def test_the_classifier_sees_each_kind_of_defect() -> None:
    """The checks the campaign relies on would fail when they should."""
    assert fuzz._classify(None, "", False) == "hang"
    assert fuzz._classify(1, "Traceback (most recent call last):\n...", False) == "crash"
    assert fuzz._classify(1, "MemoryError\n", False) == "memory"
    assert fuzz._classify(-9, "", False) == "memory"
    assert fuzz._classify(2, "urushi: error: a\nRuntimeWarning: overflow\n", False) == "stderr"
    assert fuzz._classify(2, "urushi: warning: odd\nurushi: error: bad; fix it\n", False) == "refused"
    assert fuzz._classify(2, "[ 10%] reading (0.0 s)\nurushi: error: bad; fix it\n", False) == "stderr"
    assert fuzz._classify(0, "", False) == "accepted"


def test_mutations_are_seeded_and_change_the_input() -> None:
    import random

    data = b"name,R,m\na,0.03,0.0022\nb,0.06,0.0028\n" * 4
    runs = [fuzz.mutate("pairs-csv", data, random.Random("15:pairs-csv:3")) for _ in range(2)]
    assert runs[0] == runs[1] and runs[0][0] != data
    zipped = fuzz.FORMATS["x3p"]
    assert zipped.name == "x3p" and any(fuzz.mutate("x3p", _x3p_bytes(), random.Random(f"s{i}"))[1].startswith("zip:")
                                        for i in range(8))


def _x3p_bytes() -> bytes:
    import tempfile

    return fuzz.inputs._x3p(Path(tempfile.mkdtemp())).read_bytes()
