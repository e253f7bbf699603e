"""Inputs and outputs of one command, checked before any work (issue 15, "data loss").

Three promises rest on these checks:

* an input is a readable regular file, and when it is not, the message says what it is (a
  folder, a FIFO, a device, a symlink loop) instead of "no such file", and nothing ever reads
  an endless stream;
* an output never is an input: paths are compared after resolving symlinks, by device and
  inode (hard links, and case-insensitive file systems, where two spellings open one file),
  and by resolved name for outputs that do not exist yet — case-folded where the output's
  folder is on a case-insensitive file system (:func:`case_insensitive` probes it); two outputs
  of one command are never one file either (``fit-flat x/A.exr y/A.exr --plot P`` would write
  both images' plots to ``P/A_profile.png``);
* an existing output of a *different kind* (a sample library where a calibration goes) is
  only replaced with ``--force``.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional, Sequence

from .errors import UrushiInputError

#: How much of an existing JSON output is read to learn its kind (an Urushi file is far smaller).
_KIND_PEEK_BYTES = 1 << 20


@dataclass(frozen=True)
class Output:
    """One output of a command.

    Attributes
    ----------
    flag
        The option that names it (``-o``, ``--plot``, ``--capture-out``), for messages.
    path
        The file, or the folder when ``folder`` is true.
    folder
        The output is a folder the command writes into (``--plot DIR``, ``demo --out``).
    json_format
        For JSON outputs, the ``format`` key the command writes (``urushi-calibration``); an
        existing file with another (or none) is a different kind.
    legacy_keys
        Keys of the same kind of file written before it had a ``format`` key: an object without
        ``format`` whose keys are all among these is the same kind.
    """

    flag: str
    path: Path
    folder: bool = False
    json_format: Optional[str] = None
    legacy_keys: frozenset = frozenset()


def what_is(path: Path) -> Optional[str]:
    """``None`` for a regular file (after symlinks), else a phrase saying what ``path`` is.

    Example
    -------
    >>> what_is(Path("/dev/null"))
    'a character device, not a regular file'
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a symlink loop, not a file"
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return "a broken symlink (its target does not exist)" if os.path.islink(path) else "no such file"
        return exc.strerror or "not readable"
    kinds = ((stat.S_ISDIR, "a folder, not a file"), (stat.S_ISFIFO, "a FIFO (named pipe), not a regular file"),
             (stat.S_ISCHR, "a character device, not a regular file"),
             (stat.S_ISBLK, "a block device, not a regular file"), (stat.S_ISSOCK, "a socket, not a regular file"))
    for test, phrase in kinds:
        if test(mode):
            return phrase
    return None


def check_input(flag: str, path: Path) -> None:
    """Refuse an input that is not a regular file, naming the option and what the path is."""
    problem = what_is(path)
    if problem is not None:
        where = f"{flag} {path}" if flag.startswith("-") else str(path)
        remedy = "check the path" if problem == "no such file" else "give a regular file"
        raise UrushiInputError(f"{where}: {problem}; {remedy}")


def _same_entry(a: Path, b: Path) -> bool:
    """Both names exist and are one directory entry's file (device and inode, symlinks not followed)."""
    try:
        sa, sb = os.lstat(a), os.lstat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def case_insensitive(folder: Path) -> bool:
    """Whether the file system holding ``folder`` (or its nearest existing ancestor) ignores case.

    Probed, not guessed from the platform (macOS and Windows volumes can be either, a Linux
    ext4 folder can be casefolded): the first entry of the folder whose name has letters is looked
    up under its case-swapped name; a folder without one gets a private empty file for the probe,
    removed at once. A folder that cannot be read or written counts as case-sensitive.

    Examples
    --------
    >>> case_insensitive(Path(tempfile.gettempdir()))  # doctest: +SKIP
    False
    """
    folder = Path(os.path.realpath(folder))
    while not folder.is_dir() and folder != folder.parent:
        folder = folder.parent
    try:
        with os.scandir(folder) as entries:
            name = next((e.name for e in entries if e.name.swapcase() != e.name), None)
        if name is not None:
            return _same_entry(folder / name, folder / name.swapcase())
        fd, probe = tempfile.mkstemp(prefix=".urushi-case-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    try:
        return _same_entry(Path(probe), Path(probe).with_name(Path(probe).name.swapcase()))
    finally:
        os.unlink(probe)


def _identity(path: Path) -> tuple[Optional[tuple[int, int]], str]:
    """(device, inode) if the path exists, and the resolved path (what a new file would be) —
    case-folded where its folder's file system ignores case."""
    try:
        st = os.stat(path)
        ident: Optional[tuple[int, int]] = (st.st_dev, st.st_ino)
    except OSError:
        ident = None
    real = os.path.realpath(path)
    return ident, real.casefold() if case_insensitive(Path(real).parent) else real


def _check_distinct(outputs: Sequence[Output]) -> None:
    """Two output files of one command must not be one file (same resolved name, or same inode)."""
    seen: dict[object, Output] = {}
    for out in outputs:
        if out.folder:
            continue
        ident, real = _identity(out.path)
        for key in (real, ident):
            if key is None:
                continue
            if key in seen:
                first = seen[key]
                what = ("is written twice" if str(first.path) == str(out.path)
                        else f"is also the output {first.path} ({first.flag})")
                raise UrushiInputError(f"{out.flag} {out.path}: {what}; "
                                       "two outputs of one command would be one file; name them apart (outputs "
                                       "named after inputs, such as plots: rename an input)")
            seen[key] = out


def _existing_kind(path: Path, legacy_keys: frozenset, expected: str) -> Optional[str]:
    """The ``format`` key of an existing JSON file, or a phrase for any other content."""
    with open(path, "rb") as fh:
        head = fh.read(_KIND_PEEK_BYTES + 1)
    if not head.strip():
        return None  # an empty file holds nothing to lose
    try:
        data = json.loads(head.decode("utf-8")) if len(head) <= _KIND_PEEK_BYTES else None
    except (UnicodeDecodeError, ValueError, RecursionError):
        data = None
    if isinstance(data, dict) and isinstance(data.get("format"), str):
        return data["format"]
    if isinstance(data, dict) and data and "format" not in data and set(data) <= legacy_keys:
        return expected
    return "not an Urushi JSON file"


def check_outputs(inputs: Sequence[tuple[str, Path]], outputs: Iterable[Output], force: bool = False) -> None:
    """Refuse outputs that are inputs, folders that are files, and files of another kind.

    Parameters
    ----------
    inputs
        ``(flag, path)`` of every input file of the command.
    outputs
        Every output (files and folders).
    force
        Replace an existing output of a different kind (``--force``).

    Raises
    ------
    UrushiInputError
        Naming both options, e.g. ``-o lib.json is the input LIBRARY.json; ...``.
    """
    ins = [(flag, path, *_identity(path)) for flag, path in inputs]
    outputs = list(outputs)
    _check_distinct(outputs)
    made = {os.path.realpath(out.path) for out in outputs if out.folder}  # folders the command creates
    for out in outputs:
        ident, real = _identity(out.path)
        parent = out.path.parent if str(out.path.parent) else Path(".")
        if not parent.is_dir() and os.path.realpath(parent) not in made:
            raise UrushiInputError(f"{out.flag} {out.path}: folder {parent} does not exist; create it first")
        if out.folder:
            if out.path.exists() and not out.path.is_dir():
                raise UrushiInputError(f"{out.flag} {out.path}: is a file, but an output folder goes there; "
                                       f"give {out.flag} a folder (it is created if missing)")
            continue  # the files a folder output holds are listed as outputs of their own
        if out.path.is_dir():
            raise UrushiInputError(f"{out.flag} {out.path}: is a folder, but an output file goes there; "
                                   "give a file name")
        elif ident is not None and what_is(out.path) is not None:  # a FIFO or a device: never replaced
            raise UrushiInputError(f"{out.flag} {out.path}: is {what_is(out.path)}; an output replaces only "
                                   "a regular file, give a file name")
        for flag, path, in_ident, in_real in ins:
            if (ident is not None and ident == in_ident) or real == in_real:
                raise UrushiInputError(f"{out.flag} {out.path}: is the input {path} ({flag}); an output never "
                                       "replaces an input, give another output name")
        if out.json_format and ident is not None and not force:
            kind = _existing_kind(out.path, out.legacy_keys, out.json_format)
            if kind is not None and kind != out.json_format:
                raise UrushiInputError(f"{out.flag} {out.path}: exists and holds {kind!r}, not {out.json_format!r}; "
                                       "choose another output name, or pass --force to replace it")


def folder_outputs(flag: str, folder: Optional[str | os.PathLike], names: Sequence[str]) -> list[Output]:
    """The output folder given by ``flag`` and the files ``names`` a command writes into it."""
    if folder is None:
        return []
    folder = Path(folder)
    return [Output(flag, folder, folder=True), *(Output(flag, folder / name) for name in names)]
