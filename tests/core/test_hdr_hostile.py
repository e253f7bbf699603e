"""Hostile and damaged input to ``merge`` and the HDR EXR reader: one ``urushi: error:`` line, exit 2,
nothing written, nothing on stderr from the libraries underneath (issue 15)."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from urushi.cli import main
from urushi.core import hdr
from urushi.core.util.errors import UrushiInputError
from urushi.core.synthetic import raw_bracket as rb

TIMES = [4e-4 * 8.0 ** k for k in range(3)]


@pytest.fixture(scope="module")
def bracket(tmp_path_factory) -> list[Path]:
    scene = rb.highlight_radiance((32, 32), peak=1.0e3, width_px=3.0)
    return rb.write_bracket(scene, tmp_path_factory.mktemp("hostile"), TIMES, seed=8)


@pytest.fixture(scope="module")
def exr(bracket, tmp_path_factory) -> Path:
    return hdr.merge(bracket).write(tmp_path_factory.mktemp("exr") / "hdr.exr")


def refused(capfd, tmp_path: Path, *argv: object) -> str:
    """Run ``merge``; assert exit 2, the one error line (progress lines aside), no output; return it."""
    out = tmp_path / "out.exr"
    code = main(["merge", *map(str, argv), "-o", str(out)])
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if not re.match(r"\[\s*\d+%\]", line)]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("urushi: error: "), err
    assert not out.exists()
    return lines[0]


@pytest.mark.parametrize("seconds", ["1e-320", "1e300", "inf", "nan", "1/0"])
def test_exposure_override_outside_the_plausible_range_is_refused(bracket, tmp_path, capfd, seconds) -> None:
    line = refused(capfd, tmp_path, *bracket, "--exposure", f"{bracket[0].name}={seconds}")
    assert f"--exposure {bracket[0].name}={seconds}: exposure must be a number of seconds > 0, from 1e-07" in line


@pytest.mark.parametrize("flag, value, expected", [
    ("--clip-fraction", "nan", "--clip-fraction nan: must be in (0, 1]"),
    ("--clip-fraction", "1.5", "--clip-fraction 1.5: must be in (0, 1]"),
    ("--white-region", "inf", "--white-region inf: must be in (0, 1]"),
    ("--read-noise-dn", "inf", "--read-noise-dn inf: must be a finite number ≥ 0"),
    ("--read-noise-dn", "-2", "--read-noise-dn -2.0: must be a finite number ≥ 0"),
    ("--dn-per-electron", "nan", "--dn-per-electron nan: must be a finite number > 0"),
    ("--dn-per-electron", "0", "--dn-per-electron 0.0: must be a finite number > 0"),
])
def test_non_finite_or_out_of_range_option_names_its_flag(bracket, tmp_path, capfd, flag, value, expected) -> None:
    partner = {"--read-noise-dn": ("--dn-per-electron", "0.25"), "--dn-per-electron": ("--read-noise-dn", "2")}
    line = refused(capfd, tmp_path, *bracket, flag, value, *partner.get(flag, ()))
    assert expected in line


def test_half_a_noise_model_names_both_flags(bracket, tmp_path, capfd) -> None:
    assert "give both --read-noise-dn and --dn-per-electron" in refused(capfd, tmp_path, *bracket,
                                                                        "--read-noise-dn", "2")


def test_fifo_and_folder_given_as_a_frame_say_what_they_are(bracket, tmp_path, capfd) -> None:
    fifo = tmp_path / "frame.dng"
    os.mkfifo(fifo)  # reading it would block for ever: it must never be opened
    # The command line checks every input before the merge (core/util/paths.py): its words.
    assert f"{fifo}: a FIFO (named pipe), not a regular file" in refused(capfd, tmp_path, *bracket[:2], fifo)
    assert f"{tmp_path}: a folder, not a file" in refused(capfd, tmp_path, *bracket[:2], tmp_path)


def test_frame_larger_than_the_memory_limit_is_refused_before_unpacking(bracket, tmp_path, capfd,
                                                                         monkeypatch) -> None:
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "1e-6")  # 1 KiB: less than one 32 x 32 frame needs
    assert "memory" in refused(capfd, tmp_path, *bracket).lower()


def test_corrupt_exif_text_stays_off_stderr(bracket, tmp_path, capfd) -> None:
    # A Make tag that is not UTF-8: exifread logs "Possibly corrupted field Make"; the merge goes on.
    frames = []
    for path in bracket:
        frames.append(tmp_path / path.name)
        frames[-1].write_bytes(path.read_bytes().replace(b"Urushi\x00", b"\xff\xfeushi\x00", 1))
    code = main(["merge", *map(str, frames), "-o", str(tmp_path / "out.exr")])
    err = capfd.readouterr().err
    assert code == 0, err
    assert "corrupted" not in err and "exifread" not in err


def test_exr_attributes_that_are_not_utf8_are_ignored_not_fatal(bracket, exr, tmp_path) -> None:
    data = exr.read_bytes()
    software = hdr.read(exr).meta["software"].encode()
    assert data.count(b'"software"') == 1 and data.count(software) >= 2
    # The JSON metadata and the Software attribute both get bytes that are not UTF-8.
    bad = tmp_path / "bad.exr"
    bad.write_bytes(data.replace(b"Urushi", b"\xff\xfe\xfa\x80\x81\x82"))
    image = hdr.read(bad)
    assert np.array_equal(image.rgb, hdr.read(exr).rgb)
    # OpenImageIO 3 hands the bytes over (read with U+FFFD); older bindings raise on them (attribute dropped).
    if "files" in image.meta:
        assert image.meta["software"].startswith("\ufffd") and image.meta["files"] == [p.name for p in bracket]
    else:
        assert image.meta == {"source_file": "bad.exr", "channels": ["R", "G", "B", "A"], "software": ""}
    json.dumps(image.meta, ensure_ascii=False).encode()  # printable as UTF-8 (no lone surrogates)
    image.write(tmp_path / "again.exr")
    # Metadata that is no longer JSON (its first byte replaced): the pixels still read, meta names the file.
    bad.write_bytes(data.replace(b'{"files"', b'\xff"files"', 1))
    assert hdr.read(bad).meta["source_file"] == "bad.exr"


def test_truncated_exr_is_one_input_error(exr, tmp_path) -> None:
    data = exr.read_bytes()
    cut = tmp_path / "cut.exr"
    cut.write_bytes(data[: len(data) - 40])
    with pytest.raises(UrushiInputError, match=r"cut\.exr: its pixels cannot be read \(.+\); the file may be"):
        hdr.read(cut)
    cut.write_bytes(data[:200])  # the header cut off: OpenImageIO cannot open it at all
    with pytest.raises(UrushiInputError, match=r"cut\.exr: not an image OpenImageIO can read"):
        hdr.read(cut)


def test_exr_larger_than_the_memory_limit_is_refused_before_reading(exr, monkeypatch) -> None:
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "1e-6")
    with pytest.raises(UrushiInputError, match=r"reading hdr\.exr \(16 x 16 x 4\)"):
        hdr.read(exr)


@pytest.mark.parametrize("read_noise, gain", [(float("inf"), 0.25), (2.0, float("nan")), (-1.0, 0.25), (2.0, None)])
def test_noise_model_given_through_the_api_is_checked(bracket, read_noise, gain) -> None:
    with pytest.raises(UrushiInputError, match="noise model: "):
        hdr.merge(bracket, read_noise_dn=read_noise, dn_per_electron=gain)


def test_unknown_estimator_through_the_api_is_an_input_error(bracket) -> None:
    with pytest.raises(UrushiInputError, match="estimator 'median'; choose one of sum, debevec, inverse-variance"):
        hdr.merge(bracket, estimator="median")


def _mutations(data: bytes, seed: int, count: int) -> list[bytes]:
    """Seeded byte flips, truncations, deleted chunks and header edits of ``data``."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        b = bytearray(data)
        kind = k % 4
        if kind == 0:
            for i in rng.integers(0, len(b), rng.integers(1, 20)):
                b[i] = int(rng.integers(256))
        elif kind == 1:
            del b[int(rng.integers(len(b))):]
        elif kind == 2:
            start = int(rng.integers(len(b)))
            del b[start:start + int(rng.integers(1, 2000))]
        else:
            for i in rng.integers(0, min(len(b), 600), rng.integers(1, 6)):
                b[i] = int(rng.integers(256))
        out.append(bytes(b))
    return out


def test_seeded_mutations_of_a_raw_frame_exit_0_or_2(bracket, tmp_path, capfd) -> None:
    for k, data in enumerate(_mutations(bracket[0].read_bytes(), seed=15, count=40)):
        frame = tmp_path / f"m{k}" / bracket[0].name
        frame.parent.mkdir()
        frame.write_bytes(data)
        code = main(["merge", str(frame), *map(str, bracket[1:]), "-o", str(frame.parent / "out.exr")])
        err = capfd.readouterr().err
        assert code in (0, 2) and "Traceback" not in err, (k, err)
        assert code == 0 or not (frame.parent / "out.exr").exists()


def test_seeded_mutations_of_an_exr_read_or_refuse(exr, tmp_path) -> None:
    for k, data in enumerate(_mutations(exr.read_bytes(), seed=15, count=40)):
        path = tmp_path / f"m{k}.exr"
        path.write_bytes(data)
        try:
            image = hdr.read(path)
        except UrushiInputError:
            continue
        json.dumps(image.meta, ensure_ascii=False).encode()   # whatever was read can be reported
