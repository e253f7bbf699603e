"""Argument parsing, output and error handling for the command line (see package docstring)."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Iterator, TextIO

from ..core.util.errors import UrushiDependencyError, UrushiInputError, UrushiWarning
from ..core.util.results import to_jsonable

REPORT_URL = "the Urushi issue tracker"


class UsageError(Exception):
    """A command-line usage error (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting, so errors stay one line."""

    def error(self, message: str) -> None:  # noqa: D102 (argparse API)
        raise UsageError(f"{message} (see `{self.prog} --help`)")


@dataclass
class Context:
    """What a command gets besides its arguments: progress output and the JSON flag."""

    json: bool = False
    stderr: TextIO = field(default_factory=lambda: sys.stderr)
    #: Exit status after the result is printed: a command that went on past failures (batch) sets 2.
    exit_status: int = 0
    _started: float = field(default_factory=time.perf_counter)
    _last_step: str = ""

    def progress(self, fraction: float, message: str) -> None:
        """Print ``[ 42%] message (3.1 s)`` on stderr; usable as a core progress callback."""
        elapsed = time.perf_counter() - self._started
        self.stderr.write(f"[{100 * fraction:3.0f}%] {message} ({elapsed:.1f} s)\n")
        self.stderr.flush()

    def fail(self, message: str) -> None:
        """One ``urushi: error:`` line now; the result is still printed, and the exit status is 2."""
        self.stderr.write(f"urushi: error: {message}\n")
        self.stderr.flush()
        self.exit_status = 2

    def warn(self, message: str) -> None:
        """Print a warning line on stderr (never on stdout: it is reserved for results)."""
        self.stderr.write(f"urushi: warning: {message}\n")
        self.stderr.flush()


def build_parser(prog: str, commands: list[ModuleType]) -> argparse.ArgumentParser:
    """The top-level parser with one sub-parser per command module."""
    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true",
                        help="print the result as one JSON object on stdout")
    parser = _Parser(prog=prog, description="Measured gloss: roughness from laser scans and HDR photos.",
                     parents=[common])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in commands:
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP, parents=[common])
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


@contextlib.contextmanager
def _stdout_reserved() -> Iterator[TextIO]:
    """Send everything written to stdout (Python *and* C level, e.g. Blender's own logging)
    to stderr while a command runs, and yield a stream to the real stdout for the result."""
    sys.stdout.flush()
    try:
        saved_fd = os.dup(1)
    except OSError:  # no real file descriptor (embedded interpreter without stdout)
        yield sys.stdout
        return
    real = os.fdopen(saved_fd, "w", encoding="utf-8", closefd=True)
    py_stdout = sys.stdout
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    try:
        yield real
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved_fd, 1)
        sys.stdout = py_stdout
        real.flush()
        real.close()


def _format_text(result: dict[str, Any]) -> str:
    lines = []
    for key, value in result.items():
        if isinstance(value, (dict, list)):
            value = json.dumps(to_jsonable(value))
        lines.append(f"{key}: {value}")
    return "\n".join(lines)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def run_command(argv: list[str], prog: str, commands: list[ModuleType]) -> int:
    """Parse ``argv``, run the command, print the result; return the exit status."""
    want_json = "--json" in argv
    parser = build_parser(prog, commands)
    with _stdout_reserved() as out:
        try:
            if not argv or argv in (["-h"], ["--help"]):
                out.write(parser.format_help())
                return 0 if argv else 2
            sys.stdout = out  # so that `COMMAND --help` prints on the real stdout
            try:
                args = parser.parse_args(argv)
            except SystemExit as exit_:  # --help of a sub-command
                return int(exit_.code or 0)
            finally:
                sys.stdout = sys.stderr
            if getattr(args, "_module", None) is None:
                raise UsageError(f"no command given (see `{prog} --help`)")
            ctx = Context(json=args.json)
            with warnings.catch_warnings():
                warnings.simplefilter("always", UrushiWarning)
                _show = warnings.showwarning

                def show(message, category, *rest):  # UrushiWarning → one `urushi: warning:` line
                    if issubclass(category, UrushiWarning):
                        ctx.warn(str(message))
                    else:
                        _show(message, category, *rest)

                warnings.showwarning = show
                result = args._module.run(args, ctx)
            payload = to_jsonable(result)
            out.write(json.dumps(payload, indent=2, sort_keys=False) + "\n" if ctx.json
                      else _format_text(payload) + "\n")
            return ctx.exit_status
        except (UsageError, UrushiInputError, UrushiDependencyError,
                FileNotFoundError, IsADirectoryError, PermissionError) as exc:
            message = _one_line(exc)
            if isinstance(exc, OSError) and exc.filename:
                message = f"{exc.filename}: {exc.strerror or message}; check the path"
            sys.stderr.write(f"{prog}: error: {message}\n")
            if want_json:
                out.write(json.dumps({"error": message, "status": 2}) + "\n")
            return 2
        except KeyboardInterrupt:
            sys.stderr.write(f"{prog}: interrupted\n")
            return 130
        except Exception as exc:  # an internal error: show everything, ask for a report
            traceback.print_exc()
            sys.stderr.write(f"{prog}: internal error: {_one_line(exc)}; "
                             f"please report it with the traceback above to {REPORT_URL}\n")
            if want_json:
                out.write(json.dumps({"error": _one_line(exc), "status": 1}) + "\n")
            return 1
