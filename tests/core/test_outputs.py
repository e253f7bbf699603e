"""Outputs never destroy anything (issue 15, "data loss"): no output is an input, other kinds
need --force, a failed command writes nothing, SIGTERM cleans up, the library file is locked."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from urushi.cli import main
from urushi.core.calibration import library
from urushi.core.calibration.library_file import add_to_file

from .test_bad_inputs import GOOD_PAIRS, assert_refused, pairs, snapshot

PAPER_LIB = library.presets()


def _lib(d: Path, name: str = "lib.json") -> Path:
    return library.save(PAPER_LIB, d / name)


def _run(argv: list[str], capfd) -> tuple[int, str, str]:
    capfd.readouterr()
    code = main(argv)
    out, err = capfd.readouterr()
    return code, out, err


@pytest.mark.parametrize("alias", ["same", "symlink", "hardlink", "dotdot"])
def test_calibrate_output_onto_its_own_input_is_refused(alias: str, tmp_path: Path, capfd) -> None:
    src = _lib(tmp_path)
    out = {"same": lambda: src, "dotdot": lambda: tmp_path / "sub" / ".." / src.name,
           "symlink": lambda: (tmp_path / "link.json").symlink_to(src) or tmp_path / "link.json",
           "hardlink": lambda: os.link(src, tmp_path / "hard.json") or tmp_path / "hard.json"}[alias]()
    (tmp_path / "sub").mkdir()
    before = snapshot(tmp_path)
    code, stdout, err = _run(["calibrate", str(src), "-o", str(out)], capfd)
    assert_refused(code, stdout, err, r"-o .*: is the input .*an output never replaces an input")
    assert snapshot(tmp_path) == before


def test_merge_output_onto_a_frame_is_refused(tmp_path: Path, capfd) -> None:
    frames = [tmp_path / "a.exr", tmp_path / "b.exr"]
    for f in frames:
        f.write_bytes(b"frame")
    code, stdout, err = _run(["merge", *map(str, frames), "-o", str(frames[0])], capfd)
    assert_refused(code, stdout, err, r"-o .*a\.exr: is the input .*a\.exr \(RAW\)")
    assert frames[0].read_bytes() == b"frame"


def test_scene_capture_out_onto_capture_is_refused_before_bpy(tmp_path: Path, capfd) -> None:
    from urushi.core.capture.description import preset

    cap = preset("flat").write(tmp_path / "c.json")
    before = snapshot(tmp_path)
    code, stdout, err = _run(["scene", "--capture", str(cap), "--capture-out", str(cap),
                              "-o", str(tmp_path / "s.blend")], capfd)
    assert_refused(code, stdout, err, r"--capture-out .*c\.json: is the input .*\(--capture\)")
    assert snapshot(tmp_path) == before


def test_an_output_of_another_kind_needs_force(tmp_path: Path, capfd) -> None:
    src = pairs(tmp_path, GOOD_PAIRS)
    other = _lib(tmp_path, "other.json")
    before = snapshot(tmp_path)
    code, stdout, err = _run(["calibrate", str(src), "-o", str(other)], capfd)
    assert_refused(code, stdout, err, r"exists and holds 'urushi-sample-library', not 'urushi-calibration'; "
                                      r".*pass --force")
    assert snapshot(tmp_path) == before
    code, stdout, err = _run(["--force", "calibrate", str(src), "-o", str(other), "--json"], capfd)
    assert code == 0, err
    assert json.loads(other.read_text())["format"] == "urushi-calibration"
    # the same kind is replaced without --force (re-running a command is normal)
    code, _, err = _run(["calibrate", str(src), "-o", str(other)], capfd)
    assert code == 0, err


def test_a_command_failing_at_its_last_step_writes_nothing(tmp_path: Path, capfd) -> None:
    """calibrate --plot P --level 2: the plot fails after the calibration was computed."""
    src = pairs(tmp_path, GOOD_PAIRS)
    before = snapshot(tmp_path)
    code, stdout, err = _run(["calibrate", str(src), "-o", str(tmp_path / "cal.json"), "--plot",
                              str(tmp_path / "plots"), "--level", "2"], capfd)
    assert code == 2, err
    assert snapshot(tmp_path) == before and sorted(p.name for p in tmp_path.iterdir()) == ["pairs.csv"]


def test_demo_with_a_blocked_path_writes_nothing(tmp_path: Path, capfd) -> None:
    out = tmp_path / "demo"
    out.mkdir()
    (out / "data").write_text("a file where the demo's data folder goes")
    before = snapshot(tmp_path)
    code, stdout, err = _run(["demo", "--quick", "--no-blender", "--quiet", "--out", str(out)], capfd)
    assert_refused(code, stdout, err, r"demo/data is a file where the output folder goes")
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"] and os.listdir(out) == ["data"]


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_clean_up_like_ctrl_c(signame: str, tmp_path: Path) -> None:
    out = tmp_path / "demo"
    proc = subprocess.Popen([sys.executable, "-m", "urushi", "demo", "--quick", "--no-blender", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(tmp_path))
    try:
        deadline = time.monotonic() + 60
        while not any(p.name.startswith(".demo.") for p in tmp_path.iterdir()):  # the staging folder
            assert time.monotonic() < deadline and proc.poll() is None, "the demo never started writing"
            time.sleep(0.05)
        time.sleep(0.5)
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 128 + getattr(signal, signame), err
    assert f"terminated by {signame}" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == [], "the staged outputs must be removed"


_ADDER = """
import sys
from urushi.core.calibration import library
from urushi.core.calibration.library_file import add_to_file
who, path = sys.argv[1], sys.argv[2]
for i in range(20):
    add_to_file(path, library.Library((library.make_sample(f"{who}-{i}", R=0.01 + i / 100, m=0.001 + i / 1000),)))
"""


def test_two_processes_adding_samples_lose_none(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    procs = [subprocess.Popen([sys.executable, "-c", _ADDER, who, str(path)], stderr=subprocess.PIPE, text=True)
             for who in ("a", "b")]
    try:
        errors = [p.communicate(timeout=120)[1] for p in procs]
    finally:
        for p in procs:
            p.kill()
            p.wait()
    assert [p.returncode for p in procs] == [0, 0], errors
    names = library.load(path).names()
    assert sorted(names) == sorted(f"{w}-{i}" for w in "ab" for i in range(20))


def test_add_to_file_keeps_what_is_there_and_renames_conflicts(tmp_path: Path) -> None:
    path = _lib(tmp_path)
    first = PAPER_LIB.samples[0]
    changed = library.Library((library.make_sample(first.name, R=0.3, m=0.02),))
    result = add_to_file(path, changed)
    assert result.renamed == ((first.name, f"{first.name} (2)"),)
    assert library.load(path).names() == [*PAPER_LIB.names(), f"{first.name} (2)"]
    with pytest.raises(library.UrushiInputError, match="does not exist; create it first"):
        add_to_file(tmp_path / "no" / "lib.json", changed)
    assert not (tmp_path / "no").exists()


def test_an_older_capture_file_without_format_is_the_same_kind(tmp_path: Path) -> None:
    """Capture files written before the ``format`` key are replaced by ``--capture-out`` without --force."""
    from urushi.core.capture.description import preset
    from urushi.core.util.paths import Output, check_outputs

    old = tmp_path / "c.json"
    old.write_text(json.dumps(preset("flat").to_dict()))
    legacy = frozenset(preset("flat").to_dict())
    check_outputs([], [Output("--capture-out", old, json_format="urushi-capture", legacy_keys=legacy)])
    old.write_text(json.dumps({"samples": []}))
    with pytest.raises(library.UrushiInputError, match="pass --force"):
        check_outputs([], [Output("--capture-out", old, json_format="urushi-capture", legacy_keys=legacy)])


@pytest.mark.parametrize("special", ["/dev/null", "fifo"])
def test_an_output_never_replaces_a_device_or_fifo(special: str, tmp_path: Path, capfd) -> None:
    """As root, renaming onto /dev/null would replace the device node; a FIFO would block the kind check."""
    target = Path(special) if special.startswith("/") else tmp_path / "out.json"
    if special == "fifo":
        os.mkfifo(target)
    code, stdout, err = _run(["calibrate", str(pairs(tmp_path, GOOD_PAIRS)), "-o", str(target)], capfd)
    assert_refused(code, stdout, err, r"-o .*: is a (character device|FIFO \(named pipe\)), not a regular file; "
                                      r"an output replaces only a regular file")
    assert os.path.exists("/dev/null") and not Path("/dev/null").is_file()


def test_a_new_plot_folder_is_created_but_not_its_missing_parent(tmp_path: Path, capfd) -> None:
    src = pairs(tmp_path, GOOD_PAIRS)
    code, _, err = _run(["calibrate", str(src), "--plot", str(tmp_path / "plots"), "--quiet"], capfd)
    assert code == 0, err
    assert (tmp_path / "plots" / "calibration.png").is_file()
    before = snapshot(tmp_path)
    code, stdout, err = _run(["calibrate", str(src), "--plot", str(tmp_path / "no" / "plots")], capfd)
    assert_refused(code, stdout, err, r"--plot .*: folder .*no does not exist; create it first")
    assert snapshot(tmp_path) == before and not (tmp_path / "no").exists()
