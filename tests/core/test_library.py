"""core.calibration.library: the sample-library format, validation, merge, CSV and calibration."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from urushi.core.calibration import finishes, library, regression
from urushi.core.util.errors import UrushiInputError


def measured(name: str, R: float, m: float, **kw) -> library.Sample:
    return library.make_sample(name, kind="lacquer", R=R, m=m, **kw)


def test_presets_are_the_papers_samples_marked_from_the_paper() -> None:
    lib = library.presets()
    assert len(lib.samples) == 8 and all(s.source == "from the paper" for s in lib.samples)
    assert lib.get("lacquer C").R == 0.0554 and lib.get("lacquer C").m == 0.00287
    assert lib.get("PVC").m == 0.002222 and lib.get("acrylic").R == 0.0310
    assert lib.get("towel holder (flat)").m == 0.01859 and lib.get("towel holder (flat)").R is None
    assert lib.get("sake cup").R == 0.2560 and lib.get("sake cup").m is None  # 0.0193 was derived, not measured
    assert (lib.get("towel holder curved front").m, lib.get("towel holder curved back").m) == (0.030, 0.025)
    assert [s.name for s in library.calibration_samples(lib)] == ["lacquer C", "lacquer D", "acrylic", "PVC"]


@pytest.mark.parametrize("name, finish", [("lacquer C", "black lacquer"), ("lacquer D", "black lacquer"),
                                          ("acrylic", "black acrylic"), ("PVC", "black PVC"),
                                          ("sake cup", "red lacquer")])
def test_presets_carry_the_documented_colour_and_ior(name, finish) -> None:
    sample = library.presets().get(name)
    stored = finishes.FINISHES[finish]
    assert sample.ior == stored.ior and sample.color == {"rgb": list(stored.rgb)}
    assert "stand-in spectrum" in sample.notes and stored.ior_source in sample.notes
    # The stored RGB is the documented spectrum through core.optics.spectra (paper grid, D65).
    assert stored.rgb == pytest.approx(finishes.colorchecker_rgb(stored.patch), abs=1e-6)


def test_preset_colours_are_black_or_red_as_the_paper_says_and_iors_differ() -> None:
    lib = library.presets()
    black, red = lib.get("lacquer C").color["rgb"], lib.get("sake cup").color["rgb"]
    assert max(black) < 0.04 and max(black) / min(black) < 1.1          # dark neutral
    assert red[0] > 0.4 and red[0] > 10 * red[1]                        # saturated red
    assert (lib.get("acrylic").ior, lib.get("PVC").ior, lib.get("lacquer C").ior) == (1.4905, 1.54, 1.5)
    assert lib.get("towel holder (flat)").color is None                  # the paper does not say


def test_json_round_trip_keeps_every_field(tmp_path) -> None:
    spec = {"spectrum": {"wavelength_nm": [400.0, 550.0, 700.0], "reflectance": [0.05, 0.1, 0.6]}}
    s = measured("cup", 0.25, 0.019, R_stderr=0.002, m_stderr=0.001, R_settings={"detrend": "plane", "k": 6},
                 R_input_sha256="ab" * 32, m_settings={"model": "beckmann"}, ior=1.52, F0=0.043,
                 color=spec, notes="red\nlacquer")
    lib = library.Library(samples=(s, measured("plate", 0.05, 0.003, color={"rgb": [0.1, 0.02, 0.01]})))
    path = library.save(lib, tmp_path / "lib.json")
    back = library.load(path)
    assert back.samples == lib.samples
    raw = json.loads(path.read_text())
    assert raw["format"] == "urushi-sample-library" and raw["version"] == library.VERSION


@pytest.mark.parametrize("patch, words", [
    ({"m": -0.01}, "samples[0] 'a'.m"),
    ({"R": "rough"}, "not a number"),
    ({"source": "guess"}, "source"),
    ({"R_input_sha256": "xyz"}, "SHA-256"),
    ({"color": {"rgb": [1, 2]}}, "three numbers"),
    ({"colour": "red"}, "unknown field"),
    ({"name": ""}, "non-empty name"),
    ({"F0": 1.2}, "below 1"),
])
def test_validation_names_file_record_and_field(patch, words) -> None:
    d = {"format": library.FORMAT, "version": 1, "samples": [{"name": "a", "R": 0.1, "m": 0.01, **patch}]}
    with pytest.raises(UrushiInputError, match=r"^lib\.json: ") as info:
        library.validate(d, "lib.json")
    assert words in str(info.value)


def test_file_level_errors(tmp_path) -> None:
    for text, words in (("{", "not valid JSON"), ('{"format": "x"}', "is this an Urushi"),
                        (json.dumps({"format": library.FORMAT, "version": 99, "samples": []}), "newer"),
                        (json.dumps({"format": library.FORMAT, "version": 1,
                                     "samples": [{"name": "a"}, {"name": "a"}]}), "more than once")):
        (tmp_path / "l.json").write_text(text)
        with pytest.raises(UrushiInputError, match=words):
            library.load(tmp_path / "l.json")


def test_merge_loses_no_entry_and_renames_conflicts() -> None:
    a = library.Library(samples=(measured("x", 0.1, 0.01), measured("y", 0.2, 0.02)))
    b = library.Library(samples=(measured("x", 0.1, 0.01), measured("y", 0.2, 0.025), measured("z", 0.3, 0.03)))
    c = library.Library(samples=(measured("y", 0.2, 0.03),))
    first = library.merge(a, b)
    assert first.identical == ("x",) and first.added == ("z",) and first.renamed == (("y", "y (2)"),)
    assert first.library.names() == ["x", "y", "y (2)", "z"]
    assert first.library.get("y (2)").m == 0.025 and "renamed from 'y'" in first.library.get("y (2)").notes
    second = library.merge(first.library, c)
    assert second.renamed == (("y", "y (3)"),) and len(second.library.samples) == 5
    # merging a library with itself changes nothing
    assert library.merge(second.library, second.library).library.samples == second.library.samples


def test_csv_round_trip_and_plain_pairs(tmp_path) -> None:
    lib = library.Library(samples=(
        measured("a", 0.1, 0.01, R_settings={"k": 6}, color={"rgb": [0.5, 0.25, 0.125]}, notes='says "hi", ok'),
        library.make_sample("b", m=0.02, use_in_calibration=False)))
    back = library.from_csv(library.to_csv(lib, tmp_path / "lib.csv"))
    assert [s.content() for s in back.samples] == [s.content() for s in lib.samples]
    (tmp_path / "pairs.csv").write_text("R;m;operator\n0.1;0.006;me\n\n0.2;0.014;you\n0.3;0.022;me\n")
    pairs = library.from_csv(tmp_path / "pairs.csv")
    assert pairs.names() == ["row 2", "row 4", "row 5"] and [s.R for s in pairs.samples] == [0.1, 0.2, 0.3]
    (tmp_path / "bad.csv").write_text("R,m\n0.1,abc\n")
    with pytest.raises(UrushiInputError, match="line 2 column m"):
        library.from_csv(tmp_path / "bad.csv")
    (tmp_path / "nohead.csv").write_text("0.1,0.006\n0.2,0.014\n")
    with pytest.raises(UrushiInputError, match="header row"):
        library.from_csv(tmp_path / "nohead.csv")


def test_calibrate_from_library_uses_only_measured_pairs() -> None:
    lib = library.merge(library.presets(), library.Library(samples=(
        measured("excluded", 0.5, 0.2, use_in_calibration=False),))).library
    cal = library.calibrate(lib)
    ref = regression.fit([0.0554, 0.1062, 0.0310, 0.0740], [0.00287, 0.011236, 0.002288, 0.002222])
    assert (cal.c0, cal.c1, cal.n) == (ref.c0, ref.c1, 4)
    assert cal.labels == ("lacquer C", "lacquer D", "acrylic", "PVC")
    with pytest.raises(UrushiInputError, match="m_stderr"):
        library.calibrate(lib, method="weighted")
    with pytest.raises(UrushiInputError, match="at least 2"):
        library.calibrate(library.Library(samples=(measured("only", 0.1, 0.01),)))


def test_sha256_of_a_file(tmp_path) -> None:
    (tmp_path / "f").write_bytes(b"abc")
    assert library.sha256_file(tmp_path / "f") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "urushi", *args], capture_output=True, text=True, timeout=120)


def test_cli_calibrate_and_predict(tmp_path) -> None:
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("name,R,m\n" + "".join(f"s{i},{R},{-0.0023 + 0.0831 * R + d}\n" for i, (R, d) in
                                             enumerate([(0.05, 2e-4), (0.1, -3e-4), (0.2, 1e-4), (0.3, -1e-4), (0.4, 2e-4)])))
    out = tmp_path / "cal.json"
    done = run_cli("calibrate", str(pairs), "-o", str(out), "--plot", str(tmp_path / "plots"), "--json")
    assert done.returncode == 0, done.stderr
    res = json.loads(done.stdout)
    assert res["n"] == 5 and abs(res["c1"] - 0.0831) < 2e-3 and res["r"] > 0.99
    assert (tmp_path / "plots" / "calibration.png").stat().st_size > 10_000 and out.is_file()
    done = run_cli("predict", "--m", "0.030", "--calibration", str(out), "--json")
    assert done.returncode == 0, done.stderr
    pred = json.loads(done.stdout)
    assert pred["quantity"] == "R" and pred["interval"][0] < pred["R"] < pred["interval"][1]
    assert abs(pred["R"] - 0.3887) < 0.01
    done = run_cli("predict", "--R", "0.2560", "--json")  # the paper's calibration
    assert json.loads(done.stdout)["m"] == pytest.approx(0.0189736, abs=1e-9)
    done = run_cli("predict", "--R", "0.01", "--negative", "raise")
    assert done.returncode == 2 and done.stderr.startswith("urushi: error: ") and "Traceback" not in done.stderr
    done = run_cli("calibrate", str(tmp_path / "missing.csv"))
    assert done.returncode == 2
