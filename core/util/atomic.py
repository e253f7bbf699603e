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


def _private_folder(beside: Path, name: str) -> Path:
    if not beside.is_dir():
        from .errors import UrushiInputError

        raise UrushiInputError(f"{beside / name}: folder {beside} does not exist; create it first")
    return Path(tempfile.mkdtemp(prefix=f".{name}.", dir=beside))


def _blockers(staged: Path, final: Path) -> list[str]:
    """What in ``final`` would stop the files under ``staged`` from moving in (a file where a
    folder goes, a folder where a file goes): checked for every file before any is moved."""
    problems = []
    for src in sorted(staged.rglob("*")):
        dest = final / src.relative_to(staged)
        if src.is_dir() and dest.exists() and not dest.is_dir():
            problems.append(f"{dest} is a file where the output folder goes")
        elif src.is_file() and dest.is_dir():
            problems.append(f"{dest} is a folder where an output file goes")
    return problems


class Staging:
    """All outputs of one command: written to private folders, moved into place together.

    A command asks for a temporary path per output (:meth:`file`) or a temporary folder for a
    whole output folder (:meth:`folder`), writes there, and the caller :meth:`commit` s only
    after the command succeeded, or :meth:`abort` s: so a command that fails at its last step
    leaves none of its earlier outputs behind (issue 15, "a failed command writes nothing").

    Example
    -------
    >>> import tempfile; d = Path(tempfile.mkdtemp())
    >>> with Staging() as stage:
    ...     _ = stage.file(d / "a.txt").write_text("a")
    ...     _ = stage.file(d / "b.txt").write_text("b")
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    """

    def __init__(self) -> None:
        self._private: dict[Path, Path] = {}   # destination folder -> private folder beside it
        self._files: list[tuple[Path, Path]] = []    # (temporary, final)
        self._folders: list[tuple[Path, Path]] = []  # (temporary folder, final folder)

    def file(self, final: str | os.PathLike) -> Path:
        """A not-yet-existing temporary path with ``final``'s name (so writers that derive side
        files from the name, e.g. ``OUT.variance.exr``, put them beside it: stage those too)."""
        final = Path(final)
        folder = final.parent if str(final.parent) else Path(".")
        key = folder.resolve()
        if key not in self._private:
            self._private[key] = _private_folder(folder, final.name)
        tmp = self._private[key] / final.name
        self._files.append((tmp, final))
        return tmp

    def folder(self, final: str | os.PathLike) -> Path:
        """An empty temporary folder whose contents go into the folder ``final`` on commit."""
        final = Path(final)
        for tmp, staged in self._folders:  # asked again (one plot per image): the same folder
            if staged == final:
                return tmp
        if final.exists() and not final.is_dir():
            from .errors import UrushiInputError

            raise UrushiInputError(f"{final} is a file where the output folder goes; give a folder")
        parent = final.parent if str(final.parent) else Path(".")
        tmp = _private_folder(parent, final.name)
        self._folders.append((tmp, final))
        return tmp

    def commit(self) -> None:
        """Check every destination, then move every written output into place."""
        from .errors import UrushiInputError

        problems = [p for tmp, final in self._folders if final.exists() for p in _blockers(tmp, final)]
        problems += [f"{final} is a folder where an output file goes" for tmp, final in self._files
                     if tmp.exists() and final.is_dir()]
        if problems:
            self.abort()
            raise UrushiInputError(f"{problems[0]}; move it away or choose another output")
        umask = os.umask(0)
        os.umask(umask)
        for tmp, final in self._files:
            if tmp.exists():  # an output the command chose not to write is not an error
                os.chmod(tmp, 0o666 & ~umask)  # mkdtemp's folder is private (0700)
                os.replace(tmp, final)
        for tmp, final in self._folders:
            if not final.exists():
                os.chmod(tmp, 0o777 & ~umask)
                os.replace(tmp, final)
                continue
            for src in sorted(tmp.rglob("*")):
                dest = final / src.relative_to(tmp)
                if src.is_dir():
                    dest.mkdir(exist_ok=True)
                else:
                    os.replace(src, dest)
        self.abort()

    def abort(self) -> None:
        """Remove every temporary output (the destinations stay as they were)."""
        for private in [*self._private.values(), *(tmp for tmp, _ in self._folders)]:
            shutil.rmtree(private, ignore_errors=True)
        self._private.clear()
        self._files.clear()
        self._folders.clear()

    def __enter__(self) -> "Staging":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()
