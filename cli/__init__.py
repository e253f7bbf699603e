"""The ``urushi`` command line, shared by ``python -m urushi`` and ``blender -b -c urushi``.

Every command is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)``
(numeric options typed with :mod:`~urushi.core.util.numbers`), ``files(args) -> (inputs, outputs)``
(``[(flag, path)]`` and :class:`~urushi.core.util.paths.Output` s, checked before any work: no output
is an input) and ``run(args, ctx) -> dict``, which writes every output to ``ctx.output(path)`` or
``ctx.output_folder(dir)`` (moved into place only when ``run`` returned); :data:`COMMANDS` lists
them in the order of ``--help``. To add a command: a module here and its name and ``HELP`` in
:data:`COMMAND_HELP` (the parser imports only the module of the command being run).
Conventions (docs/design.md): ``--json`` prints exactly one JSON object on stdout (with
``urushi_version``, ``command`` and ``warnings``); exit status 0 on success, 2 on bad input (one
line ``urushi: error: ...`` on stderr, no traceback), 1 on an internal error (traceback and a
request to report it).
"""

from __future__ import annotations

import sys
from typing import Sequence

from ._runner import LazyCommand, run_command

#: Every command with its one-line help (the module's ``HELP``; tests/core/test_cli.py compares them),
#: in the order ``urushi --help`` lists them. The parser is built from this table, and only the
#: command being run is imported: the modules together import SciPy, OpenImageIO and the fits
#: (~0.7 s of start-up, issue 17), which ``urushi version`` or ``urushi predict`` do not need.
COMMAND_HELP: dict[str, str] = {
    "version": "print Urushi's version",
    "doctor": "list the versions of Python, Blender and every dependency, and which are importable",
    "roughness": "roughness R (std-dev of surface normals) of a height map (.csv/.txt/.asc, .xyz, .npy, "
                 ".tif/.tiff/.exr, .x3p, .plu, .sur, .nms, .opd, .tmd, .sdf, .vk4/.vk3, .vk6/.vk7, .gwy, "
                 ".dat, .datx)",
    "merge": "merge bracketed RAW photos into a linear HDR EXR, optionally relative to a white reference",
    "fit-flat": "fit the Beckmann roughness m to the highlight in an HDR image of a flat sample (eq. 10-12)",
    "calibrate": "fit the R–m calibration line m = c0 + c1·R (paper eq. 13) to a PAIRS.csv or LIBRARY.json",
    "predict": "predict m from R (--R) or R from m (--m) with eq. 13; default calibration: the paper's",
    "material": "build a measured Blender material from m, R (through eq. 13) or a library sample into a .blend",
    "maps": "normal, height, R, m and roughness maps (float EXR) of a height map, at its pitch, with maps.json",
    "library": "publish library samples (and/or the paper's presets) as material assets into a .blend "
               "asset library",
    "scene": "build a Cycles scene of the capture geometry (preset or options, OBJ/PLY mesh) into a .blend",
    "fit-curved": "fit Beckmann m to an HDR photo of a curved object by rendering its mesh (analytic or "
                  "render method)",
    "batch": "run a measurement campaign (CAMPAIGN.toml) into a library, calibration and report; resumable",
    "demo": "run the whole pipeline on generated synthetic samples (laser scans, RAW brackets, a sake cup) "
            "into a folder with report.html, results.json and demo.blend",
}

#: Command modules of this package, in the order ``urushi --help`` lists them.
COMMANDS: tuple[str, ...] = tuple(COMMAND_HELP)


def module_name(command: str) -> str:
    """The module of ``command`` (``"fit-curved"`` → ``"urushi.cli.fit_curved"``)."""
    return f"{__name__}.{command.replace('-', '_')}"


def main(argv: Sequence[str] | None = None, prog: str = "urushi") -> int:
    """Run the command line and return the exit status (does not call ``sys.exit``)."""
    return run_command(list(sys.argv[1:] if argv is None else argv), prog,
                       [LazyCommand(name, text, module_name(name)) for name, text in COMMAND_HELP.items()])
