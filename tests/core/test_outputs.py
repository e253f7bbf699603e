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


# --------------------------------------------------------------------------- case-insensitive file systems
# None can be mounted here without root, so the probe is tested on folders where two case-swapped
# names really are one file (a hard link), which is what a case-insensitive file system shows it.


def _casefold_like(folder: Path) -> Path:
    """``folder`` holding one file under two case-swapped names, as a case-insensitive volume shows it."""
    folder.mkdir(exist_ok=True)
    (folder / "Probe").write_text("")
    os.link(folder / "Probe", folder / "pROBE")
    return folder


def test_the_case_probe_tells_one_file_from_two(tmp_path: Path) -> None:
    from urushi.core.util.paths import case_insensitive

    assert case_insensitive(_casefold_like(tmp_path / "ci")) is True
    (tmp_path / "cs").mkdir()
    (tmp_path / "cs" / "Probe").write_text("a")
    (tmp_path / "cs" / "pROBE").write_text("b")  # two files: case-sensitive
    assert case_insensitive(tmp_path / "cs") is False
    (tmp_path / "empty").mkdir()
    assert case_insensitive(tmp_path / "empty") is False and list((tmp_path / "empty").iterdir()) == []  # probe gone
    assert case_insensitive(tmp_path / "empty" / "not" / "yet") is False  # the nearest existing folder is probed


def test_outputs_differing_only_in_case_are_one_file_on_a_case_insensitive_folder(tmp_path: Path, capfd) -> None:
    """fit-flat x/A.exr y/a.exr --plot P: A_profile.png and a_profile.png are one file there."""
    from urushi.core.synthetic.highlight import flat_highlight

    for sub, name in (("x", "A.exr"), ("y", "a.exr")):
        (tmp_path / sub).mkdir()
        flat_highlight(0.00287, width=64, height=64).write(tmp_path / sub / name, variance=False)
    argv = ["fit-flat", str(tmp_path / "x" / "A.exr"), str(tmp_path / "y" / "a.exr"), "--deg-per-px", "0.0246",
            "--no-compare", "--quiet", "--plot"]
    plots = _casefold_like(tmp_path / "P")
    before = snapshot(plots)
    code, out, err = _run([*argv, str(plots)], capfd)
    assert_refused(code, out, err, r"--plot .*a_profile\.png: is also the output .*A_profile\.png \(--plot\); two "
                                   r"outputs of one command would be one file")
    assert snapshot(plots) == before
    assert _run([*argv, str(tmp_path / "sensitive")], capfd)[0] == 0  # a case-sensitive folder: four plots
    assert len(list((tmp_path / "sensitive").glob("*.png"))) == 4


def test_two_outputs_of_one_name_are_refused(tmp_path: Path, capfd) -> None:
    """Two photos of one name into one plot folder: the second's plots would replace the first's."""
    from urushi.core.synthetic.highlight import flat_highlight

    for sub in ("x", "y"):
        (tmp_path / sub).mkdir()
        flat_highlight(0.00287, width=64, height=64).write(tmp_path / sub / "A.exr", variance=False)
    code, out, err = _run(["fit-flat", str(tmp_path / "x" / "A.exr"), str(tmp_path / "y" / "A.exr"), "--deg-per-px",
                           "0.0246", "--no-compare", "--plot", str(tmp_path / "P")], capfd)
    assert_refused(code, out, err, r"--plot .*A_profile\.png: is written twice; two outputs of one command")
    assert not (tmp_path / "P").exists()


def test_an_input_spelled_in_another_case_is_the_input_on_a_case_insensitive_folder(tmp_path: Path, capfd) -> None:
    """The resolved-name comparison folds case there (the inode one needs the file to exist)."""
    from urushi.core.util.paths import Output, check_outputs
    from urushi.core.util.errors import UrushiInputError

    folder = _casefold_like(tmp_path / "ci")
    (folder / "pairs.csv").write_text(GOOD_PAIRS)
    with pytest.raises(UrushiInputError, match=r"-o .*PAIRS\.CSV: is the input .*pairs\.csv"):
        check_outputs([("PAIRS", folder / "pairs.csv")], [Output("-o", folder / "PAIRS.CSV")])
    check_outputs([("PAIRS", tmp_path / "pairs.csv")], [Output("-o", tmp_path / "PAIRS.CSV")])  # sensitive: fine
