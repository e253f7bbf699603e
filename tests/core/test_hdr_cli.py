"""``urushi merge``: JSON keys, and bad inputs → exit 2 with one clear ``urushi: error:`` line."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from urushi.cli import main
from urushi.core import hdr
from urushi.core.util.oiio import openimageio
from urushi.core.synthetic import raw_bracket as rb

GAIN = 1000.0
TIMES = [4e-4 * 8.0 ** k for k in range(5)]


@pytest.fixture(scope="module")
def bracket(tmp_path_factory) -> list[Path]:
    scene = rb.highlight_radiance((48, 48), peak=1.0e4, width_px=3.0)
    return rb.write_bracket(scene, tmp_path_factory.mktemp("cli"), TIMES, gain_dn_per_unit=GAIN, seed=2)


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    code = main(["merge", *map(str, argv)])
    out, err = capfd.readouterr()
    return code, out, err


def assert_input_error(capfd, *argv: str, match: str) -> str:
    code, out, err = run_cli(capfd, *argv)
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("urushi: error: ") and match in last, err
    assert "Traceback" not in err
    return last


def test_merge_json_has_the_contract_keys(bracket, tmp_path, capfd) -> None:
    out = tmp_path / "hdr.exr"
    code, stdout, err = run_cli(capfd, *bracket, "-o", out, "--json")
    assert code == 0, err
    payload = json.loads(stdout)
    assert payload["out"] == str(out) and payload["frames"] == len(TIMES)
    assert payload["clipped_fraction"] == 0.0
    assert out.is_file() and hdr.variance_path(out).is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind


def test_exposure_override_is_applied(bracket, tmp_path, capfd) -> None:
    out = tmp_path / "o.exr"
    code, stdout, err = run_cli(capfd, *bracket, "-o", out, "--json", "--exposure", f"{bracket[0].name}=1/2000")
    assert code == 0, err
    assert json.loads(stdout)["exposure_times_s"][0] == pytest.approx(1 / 2000)
    assert hdr.read(out).meta["frames"][0]["exposure_source"] == "override"


@pytest.mark.parametrize("value", ["0", "-0.01", "fast"])
def test_bad_exposure_override_exits_2(bracket, tmp_path, capfd, value) -> None:
    assert_input_error(capfd, *bracket, "-o", tmp_path / "x.exr", "--exposure", f"{bracket[1].name}={value}",
                       match="exposure must be a number of seconds > 0")
    assert not (tmp_path / "x.exr").exists()


def test_override_of_an_unknown_file_exits_2(bracket, tmp_path, capfd) -> None:
    assert_input_error(capfd, *bracket, "-o", tmp_path / "x.exr", "--exposure", "nope.dng=0.1",
                       match="no such frame")


def test_single_frame_exits_2(bracket, tmp_path, capfd) -> None:
    assert_input_error(capfd, bracket[0], "-o", tmp_path / "x.exr", match="at least 2 exposures")


def test_truncated_raw_exits_2(bracket, tmp_path, capfd) -> None:
    cut = tmp_path / "cut.dng"
    data = bracket[2].read_bytes()
    cut.write_bytes(data[: len(data) * 3 // 5])
    assert_input_error(capfd, *bracket[:2], cut, "-o", tmp_path / "x.exr", match="cut.dng: not a RAW file")


def test_text_renamed_dng_exits_2(bracket, tmp_path, capfd) -> None:
    fake = tmp_path / "notes.dng"
    fake.write_text("exposure notes, not a photograph\n")
    assert_input_error(capfd, *bracket[:2], fake, "-o", tmp_path / "x.exr", match="notes.dng: not a RAW file")


def test_jpeg_renamed_dng_exits_2(bracket, tmp_path, capfd) -> None:
    oiio = openimageio()
    jpeg = tmp_path / "photo.jpg"
    buf = oiio.ImageBuf(oiio.ImageSpec(32, 32, 3, "uint8"))
    oiio.ImageBufAlgo.fill(buf, (0.8, 0.5, 0.2))
    assert buf.write(str(jpeg))
    fake = tmp_path / "photo.dng"
    shutil.move(jpeg, fake)
    assert_input_error(capfd, *bracket[:2], fake, "-o", tmp_path / "x.exr", match="photo.dng: not a RAW file")


def test_mismatched_sizes_exit_2(bracket, tmp_path, capfd) -> None:
    small = rb.write_bracket(np.ones((40, 40, 3)), tmp_path, [0.5], prefix="small")
    assert_input_error(capfd, *bracket[:2], *small, "-o", tmp_path / "x.exr", match="size")


def test_other_camera_exits_2(bracket, tmp_path, capfd) -> None:
    other = rb.write_bracket(np.ones((48, 48, 3)), tmp_path, [0.5], camera="Other Body")
    assert_input_error(capfd, *bracket[:2], *other, "-o", tmp_path / "x.exr", match="camera")


def test_missing_exposure_time_exits_2_unless_given(bracket, tmp_path, capfd) -> None:
    data = np.full((48, 48), 4000, dtype=np.uint16)
    untimed = rb.write_dng(data, tmp_path / "untimed.dng", exposure_s=0.0)
    assert_input_error(capfd, *bracket[:2], untimed, "-o", tmp_path / "x.exr",
                       match="untimed.dng: no exposure time")
    code, _, err = run_cli(capfd, *bracket[:2], untimed, "-o", tmp_path / "x.exr", "--exposure", "untimed.dng=0.5")
    assert code == 0, err


def test_missing_file_and_bad_output_exit_2(bracket, tmp_path, capfd) -> None:
    assert_input_error(capfd, *bracket[:2], tmp_path / "gone.dng", "-o", tmp_path / "x.exr", match="gone.dng")
    assert_input_error(capfd, *bracket, "-o", tmp_path / "x.png", match="ending in .exr")


def test_python_dash_m_exit_status(bracket, tmp_path) -> None:
    """The real command line, once: exit 2 and exactly the error line on a bad input."""
    done = subprocess.run([sys.executable, "-m", "urushi", "merge", str(bracket[0]), "-o", str(tmp_path / "x.exr")],
                          capture_output=True, text=True, timeout=120, cwd="/")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [done.stderr.strip()] and done.stderr.startswith("urushi: error:")
