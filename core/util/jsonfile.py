"""Reading the JSON files Urushi writes (libraries, calibrations, capture descriptions).

One reader so that every such file fails the same way: a clear one-line
:class:`~urushi.core.util.errors.UrushiInputError` naming the file, what is wrong and the remedy,
whether the file is not JSON, not text at all (e.g. a binary renamed ``.json``) or missing.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .errors import UrushiInputError


def read_json(path: str | os.PathLike, remedy: str) -> Any:
    """Parse the JSON file at ``path``.

    Parameters
    ----------
    path
        The file.
    remedy
        What the user should do instead, appended to the error message
        (e.g. ``"give a file written by `urushi calibrate -o`"``).

    Raises
    ------
    UrushiInputError
        The file is not UTF-8 text or not valid JSON.
    FileNotFoundError
        The file does not exist (the CLI reports it as bad input).
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise UrushiInputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); {remedy}") from None
    except UnicodeDecodeError:
        raise UrushiInputError(f"{path}: not a text file, so not JSON; {remedy}") from None
