"""The command line imports only the command it runs (issue 17: start-up time).

The parser is built from ``cli.COMMAND_HELP``; these tests keep that table equal to the modules
and check, in a fresh interpreter, which command modules a run imported.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

from urushi import cli

PROBE = """
import json, sys
from urushi.cli import main
status = main(sys.argv[1:])
loaded = sorted(m for m in sys.modules if m.startswith("urushi.cli.") and m != "urushi.cli._runner"
                and m != "urushi.cli._context")
sys.stderr.write("\\nLOADED " + json.dumps({"status": status, "cli": loaded, "scipy": "scipy" in sys.modules}) + "\\n")
"""


def _imports_of(*argv: str) -> dict:
    """Run ``main(argv)`` in a fresh interpreter: its exit status and the command modules it imported."""
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True,
                          timeout=120, cwd="/")
    return json.loads(done.stderr.rsplit("LOADED ", 1)[1])


@pytest.mark.parametrize("name", cli.COMMANDS)
def test_the_help_table_is_each_modules_own(name: str) -> None:
    module = importlib.import_module(cli.module_name(name))
    assert (module.NAME, module.HELP) == (name, cli.COMMAND_HELP[name])


def test_every_command_module_is_in_the_table() -> None:
    from pathlib import Path

    files = {p.stem for p in Path(cli.__file__).parent.glob("*.py") if not p.stem.startswith("_")}
    assert files == {name.replace("-", "_") for name in cli.COMMANDS}


@pytest.mark.parametrize("argv, module", [(["version"], "urushi.cli.version"),
                                          (["--json", "predict", "--R", "0.2"], "urushi.cli.predict"),
                                          (["scene", "--help"], "urushi.cli.scene")])
def test_a_command_imports_only_its_own_module(argv: list[str], module: str) -> None:
    seen = _imports_of(*argv)
    assert seen["status"] == 0
    assert seen["cli"] == [module]


def test_version_and_the_top_level_help_import_no_scipy() -> None:
    for argv in (["version"], ["--help"]):
        seen = _imports_of(*argv)
        assert seen["status"] == 0 and not seen["scipy"], argv
    assert _imports_of("--help")["cli"] == []
