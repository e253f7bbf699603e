"""The examples in the calibration modules' docstrings run and print what they say."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ("regression", "line", "library", "library_records", "library_csv", "library_file", "calfile", "load")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(f"urushi.core.calibration.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    if name in ("regression", "line", "library_records", "library_csv"):
        assert result.attempted > 0  # these modules promise examples
