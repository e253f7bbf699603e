"""Argument parsing, output and error handling for the command line (see package docstring)."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import logging
import os
import signal
import sys
import tempfile
import traceback
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator, NamedTuple, Sequence, TextIO

from ..core.util import paths
from ..core.util.errors import UrushiDependencyError, UrushiInputError, UrushiWarning
from ..core.util.results import to_jsonable
from ..core.version import __version__
from ._context import Context, one_line

REPORT_URL = "the Urushi issue tracker"
#: OS errors that mean a wrong path or permission (exit 2); any other OSError is an internal error.
INPUT_OS_ERRORS = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError, FileExistsError)


class UsageError(Exception):
    """A command-line usage error (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting, so errors stay one line."""

    def error(self, message: str) -> None:  # noqa: D102 (argparse API)
        raise UsageError(f"{message} (see `{self.prog} --help`)")


#: The flags every command takes, before or after the command name: (flag, help).
SHARED_FLAGS: tuple[tuple[str, str], ...] = (
    ("--json", "print the result as one JSON object on stdout (errors too)"),
    ("--quiet", "no progress lines on stderr (warnings and errors still)"),
    ("--force", "replace an existing output of a different kind (e.g. a library where a calibration goes)"),
    ("--progress", "progress lines on stderr even when it is not a terminal (a log); by default only a "
                   "terminal shows progress, redrawn in place"),
)


def _shared(default: Any) -> _Parser:
    parser = _Parser(add_help=False)
    for flag, text in SHARED_FLAGS:
        parser.add_argument(flag, action="store_true", default=default, help=text)
    return parser


class LazyCommand(NamedTuple):
    """A command known by its name and help; its module (``module``, dotted) is imported only to run it."""

    NAME: str
    HELP: str
    module: str

    def load(self) -> ModuleType:
        """The command's module (``NAME``, ``HELP``, ``add_arguments``, ``run``)."""
        return importlib.import_module(self.module)


def _chosen(argv: Sequence[str], commands: Sequence[Any]) -> ModuleType | None:
    """The module of the command in ``argv`` (its first word that is not a flag: the top level's
    flags take no values), imported now; None for no or an unknown command (argparse says which)."""
    word = next((a for a in argv if not a.startswith("-")), None)
    for command in commands:
        if command.NAME == word:
            return command.load() if isinstance(command, LazyCommand) else command
    return None


def build_parser(prog: str, commands: Sequence[Any], chosen: ModuleType | None = None) -> argparse.ArgumentParser:
    """The top-level parser with one sub-parser per command (a module or a :class:`LazyCommand`).

    Only ``chosen`` (the command being run) gets its options; the others are a name and a help
    line, enough for ``urushi --help`` and for argparse to name the choices. The shared flags may
    stand before the command (``urushi --json predict``) or after it: the sub-parsers default them
    to SUPPRESS so that they do not overwrite the top level's value.
    """
    parser = _Parser(prog=prog, description="Measured gloss: roughness from laser scans and HDR photos.",
                     parents=[_shared(False)])
    parser.add_argument("--version", action="version", version=f"{prog} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for command in commands:
        p = sub.add_parser(command.NAME, help=command.HELP, description=command.HELP,
                           parents=[_shared(argparse.SUPPRESS)])
        if chosen is not None and command.NAME == chosen.NAME:
            chosen.add_arguments(p)
            p.set_defaults(_module=chosen)
    return parser


class _Held:
    """What C code printed on stdout during a command (Blender's "Info: Saved copy as …", Cycles'
    log): shown on stderr after a command that succeeded or crashed, dropped after a refusal, whose
    stderr is its one error line (issue 15)."""

    show = True


def _flush_c_stdio() -> None:
    """``fflush(NULL)``: C's buffered stdout reaches the held file before descriptor 1 is restored."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to ask (some embedded builds)
        pass


@contextlib.contextmanager
def _stdout_reserved() -> Iterator[tuple[TextIO, _Held]]:
    """While a command runs, Python's stdout goes to stderr and C-level stdout (file descriptor 1)
    to a private file (see :class:`_Held`); yield a stream to the real stdout for the result."""
    held = _Held()
    sys.stdout.flush()
    _flush_c_stdio()  # what C printed before the command (Blender's version line) stays on stdout
    try:
        saved_fd = os.dup(1)
    except OSError:  # no real file descriptor (embedded interpreter without stdout)
        yield sys.stdout, held
        return
    real = os.fdopen(saved_fd, "w", encoding="utf-8", closefd=True)
    py_stdout = sys.stdout
    sink = tempfile.TemporaryFile()
    os.dup2(sink.fileno(), 1)
    sys.stdout = sys.stderr
    try:
        yield real, held
    finally:
        _flush_c_stdio()
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved_fd, 1)
        sys.stdout = py_stdout
        sink.seek(0)
        printed = sink.read().decode(errors="replace")
        sink.close()
        if held.show and printed.strip():
            sys.stderr.write(printed if printed.endswith("\n") else printed + "\n")
            sys.stderr.flush()
        real.flush()
        real.close()


def _text_value(value: Any) -> str:
    """A result value as text: JSON for containers and None/bools (``null``, ``false``), never a repr."""
    if isinstance(value, (dict, list, bool)) or value is None:
        return json.dumps(value, ensure_ascii=False)
    return str(value)


def _format_text(result: dict[str, Any]) -> str:
    return "\n".join(f"{key}: {_text_value(value)}" for key, value in result.items())


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: unwinds like Ctrl-C, so every ``finally`` removes its temporaries."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def _signals_unwind() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` while a command runs (main thread only)."""
    def handler(signum, frame):
        raise Terminated(signum)

    saved = {}
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is None:
            continue  # Windows has no SIGHUP
        try:
            saved[signum] = signal.signal(signum, handler)
        except ValueError:  # not the main thread (e.g. called from a Blender worker)
            break
    try:
        yield
    finally:
        for signum, old in saved.items():
            signal.signal(signum, old)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGTERM, SIGHUP and SIGINT until the block is done (where the platform can)."""
    held = {getattr(signal, n) for n in ("SIGTERM", "SIGHUP", "SIGINT") if hasattr(signal, n)}
    if not hasattr(signal, "pthread_sigmask"):  # Windows: nothing to hold them with
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _check_files(module: ModuleType, args: argparse.Namespace) -> None:
    """Every input a regular file, no output an input, no other kind replaced (before any work)."""
    if not hasattr(module, "files"):
        return
    inputs, outputs = module.files(args)
    inputs = [(flag, Path(p)) for flag, p in inputs if p is not None]
    for flag, path in inputs:
        paths.check_input(flag, path)
    paths.check_outputs(inputs, outputs, force=args.force)


def _run_module(args: argparse.Namespace, ctx: Context) -> dict[str, Any]:
    """Run the command with warnings routed to ``ctx``; commit its staged outputs on success."""
    with warnings.catch_warnings():
        warnings.simplefilter("always", UrushiWarning)
        # NumPy's floating-point chatter is not for the user: results are checked for finiteness.
        warnings.simplefilter("ignore", RuntimeWarning)

        def show(message, category, *rest):  # any warning → one `urushi: warning:` line
            ctx.warn(str(message) if issubclass(category, UrushiWarning) else f"{category.__name__}: {message}")

        warnings.showwarning = show
        # exifread logs "Possibly corrupted field ..." for odd maker notes: not the user's concern,
        # and stderr on an error must be the one error line.
        logging.getLogger("exifread").setLevel(logging.ERROR)
        try:
            _check_files(args._module, args)
            result = dict(args._module.run(args, ctx))
            with _signals_deferred():  # all outputs move into place, or none: no signal in between
                ctx.staging.commit()
        except BaseException:
            ctx.clear_progress()  # the error line stands alone
            raise
        finally:
            ctx.staging.abort()
        ctx.end_progress()
    return result


def _payload(result: dict[str, Any], command: str, ctx: Context) -> dict[str, Any]:
    """The result with ``urushi_version``, ``command`` and every warning of the run."""
    payload = {"urushi_version": __version__, "command": command, **to_jsonable(result)}
    listed = [one_line(w) for w in payload.get("warnings") or []]
    payload["warnings"] = listed + [w for w in ctx.warnings if w not in listed]
    return payload


def _error_message(exc: BaseException) -> str:
    message = one_line(str(exc)) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename:
        message = one_line(f"{exc.filename}: {exc.strerror or message}; check the path")
    return message


def run_command(argv: list[str], prog: str, commands: Sequence[Any]) -> int:
    """Parse ``argv``, run the command, print the result; return the exit status.

    ``commands``: modules or :class:`LazyCommand` s, in the order of ``--help``.
    """
    want_json = "--json" in argv
    parser = build_parser(prog, commands, _chosen(argv, commands))
    with _stdout_reserved() as (out, held), _signals_unwind():
        try:
            if not argv or argv in (["-h"], ["--help"]):
                out.write(parser.format_help())
                return 0 if argv else 2
            sys.stdout = out  # so that `COMMAND --help` and `--version` print on the real stdout
            try:
                args = parser.parse_args(argv)
            except SystemExit as exit_:  # --help of a sub-command, --version
                return int(exit_.code or 0)
            finally:
                sys.stdout = sys.stderr
            if getattr(args, "_module", None) is None:
                raise UsageError(f"no command given (see `{prog} --help`)")
            ctx = Context(json=args.json, quiet=args.quiet, force=args.force, progress_lines=args.progress)
            payload = _payload(_run_module(args, ctx), args._module.NAME, ctx)
            out.write(json.dumps(payload, indent=2, sort_keys=False) + "\n" if ctx.json
                      else _format_text(payload) + "\n")
            return ctx.exit_status
        except (UsageError, UrushiInputError, UrushiDependencyError, *INPUT_OS_ERRORS) as exc:
            message = _error_message(exc)
            held.show = False  # the error line is all of stderr
            sys.stderr.write(f"{prog}: error: {message}\n")
            if want_json:
                out.write(json.dumps({"error": message, "status": 2}) + "\n")
            return 2
        except Terminated as exc:
            held.show = False
            sys.stderr.write(f"{prog}: terminated by {exc}\n")
            return 128 + exc.signum
        except KeyboardInterrupt:
            held.show = False
            sys.stderr.write(f"{prog}: interrupted\n")
            return 130
        except Exception as exc:  # an internal error: show everything, ask for a report
            return _internal_error(exc, prog, out, want_json)


def _internal_error(exc: BaseException, prog: str, out: TextIO, want_json: bool) -> int:
    traceback.print_exc()
    sys.stderr.write(f"{prog}: internal error: {_error_message(exc)}; "
                     f"please report it with the traceback above to {REPORT_URL}\n")
    if want_json:
        out.write(json.dumps({"error": _error_message(exc), "status": 1}) + "\n")
    return 1
