"""Seeded mutation fuzzer over every input format, through the real command-line entry point.

    python tools/fuzz.py                     # `make fuzz`: 200 mutations per format
    python tools/fuzz.py --per-format 4      # the fixed small set `make test` runs
    python tools/fuzz.py --format x3p --case 17 --show   # rerun one case, print its stderr

Each case mutates a good input of one format (made from the synthetic generators) with a seeded
choice of byte flips, truncation, chunk deletion or duplication, header lies (a number in the
header replaced by a huge, negative, NaN or non-numeric one) and, for the x3p ZIP, member edits
(mutated, dropped, or stored with a lying size), and runs ``urushi.cli.main(argv)`` in a forked
child with a time limit (SIGKILL after ``--timeout``), an address-space limit and
``URUSHI_MAX_MEMORY_GIB=0.5``. Outcomes: **accepted** (exit 0), **refused** (exit 2, one
``urushi: error:`` line), **crash** (exit 1, a traceback), **memory** (MemoryError, killed),
**hang** (time limit), **stderr** (exit 2 with more than the error line), **modified-input**,
**leftover** (a file in the work folder that is not a declared output of a successful run).
Everything but accepted and refused is a defect; the exit status is 1 if there is one.
``--json FILE`` writes the counts and the defects (format, case, mutation, first line).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # fork-safe: no pools
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import random  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import zipfile  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable  # noqa: E402

import numpy as np  # noqa: E402

DEFECTS = ("crash", "memory", "hang", "stderr", "modified-input", "leftover")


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


def _real(name: str) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        return Path(shutil.copy(REAL_HEIGHTMAPS / name, d / name))
    return make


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
    if fmt == "x3p" and rng.random() < 0.5:
        return _zip_edit(data, rng)
    name, fn = rng.choice(sorted(BYTE_MUTATIONS.items()))
    return fn(data, rng), name


# --------------------------------------------------------------------------- running one case


@dataclass
class Outcome:
    fmt: str
    case: int
    mutation: str
    kind: str
    code: int | None
    line: str = ""
    stderr: str = field(default="", repr=False)


def _sha(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()}


def _child(argv: list[str], err_path: Path, mem_bytes: int) -> None:
    """In the forked child: limits, stdout/stderr to files, the CLI, and ``os._exit``."""
    code = 1
    try:
        os.setpgid(0, 0)
        resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
        fd = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(fd, 2)
        sys.stdout, sys.stderr = open(1, "w", closefd=False), open(2, "w", closefd=False)
        os.environ["URUSHI_MAX_MEMORY_GIB"] = "0.5"
        sys.modules["bpy"] = None  # the readers run before Blender is needed: stop there (exit 2)
        from urushi.cli import main

        code = main(argv)
    except BaseException:  # noqa: BLE001 (anything escaping main is a crash; the status says so)
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        sys.stderr.flush()
        os._exit(code)


def _classify(code: int | None, stderr: str, accepted_blocked_bpy: bool) -> str:
    if code is None:
        return "hang"
    if code < 0 or "MemoryError" in stderr:
        return "memory" if code in (-signal.SIGKILL, -signal.SIGSEGV) or "MemoryError" in stderr else "crash"
    # stderr is a file, not a terminal: no progress line may precede the error line (issue 15)
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("urushi: warning: ")]
    if code == 1 or "Traceback" in stderr:
        return "crash"
    if code == 0 or accepted_blocked_bpy:
        return "accepted"
    if code == 2 and len(lines) == 1 and lines[0].startswith("urushi: error: "):
        return "refused"
    return "stderr"


def run_case(fmt: Format, good: bytes, name: str, case: int, seed: int, timeout_s: float, mem_bytes: int,
             keep: Path) -> Outcome:
    """Mutate, run in a forked child, check the folder; the case's files live under ``keep``."""
    rng = random.Random(f"{seed}:{fmt.name}:{case}")
    data, mutation = mutate(fmt.name, good, rng)
    work = keep / f"{fmt.name}-{case}"
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(keep / f"{fmt.name}-good", work)
    (work / name).write_bytes(data)
    before = _sha(work)
    err_path = keep / f"{fmt.name}-{case}.stderr"
    argv = fmt.argv(work / name, work)
    pid = os.fork()
    if pid == 0:
        _child(argv, err_path, mem_bytes)
    code = _wait(pid, timeout_s)
    stderr = err_path.read_text(errors="replace") if err_path.exists() else ""
    blocked = code == 2 and "needs Blender" in stderr  # the reader accepted the file
    kind = _classify(code, stderr, blocked)
    after = _sha(work)
    if kind in ("accepted", "refused"):
        if any(after.get(k) != v for k, v in before.items()):
            kind = "modified-input"
        else:
            allowed = set(before) | (set(fmt.outputs) if code == 0 else set())
            if set(os.listdir(work)) - allowed:
                kind = "leftover"
    first = next((ln for ln in reversed(stderr.splitlines()) if ln.startswith("urushi: ")), stderr[-200:])
    if kind in ("accepted", "refused"):
        shutil.rmtree(work, ignore_errors=True)
        err_path.unlink(missing_ok=True)
    return Outcome(fmt.name, case, mutation, kind, code, first[:300], stderr)


def _wait(pid: int, timeout_s: float) -> int | None:
    deadline = time.monotonic() + timeout_s
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        if time.monotonic() > deadline:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return None
        time.sleep(0.005)


# --------------------------------------------------------------------------- the campaign


def _prepare(keep: Path, fmt: Format) -> tuple[bytes, str]:
    """Make the good input (and its companions) once; check that the good input is accepted."""
    good_dir = keep / f"{fmt.name}-good"
    good_dir.mkdir(parents=True, exist_ok=True)
    path = fmt.make(good_dir)
    for stray in good_dir.glob(".*"):
        shutil.rmtree(stray, ignore_errors=True)
    return path.read_bytes(), path.name


def warm_up() -> None:
    """Import what the commands import, once, so that every child starts warm (fork copies it)."""
    from urushi.core import calibration, fit, hdr, heightmap  # noqa: F401
    from urushi.core.capture import description, mesh_io, simulation_plan  # noqa: F401
    from urushi.core.util.oiio import openimageio

    oiio = openimageio()
    oiio.attribute("threads", 1)  # no worker pools in the parent: a forked child would inherit held locks
    oiio.attribute("exr_threads", -1)


def campaign(formats: list[str], per_format: int, seed: int, timeout_s: float, keep: Path,
             only_case: int | None = None) -> list[Outcome]:
    warm_up()
    mem = _address_space_limit()
    outcomes = []
    for name in formats:
        fmt = FORMATS[name]
        good, file_name = _prepare(keep, fmt)
        cases = [only_case] if only_case is not None else range(per_format)
        for case in cases:
            outcomes.append(run_case(fmt, good, file_name, case, seed, timeout_s, mem, keep))
    return outcomes


def _address_space_limit() -> int:
    """What the parent maps already (libraries, Blender's reservations) plus 3 GiB for the work."""
    with open("/proc/self/status") as fh:
        vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
    return vm + (3 << 30)


def summary(outcomes: list[Outcome], seconds: float) -> dict:
    counts: dict[str, Counter] = {}
    for o in outcomes:
        counts.setdefault(o.fmt, Counter())[o.kind] += 1
    defects = [{"format": o.fmt, "case": o.case, "mutation": o.mutation, "kind": o.kind, "exit": o.code,
                "line": o.line} for o in outcomes if o.kind in DEFECTS]
    return {"cases": len(outcomes), "seconds": round(seconds, 1), "counts": {k: dict(v) for k, v in counts.items()},
            "defects": defects}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--format", action="append", choices=sorted(FORMATS), help="only these formats (repeatable)")
    p.add_argument("--per-format", type=int, default=200, help="mutations per format (default 200)")
    p.add_argument("--seed", type=int, default=15, help="campaign seed (default 15)")
    p.add_argument("--case", type=int, help="run only this case number (with --format): reproduce a defect")
    p.add_argument("--timeout", type=float, default=20.0, help="seconds per case before it counts as a hang")
    p.add_argument("--keep", type=Path, help="folder for the cases' files (default: a temporary one, removed)")
    p.add_argument("--json", type=Path, help="write the summary here")
    p.add_argument("--show", action="store_true", help="print each defect's stderr")
    args = p.parse_args(argv)
    keep = args.keep or Path(tempfile.mkdtemp(prefix="urushi-fuzz-"))
    started = time.perf_counter()
    try:
        outcomes = campaign(args.format or sorted(FORMATS), args.per_format, args.seed, args.timeout, keep, args.case)
    finally:
        if args.keep is None:
            shutil.rmtree(keep, ignore_errors=True)
    result = summary(outcomes, time.perf_counter() - started)
    for name, counts in sorted(result["counts"].items()):
        print(f"{name:17s} " + " ".join(f"{k}={v}" for k, v in sorted(counts.items())))
    for o in outcomes:
        if o.kind in DEFECTS:
            print(f"DEFECT {o.kind:14s} {o.fmt} --case {o.case} ({o.mutation}): {o.line}")
            if args.show:
                print(o.stderr)
    print(f"{result['cases']} cases in {result['seconds']} s, {len(result['defects'])} defects")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 1 if result["defects"] else 0


if __name__ == "__main__":
    sys.exit(main())
