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
    assert json.loads(out) == {"ok": True}
    assert err.strip() == "urushi: warning: frame_2.dng: LibRaw: odd maker notes"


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
