"""What a command gets besides its arguments: progress, warnings, and its staged outputs."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from ..core.util.atomic import Staging


def one_line(text: str) -> str:
    """``text`` with every run of whitespace (newlines in a path included) as one space."""
    return " ".join(str(text).split())


@dataclass
class Context:
    """Progress and warnings on stderr, the flags every command shares, and the outputs.

    Attributes
    ----------
    json, quiet, force, progress
        The shared flags: result as JSON, no progress, replace outputs of another kind, progress
        lines even where stderr is not a terminal.
    warnings
        Every warning of the run, in order (the JSON result's ``warnings`` lists them all).
    staging
        Where the command writes its outputs (:meth:`output`, :meth:`output_folder`); the
        runner moves them into place only after the command succeeded.
    """

    json: bool = False
    quiet: bool = False
    force: bool = False
    progress_lines: bool = False
    stderr: TextIO = field(default_factory=lambda: sys.stderr)
    warnings: list[str] = field(default_factory=list)
    staging: Staging = field(default_factory=Staging)
    #: Exit status after the result is printed: a command that went on past failures (batch) sets 2.
    exit_status: int = 0
    _started: float = field(default_factory=time.perf_counter)
    _open_line: bool = False

    def _tty(self) -> bool:
        try:
            return bool(self.stderr.isatty())
        except (AttributeError, ValueError):
            return False

    def progress(self, fraction: float, message: str) -> None:
        """``[ 42%] message (3.1 s)`` on stderr, redrawn in place on a terminal.

        Elsewhere (a pipe, a log file) nothing unless ``--progress`` asked for one line each: stderr
        of a failed command is then its one error line (issue 15). Usable as a core
        :data:`~urushi.core.util.progress.ProgressCallback`; silent with ``--quiet``.
        """
        if self.quiet or not (self._tty() or self.progress_lines):
            return
        elapsed = time.perf_counter() - self._started
        line = f"[{100 * fraction:3.0f}%] {one_line(message)} ({elapsed:.1f} s)"
        if self._tty():
            self.stderr.write(f"\r\x1b[K{line}")
            self._open_line = True
        else:
            self.stderr.write(line + "\n")
        self.stderr.flush()

    def end_progress(self) -> None:
        """End a progress line left open on a terminal, so the next line starts clean."""
        if self._open_line:
            self.stderr.write("\n")
            self.stderr.flush()
            self._open_line = False

    def clear_progress(self) -> None:
        """Erase a progress line left open on a terminal: a failed command shows only its error."""
        if self._open_line:
            self.stderr.write("\r\x1b[K")
            self.stderr.flush()
            self._open_line = False

    def fail(self, message: str) -> None:
        """One ``urushi: error:`` line now; the result is still printed, and the exit status is 2."""
        self.end_progress()
        self.stderr.write(f"urushi: error: {one_line(message)}\n")
        self.stderr.flush()
        self.exit_status = 2

    def warn(self, message: str) -> None:
        """One ``urushi: warning:`` line on stderr (never stdout), kept for the JSON result."""
        message = one_line(message)
        if message not in self.warnings:
            self.warnings.append(message)
        self.end_progress()
        self.stderr.write(f"urushi: warning: {message}\n")
        self.stderr.flush()

    def output(self, final: str | Path) -> Path:
        """The temporary path to write the output ``final`` to (moved there on success)."""
        return self.staging.file(final)

    def output_folder(self, final: str | Path) -> Path:
        """A temporary folder whose contents go into the folder ``final`` on success."""
        return self.staging.folder(final)
