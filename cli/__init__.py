"""The ``urushi`` command line, shared by ``python -m urushi`` and ``blender -b -c urushi``.

Every command is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)``
(numeric options typed with :mod:`~urushi.core.util.numbers`), ``files(args) -> (inputs, outputs)``
(``[(flag, path)]`` and :class:`~urushi.core.util.paths.Output` s, checked before any work: no output
is an input) and ``run(args, ctx) -> dict``, which writes every output to ``ctx.output(path)`` or
``ctx.output_folder(dir)`` (moved into place only when ``run`` returned); :data:`COMMANDS` lists
them in the order of ``--help``. To add a command: a module here and its name in :data:`COMMANDS`.
Conventions (docs/design.md): ``--json`` prints exactly one JSON object on stdout (with
``urushi_version``, ``command`` and ``warnings``); exit status 0 on success, 2 on bad input (one
line ``urushi: error: ...`` on stderr, no traceback), 1 on an internal error (traceback and a
request to report it).
"""

from __future__ import annotations

import importlib
import sys
from typing import Sequence

from ._runner import run_command

#: Command modules of this package, in the order ``urushi --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "version",
    "doctor",
    "roughness",
    "merge",
    "fit-flat",
    "calibrate",
    "predict",
    "material",
    "maps",
    "library",
    "scene",
    "fit-curved",
    "batch",
    "demo",
)


def _load(name: str):
    return importlib.import_module(f".{name.replace('-', '_')}", __name__)


def main(argv: Sequence[str] | None = None, prog: str = "urushi") -> int:
    """Run the command line and return the exit status (does not call ``sys.exit``)."""
    return run_command(list(sys.argv[1:] if argv is None else argv), prog,
                       [_load(name) for name in COMMANDS])
