"""The command line's conventions: --json, exit status, one-line errors (docs/design.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def urushi(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "urushi", *args], capture_output=True,
                          text=True, timeout=timeout, cwd="/")


def test_version_json_is_exactly_one_object() -> None:
    done = urushi("version", "--json")
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    import urushi as package

    assert payload["urushi"] == package.__version__


def test_doctor_lists_every_dependency() -> None:
    done = urushi("doctor", "--json", "--no-blender")
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    for name in ("numpy", "scipy", "OpenImageIO", "rawpy", "colour", "exifread"):
        assert payload["dependencies"][name]["importable"], name
        assert payload["dependencies"][name]["version"]
    assert payload["dependencies"]["OpenImageIO"]["source"] in ("wheel", "blender-bundled", "system")
    assert payload["python"]["version"] == ".".join(map(str, sys.version_info[:3]))


@pytest.mark.parametrize("argv", [["no-such-command"], ["version", "--no-such-option"]])
def test_usage_errors_exit_2_with_one_line(argv: list[str]) -> None:
    done = urushi(*argv)
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("urushi: error: "), done.stderr
    assert "Traceback" not in done.stderr
    assert done.stdout == ""


def test_no_command_prints_the_usage_and_exits_2() -> None:
    from urushi.cli import COMMANDS

    done = urushi()
    assert done.returncode == 2
    assert done.stderr == ""
    assert done.stdout.startswith("usage: urushi ")
    listed = [line.split()[0] for line in done.stdout.split("positional arguments:")[1].split("options:")[0]
              .splitlines()[2:] if line.startswith("    ") and not line.startswith("     ")]
    assert listed == list(COMMANDS)


def test_help_goes_to_stdout() -> None:
    done = urushi("--help")
    assert done.returncode == 0
    assert "doctor" in done.stdout


def test_json_error_is_still_one_object() -> None:
    done = urushi("version", "--json", "--bogus")
    assert done.returncode == 2
    assert json.loads(done.stdout)["status"] == 2


def test_core_warnings_become_one_warning_line(capfd) -> None:
    """Core code without a callback warns with UrushiWarning; the CLI prints one line."""
    import types
    import warnings

    from urushi.cli._runner import run_command
    from urushi.core.util.errors import UrushiWarning

    def run(args, ctx):
        warnings.warn("frame_2.dng: LibRaw: odd maker notes", UrushiWarning)
        return {"ok": True}

    command = types.SimpleNamespace(NAME="probe", HELP="test", add_arguments=lambda p: None, run=run)
    assert run_command(["probe", "--json"], "urushi", [command]) == 0
    out, err = capfd.readouterr()
    assert json.loads(out) == {"urushi_version": __import__("urushi").__version__, "command": "probe", "ok": True,
                               "warnings": ["frame_2.dng: LibRaw: odd maker notes"]}
    assert err.strip() == "urushi: warning: frame_2.dng: LibRaw: odd maker notes"


def test_version_flag() -> None:
    done = urushi("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"urushi {__import__('urushi').__version__}"


@pytest.mark.parametrize("argv", [["--json", "predict", "--R", "0.256"], ["predict", "--json", "--R", "0.256"]])
def test_json_before_or_after_the_command_and_every_warning_in_it(argv: list[str]) -> None:
    done = urushi(*argv)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["urushi_version"] == __import__("urushi").__version__ and payload["command"] == "predict"
    stderr_warnings = [line[len("urushi: warning: "):] for line in done.stderr.splitlines()
                       if line.startswith("urushi: warning: ")]
    assert stderr_warnings and payload["warnings"] == stderr_warnings  # the "no interval" warning too


def test_text_output_has_no_python_reprs() -> None:
    done = urushi("predict", "--R", "0.256")
    assert done.returncode == 0, done.stderr
    assert "interval: null" in done.stdout and "clamped: false" in done.stdout
    for repr_ in (": None", ": False", ": True", "{'"):
        assert repr_ not in done.stdout, repr_


def test_quiet_and_terminal_progress() -> None:
    import io

    from urushi.cli._context import Context

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, pipe, log, quiet = Terminal(), io.StringIO(), io.StringIO(), io.StringIO()
    for stream, flags in ((tty, {}), (pipe, {}), (log, {"progress_lines": True}), (quiet, {"quiet": True})):
        ctx = Context(stderr=stream, **flags)
        ctx.progress(0.1, "reading")
        ctx.progress(0.9, "fitting\nthe lobe")
        ctx.warn("odd")
    assert tty.getvalue().count("\r\x1b[K") == 2 and tty.getvalue().count("\n") == 2  # one redrawn line + warning
    assert pipe.getvalue() == "urushi: warning: odd\n"  # no progress where stderr is not a terminal
    assert log.getvalue().splitlines()[1].startswith("[ 90%] fitting the lobe (")  # --progress: lines
    assert quiet.getvalue() == "urushi: warning: odd\n"


def test_every_command_result_has_version_and_command(tmp_path) -> None:
    done = urushi("doctor", "--json", "--no-blender", "--quiet")
    payload = json.loads(done.stdout)
    assert payload["command"] == "doctor" and "urushi_version" in payload and payload["warnings"] == []
    assert done.stderr == ""


def test_a_path_with_a_newline_gives_one_error_line(tmp_path) -> None:
    done = urushi("predict", "--R", "0.1", "--calibration", str(tmp_path / "two\nlines.json"))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "two lines.json: no such file" in done.stderr, done.stderr


def test_numpy_runtime_warnings_stay_off_stderr(capfd) -> None:
    import types

    import numpy as np

    from urushi.cli._runner import run_command

    def run(args, ctx):
        with np.errstate(all="warn"):
            return {"value": float(np.float64(1e308) * 10.0)}  # overflow: a RuntimeWarning

    command = types.SimpleNamespace(NAME="probe", HELP="test", add_arguments=lambda p: None, run=run)
    assert run_command(["probe"], "urushi", [command]) == 0
    out, err = capfd.readouterr()
    assert "value: null" in out and err == ""  # inf is not JSON: null


def _on_a_terminal(*args: str) -> tuple[int, str]:
    """Run ``python -m urushi ARGS`` with stderr on a pseudo-terminal: (exit status, what it showed)."""
    import os
    import pty

    master, slave = pty.openpty()
    try:
        done = subprocess.run([sys.executable, "-m", "urushi", *args], stdout=subprocess.PIPE,
                              stderr=slave, timeout=120, cwd="/")
        os.close(slave)
        chunks = []
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO: the terminal's other end is closed and drained
                break
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(master)
    return done.returncode, b"".join(chunks).decode()


def test_progress_redraws_in_place_on_a_real_terminal(tmp_path) -> None:
    """stderr on a pseudo-terminal: progress lines overwrite each other; on a pipe only with --progress."""
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("name,R,m\na,0.03,0.0022\nb,0.06,0.0028\nc,0.1,0.011\n")
    code, seen = _on_a_terminal("calibrate", str(pairs))
    assert code == 0
    assert seen.count("\r\x1b[K[") >= 2 and "[100%]" in seen
    piped = urushi("calibrate", str(pairs), "--progress")
    assert "\r" not in piped.stderr and piped.stderr.count("%]") >= 2
    assert "%]" not in urushi("calibrate", str(pairs)).stderr  # a pipe without --progress: none


def test_a_failure_on_a_terminal_erases_the_progress_line(tmp_path) -> None:
    """issue 15: what stays on the screen after a failure is the one error line."""
    import numpy as np

    grid = tmp_path / "g.csv"
    np.savetxt(grid, np.random.default_rng(0).normal(0, 1, (40, 40)), delimiter=",")
    code, seen = _on_a_terminal("roughness", str(grid), "--pitch-um", "1", "200", "--height-unit", "um")
    assert code == 2 and "[ 10%] normals" in seen  # progress was drawn ...
    shown = seen.rsplit("\r\x1b[K", 1)[1]        # ... and erased before the error line
    assert shown.startswith("urushi: error: normals: with pitch dx = 1e-06 m") and shown.count("\n") == 1, seen


def test_fit_flat_many_images_in_one_call(tmp_path) -> None:
    """issue 17: one process fits several photos, one result each, in order; one bad image fails it all."""
    from urushi.core.synthetic.highlight import flat_highlight

    paths = []
    for k, m in enumerate((0.00287, 0.011236)):
        paths.append(str(flat_highlight(m, width=128, height=128, deg_per_px=0.1).write(tmp_path / f"s{k}.exr")))
    plots = tmp_path / "plots"
    plots.mkdir()
    done = urushi("fit-flat", *paths, "--deg-per-px", "0.1", "--no-compare", "--plot", str(plots), "--json")
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["count"] == 2 and [r["image"] for r in payload["results"]] == paths
    assert [round(r["m"], 4) for r in payload["results"]] == [0.0029, 0.0112]
    assert {p.name for p in plots.iterdir()} >= {"s0_profile.png", "s1_profile.png"}
    single = json.loads(urushi("fit-flat", paths[1], "--deg-per-px", "0.1", "--no-compare", "--json").stdout)
    assert single["m"] == payload["results"][1]["m"] and "results" not in single
    bad = urushi("fit-flat", paths[0], str(tmp_path / "gone.exr"), "--deg-per-px", "0.1", "--json")
    assert bad.returncode == 2 and "gone.exr: no such file" in json.loads(bad.stdout)["error"]


def _probe(run):
    import types

    return types.SimpleNamespace(NAME="probe", HELP="test", add_arguments=lambda p: None, run=run)


def test_c_level_stdout_is_held_and_dropped_when_the_command_is_refused(capfd) -> None:
    """issue 15: Blender's "Info: Saved copy as …" (C code writing to descriptor 1) before an error
    would be a second stderr line; after a success it still shows on stderr, never on stdout."""
    import os

    from urushi.cli._runner import run_command
    from urushi.core.util.errors import UrushiInputError

    def refused(args, ctx):
        os.write(1, b"Info: Saved copy as \"s.blend\"\n")
        raise UrushiInputError("late; fix it")

    def succeeded(args, ctx):
        os.write(1, b"Info: Saved copy as \"s.blend\"\n")
        return {"value": 1}

    assert run_command(["probe"], "urushi", [_probe(refused)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and err == "urushi: error: late; fix it\n"
    assert run_command(["probe"], "urushi", [_probe(succeeded)]) == 0
    out, err = capfd.readouterr()
    assert "value: 1\n" in out and "Info" not in out and err == "Info: Saved copy as \"s.blend\"\n"
