"""`make mutate`: mutation testing of the core numerics with cosmic-ray, within a time budget.

Each module of :data:`MODULES` is mutated in a scratch copy of the working tree (never in the
checkout), against the tests that guard it. A seeded random sample of its mutants (at most
``--max-mutants``) runs until the module's share of ``--budget-s`` is spent; the score is
killed / (killed + survived) over the mutants that ran, and every survivor is listed with
its diff so it can be judged (docs/testing.md records the latest scores and the judgements).

    python tools/mutate/run.py --budget-s 1200 --modules microfacet regression
    python tools/mutate/run.py --list

Writes ``out/mutate/<module>.json`` and ``out/mutate/summary.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: name → (files to mutate, tests that guard them). Tests are the fast, independent ones.
MODULES: dict[str, tuple[list[str], list[str]]] = {
    "microfacet": (["core/optics/microfacet.py"], ["tests/core/test_microfacet.py", "tests/core/test_truth_microfacet.py"]),
    "regression": (["core/calibration/regression.py", "core/calibration/line.py"],
                   ["tests/core/test_regression.py", "tests/core/test_truth_regression.py", "tests/core/test_truth_paper.py"]),
    "quadrature": (["core/capture/geometry.py"], ["tests/core/test_truth_parts.py", "tests/core/test_geometry.py"]),
    "fit-model": (["core/fit/model.py"], ["tests/core/test_truth_parts.py", "tests/core/test_truth_fit.py"]),
    "fit-flat": (["core/fit/flat.py", "core/fit/profile.py", "core/fit/varpro.py"],
                 ["tests/core/test_truth_fit.py", "tests/core/test_profile.py"]),
    "curved": (["core/fit/curved/quadrature.py", "core/fit/curved/specular.py", "core/fit/curved/search.py"],
               ["tests/core/test_curved.py"]),
    "heightmap": (["core/heightmap/normals.py", "core/heightmap/pca.py", "core/heightmap/detrend.py",
                   "core/heightmap/statistics.py"],
                  ["tests/core/test_heightmap.py", "tests/core/test_heightmap_properties.py"]),
    "x3p": (["core/heightmap/x3p.py"], ["tests/core/test_truth_x3p.py", "tests/core/test_x3p.py"]),
    "hdr": (["core/hdr/merge.py", "core/hdr/estimators.py"], ["tests/core/test_hdr.py"]),
}


def scratch_copy(dest: Path) -> Path:
    """Copy the tracked and untracked-but-not-ignored files into ``dest/urushi``."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    pkg = dest / "urushi"
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, pkg / rel)
    return pkg


def write_config(pkg: Path, files: list[str], tests: list[str], timeout_s: float) -> Path:
    cfg = pkg / "cosmic-ray.toml"
    test_cmd = f"{sys.executable} -m pytest -x -q -p no:cacheprovider " + " ".join(tests)
    cfg.write_text("[cosmic-ray]\n"
                   f"module-path = {json.dumps(files)}\n"
                   f"timeout = {timeout_s}\n"
                   "excluded-modules = []\n"
                   f"test-command = {json.dumps(test_cmd)}\n\n"
                   "[cosmic-ray.distributor]\nname = \"local\"\n", encoding="utf-8")
    return cfg


def sample_work(db_path: Path, max_mutants: int, seed: int) -> int:
    """Keep a seeded random sample of at most ``max_mutants`` work items; return how many exist."""
    from cosmic_ray.work_db import WorkDB, use_db

    with use_db(str(db_path), WorkDB.Mode.open) as db:
        items = list(db.work_items)
        total = len(items)
        if total > max_mutants:
            random.Random(seed).shuffle(items)
            db.clear()
            db.add_work_items(items[:max_mutants])
    return total


def run_module(name: str, budget_s: float, max_mutants: int, seed: int, timeout_s: float) -> dict:
    files, tests = MODULES[name]
    env = dict(os.environ)
    # ignore_cleanup_errors: a test run stopped at the budget may still be writing its caches
    with tempfile.TemporaryDirectory(prefix=f"urushi-mutate-{name}-", ignore_cleanup_errors=True) as tmp:
        pkg = scratch_copy(Path(tmp))
        env["PYTHONPATH"] = tmp  # the scratch copy's `urushi` comes before the editable install
        env["MPLBACKEND"] = "Agg"
        cfg = write_config(pkg, files, tests, timeout_s)
        db = pkg / "session.sqlite"
        cr = [sys.executable, "-m", "cosmic_ray.cli"]
        subprocess.run([*cr, "init", str(cfg), str(db)], cwd=pkg, env=env, check=True, capture_output=True)
        total = sample_work(db, max_mutants, seed)
        started = time.monotonic()
        proc = subprocess.Popen([*cr, "exec", str(cfg), str(db)], cwd=pkg, env=env, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            proc.wait(timeout=budget_s)
        except subprocess.TimeoutExpired:  # the budget is spent: stop the session's group, report what ran
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        elapsed = time.monotonic() - started
        return summarize(name, db, total, elapsed)


def summarize(name: str, db_path: Path, total: int, elapsed: float) -> dict:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    counts = {"killed": 0, "survived": 0, "incompetent": 0}
    survivors = []
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        sampled = db.num_work_items
        for item, result in db.completed_work_items:
            if result.worker_outcome != WorkerOutcome.NORMAL or result.test_outcome == TestOutcome.INCOMPETENT:
                counts["incompetent"] += 1  # timeout or a mutant that breaks the import: counts as caught
            elif result.test_outcome == TestOutcome.SURVIVED:
                counts["survived"] += 1
                mut = item.mutations[0]
                survivors.append({"file": str(mut.module_path), "line": mut.start_pos[0], "operator": mut.operator_name,
                                  "occurrence": mut.occurrence, "diff": result.diff})
            else:
                counts["killed"] += 1
    ran = sum(counts.values())
    caught = counts["killed"] + counts["incompetent"]
    return {"module": name, "files": MODULES[name][0], "tests": MODULES[name][1], "mutants_total": total,
            "sampled": sampled, "ran": ran, **counts, "score": caught / ran if ran else None,
            "seconds": round(elapsed, 1), "survivors": survivors}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modules", nargs="+", choices=sorted(MODULES), default=sorted(MODULES))
    ap.add_argument("--budget-s", type=float, default=1800.0, help="total wall time, split evenly (default 1800)")
    ap.add_argument("--max-mutants", type=int, default=200, help="random sample per module (default 200)")
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--timeout-s", type=float, default=120.0, help="one mutant's test run (default 120)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "mutate")
    ap.add_argument("--list", action="store_true", help="print the modules and their tests")
    args = ap.parse_args(argv)
    if args.list:
        for name, (files, tests) in MODULES.items():
            print(f"{name}: {' '.join(files)}  <-  {' '.join(tests)}")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.modules:
        res = run_module(name, args.budget_s / len(args.modules), args.max_mutants, args.seed, args.timeout_s)
        (args.out / f"{name}.json").write_text(json.dumps(res, indent=2), encoding="utf-8")
        rows.append(res)
        score = "n/a" if res["score"] is None else f"{100 * res['score']:.0f} %"
        print(f"{name}: {res['ran']}/{res['mutants_total']} mutants ran in {res['seconds']} s, "
              f"killed {res['killed']}, incompetent {res['incompetent']}, survived {res['survived']}: score {score}")
    lines = ["| module | mutants (ran / all) | killed | incompetent | survived | score |", "|---|---|---|---|---|---|"]
    for r in rows:
        score = "n/a" if r["score"] is None else f"{100 * r['score']:.0f} %"
        lines.append(f"| {r['module']} | {r['ran']} / {r['mutants_total']} | {r['killed']} | {r['incompetent']} | "
                     f"{r['survived']} | {score} |")
    (args.out / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
