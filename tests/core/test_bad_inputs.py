"""The bad-input corpus of issue 11: every command answers each bad input with exit status 2,
one ``urushi: error: <what and what to do>`` line, no traceback, no output file, inputs untouched.

Each row of :data:`ERRORS` is ``(id, build, pattern)``: ``build(d, kit)`` writes the bad input into
the empty folder ``d`` and returns the argv; ``pattern`` is a regular expression the error line must
match (it names the problem *and* the remedy). Rows whose command needs Blender (``BPY_COMMANDS``)
run in tests/bpy/test_operator_errors.py, which loads this table; all other rows run here in-process
(fast), and :func:`test_real_process_exit_status_and_stdout` runs a few through ``python -m urushi``.
:data:`ACCEPTED` lists inputs that are odd but usable: they must succeed with a warning or with the
odd values counted, never silently.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from urushi.cli import COMMANDS, main
from urushi.core.heightmap import readers, x3p
from urushi.core.util.oiio import openimageio
from urushi.core.synthetic import raw_bracket as rb
from urushi.core.synthetic import surfaces as S
from urushi.core.synthetic.highlight import flat_highlight

#: Commands that import bpy before they can fail; their rows run in tests/bpy.
BPY_COMMANDS = frozenset({"material", "scene", "fit-curved"})
#: Commands without input files to get wrong.
NO_INPUT_COMMANDS = frozenset({"version", "doctor"})
DEG = "0.0246"
TIMES = (4e-4, 3.2e-3, 2.56e-2)


# --------------------------------------------------------------------------- inputs


class Kit:
    """Good inputs, made once per session, copied into a case's folder on demand."""

    def __init__(self, folder: Path):
        self.folder = folder
        self._made: dict[str, list[Path]] = {}

    def _once(self, key: str, make: Callable[[Path], list[Path]]) -> list[Path]:
        if key not in self._made:
            sub = self.folder / key
            sub.mkdir()
            self._made[key] = make(sub)
        return self._made[key]

    def copy(self, key: str, d: Path, make: Callable[[Path], list[Path]]) -> list[Path]:
        return [Path(shutil.copy(p, d / p.name)) for p in self._once(key, make)]

    def bracket(self, d: Path) -> list[Path]:
        scene = rb.highlight_radiance((48, 48), peak=1.0e4, width_px=3.0)
        return self.copy("bracket", d, lambda f: rb.write_bracket(scene, f, TIMES, gain_dn_per_unit=1000.0, seed=2))

    def surface(self) -> S.Surface:
        return S.paper_like("acrylic", shape=(48, 48), correlation_length=30e-6)

    def grid(self, d: Path) -> Path:
        return self.copy("grid", d, lambda f: [readers.save_grid(f / "scan.csv", self.surface().z, "um")])[0]

    def x3p(self, d: Path) -> Path:
        surf = self.surface()
        return self.copy("x3p", d, lambda f: [x3p.write(f / "scan.x3p", surf.z, surf.pitch)])[0]

    def highlight(self, d: Path, m: float = 0.00287, **kw) -> Path:
        key = "hl-" + "-".join([str(m)] + [f"{k}{v}" for k, v in sorted(kw.items())])
        return self.copy(key, d, lambda f: [flat_highlight(m, width=128, height=128, **kw).write(f / "flat.exr",
                                                                                               variance=False)])[0]


@pytest.fixture(scope="module")
def kit(tmp_path_factory) -> Kit:
    return Kit(tmp_path_factory.mktemp("kit"))


def write_exr(path: Path, pixels: np.ndarray) -> Path:
    """A float EXR of any content (OpenImageIO), for images that no generator would make."""
    oiio = openimageio()
    arr = np.ascontiguousarray(pixels, dtype=np.float32)
    arr = arr if arr.ndim == 3 else arr[..., None]
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(arr.shape[1], arr.shape[0], arr.shape[2], "float")), oiio.geterror()
    assert out.write_image(arr)
    out.close()
    return path


def write_jpeg(path: Path) -> Path:
    """A real JPEG (whatever the name), to stand for a photo renamed to a RAW extension."""
    oiio = openimageio()
    jpeg = path.with_name(path.stem + ".tmp.jpg")
    buf = oiio.ImageBuf(oiio.ImageSpec(32, 32, 3, "uint8"))
    oiio.ImageBufAlgo.fill(buf, (0.8, 0.5, 0.2))
    assert buf.write(str(jpeg)), oiio.geterror()
    assert jpeg.read_bytes()[:2] == b"\xff\xd8"
    return Path(shutil.move(jpeg, path))


def truncate(path: Path, fraction: float = 0.5) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    return path


def text(path: Path, content: str) -> Path:
    path.write_text(content, encoding="utf-8")
    return path


def rewrite_zip(src: Path, dst: Path, replace: dict[str, bytes] | None = None, extra: dict[str, bytes] | None = None,
                drop: tuple[str, ...] = ()) -> Path:
    """A copy of the x3p ZIP ``src`` with members replaced, added or dropped (hostile archives)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", compression=zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename not in drop:
                zout.writestr(info.filename, (replace or {}).get(info.filename, zin.read(info.filename)))
        for name, data in (extra or {}).items():
            zout.writestr(name, data)
    if src != dst:
        src.unlink()
    return dst


def hm(path: Path, *extra: str) -> list[str]:
    """roughness argv for a unit-less height map in µm at 2 µm pitch."""
    return ["roughness", str(path), "--pitch-um", "2", "--height-unit", "um", *extra]


def _maps(d: Path, kit: "Kit", *extra: str) -> list[str]:
    """maps argv for the kit's unit-less grid in µm at 2 µm pitch, into ``d/maps``."""
    return ["maps", str(kit.grid(d)), "--pitch-um", "2", "--height-unit", "um", "-o", str(d / "maps"), *extra]


def ff(path: Path, *extra: str) -> list[str]:
    return ["fit-flat", str(path), "--deg-per-px", DEG, "--no-compare", *extra]


def merge(d: Path, *frames: Path, extra: tuple[str, ...] = ()) -> list[str]:
    return ["merge", *map(str, frames), "-o", str(d / "out.exr"), *extra]


def pairs(d: Path, rows: str, name: str = "pairs.csv") -> Path:
    return text(d / name, "name,R,m\n" + rows)


TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
GOOD_PAIRS = "a,0.03,0.0022\nb,0.06,0.0028\nc,0.1,0.011\nd,0.26,0.019\n"


def _hostile_x3p(d: Path, kit: Kit, **kw) -> Path:
    return rewrite_zip(kit.x3p(d), d / "hostile.x3p", **kw)


def _xml_of(kit: Kit, d: Path) -> bytes:
    with zipfile.ZipFile(kit.x3p(d)) as zf:
        return zf.read("main.xml")


def _billion_laughs(d: Path, kit: Kit) -> Path:
    xml = _xml_of(kit, d).decode()
    head, rest = xml.split("\n", 1)
    lol = ('<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">'
           '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>')
    return _hostile_x3p(d, kit, replace={"main.xml": (head + "\n" + lol + rest.replace("SUR", "&lol3;SUR")).encode()})


def _integer_tiff(d: Path) -> Path:
    oiio = openimageio()
    buf = oiio.ImageBuf(oiio.ImageSpec(16, 16, 1, "uint16"))
    path = d / "heights.tif"
    assert buf.write(str(path))
    return path


def _frames_of_two_sizes(d: Path, kit: Kit) -> list[str]:
    small = rb.write_bracket(np.ones((40, 40, 3)), d, [0.5], prefix="small")
    return merge(d, *kit.bracket(d)[:2], *small)


def _frames_of_two_cameras(d: Path, kit: Kit) -> list[str]:
    other = rb.write_bracket(np.ones((48, 48, 3)), d, [0.5], camera="Other Body", prefix="other")
    return merge(d, *kit.bracket(d)[:2], *other)


def _clipped_everywhere(d: Path, kit: Kit) -> list[str]:
    scene = 1e6 * rb.highlight_radiance((48, 48), peak=1.0e4, width_px=3.0)
    return merge(d, *rb.write_bracket(scene, d, [0.1, 0.2, 0.4], gain_dn_per_unit=1000.0, prefix="clip"))


def _white_clipped(d: Path, kit: Kit) -> list[str]:
    white = rb.write_bracket(np.full((48, 48, 3), 1e6), d, [0.1, 0.2], prefix="white")
    return merge(d, *kit.bracket(d), extra=("--white", *map(str, white)))


def _untimed_frame(d: Path, kit: Kit) -> list[str]:
    untimed = rb.write_dng(np.full((48, 48), 4000, dtype=np.uint16), d / "untimed.dng", exposure_s=0.0)
    return merge(d, *kit.bracket(d)[:2], untimed)


def _heights(d: Path, z: np.ndarray, name: str = "scan.csv") -> Path:
    np.savetxt(d / name, z, delimiter=",")
    return d / name


def _rough(shape=(20, 20)) -> np.ndarray:
    return np.random.default_rng(0).normal(0.0, 0.05, shape)


@dataclass(frozen=True)
class Row:
    id: str
    build: Callable[[Path, Kit], list[str]]
    pattern: str

    @property
    def command(self) -> str:
        return self.id.split(":", 1)[0]


#: (command:case, build(d, kit) -> argv, regex of the error line). Sorted by command.
ERRORS: tuple[Row, ...] = (
    # ---- roughness: height maps
    Row("roughness:empty-file", lambda d, k: hm(text(d / "scan.csv", "")),
        r"scan\.csv: no numeric line found .*the file must hold rows of heights"),
    Row("roughness:truncated-grid", lambda d, k: hm(text(d / "scan.csv", "1,2,3,4\n5,6,7,8\n9,10,11,12\n13,14")),
        r"scan\.csv: line 4 has 2 fields, earlier rows have 4; every row .* needs the same number"),
    Row("roughness:grid-1x1", lambda d, k: hm(text(d / "scan.csv", "1.5\n")),
        r"1 x 1 grid .*need at least 3 x 3 points"),
    Row("roughness:grid-1xN", lambda d, k: hm(text(d / "scan.csv", "1,2,3,4,5\n")),
        r"1 x 5 grid .*need at least 3 x 3 points .*check the delimiter"),
    Row("roughness:grid-Nx2", lambda d, k: hm(text(d / "scan.csv", "1,2\n3,4\n5,6\n7,8\n")),
        r"4 x 2 grid .*need at least 3 x 3 points"),
    Row("roughness:all-nan", lambda d, k: hm(_heights(d, np.full((6, 6), np.nan))),
        r"no valid height \(all NaN or masked\); check the file"),
    Row("roughness:absurd-heights", lambda d, k: hm(_heights(d, 1e300 * _rough())),
        r"heights .* m .*implausible.*(unit|invalid)"),
    Row("roughness:float32-max-marker", lambda d, k: hm(_heights(d, np.where(_rough() > 0.08, 3.4e38, _rough()))),
        r"implausible.*invalid-value marker"),
    Row("roughness:text-renamed-exr", lambda d, k: hm(text(d / "scan.exr", "a text file, not an EXR\n")),
        r"scan\.exr: OpenImageIO cannot open it .*check the file"),
    Row("roughness:truncated-exr", lambda d, k: hm(truncate(k.highlight(d), 0.6)),
        r"flat\.exr: (pixel data cannot be read .*the file is truncated or corrupt|OpenImageIO cannot open it)"),
    Row("roughness:integer-tiff", lambda d, k: hm(_integer_tiff(d)),
        r"not floating point, so the height scale is unknown; save heights as a float TIFF/EXR"),
    Row("roughness:empty-npy", lambda d, k: hm(text(d / "scan.npy", "")),
        r"scan\.npy: .*\.npy.*(save|numpy\.save)"),
    Row("roughness:truncated-npy", lambda d, k: (np.save(d / "scan.npy", _rough((50, 50))),
                                                 hm(truncate(d / "scan.npy", 0.5)))[1],
        r"scan\.npy: .*\.npy.*(save|numpy\.save)"),
    Row("roughness:pickled-npy", lambda d, k: (np.save(d / "scan.npy", np.array([{"a": 1}], dtype=object),
                                                       allow_pickle=True), hm(d / "scan.npy"))[1],
        r"not a plain numeric \.npy array .*save with numpy\.save"),
    Row("roughness:no-units", lambda d, k: ["roughness", str(k.grid(d))],
        r"scan\.csv carries no units; give the height unit"),
    Row("roughness:pitch-zero", lambda d, k: ["roughness", str(k.grid(d)), "--pitch-um", "0", "--height-unit", "um"],
        r"argument --pitch-um: '0' is out of range; give a pitch in um in \(0, 1e\+06\]"),
    Row("roughness:pitch-negative", lambda d, k: ["roughness", str(k.grid(d)), "--pitch-um", "-2",
                                                  "--height-unit", "um"],
        r"argument --pitch-um: '-2' is out of range; give a pitch in um"),
    Row("roughness:units-on-x3p", lambda d, k: ["roughness", str(k.x3p(d)), "--height-unit", "um"],
        r"x3p files carry their units .*do not pass"),
    Row("roughness:k-too-small", lambda d, k: hm(k.grid(d), "--k", "2"), r"argument --k: 2 is out of range; give a neighbour count in \[3, 64\]"),
    Row("roughness:crop-outside", lambda d, k: hm(k.grid(d), "--crop", "40", "40", "20", "20"),
        r"crop 40 40 20 20 does not fit the 48 x 48 map"),
    Row("roughness:unknown-format", lambda d, k: hm(text(d / "scan.hgt", "1 2 3\n")),
        r"unknown height-map format '\.hgt'; use \.csv"),
    Row("roughness:missing-file", lambda d, k: hm(d / "gone.csv"), r"gone\.csv: no such file; check the path"),
    Row("roughness:x3p-empty", lambda d, k: ["roughness", str(text(d / "scan.x3p", ""))],
        r"scan\.x3p: not a ZIP archive, so not an x3p file"),
    Row("roughness:x3p-truncated", lambda d, k: ["roughness", str(truncate(k.x3p(d), 0.6))],
        r"scan\.x3p: (not a ZIP archive|.*damaged)"),
    Row("roughness:x3p-text-renamed", lambda d, k: ["roughness", str(text(d / "scan.x3p", "<xml/>"))],
        r"not a ZIP archive, so not an x3p file; check the file"),
    Row("roughness:x3p-path-traversal", lambda d, k: ["roughness", str(_hostile_x3p(
        d, k, extra={"../../evil.sh": b"rm -rf /"}))], r"'\.\./\.\./evil\.sh' points outside the archive \(path traversal\)"),
    Row("roughness:x3p-absolute-member", lambda d, k: ["roughness", str(_hostile_x3p(
        d, k, extra={"/etc/passwd": b"x"}))], r"points outside the archive \(path traversal\); refusing"),
    Row("roughness:x3p-zip-bomb", lambda d, k: ["roughness", str(_hostile_x3p(
        d, k, replace={"bindata/data.bin": bytes(8 << 20)}))], r"inflates \d+x .*zip bomb; refusing it"),
    Row("roughness:x3p-entity-expansion", lambda d, k: ["roughness", str(_billion_laughs(d, k))],
        r"declares a DOCTYPE or entities.*refusing it"),
    Row("roughness:x3p-missing-data", lambda d, k: ["roughness", str(_hostile_x3p(d, k, replace={},
                                                                                  drop=("bindata/data.bin",)))],
        r"'bindata/data\.bin' is missing from the archive; the file is incomplete"),
    Row("roughness:x3p-wrong-length", lambda d, k: ["roughness", str(_hostile_x3p(
        d, k, replace={"bindata/data.bin": bytes(100)}))], r"holds 100 bytes, the matrix needs \d+; the file is damaged"),
    # ---- maps: texture maps of a height map
    Row("maps:no-units", lambda d, k: ["maps", str(k.grid(d)), "-o", str(d / "maps")],
        r"scan\.csv carries no units; give the height unit"),
    Row("maps:window-larger-than-scan", lambda d, k: _maps(d, k, "--window-um", "1000"),
        r"--window-um 1000: 501 x 501 points is larger than the 48 x 48 scan; use a smaller window"),
    Row("maps:filter-detrend", lambda d, k: _maps(d, k, "--detrend", "moving-average:11"),
        r"--detrend 'moving-average:11': maps remove only a form .*--window-um separates the scales"),
    Row("maps:output-is-a-file", lambda d, k: ["maps", str(k.grid(d)), "--pitch-um", "2", "--height-unit", "um",
                                               "-o", str(text(d / "taken", "x"))],
        r"-o .*taken: is a file, but an output folder goes there; give -o a folder"),
    Row("maps:calibration-not-json", lambda d, k: _maps(d, k, "--calibration", str(text(d / "cal.json", "{"))),
        r"cal\.json: .*JSON"),
    # ---- merge: RAW brackets
    Row("merge:one-frame", lambda d, k: merge(d, k.bracket(d)[0]), r"1 frame\(s\); an HDR merge needs at least 2"),
    Row("merge:empty-file", lambda d, k: merge(d, *k.bracket(d)[:2], text(d / "empty.dng", "")),
        r"empty\.dng: not a RAW file LibRaw can read, or truncated .*pass the camera's original RAW"),
    Row("merge:truncated-raw", lambda d, k: merge(d, *k.bracket(d)[:2], truncate(k.bracket(d)[2], 0.6)),
        r"not a RAW file LibRaw can read, or truncated"),
    Row("merge:jpeg-renamed-dng", lambda d, k: merge(d, *k.bracket(d)[:2], write_jpeg(d / "photo.dng")),
        r"photo\.dng: not a RAW file LibRaw can read"),
    Row("merge:text-renamed-dng", lambda d, k: merge(d, *k.bracket(d)[:2], text(d / "notes.dng", "notes\n")),
        r"notes\.dng: not a RAW file LibRaw can read"),
    Row("merge:different-sizes", _frames_of_two_sizes, r"size '40x40' differs from .*same size"),
    Row("merge:different-cameras", _frames_of_two_cameras, r"camera 'Urushi Other Body'|camera .*differs.*one camera"),
    Row("merge:clipped-everywhere", _clipped_everywhere, r"clipped in every frame.*shorter exposure"),
    Row("merge:white-clipped", _white_clipped, r"white reference: .*clipped in every frame; add a shorter exposure"),
    Row("merge:exposure-zero", lambda d, k: merge(d, *(b := k.bracket(d)), extra=("--exposure", f"{b[0].name}=0")),
        r"exposure must be a number of seconds > 0"),
    Row("merge:exposure-negative", lambda d, k: merge(d, *(b := k.bracket(d)),
                                                       extra=("--exposure", f"{b[1].name}=-1/250")),
        r"exposure must be a number of seconds > 0"),
    Row("merge:exposure-missing", _untimed_frame, r"untimed\.dng: no exposure time"),
    Row("merge:same-file-twice", lambda d, k: merge(d, (b := k.bracket(d))[0], b[0], b[1]),
        r"the same file is given twice; pass each frame once"),
    Row("merge:output-not-exr", lambda d, k: ["merge", *map(str, k.bracket(d)), "-o", str(d / "out.png")],
        r"give a file name ending in \.exr"),
    Row("merge:output-folder-missing", lambda d, k: ["merge", *map(str, k.bracket(d)), "-o", str(d / "no" / "o.exr")],
        r"folder .* does not exist; create it first"),
    Row("merge:clip-fraction-zero", lambda d, k: merge(d, *k.bracket(d), extra=("--clip-fraction", "0")),
        r"--clip-fraction 0\.0: must be in \(0, 1\]"),
    # ---- fit-flat: HDR images of a flat sample
    Row("fit-flat:text-renamed-exr", lambda d, k: ff(text(d / "flat.exr", "not an image\n")),
        r"not an image OpenImageIO can read .*pass an EXR file"),
    Row("fit-flat:empty-exr", lambda d, k: ff(text(d / "flat.exr", "")), r"not an image OpenImageIO can read"),
    Row("fit-flat:truncated-exr", lambda d, k: ff(truncate(k.highlight(d), 0.4)),
        r"(cannot be read.*the file may be truncated|not an image OpenImageIO can read)"),
    Row("fit-flat:all-nan", lambda d, k: ff(write_exr(d / "flat.exr", np.full((64, 64, 3), np.nan))),
        r"no valid pixels; check the alpha channel"),
    Row("fit-flat:image-1x1", lambda d, k: ff(write_exr(d / "flat.exr", np.ones((1, 1, 3)))),
        r"shape \(1, 1\): need a 2-D image of at least 8 x 8"),
    Row("fit-flat:image-1xN", lambda d, k: ff(write_exr(d / "flat.exr", np.ones((1, 64, 3)))),
        r"shape \(1, 64\): need a 2-D image of at least 8 x 8"),
    Row("fit-flat:no-highlight", lambda d, k: ff(write_exr(d / "flat.exr", np.random.default_rng(0).normal(
        1.0, 0.1, (128, 128, 3)))), r"no highlight: .*check the exposure"),
    Row("fit-flat:constant-image", lambda d, k: ff(write_exr(d / "flat.exr", np.full((64, 64, 3), 0.5))),
        r"no highlight"),
    Row("fit-flat:highlight-at-border", lambda d, k: ff(k.highlight(d, normal=(0.025, 0.0, 1.0))),
        r"px from the border, .*centre it in the frame"),
    Row("fit-flat:lobe-narrower-than-pixel", lambda d, k: ff(k.highlight(d, 1e-4)),
        r"narrower than a pixel.*smaller --deg-per-px"),
    Row("fit-flat:lobe-wider-than-image", lambda d, k: ff(k.highlight(d, 0.2)), r"wider than the image"),
    Row("fit-flat:deg-per-px-zero", lambda d, k: ["fit-flat", str(k.highlight(d)), "--deg-per-px", "0"],
        r"deg_per_px = 0\.0: give the angle of one pixel in degrees \(> 0\)"),
    Row("fit-flat:deg-per-px-nan", lambda d, k: ["fit-flat", str(k.highlight(d)), "--deg-per-px", "nan"],
        r"argument --deg-per-px: 'nan' is not a finite number; give the angle of one pixel in degrees"),
    Row("fit-flat:fit-radius-negative", lambda d, k: ff(k.highlight(d), "--fit-radius-px", "-3"),
        r"fit radius -3\.0 px: give a positive radius"),
    Row("fit-flat:peak-outside", lambda d, k: ff(k.highlight(d), "--peak", "500", "500"),
        r"lies outside the 128 x 128 image"),
    Row("fit-flat:missing-file", lambda d, k: ff(d / "gone.exr"), r"gone\.exr: no such file"),
    # ---- calibrate: R–m pairs
    Row("calibrate:empty-file", lambda d, k: ["calibrate", str(text(d / "pairs.csv", ""))],
        r"lacks the columns 'R' and 'm'; the first line must name the columns"),
    Row("calibrate:header-only", lambda d, k: ["calibrate", str(pairs(d, ""))], r"0 sample\(s\) .*needs at least 2"),
    Row("calibrate:one-sample", lambda d, k: ["calibrate", str(pairs(d, "a,0.05,0.002\n"))],
        r"1 sample\(s\) .*needs at least 2"),
    Row("calibrate:identical-R", lambda d, k: ["calibrate", str(pairs(d, "a,0.05,0.002\nb,0.05,0.003\nc,0.05,0.004\n"))],
        r"all 3 samples have the same R = 0\.05; a calibration needs samples of different roughness"),
    Row("calibrate:nan", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS + "e,nan,0.01\n"))],
        r"line 6 column R: 'nan' is not finite; write a number"),
    Row("calibrate:inf", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS + "e,0.2,inf\n"))],
        r"line 6 column m: 'inf' is not finite"),
    Row("calibrate:negative-m", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS + "e,0.2,-0.01\n"))],
        r"-0\.01 must be positive \(Beckmann m\)"),
    Row("calibrate:wrong-columns", lambda d, k: ["calibrate", str(text(d / "pairs.csv", "a,b\n1,2\n3,4\n5,6\n"))],
        r"lacks the columns 'R' and 'm'"),
    Row("calibrate:truncated-json", lambda d, k: ["calibrate", str(text(d / "lib.json", '{"format": "urushi-lib'))],
        r"not valid JSON .*fix the file or export it again"),
    Row("calibrate:json-not-object", lambda d, k: ["calibrate", str(text(d / "lib.json", "[1, 2]"))],
        r"a library file is one JSON object"),
    Row("calibrate:output-folder-missing", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS)), "-o",
                                                         str(d / "no" / "cal.json")],
        r"folder .* does not exist; create it first"),
    Row("calibrate:deming-ratio-negative", lambda d, k: ["calibrate", str(pairs(d, GOOD_PAIRS)), "--method", "deming",
                                                         "--ratio", "-1"], r"Deming ratio -1\.0 is not a positive number"),
    # ---- predict
    Row("predict:m-negative", lambda d, k: ["predict", "--m", "-1"], r"m = -1\.0 is not a positive number"),
    Row("predict:m-above-range", lambda d, k: ["predict", "--m", "5"], r"m = 5(\.0)? is outside .*1e-05"),
    Row("predict:m-below-range", lambda d, k: ["predict", "--m", "1e-9"], r"m = 1e-09 is outside .*1e-05"),
    Row("predict:m-nan", lambda d, k: ["predict", "--m", "nan"], r"m = nan is not a positive number"),
    Row("predict:R-above-one", lambda d, k: ["predict", "--R", "2"], r"R = 2(\.0)? .*at most 1"),
    Row("predict:R-negative", lambda d, k: ["predict", "--R", "-0.5"], r"R = -0\.5 is not a non-negative number"),
    Row("predict:R-inf", lambda d, k: ["predict", "--R", "inf"], r"R = inf is not a non-negative number"),
    Row("predict:calibration-truncated", lambda d, k: ["predict", "--R", "0.1", "--calibration",
                                                       str(text(d / "cal.json", '{"c0": 0.1, '))],
        r"not valid JSON .*give a file written by `urushi calibrate -o`"),
    Row("predict:calibration-missing", lambda d, k: ["predict", "--R", "0.1", "--calibration", str(d / "gone.json")],
        r"--calibration .*gone\.json: no such file; check the path"),
    Row("predict:level-zero", lambda d, k: ["predict", "--R", "0.1", "--level", "0"],
        r"argument --level: '0' is out of range; give a probability in \(0, 1\)"),
    # ---- batch: campaign files
    Row("batch:missing-file", lambda d, k: ["batch", str(d / "none.toml"), "-o", str(d / "out")],
        r"none\.toml: no such file; check the path"),
    Row("batch:not-toml", lambda d, k: ["batch", str(text(d / "c.toml", "[campaign\n")), "-o", str(d / "out")],
        r"c\.toml: not valid TOML: .*line 1"),
    Row("batch:no-samples", lambda d, k: ["batch", str(text(d / "c.toml", "[campaign]\nname = 'x'\n")),
                                           "-o", str(d / "out")], r"no samples: add one \[\[sample\]\] table"),
    Row("batch:output-is-a-file", lambda d, k: ["batch", str(text(d / "c.toml", f"[[sample]]\nname = 'a'\nscans = "
                                                                f"['{k.grid(d).name}']\n")),
                                                 "-o", str(text(d / "out", "x"))], r"-o .*out: is a file, but an output folder goes there"),
    Row("batch:jobs-zero", lambda d, k: ["batch", str(text(d / "c.toml", "")), "-o", str(d / "run"), "--jobs", "0"],
        r"argument --jobs: 0 is out of range; give a number of processes in \[1, 1024\]"),
    # ---- demo
    Row("demo:out-is-a-file", lambda d, k: ["demo", "--quick", "--no-blender", "--out", str(text(d / "out", "x"))],
        r"--out .*out: is a file, but an output folder goes there; give --out a folder"),
    Row("library:nothing-to-publish", lambda d, k: ["library", "publish", "-o", str(d / "lib.blend")],
        r"nothing to publish: give LIB\.json, --presets or both"),
    Row("library:output-is-input", lambda d, k: ["library", "publish", str(text(d / "l.json", "{}")), "-o",
                                                 str(d / "l.json")],
        r"-o .*l\.json: is the input .*l\.json \(LIB\.json\); an output never replaces an input"),
    Row("library:output-is-a-hard-link-of-the-input", lambda d, k: ["library", "publish", str(text(
        d / "l.json", "{}")), "-o", str((d / "l.blend").hardlink_to(d / "l.json") or d / "l.blend")],
        r"-o .*l\.blend: is the input .*l\.json \(LIB\.json\)"),
    Row("library:catalog-is-the-input", lambda d, k: ["library", "publish", str(text(
        d / "blender_assets.cats.txt", "{}")), "-o", str(d / "l.blend")],
        r"-o .*blender_assets\.cats\.txt: is the input .*blender_assets\.cats\.txt \(LIB\.json\)"),
    # ---- Blender commands (rows run in tests/bpy/test_operator_errors.py)
    Row("material:m-above-range", lambda d, k: ["material", "--m", "5", "-o", str(d / "m.blend")],
        r"Beckmann m = 5 is outside 1e-05…1"),
    Row("material:m-zero", lambda d, k: ["material", "--m", "0", "-o", str(d / "m.blend")], r"m = 0 is outside"),
    Row("material:R-above-one", lambda d, k: ["material", "--R", "2", "-o", str(d / "m.blend")], r"R = 2(\.0)? .*at most 1"),
    Row("material:unknown-sample", lambda d, k: ["material", "--sample", "nosuch", "-o", str(d / "m.blend")],
        r"no sample named 'nosuch'; the library has: "),
    Row("material:mtlx-is-the-blend", lambda d, k: ["material", "--m", "0.01", "-o", str(d / "m.blend"), "--mtlx",
                                                    str(d / "m.blend")],
        r"--mtlx .*m\.blend: is written twice; two outputs of one command would be one file"),
    Row("material:mtlx-is-a-hard-link-of-the-library", lambda d, k: ["material", "--sample", "acrylic", "--library", str(
        text(d / "lib.json", "{}")), "-o", str(d / "m.blend"), "--mtlx",
        str((d / "m.mtlx").hardlink_to(d / "lib.json") or d / "m.mtlx")],
        r"--mtlx .*m\.mtlx: is the input .*lib\.json \(--library\); an output never replaces an input"),
    Row("material:output-not-blend", lambda d, k: ["material", "--m", "0.01", "-o", str(d / "m.exr")],
        r"the output must be a \.blend file"),
    Row("material:ior-below-one", lambda d, k: ["material", "--m", "0.01", "--ior", "0.5", "-o", str(d / "m.blend")],
        r"IOR = 0\.5: a dielectric lacquer needs 1 < IOR <= 3"),
    Row("material:negative-colour", lambda d, k: ["material", "--m", "0.01", "--base-color", "2", "-1", "0",
                                                  "-o", str(d / "m.blend")], r"need three linear RGB values >= 0"),
    Row("material:bad-spectrum", lambda d, k: ["material", "--m", "0.01", "--spectrum",
                                               str(text(d / "s.csv", "wavelength_nm,value\n500,abc\n")),
                                               "-o", str(d / "m.blend")], r"s\.csv"),
    Row("scene:camera-distance-negative", lambda d, k: ["scene", "--preset", "flat", "--camera-distance-mm", "-5",
                                                        "-o", str(d / "s.blend")],
        r"camera distance = -5\.0: the camera distance \(mm\) must be a positive number"),
    Row("scene:deg-per-px-zero", lambda d, k: ["scene", "--preset", "flat", "--deg-per-px", "0", "-o", str(d / "s.blend")],
        r"deg_per_px = 0\.0: must lie in \(0, 10\) degrees"),
    Row("scene:width-zero", lambda d, k: ["scene", "--preset", "flat", "--width", "0", "-o", str(d / "s.blend")],
        r"image width = 0: must be a whole number of pixels"),
    Row("scene:obj-without-faces", lambda d, k: ["scene", "--preset", "sake-cup", "--mesh",
                                                 str(text(d / "cup.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")),
                                                 "-o", str(d / "s.blend")],
        r"cup\.obj: the mesh has no faces \(a point cloud\?\); export the scan as a triangulated surface"),
    Row("scene:empty-obj", lambda d, k: ["scene", "--preset", "sake-cup", "--mesh", str(text(d / "cup.obj", "")),
                                         "-o", str(d / "s.blend")], r"cup\.obj: no vertices"),
    Row("scene:capture-out-is-the-blend", lambda d, k: ["scene", "--preset", "flat", "-o", str(d / "z.blend"),
                                                        "--capture-out", str(d / "z.blend")],
        r"--capture-out .*z\.blend: is written twice; two outputs of one command would be one file"),
    Row("scene:output-not-blend", lambda d, k: ["scene", "--preset", "flat", "-o", str(d / "s.exr")],
        r"the output must be a \.blend file"),
    Row("fit-curved:text-renamed-exr", lambda d, k: ["fit-curved", "--preset", "sake-cup", "--hdr",
                                                     str(text(d / "p.exr", "text")), "--mesh",
                                                     str(text(d / "cup.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))],
        r"p\.exr: not an image OpenImageIO can read"),
    Row("fit-curved:truncated-exr", lambda d, k: ["fit-curved", "--preset", "sake-cup", "--hdr",
                                                  str(truncate(k.highlight(d), 0.6)), "--mesh",
                                                  str(text(d / "tri.obj", TRIANGLE))],
        r"flat\.exr: (its pixels cannot be read .*truncated or damaged|not an image OpenImageIO can read)"),
    Row("fit-curved:m-range-inverted", lambda d, k: ["fit-curved", "--preset", "sake-cup", "--hdr", str(k.highlight(d)),
                                                     "--mesh", str(text(d / "tri.obj", TRIANGLE)), "--m-min", "0.5",
                                                     "--m-max", "0.1"], r"--m-min 0\.5 --m-max 0\.1: need 0 < m-min < m-max"),
    Row("fit-curved:ior-below-one", lambda d, k: ["fit-curved", "--preset", "sake-cup", "--hdr", str(k.highlight(d)),
                                                  "--mesh", str(text(d / "tri.obj", TRIANGLE)), "--ior", "0.5"],
        r"--ior 0\.5: a dielectric lacquer needs 1 < IOR <= 3"),
    Row("fit-curved:obj-without-faces", lambda d, k: ["fit-curved", "--preset", "sake-cup", "--hdr",
                                                      str(k.highlight(d)), "--mesh",
                                                      str(text(d / "cup.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"))],
        r"the mesh has no faces"),
)


# --------------------------------------------------------------------------- checks


def snapshot(*folders: Path) -> dict[str, str]:
    """sha256 of every file under ``folders`` (hidden temporaries included)."""
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest()
            for folder in folders for p in sorted(folder.rglob("*")) if p.is_file()}


def error_lines(stderr: str) -> list[str]:
    """stderr without warning lines: for a bad input exactly the error line (no progress line:
    stderr here is not a terminal, and no ``--progress`` was asked for)."""
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith("urushi: warning: ")]


def assert_refused(code: int, stdout: str, stderr: str, pattern: str, want_json: bool = False) -> str:
    assert code == 2, f"exit status {code}, expected 2\n{stderr}"
    assert "Traceback" not in stderr, stderr
    lines = error_lines(stderr)
    assert len(lines) == 1 and lines[0].startswith("urushi: error: "), f"expected one error line, got:\n{stderr}"
    assert re.search(pattern, lines[0]), f"{lines[0]!r} does not match {pattern!r}"
    if want_json:
        assert json.loads(stdout) == {"error": lines[0][len("urushi: error: "):], "status": 2}
    else:
        assert stdout == "", f"stdout must stay empty on an error: {stdout!r}"
    return lines[0]


def run_row(row: Row, d: Path, kit: Kit, capfd) -> str:
    """Build the row's input in ``d``, run the command in-process, check every promise."""
    argv = row.build(d, kit)
    assert argv[0] == row.command, f"row {row.id} runs {argv[0]}"
    capfd.readouterr()
    before = snapshot(d, kit.folder)
    code = main(argv)
    out, err = capfd.readouterr()
    line = assert_refused(code, out, err, row.pattern)
    assert snapshot(d, kit.folder) == before, "an input was modified or an output (or temporary) file was written"
    return line


CORE_ROWS = [r for r in ERRORS if r.command not in BPY_COMMANDS]


@pytest.mark.parametrize("row", CORE_ROWS, ids=[r.id for r in CORE_ROWS])
def test_bad_input_is_refused_with_one_clear_line(row: Row, kit: Kit, tmp_path: Path, capfd) -> None:
    run_row(row, tmp_path, kit, capfd)


def test_every_command_has_rows() -> None:
    """A command without a row in the corpus is a command nobody has fed bad input."""
    covered = {r.command for r in ERRORS}
    missing = set(COMMANDS) - covered - NO_INPUT_COMMANDS
    assert not missing, f"commands without bad-input rows: {sorted(missing)}; add rows to ERRORS"
    assert covered <= set(COMMANDS), f"rows for commands that do not exist: {sorted(covered - set(COMMANDS))}"
    assert len({r.id for r in ERRORS}) == len(ERRORS)


# --------------------------------------------------------------------------- the real process

SUBPROCESS_ROWS = ("roughness:no-units", "merge:one-frame", "calibrate:identical-R", "fit-flat:no-highlight")


@pytest.mark.parametrize("row_id", SUBPROCESS_ROWS)
def test_real_process_exit_status_and_stdout(row_id: str, kit: Kit, tmp_path: Path) -> None:
    """``python -m urushi``: the real exit status, and with --json exactly one JSON object on stdout."""
    row = next(r for r in ERRORS if r.id == row_id)
    argv = row.build(tmp_path, kit)
    before = snapshot(tmp_path)
    done = subprocess.run([sys.executable, "-m", "urushi", *argv, "--json"], capture_output=True, text=True,
                          timeout=120, cwd="/")
    assert_refused(done.returncode, done.stdout, done.stderr, row.pattern, want_json=True)
    assert snapshot(tmp_path) == before


# --------------------------------------------------------------------------- odd but usable


def _run_ok(argv: list[str], capfd) -> tuple[dict, str]:
    capfd.readouterr()
    code = main([*argv, "--json"])
    out, err = capfd.readouterr()
    assert code == 0, err
    assert "Traceback" not in err
    return json.loads(out), err


def test_nan_and_inf_heights_are_invalid_points_counted_not_used(tmp_path: Path, capfd) -> None:
    z = _rough()
    z[3, 4], z[10, 11], z[15, 2] = np.nan, np.inf, -np.inf
    res, _ = _run_ok(hm(_heights(tmp_path, z)), capfd)
    assert res["n_invalid_heights"] == 3 and res["n_valid"] <= z.size - 3
    clean, _ = _run_ok(hm(_heights(tmp_path, np.where(np.isfinite(z), z, np.nan), "clean.csv")), capfd)
    assert res["R"] == clean["R"] and 0 < res["R"] < 1


def test_constant_height_map_gives_zero_with_a_warning(tmp_path: Path, capfd) -> None:
    res, err = _run_ok(hm(_heights(tmp_path, np.full((12, 12), 1.5))), capfd)
    assert res["R"] == 0.0 and res["Sdq"] == 0.0
    assert "urushi: warning: all valid heights are equal" in err


@pytest.mark.parametrize("units,words", [
    (["--pitch-um", "2", "--height-unit", "mm"], "check --height-unit and --pitch-um"),   # heights 1000x too big
    (["--pitch-um", "2000", "--height-unit", "um"], "check --height-unit and --pitch-um"),  # pitch in mm given as um
])
def test_units_that_do_not_match_are_warned_about(units: list[str], words: str, kit: Kit, tmp_path: Path,
                                                 capfd) -> None:
    """The issue: pitch in mm for µm data. Both mistakes give an implausible slope, which is named."""
    res, err = _run_ok(["roughness", str(kit.grid(tmp_path)), *units], capfd)
    assert any(words in w for w in res["warnings"]) and "urushi: warning: " in err


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_nan_or_inf_pixels_in_an_image_are_excluded(value: float, kit: Kit, tmp_path: Path, capfd) -> None:
    from urushi.core import hdr

    good = kit.highlight(tmp_path)
    ref, _ = _run_ok(ff(good), capfd)
    rgb = np.array(hdr.read(good).rgb, dtype=np.float64)
    rgb[10:14, 10:14] = value  # far from the peak: excluded, so m is unchanged
    res, _ = _run_ok(ff(write_exr(tmp_path / "holes.exr", rgb)), capfd)
    assert res["m"] == pytest.approx(ref["m"], rel=1e-3)


def test_two_samples_calibrate_with_a_warning_and_no_intervals(tmp_path: Path, capfd) -> None:
    res, err = _run_ok(["calibrate", str(pairs(tmp_path, "a,0.03,0.002\nb,0.1,0.01\n"))], capfd)
    assert res["n"] == 2 and res["intervals_available"] is False and res["c0_stderr"] is None
    assert "urushi: warning: n = 2 < 3" in err


# --------------------------------------------------------------------------- memory limit


@pytest.mark.parametrize("make_argv", [
    lambda d, k: hm(k.grid(d)),
    lambda d, k: merge(d, *k.bracket(d)),
], ids=["roughness", "merge"])
def test_inputs_over_the_memory_limit_are_refused_before_allocating(make_argv, kit: Kit, tmp_path: Path, capfd,
                                                                    monkeypatch) -> None:
    from urushi.core.util import limits

    monkeypatch.setenv(limits.ENV_VAR, "0.00005")  # 52 kB: less than either input needs
    run_row(Row(make_argv(tmp_path, kit)[0] + ":limit", make_argv,
                r"needs about [\d.]+ GiB of memory, more than the limit of 0\.00 GiB; crop or subsample the input, "
                r"or raise the limit with URUSHI_MAX_MEMORY_GIB="), tmp_path, kit, capfd)


def test_memory_limit_setting() -> None:
    from urushi.core.util import limits
    from urushi.core.util.errors import UrushiInputError

    env = {limits.ENV_VAR: "0.5"}
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv(limits.ENV_VAR, raising=False)
        assert limits.max_memory_bytes() == 2 << 30
        limits.check_memory(2 << 30, "exactly the limit")  # at the limit: allowed
        mp.setenv(limits.ENV_VAR, env[limits.ENV_VAR])
        assert limits.max_memory_bytes() == 1 << 29
        with pytest.raises(UrushiInputError, match=r"test step needs about 1\.00 GiB .*limit of 0\.50 GiB"):
            limits.check_memory(1 << 30, "test step")
        for bad in ("zero", "0", "-1", "nan", "inf"):
            mp.setenv(limits.ENV_VAR, bad)
            with pytest.raises(UrushiInputError, match="is not a positive number of GiB"):
                limits.max_memory_bytes()
