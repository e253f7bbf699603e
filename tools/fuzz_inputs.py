"""The fuzzer's inputs (tools/fuzz.py): a good file of every format, the command that reads it,
and the seeded mutations (byte flips, truncation, chunk deletion or duplication, header lies, x3p
ZIP member edits).

The instrument formats are seeded from the real files of the repository
(tests/data/realdata/heightmaps, SOURCES.md); the others are made by the synthetic generators.
"""

from __future__ import annotations

import io
import random
import re
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np


# --------------------------------------------------------------------------- good inputs


def _surface():
    from urushi.core.synthetic import surfaces as S

    return S.paper_like("acrylic", shape=(32, 32), correlation_length=30e-6)


def _grid(d: Path) -> Path:
    from urushi.core.heightmap import readers

    return readers.save_grid(d / "scan.csv", _surface().z, "um")


def _xyz(d: Path) -> Path:
    z = _surface().z * 1e6
    y, x = np.mgrid[:z.shape[0], :z.shape[1]] * 2.0  # 2 µm pitch
    np.savetxt(d / "scan.xyz", np.column_stack([x.ravel(), y.ravel(), z.ravel()]), fmt="%.6f")
    return d / "scan.xyz"


def _npy(d: Path) -> Path:
    np.save(d / "scan.npy", _surface().z * 1e6)
    return d / "scan.npy"


def _x3p(d: Path) -> Path:
    from urushi.core.heightmap import x3p

    s = _surface()
    return x3p.write(d / "scan.x3p", s.z, s.pitch)


def _height_image(suffix: str) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        from urushi.core.util.oiio import openimageio

        oiio = openimageio()
        z = np.ascontiguousarray((_surface().z * 1e6).astype(np.float32)[..., None])
        path = d / f"scan{suffix}"
        out = oiio.ImageOutput.create(str(path))
        out.open(str(path), oiio.ImageSpec(z.shape[1], z.shape[0], 1, "float"))
        out.write_image(z)
        out.close()
        return path
    return make


#: Real instrument files of the repository (tests/data/realdata/SOURCES.md), the vendor readers' seeds.
REAL_HEIGHTMAPS = Path(__file__).resolve().parents[1] / "tests" / "data" / "realdata" / "heightmaps"
VENDOR_SEEDS = {"sdf": "surfalize_test_ascii.sdf", "tmd": "surfalize_test_1.tmd", "nms": "surfalize_test_1.nms",
                "opd": "surfalize_test_1.opd", "sur": "surfalize_test_uncompressed.sur", "plu": "surfalize_test_1.plu",
                "dat": "surfalize_test_1.dat"}


def _real(name: str, folder: Path = REAL_HEIGHTMAPS) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        return Path(shutil.copy(folder / name, d / name))
    return make


def _fixtures():
    """The VK4 and Gwyddion writers of tests/core/test_heightmap_formats.py (the readers' own fixtures,
    checked there against surfalize), loaded from the file rather than copied."""
    import importlib.util
    import sys

    name = "urushi_fuzz_vendor_fixtures"
    if name not in sys.modules:
        path = Path(__file__).resolve().parents[1] / "tests" / "core" / "test_heightmap_formats.py"
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    return sys.modules[name]


def _vk4_bytes() -> bytes:
    codes = np.random.default_rng(15).integers(0, 60000, (32, 32))
    return _fixtures()._vk4(codes, (2_000_000, 2_000_000), 1_000)  # 2 µm pitch, 1 nm per code


def _vk4(d: Path) -> Path:
    (d / "scan.vk4").write_bytes(_vk4_bytes())
    return d / "scan.vk4"


def _vk6(d: Path) -> Path:
    with zipfile.ZipFile(d / "scan.vk6", "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("Vk4File", _vk4_bytes())
    return d / "scan.vk6"


def _gwy(d: Path) -> Path:
    fx = _fixtures()
    z = _surface().z
    (d / "scan.gwy").write_bytes(fx._gwy([("Height", fx._gwy_field(z, z.shape[1] * 2e-6, z.shape[0] * 2e-6))]))
    return d / "scan.gwy"


def _hdr(d: Path) -> Path:
    from urushi.core.synthetic.highlight import flat_highlight

    return flat_highlight(0.00287, width=64, height=64).write(d / "flat.exr", variance=False)


def _raw(d: Path) -> Path:
    from urushi.core.synthetic import raw_bracket as rb

    scene = rb.highlight_radiance((32, 32), peak=1.0e4, width_px=3.0)
    frames = rb.write_bracket(scene, d, (4e-4, 3.2e-3, 2.56e-2), gain_dn_per_unit=1000.0, seed=2)
    return Path(frames[-1])  # the one mutated; the other two stay good


def _pairs(d: Path) -> Path:
    (d / "pairs.csv").write_text("name,R,m\na,0.03,0.0022\nb,0.06,0.0028\nc,0.1,0.011\nd,0.26,0.019\n")
    return d / "pairs.csv"


def _library(d: Path) -> Path:
    from urushi.core.calibration import library

    return library.save(library.presets(), d / "lib.json")


def _calibration(d: Path) -> Path:
    from urushi.core.calibration import library

    return library.calibrate(library.presets()).save(d / "cal.json")


def _capture(d: Path) -> Path:
    from urushi.core.capture.description import preset

    return preset("sake-cup").write(d / "capture.json")


def _spectrum(d: Path) -> Path:
    rows = "".join(f"{w},{0.05 + 0.45 * (w - 400) / 300:.4f}\n" for w in range(400, 701, 25))
    (d / "spectrum.csv").write_text("wavelength_nm,value\n" + rows)
    return d / "spectrum.csv"


def _illuminant(d: Path) -> Path:
    _spectrum(d)  # the reflectance the illuminant lights (a good file beside the fuzzed one)
    rows = "".join(f"{w},{80 + 40 * (w - 380) / 400:.3f}\n" for w in range(380, 781, 20))
    (d / "light.csv").write_text("wavelength_nm,value\n" + rows)
    return d / "light.csv"


def _campaign(d: Path) -> Path:
    from urushi.core.heightmap import x3p

    s = _surface()
    x3p.write(d / "A_1.x3p", s.z[:24, :24], s.pitch)
    (d / "campaign.toml").write_text('[campaign]\nname = "fuzz"\ncalibration = "paper"\n\n'
                                     '[defaults.roughness]\ndetrend = "plane"\nk = 6\n\n'
                                     '[[sample]]\nname = "A"\nkind = "lacquer"\nscans = ["A_*.x3p"]\n')
    return d / "campaign.toml"


def _mesh(suffix: str, binary: bool = False) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        from urushi.core.capture import mesh_io

        u, v = np.meshgrid(np.linspace(0, np.pi / 2, 6), np.linspace(0, 2 * np.pi, 9, endpoint=False))
        verts = np.stack([30 * np.sin(u) * np.cos(v), 30 * np.sin(u) * np.sin(v), 30 * np.cos(u)], -1).reshape(-1, 3)
        idx = np.arange(verts.shape[0]).reshape(9, 6)
        faces = [(idx[i, j], idx[(i + 1) % 9, j], idx[(i + 1) % 9, j + 1]) for i in range(9) for j in range(5)]
        mesh = mesh_io.make_mesh(verts, np.array(faces), name="cup")
        if suffix == ".obj":
            return mesh_io.write_obj(mesh, d / "cup.obj")
        return mesh_io.write_ply(mesh, d / f"cup{'_bin' if binary else ''}.ply", binary=binary)
    return make


@dataclass(frozen=True)
class Format:
    """One input format: how to make a good file, and the command that reads it."""

    name: str
    make: Callable[[Path], Path]
    argv: Callable[[Path, Path], list[str]]   #: (input, work folder) -> argv
    outputs: tuple[str, ...] = ()             #: what a successful run may write into the folder
    #: what a failed run may leave: only a resumable output (a campaign's folder, by design:
    #: finished steps are kept so that a rerun resumes; docs/campaign.md)
    partial: tuple[str, ...] = ()


def _hm(p: Path, d: Path) -> list[str]:
    return ["roughness", str(p), "--pitch-um", "2", "--height-unit", "um"]


def _vendor(p: Path, d: Path) -> list[str]:
    """roughness of an instrument file, on a small corner (the reader is what is fuzzed; sdf is 7 x 4)."""
    small = p.suffix == ".sdf"
    return ["roughness", str(p), "--crop", "0", "0", "4" if small else "24", "3" if small else "24"]


def _scene(p: Path, d: Path) -> list[str]:
    return ["scene", "--preset", "sake-cup", "--mesh", str(p), "-o", str(d / "s.blend")]


FORMATS: dict[str, Format] = {f.name: f for f in (
    Format("grid-csv", _grid, _hm),
    Format("npy", _npy, _hm),
    Format("xyz", _xyz, lambda p, d: ["roughness", str(p), "--height-unit", "um", "--xy-unit", "um"]),
    Format("x3p", _x3p, lambda p, d: ["roughness", str(p)]),
    Format("tiff-height", _height_image(".tif"), _hm),
    Format("exr-height", _height_image(".exr"), _hm),
    *(Format(f"vendor-{ext}", _real(name), _vendor) for ext, name in VENDOR_SEEDS.items()),
    Format("vendor-datx", _real("mx_layout.datx", REAL_HEIGHTMAPS.parents[1] / "datx"), _vendor),  # HDF5 (h5py)
    Format("vendor-vk4", _vk4, _vendor),
    Format("vendor-vk6", _vk6, _vendor),
    Format("vendor-gwy", _gwy, _vendor),
    Format("hdr-exr", _hdr, lambda p, d: ["fit-flat", str(p), "--deg-per-px", "0.0246", "--no-compare"]),
    Format("raw-dng", _raw, lambda p, d: ["merge", *sorted(map(str, d.glob("*.dng"))), "-o", str(d / "out.exr")],
           ("out.exr", "out.variance.exr")),
    Format("pairs-csv", _pairs, lambda p, d: ["calibrate", str(p), "-o", str(d / "out.json")], ("out.json",)),
    Format("library-json", _library, lambda p, d: ["calibrate", str(p), "-o", str(d / "out.json")], ("out.json",)),
    Format("calibration-json", _calibration, lambda p, d: ["predict", "--R", "0.1", "--calibration", str(p)]),
    Format("capture-json", _capture, lambda p, d: ["scene", "--capture", str(p), "-o", str(d / "s.blend")]),
    Format("obj", _mesh(".obj"), _scene),
    Format("ply-ascii", _mesh(".ply"), _scene),
    Format("ply-binary", _mesh(".ply", binary=True), _scene),
    Format("spectrum-csv", _spectrum, lambda p, d: ["material", "--m", "0.01", "--spectrum", str(p),
                                                    "-o", str(d / "out.blend")], ("out.blend",)),
    Format("illuminant-csv", _illuminant, lambda p, d: ["material", "--m", "0.01", "--spectrum",
                                                        str(d / "spectrum.csv"), "--illuminant", str(p),
                                                        "-o", str(d / "out.blend")], ("out.blend",)),
    Format("campaign-toml", _campaign, lambda p, d: ["batch", str(p), "-o", str(d / "out"), "--jobs", "1"],
           ("out",), partial=("out",)),
)}


# --------------------------------------------------------------------------- mutations

_NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")
_LIES = (b"10000000", b"4294967297", b"-1", b"0", b"nan", b"1e308", b"three", b"99999999999999999999999")


def _flip(data: bytes, rng: random.Random) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(buf))
        buf[i] ^= 1 << rng.randrange(8)
    return bytes(buf)


def _truncate(data: bytes, rng: random.Random) -> bytes:
    return data[:rng.randrange(len(data))]


def _delete_chunk(data: bytes, rng: random.Random) -> bytes:
    i = rng.randrange(len(data))
    return data[:i] + data[i + rng.randint(1, max(1, len(data) // 8)):]


def _duplicate_chunk(data: bytes, rng: random.Random) -> bytes:
    i = rng.randrange(len(data))
    j = min(len(data), i + rng.randint(1, 256))
    return data[:j] + data[i:j] * rng.randint(1, 4) + data[j:]


def _header_lie(data: bytes, rng: random.Random) -> bytes:
    """A number among the first 2 KiB replaced by a lie (sizes, counts, versions, shapes)."""
    numbers = list(_NUMBER.finditer(data[:2048]))
    if not numbers:
        return _flip(data, rng)
    m = rng.choice(numbers)
    return data[:m.start()] + rng.choice(_LIES) + data[m.end():]


BYTE_MUTATIONS: dict[str, Callable[[bytes, random.Random], bytes]] = {
    "flip": _flip, "truncate": _truncate, "delete-chunk": _delete_chunk,
    "duplicate-chunk": _duplicate_chunk, "header-lie": _header_lie,
}


def _zip_edit(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    """Rewrite the archive with one member mutated, dropped, or stored with a wrong size."""
    with zipfile.ZipFile(io.BytesIO(data)) as zin:
        members = [(info, zin.read(info.filename)) for info in zin.infolist()]
    victim = rng.randrange(len(members))
    how = rng.choice(("member-bytes", "member-drop", "member-stored"))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as zout:
        for k, (info, body) in enumerate(members):
            if k == victim and how == "member-drop":
                continue
            if k == victim and how == "member-bytes":
                name, mutate = rng.choice(sorted(BYTE_MUTATIONS.items()))
                body, how = mutate(body, rng) if body else body, f"member-{name}"
            compress = zipfile.ZIP_STORED if k == victim and how == "member-stored" else zipfile.ZIP_DEFLATED
            zout.writestr(info.filename, body, compress_type=compress)
    blob = out.getvalue()
    if how == "member-stored":  # the central directory lies about the member's size
        blob = blob.replace(len(members[victim][1]).to_bytes(4, "little"), (1 << 31).to_bytes(4, "little"), 1)
    return blob, f"zip:{how}:{members[victim][0].filename}"


def mutate(fmt: str, data: bytes, rng: random.Random) -> tuple[bytes, str]:
    """A seeded mutation of ``data`` and its name."""
    if fmt in ("x3p", "vendor-vk6") and rng.random() < 0.5:
        return _zip_edit(data, rng)
    name, fn = rng.choice(sorted(BYTE_MUTATIONS.items()))
    return fn(data, rng), name
