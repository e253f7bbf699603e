"""Every JSON file Urushi reads fails the same clear way."""

from __future__ import annotations

from pathlib import Path

import pytest

from urushi.core.util.errors import UrushiInputError
from urushi.core.util.jsonfile import read_json


def test_reads_json(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text('{"c0": -0.0023}', encoding="utf-8")
    assert read_json(tmp_path / "a.json", "remedy") == {"c0": -0.0023}


@pytest.mark.parametrize("content, words", [(b"{", "not valid JSON (Expecting"),
                                            (b"\x89PNG\r\n\x1a\n\xff\xfe", "not a text file")])
def test_bad_files_name_the_file_and_the_remedy(tmp_path: Path, content: bytes, words: str) -> None:
    path = tmp_path / "calibration.json"
    path.write_bytes(content)
    with pytest.raises(UrushiInputError) as info:
        read_json(path, "give a file written by `urushi calibrate -o`")
    message = str(info.value)
    assert message.startswith(f"{path}: ") and words in message
    assert message.endswith("give a file written by `urushi calibrate -o`")
