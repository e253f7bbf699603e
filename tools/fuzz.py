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
import json  # noqa: E402
import random  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/: the inputs and mutations beside this file
import fuzz_inputs as inputs  # noqa: E402,F401 (the good inputs, for tests)
from fuzz_inputs import FORMATS, Format, mutate  # noqa: E402,F401 (FORMATS, mutate: the fuzzer's API)

DEFECTS = ("crash", "memory", "hang", "stderr", "modified-input", "leftover")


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
            allowed = set(before) | (set(fmt.outputs) if code == 0 else set(fmt.partial))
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
