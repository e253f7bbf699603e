"""Every real camera RAW of tests/data/realdata/raw through ``urushi merge``: a table of outcomes (issue 14).

Each file is copied under two names (none of them is a bracket) with its exposure times given by
``--exposure``. A readable frame must merge to exactly ``(raw − black)/t`` per photosite (read here
independently with rawpy); every other file must be refused with exit 2 and one error line (no
LibRaw or exifread chatter on stderr) that names the frame and what is wrong.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from urushi.cli import main
from urushi.core import hdr

RAW = Path(__file__).resolve().parents[1] / "data" / "realdata" / "raw"
MISSING = r"{n} bytes cannot hold its {size} image: the image data is missing or the file is truncated"
UNREADABLE = r"not a RAW file LibRaw can read, or truncated \({error}"

#: file → the end of the one error line (a regular expression), or None where the file merges.
OUTCOMES: dict[str, str | None] = {
    "rawpy_RAW_KODAK_DC50_303251.KDC": None,
    "exiftool_CanonRaw.cr2": UNREADABLE.format(error="LibRawFileUnsupportedError"),
    "exiftool_DNG.dng": MISSING.format(n=13662, size="3516 x 2328"),
    "exiftool_FujiFilm.raf": MISSING.format(n=38452, size="4352 x 1444"),
    "exiftool_Nikon.nef": MISSING.format(n=6188, size="3040 x 2014"),
    "exiftool_Panasonic.rw2": MISSING.format(n=12344, size="3724 x 2754"),
    "filetype_fixture-Leica-M10.dng": UNREADABLE.format(error="LibRawIOError"),
    "filetype_fixture-sony-zv-e10.arw": UNREADABLE.format(error="LibRawFileUnsupportedError"),
    "filetype_fixture.cr3": MISSING.format(n=131072, size="6888 x 4546"),
}
TIMES = ("1/100", "1/25")


def test_the_table_covers_every_file() -> None:
    assert sorted(OUTCOMES) == sorted(p.name for p in RAW.iterdir() if p.name != "SOURCES.md")


def _merge(name: str, tmp_path: Path, capfd) -> tuple[int, str, Path, list[Path]]:
    frames = [tmp_path / f"{tag}_{name}" for tag in ("a", "b")]
    for frame in frames:
        shutil.copyfile(RAW / name, frame)
    out = tmp_path / "out.exr"
    argv = ["merge", *map(str, frames), "-o", str(out)]
    for frame, t in zip(frames, TIMES):
        argv += ["--exposure", f"{frame.name}={t}"]
    code = main(argv)
    return code, capfd.readouterr().err, out, frames


@pytest.mark.parametrize("name", [n for n, outcome in OUTCOMES.items() if outcome is not None])
def test_unusable_file_is_refused_with_one_line(name, tmp_path, capfd) -> None:
    code, err, out, _ = _merge(name, tmp_path, capfd)
    assert code == 2, err
    # stderr is the one error line: no progress (not a terminal), nothing from LibRaw or exifread.
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert re.match(rf"urushi: error: a_{re.escape(name)}: .*{OUTCOMES[name]}", lines[0]), lines[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [f"a_{name}", f"b_{name}"]


def test_kodak_frame_merges_to_exactly_raw_minus_black_over_time(tmp_path, capfd) -> None:
    import rawpy

    name = "rawpy_RAW_KODAK_DC50_303251.KDC"
    code, err, out, frames = _merge(name, tmp_path, capfd)
    assert code == 0, err
    image = hdr.read(out)
    with rawpy.imread(str(RAW / name)) as raw:
        data = raw.raw_image_visible.astype(np.float64)
        colours = raw.raw_colors_visible
        black = np.asarray(raw.black_level_per_channel, np.float64)[colours]
        white = float(raw.white_level)
        desc = raw.color_desc.decode()
    assert image.meta["pattern"] == "".join(desc[c] for c in colours[:2, :2].ravel()) == "GRBG"
    # Σy/ΣH of the same frame at 1/100 s and 1/25 s: 2·(raw − black)/(0.01 + 0.04) per photosite.
    per_site = 2.0 * (data - black) / (0.01 + 0.04)
    quads = {letter: [] for letter in "RGB"}
    for r in range(2):
        for c in range(2):
            quads[desc[colours[r, c]]].append(per_site[r::2, c::2])
    expected = np.stack([quads["R"][0], 0.5 * (quads["G"][0] + quads["G"][1]), quads["B"][0]], axis=-1)
    clipped = np.zeros(expected.shape[:2], bool)
    for r in range(2):
        for c in range(2):
            clipped |= data[r::2, c::2] - black[r::2, c::2] >= 0.98 * (white - black[r::2, c::2])
    assert image.rgb.shape == (256, 384, 3)
    assert np.array_equal(~image.valid, clipped) and 0 < clipped.sum() < 20
    np.testing.assert_allclose(image.rgb[image.valid], expected[image.valid], rtol=1e-6)
    assert image.meta["layout"] == "cfa" and image.meta["exposure_times_s"] == [0.01, 0.04]
