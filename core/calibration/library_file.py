"""The sample library as a shared file: add samples under a lock, never lose another's.

:func:`add_to_file` is the one way Urushi updates a library file in place (the CLI, Blender's
"Export Samples", scripts): it locks the file (:func:`~urushi.core.util.locking.locked`), reads
what is there *now*, merges (:func:`~urushi.core.calibration.library.merge`: nothing is lost,
conflicting names are renamed) and writes atomically, all under the lock.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..util.errors import UrushiInputError
from ..util.locking import locked
from . import library as lib


def add_to_file(path: str | os.PathLike, other: lib.Library) -> lib.MergeResult:
    """Merge ``other`` into the library file ``path`` (created if missing), under its lock.

    Parameters
    ----------
    path
        The library JSON file.
    other
        The samples to add.

    Returns
    -------
    MergeResult
        The library as written, and which samples were added, identical or renamed.

    Example
    -------
    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "lib.json"
    >>> add_to_file(p, lib.Library((lib.make_sample("a", R=0.05, m=0.004),))).added
    ('a',)
    """
    path = Path(path)
    if not path.parent.is_dir():  # before the lock, which would create the folder
        raise UrushiInputError(f"{path}: folder {path.parent} does not exist; create it first")
    with locked(path):
        base = lib.load(path) if path.exists() else lib.Library()
        result = lib.merge(base, other)
        lib.save(result.library, path)
    return result
