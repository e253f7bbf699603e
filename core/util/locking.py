"""A cross-process lock on a shared file (the sample library), with a clear error on timeout.

Two Urushi processes (two command lines, or Blender and a script) that update one library
file at the same time would each read the old file and the later write would drop the
other's samples. :func:`locked` holds an OS-level lock on ``FILE.lock`` (``filelock``: fcntl
on POSIX, msvcrt on Windows) while the caller reads, merges and writes.
"""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

from .errors import UrushiDependencyError, UrushiInputError

#: How long to wait for another process to finish its update [s].
DEFAULT_TIMEOUT_S = 60.0


def lock_path(path: str | os.PathLike) -> str:
    """The lock file of ``path``: ``path + ".lock"`` beside it (the same file system)."""
    return os.fspath(path) + ".lock"


@contextlib.contextmanager
def locked(path: str | os.PathLike, timeout_s: float = DEFAULT_TIMEOUT_S) -> Iterator[None]:
    """Hold the lock of ``path`` for the duration of the ``with`` block.

    Raises
    ------
    UrushiInputError
        Another process held the lock for longer than ``timeout_s``.
    UrushiDependencyError
        The ``filelock`` package is missing (it is bundled with the extension).

    Example
    -------
    >>> import tempfile; p = os.path.join(tempfile.mkdtemp(), "lib.json")
    >>> with locked(p):
    ...     pass
    """
    try:
        from filelock import FileLock, Timeout
    except ImportError as exc:
        raise UrushiDependencyError("the filelock package is missing: pip install filelock "
                                    "(the Urushi extension bundles it)") from exc
    lock = FileLock(lock_path(path), timeout=timeout_s)
    try:
        lock.acquire()
    except Timeout:
        raise UrushiInputError(f"{path}: another process has been updating it for {timeout_s:g} s "
                               f"(lock {lock_path(path)}); try again, or remove the lock file if "
                               "no Urushi process is running") from None
    try:
        yield
    finally:
        lock.release()
