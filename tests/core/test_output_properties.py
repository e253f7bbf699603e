"""Properties of every command's outputs (issue 15): an output never coincides with an input,
whatever the spelling, and a failing command leaves its output folder byte-identical."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from urushi.cli import main

from .test_bad_inputs import GOOD_PAIRS, snapshot

#: (command argv with {IN} for the input file and {OUT} for the output, input file name).
#: The output spelled as the input must be refused before the command reads anything.
COMMANDS = {
    "calibrate": (["calibrate", "{IN}", "-o", "{OUT}"], "pairs.csv"),
    "calibrate-plot": (["calibrate", "{IN}", "--plot", "{OUTDIR}"], "calibration.png"),
    "merge": (["merge", "{IN}", "{IN2}", "-o", "{OUT}"], "a.exr"),
    "merge-variance": (["merge", "{IN}", "{IN2}", "-o", "{OUTDIR}/a.exr"], "a.variance.exr"),
    "roughness-plot": (["roughness", "{IN}", "--plot", "{OUTDIR}"], "shaded.png"),
    "fit-flat-plot": (["fit-flat", "{IN}", "--deg-per-px", "0.0246", "--plot", "{OUTDIR}"], "fit_flat_profile.png"),
    "scene-capture": (["scene", "--capture", "{IN}", "--capture-out", "{OUT}", "-o", "{OUTDIR}/s.blend"], "c.json"),
    "scene-blend": (["scene", "--mesh", "{IN}", "-o", "{OUT}"], "cup.blend"),
    "material": (["material", "--m", "0.01", "--calibration", "{IN}", "-o", "{OUT}"], "m.blend"),
    "maps-plot": (["maps", "{IN}", "-o", "{OUTDIR}"], "height.exr"),  # a folder of maps: the -plot rule
    "fit-curved-plot": (["fit-curved", "--hdr", "{IN2}", "--mesh", "{IN}", "--plot", "{OUTDIR}"],
                        "second_fit_curved_auto.png"),  # the plot is named after the photo and --method
}


def _alias(kind: str, d: Path, target: Path) -> str:
    """Another spelling of ``target``: the same path, with ``sub/..``, a symlink, a hard link."""
    if kind == "same":
        return str(target)
    if kind == "dotdot":
        (d / "sub").mkdir(exist_ok=True)
        return str(d / "sub" / ".." / target.name)
    if kind == "relative-dot":
        return str(target.parent / "." / target.name)
    link = d / f"alias-{kind}{target.suffix}"
    (os.symlink if kind == "symlink" else os.link)(target, link)
    return str(link)


@settings(max_examples=40)
@given(command=st.sampled_from(sorted(COMMANDS)),
       alias=st.sampled_from(["same", "dotdot", "relative-dot", "symlink", "hardlink"]))
def test_an_output_never_coincides_with_an_input(command: str, alias: str) -> None:
    argv, name = COMMANDS[command]
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        src = d / name
        src.write_bytes(b"precious input bytes\n")
        (d / "second.exr").write_bytes(b"another input\n")
        out = _alias(alias, d, src)
        into_folder = command.endswith("-plot")
        outdir = str(Path(out).parent) if into_folder or command == "merge-variance" else str(d)
        filled = [a.replace("{IN}", str(src)).replace("{IN2}", str(d / "second.exr")).replace("{OUTDIR}", outdir)
                  .replace("{OUT}", out) for a in argv]
        if into_folder and alias in ("symlink", "hardlink"):
            return  # a plot folder's file is named by the command; only spellings of the folder apply
        before = snapshot(d)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            assert main(filled) == 2
        assert "an output never replaces an input" in err.getvalue(), err.getvalue()
        assert snapshot(d) == before


@settings(max_examples=30)
@given(rows=st.lists(st.tuples(st.floats(-0.5, 1.5) | st.just(float("nan")), st.floats(-0.01, 0.05) | st.just(float("nan"))),
                     min_size=0, max_size=6),
       level=st.sampled_from(["0.95", "0.5", "2", "0"]),
       existing=st.dictionaries(st.sampled_from(["cal.json", "calibration.png", "notes.txt", ".hidden"]),
                                st.binary(max_size=64), max_size=3))
def test_a_failing_command_leaves_its_output_folder_byte_identical(rows, level, existing) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "pairs.csv").write_text("name,R,m\n" + "".join(f"s{i},{r!r},{m!r}\n" for i, (r, m) in enumerate(rows)))
        out = d / "out"
        out.mkdir()
        for name, body in existing.items():
            (out / name).write_bytes(body)
        before = snapshot(out)
        code = main(["--force", "calibrate", str(d / "pairs.csv"), "-o", str(out / "cal.json"), "--plot", str(out),
                     "--level", level, "--quiet"])
        after = snapshot(out)
        if code != 0:
            assert code == 2 and after == before
        else:  # success writes exactly the two outputs and leaves every other file as it was
            assert {k: v for k, v in after.items() if not k.endswith(("cal.json", "calibration.png"))} == \
                   {k: v for k, v in before.items() if not k.endswith(("cal.json", "calibration.png"))}
            assert {Path(k).name for k in after} == {Path(k).name for k in before} | {"cal.json", "calibration.png"}
        shutil.rmtree(out)


def test_good_pairs_still_succeed_into_an_existing_folder(tmp_path: Path) -> None:
    (tmp_path / "pairs.csv").write_text("name,R,m\n" + GOOD_PAIRS)
    assert main(["calibrate", str(tmp_path / "pairs.csv"), "-o", str(tmp_path / "cal.json"), "--plot", str(tmp_path),
                 "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.json", "calibration.png", "pairs.csv"]


#: Commands of cli.COMMANDS without a row in COMMANDS above, and why none is needed.
NO_OUTPUT_OVER_INPUT = {
    "version": "no files", "doctor": "no files", "predict": "reads a calibration, writes nothing",
    "demo": "no input file (its output folder: test_outputs.py::test_demo_with_a_blocked_path_writes_nothing)",
    "batch": "its output is a folder the campaign owns and resumes (docs/campaign.md); the folder must not be a file",
}
COMMANDS.update({
    "library-publish": (["library", "publish", "{IN}", "-o", "{OUT}"], "lib.blend"),
    "library-catalog": (["library", "publish", "{IN}", "-o", "{OUTDIR}/assets.blend"], "blender_assets.cats.txt"),
})


def test_every_command_is_in_the_property_table() -> None:
    from urushi.cli import COMMANDS as CLI_COMMANDS

    covered = {argv[0] for argv, _ in COMMANDS.values()}
    assert covered | set(NO_OUTPUT_OVER_INPUT) == set(CLI_COMMANDS), "add the command to COMMANDS or say why not"
    assert not covered & set(NO_OUTPUT_OVER_INPUT)


def _kit():
    from .test_bad_inputs import Kit

    global _KIT
    if _KIT is None:
        _KIT = Kit(Path(tempfile.mkdtemp(prefix="urushi-kit-")))
    return _KIT


_KIT = None


def _notes(d: Path) -> Path:
    (d / "notes.dng").write_text("not a photograph")
    return d / "notes.dng"


def _constant(d: Path) -> Path:
    import numpy as np

    from .test_bad_inputs import write_exr

    return write_exr(d / "flat.exr", np.full((64, 64, 3), 0.5))


#: Commands that fail part-way (after reading, during the work) with their outputs in OUT:
#: (argv builder (input folder, OUT) -> argv, the names the command writes into OUT).
FAILING = {
    "merge": (lambda d, out: ["merge", *map(str, _kit().bracket(d)), str(_notes(d)), "-o", str(out / "out.exr")],
              ("out.exr", "out.variance.exr")),
    "roughness-plot": (lambda d, out: ["roughness", str(_kit().grid(d)), "--pitch-um", "1", "200", "--height-unit",
                                       "um", "--plot", str(out)], ("deviation.png", "normals.png", "shaded.png")),
    "maps": (lambda d, out: ["maps", str(_kit().grid(d)), "--pitch-um", "1", "200", "--height-unit", "um", "-o",
                             str(out)], ("normal.exr", "height.exr", "m.exr", "maps.json")),
    "fit-flat-plot": (lambda d, out: ["fit-flat", str(_constant(d)), "--deg-per-px", "0.0246", "--no-compare",
                                      "--plot", str(out)], ("fit_flat_profile.png", "fit_flat_grid.png")),
}


@settings(max_examples=25, deadline=None)
@given(command=st.sampled_from(sorted(FAILING)), data=st.data())
def test_every_failing_command_leaves_its_output_folder_byte_identical(command: str, data) -> None:
    build, names = FAILING[command]
    existing = data.draw(st.dictionaries(st.sampled_from([*names, "notes.txt", ".hidden"]), st.binary(max_size=64),
                                         max_size=3))
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        out = d / "out"
        out.mkdir()
        for name, body in existing.items():
            (out / name).write_bytes(body)
        argv = build(d, out)
        before = sorted(out.rglob("*")), snapshot(out)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            assert main(["--force", "--quiet", *argv]) == 2, err.getvalue()
        assert (sorted(out.rglob("*")), snapshot(out)) == before  # no output, no temporary, nothing changed
