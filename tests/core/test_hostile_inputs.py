"""Hostile and damaged files and options (issue 15): each is exit 2 with one clear line.

Rows as in test_bad_inputs.py (``(id, build(d, kit) -> argv, pattern)``), run in-process by
its :func:`run_row`: exit 2, one ``urushi: error:`` line matching the pattern, no traceback,
stdout empty, nothing written, no input modified.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

REAL_HEIGHTMAPS = Path(__file__).resolve().parents[1] / "data" / "realdata" / "heightmaps"

from urushi.core.calibration import library
from urushi.core.capture.description import preset

from .test_bad_inputs import DEG, GOOD_PAIRS, Kit, Row, hm, kit, pairs, run_row, text  # noqa: F401 (kit: fixture)


def _cal_dict() -> dict:
    return library.calibrate(library.presets()).to_file_dict()


def cal(d: Path, body: str | bytes | dict | None = None, **changes) -> list[str]:
    """predict argv with a calibration file: ``body`` verbatim, or the presets' calibration changed."""
    path = d / "cal.json"
    if body is None:
        body = {**_cal_dict(), **changes}
    if isinstance(body, dict):
        body = json.dumps(body)
    path.write_bytes(body if isinstance(body, bytes) else body.encode())
    return ["predict", "--R", "0.1", "--calibration", str(path)]


def lib(d: Path, sample_changes: dict) -> list[str]:
    data = library.presets().to_file_dict()
    data["samples"] = [{**s, **sample_changes} for s in data["samples"]]
    return ["calibrate", str(text(d / "lib.json", json.dumps(data)))]


def fifo(d: Path) -> Path:
    os.mkfifo(d / "scan.csv")
    return d / "scan.csv"


def loop(d: Path) -> Path:
    (d / "scan.csv").symlink_to(d / "scan.csv")
    return d / "scan.csv"


def opd_pitch(d: Path, value: float) -> list[str]:
    """roughness argv for the real Wyko .opd with its ``Pixel_size`` block (float32, mm) set to ``value``."""
    import struct

    from urushi.core.heightmap.formats import binary, vendor

    path = d / "scan.opd"
    path.write_bytes((REAL_HEIGHTMAPS / "surfalize_test_1.opd").read_bytes())
    _, _, offset = vendor._opd_blocks(binary.Blob.read(path))["Pixel_size"]
    with path.open("r+b") as fh:
        fh.seek(offset)
        fh.write(struct.pack("<f", value))
    return ["roughness", str(path), "--crop", "0", "0", "24", "24"]


def flat(d: Path, k: Kit, *extra: str) -> list[str]:
    return ["fit-flat", str(k.highlight(d)), "--deg-per-px", DEG, "--no-compare", *extra]


HOSTILE: tuple[Row, ...] = (
    # ---- calibration files
    Row("predict:cal-not-utf8", lambda d, k: cal(d, json.dumps(_cal_dict()).encode().replace(b'"ols"', b'"o\xffs"')),
        r"cal\.json: not a text file \(not UTF-8 at byte \d+\)"),
    Row("predict:cal-deep", lambda d, k: cal(d, "[" * 100000 + "]" * 100000), r"nesting deeper than 32 levels"),
    Row("predict:cal-5000-digits", lambda d, k: cal(d, '{"format": "urushi-calibration", "version": ' + "9" * 5000 + "}"),
        r"an integer of 5000 digits"),
    Row("predict:cal-field-over-128k", lambda d, k: cal(d, note="x" * 200000), r"a text of 200000 characters"),
    Row("predict:cal-version-null", lambda d, k: cal(d, version=None), r"version = None must be a whole number"),
    Row("predict:cal-data-list", lambda d, k: cal(d, data=[1, 2]), r"data must be an object with lists R, m"),
    Row("predict:cal-string-R", lambda d, k: cal(d, data={"R": ["a"], "m": [0.01], "labels": []}),
        r"data\.R\[0\] = 'a' is not a number"),
    Row("predict:cal-c1-zero", lambda d, k: cal(d, c1=0), r"c1 = 0: the slope of eq\. 13 must not be zero"),
    Row("predict:cal-c1-nan", lambda d, k: cal(d, json.dumps(_cal_dict()).replace('"c1": ', '"c1": NaN, "x": ', 1)),
        r"NaN is not a JSON number"),
    Row("predict:cal-c1-string", lambda d, k: cal(d, c1="0.08"), r"c1 = '0\.08' is not a number; .*without quotes"),
    Row("predict:cal-urandom", lambda d, k: ["predict", "--R", "0.1", "--calibration", "/dev/urandom"],
        r"--calibration /dev/urandom: a character device, not a regular file"),
    Row("predict:cal-folder", lambda d, k: ["predict", "--R", "0.1", "--calibration", str(d)],
        r"a folder, not a file"),
    # ---- libraries and pairs
    Row("calibrate:lib-string-R", lambda d, k: lib(d, {"R": "0.1"}), r"\.R: '0\.1' is text, not a number"),
    Row("calibrate:lib-R-1e300", lambda d, k: lib(d, {"R": 1e300}), r"\.R: 1e\+300 exceeds 1"),
    Row("calibrate:lib-deep", lambda d, k: ["calibrate", str(text(d / "lib.json", '{"a":' * 50000 + "1" + "}" * 50000))],
        r"nesting deeper than 32 levels"),
    Row("calibrate:csv-field-over-128k", lambda d, k: ["calibrate", str(pairs(d, "a" * 200000 + ",0.1,0.01\n" + GOOD_PAIRS))],
        r"pairs\.csv: line \d+: field larger than field limit"),
    Row("calibrate:csv-not-utf8", lambda d, k: ["calibrate", str((d / "p.csv").write_bytes(
        b"name,R,m\na\xff,0.1,0.01\nb,0.2,0.02\n") and d / "p.csv")], r"p\.csv: not a text file \(not UTF-8"),
    Row("calibrate:csv-R-1e300", lambda d, k: ["calibrate", str(pairs(d, "e,1e300,0.01\n" + GOOD_PAIRS))],
        r"1e\+300 exceeds 1"),
    Row("calibrate:plot-is-a-file", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS)), "--plot",
                                                  str(text(d / "plots", "x"))],
        r"--plot .*plots: is a file, but an output folder goes there"),
    # ---- inputs that are not regular files
    Row("roughness:fifo", lambda d, k: hm(fifo(d)), r"scan\.csv: a FIFO \(named pipe\), not a regular file"),
    Row("roughness:symlink-loop", lambda d, k: hm(loop(d)), r"scan\.csv: a symlink loop, not a file"),
    Row("roughness:device", lambda d, k: hm(Path("/dev/zero")), r"/dev/zero: a character device"),
    Row("roughness:folder", lambda d, k: hm(d), r"a folder, not a file"),
    # ---- numeric options: finite, in range, bounded work
    Row("roughness:noise-negative", lambda d, k: hm(k.grid(d), "--noise-nm", "-5"), r"argument --noise-nm: '-5' is out"),
    Row("roughness:noise-nan", lambda d, k: hm(k.grid(d), "--noise-nm", "nan"), r"'nan' is not a finite number"),
    Row("roughness:pitch-1e300", lambda d, k: ["roughness", str(k.grid(d)), "--pitch-um", "1e300", "--height-unit", "um"],
        r"argument --pitch-um: '1e300' is out of range"),
    Row("roughness:pitch-ratio", lambda d, k: ["roughness", str(k.grid(d)), "--pitch-um", "1", "1e5", "--height-unit",
                                               "um"], r"--pitch-um: the pitches 1 and 100000 um differ by more than"),
    Row("roughness:gaussian-1e9", lambda d, k: hm(k.grid(d), "--detrend", "gaussian:1e9"),
        r"--detrend gaussian:1e9: the filter reaches .* points from each point, more than the 48 x 48 map"),
    Row("roughness:moving-average-huge", lambda d, k: hm(k.grid(d), "--detrend", "moving-average:100001"),
        r"the filter reaches 5e\+04 points"),
    Row("roughness:pitch-ratio-200", lambda d, k: ["roughness", str(k.grid(d)), "--pitch-um", "1", "200",
                                                   "--height-unit", "um"],
        r"the 6 nearest points lie on one line, so no plane fits; use --normals gradient$"),
    Row("roughness:pitch-ratio-3-k3", lambda d, k: hm(k.grid(d), "--pitch-um", "1", "3", "--k", "3"),
        r"the 3 nearest points lie on one line, so no plane fits; use --k 7 or more, or --normals gradient"),
    Row("roughness:opd-pitch-lie", lambda d, k: opd_pitch(d, 2.0e17),
        r"scan\.opd: the x pitch 2e\+20 um in its header is not in \(0, 1e\+06\] um; the header is corrupt"),
    Row("roughness:opd-pitch-nan", lambda d, k: opd_pitch(d, float("nan")), r"scan\.opd: the x pitch nan um"),
    Row("roughness:k-million", lambda d, k: hm(k.grid(d), "--k", "1000000"), r"argument --k: 1000000 is out of range"),
    Row("fit-flat:distance-inf", lambda d, k: flat(d, k, "--distance-mm", "inf"), r"argument --distance-mm: 'inf'"),
    Row("fit-flat:light-position-nan", lambda d, k: flat(d, k, "--light-position-mm", "nan", "0", "0"),
        r"argument --light-position-mm: 'nan' is not a finite number"),
    Row("fit-flat:ior-one", lambda d, k: flat(d, k, "--amplitude", "physical", "--ior", "1"),
        r"argument --ior: '1' is out of range; give a refractive index in \(1, 3\]"),
    Row("fit-flat:white-zero", lambda d, k: flat(d, k, "--amplitude", "physical", "--white-reflectance", "0"),
        r"argument --white-reflectance: '0' is out of range"),
    Row("fit-flat:peak-nan", lambda d, k: flat(d, k, "--peak", "nan", "nan"), r"argument --peak: 'nan'"),
    Row("fit-flat:light-radius-nan", lambda d, k: flat(d, k, "--light-radius-mm", "nan"),
        r"argument --light-radius-mm: 'nan' is not a finite number"),
    Row("scene:render-too-large", lambda d, k: ["scene", "--preset", "flat", "--width", "60000", "--height", "60000",
                                                "--deg-per-px", "0.001", "-o", str(d / "s.blend")],
        r"a 60000 x 60000 render of the capture needs about \d+\.\d+ GiB of memory, more than the limit"),
)


@pytest.mark.parametrize("row", HOSTILE, ids=[r.id for r in HOSTILE])
def test_hostile_input_is_refused_with_one_clear_line(row: Row, kit: Kit, tmp_path: Path, capfd) -> None:
    run_row(row, tmp_path, kit, capfd)


def test_memory_limit_setting_is_bounded(kit: Kit, tmp_path: Path, capfd, monkeypatch) -> None:
    monkeypatch.setenv("URUSHI_MAX_MEMORY_GIB", "1e300")
    run_row(Row("roughness:limit-1e300", lambda d, k: hm(k.grid(d)),
                r"URUSHI_MAX_MEMORY_GIB='1e300' is not a positive number of GiB up to 1048576"), tmp_path, kit, capfd)


@pytest.mark.parametrize("changes, words", [
    ({"deg_per_px": "0.0246"}, r"deg_per_px = '0\.0246' is not a number"),
    ({"camera_distance_mm": True}, r"camera_distance_mm = True is not a number"),
    ({"width": None}, r"width = None is not a number"),
    ({"preset": 3}, r"preset = 3 must be a text"),
])
def test_capture_fields_of_the_wrong_type_are_refused(changes: dict, words: str, tmp_path: Path) -> None:
    from urushi.core.capture.description import Capture
    from urushi.core.util.errors import UrushiInputError

    path = text(tmp_path / "c.json", json.dumps({**json.loads(preset("flat").to_json()), **changes}))
    with pytest.raises(UrushiInputError, match=rf"^{path}: {words}"):
        Capture.read(path)
    assert Capture.read(preset("flat").write(tmp_path / "good.json")) == preset("flat")  # round trip
