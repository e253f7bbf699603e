"""What C and C++ libraries print on file descriptor 2, caught so that stderr stays one line.

LibRaw ("File format not recognized.", "…: Unexpected end of file") and the OpenEXR core inside
Blender's OpenImageIO ("trunc.exr: (EXR_ERR_BAD_CHUNK_LEADER) Preparing to read scanline 32 …")
write straight to the process's stderr, past Python's ``sys.stderr``. A bad file must give one
``urushi: error:`` line (docs/reliability.md), so readers run those calls inside
:func:`c_stderr_captured` and quote what was printed inside their own message (:func:`said`).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from pathlib import Path
from typing import Iterator

#: At most this much of what a library printed is quoted in a message.
QUOTE_CHARS = 240
#: Descriptor 2 is one per process: two threads (two Blender jobs) capturing at once would restore
#: each other's sink, leaving stderr in a deleted file. Captures take turns; nesting in one thread is fine.
_TURN = threading.RLock()


class Captured:
    """What a library printed on descriptor 2 inside :func:`c_stderr_captured`, readable during and after."""

    def __init__(self) -> None:
        self._fd: int | None = None
        self._final: list[str] | None = None

    @property
    def lines(self) -> list[str]:
        """The non-empty lines printed so far (all of them once the block has ended)."""
        if self._final is not None:
            return list(self._final)
        if self._fd is None:
            return []
        data = os.pread(self._fd, os.fstat(self._fd).st_size, 0)
        return [line.strip() for line in data.decode(errors="replace").splitlines() if line.strip()]

    def said(self, path: Path) -> str:
        """The lines as one short text, the file's full path shortened to its name ('' if none).

        Examples
        --------
        >>> c = Captured(); c._final = ["/tmp/a/x.exr: (EXR_ERR_BAD_CHUNK_LEADER) corrupt leader"]
        >>> c.said(Path("/tmp/a/x.exr"))
        'x.exr: (EXR_ERR_BAD_CHUNK_LEADER) corrupt leader'
        """
        text = "; ".join(line.replace(str(path), path.name) for line in self.lines)
        return " ".join(text.split())[:QUOTE_CHARS]


@contextlib.contextmanager
def c_stderr_captured() -> Iterator[Captured]:
    """Send file descriptor 2 to a private file inside the block; yield what it caught.

    Where the process has no real descriptor 2 (an embedded interpreter) nothing is caught.
    Threads writing to stderr meanwhile are caught too: keep the block to the library call.
    Captures in other threads wait for this one to end (:data:`_TURN`).

    Examples
    --------
    >>> with c_stderr_captured() as printed:
    ...     _ = os.write(2, b"LibRaw: Unexpected end of file\\n")
    ...     during = printed.lines
    >>> during == printed.lines == ['LibRaw: Unexpected end of file']
    True
    """
    caught = Captured()
    with _TURN:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):
            yield caught
            return
        yield from _redirected(caught, saved)


def _redirected(caught: Captured, saved: int) -> Iterator[Captured]:
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        caught._fd = sink.fileno()
        try:
            yield caught
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            caught._final = caught.lines
            caught._fd = None
