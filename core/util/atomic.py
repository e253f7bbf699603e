"""Atomic file output: a failed command never leaves a partial file behind.

Write to a temporary file in the destination folder, then ``os.replace`` it onto the
final name (atomic on POSIX and Windows when both are on one file system).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a not-yet-existing temporary path beside ``final``; move it onto ``final`` on success.

    Parameters
    ----------
    final
        Destination file. Its folder must exist.
    suffix
        Suffix of the temporary file (default: that of ``final``), so that writers that
        pick a format from the extension (OpenImageIO, matplotlib, Blender) still work.

    The temporary file lives in a private folder created next to ``final`` (same file
    system, so the final rename is atomic). The file itself does not exist yet: writers
    that keep a backup of an existing file (Blender's ``.blend1``) or write side files
    leave them in that folder, which is removed afterwards. On an exception ``final`` is
    left untouched.
    """
    final = Path(final)
    folder = final.parent if str(final.parent) else Path(".")
    if not folder.is_dir():
        from .errors import UrushiInputError

        raise UrushiInputError(f"{final}: folder {folder} does not exist; create it first")
    private = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=folder))
    tmp_path = private / (final.stem + (suffix or final.suffix))
    try:
        yield tmp_path
        # mkdtemp's folder is private (0700); a finished output gets the permissions any
        # new file would get.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, final)
    finally:
        shutil.rmtree(private, ignore_errors=True)


def write_text_atomic(final: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``final`` atomically and return the path."""
    with atomic_path(final) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(final)
