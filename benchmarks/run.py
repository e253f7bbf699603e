"""`make bench`: run every benchmark module and write docs/benchmarks.md (+ PNG plots).

Each module in :data:`BENCHES` (and any other ``bench_*.py`` here) has
``run(plot_dir: Path, repeats: int) -> str`` returning a Markdown section (tables of error next to time, medians of ``repeats`` runs) and writing
its plots into ``plot_dir``. Timings are wall-clock on this machine; compare rows of one
run only (shared machines are noisy). The summary plot (error against time, log–log, one
panel per stage) is read from the modules' own tables (:func:`table_points`).

    python benchmarks/run.py [--only NAME ...] [--repeats N]
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import os
import platform
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

#: Benchmark modules (files benchmarks/bench_*.py), in the order of docs/benchmarks.md.
BENCHES: tuple[str, ...] = ("bench_heightmap", "bench_hdr", "bench_fit", "bench_curved", "bench_maps", "bench_campaign")


def _machine() -> str:
    import numpy
    import scipy

    try:
        import bpy
        blender = bpy.app.version_string
    except ImportError:
        blender = "not available"
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"- date: {datetime.date.today().isoformat()}\n- machine: {platform.machine()}, {os.cpu_count()} cores, {cpu}\n"
            f"- Python {platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}, Blender (bpy) {blender}\n")


def modules() -> list[str]:
    """:data:`BENCHES`, then any ``bench_*.py`` present but not listed (so none is left out)."""
    present = sorted(p.stem for p in ROOT.glob("bench_*.py"))
    return [n for n in BENCHES if n in present] + [n for n in present if n not in BENCHES]


_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "µs": 1e-6, "us": 1e-6}
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _cells(line: str) -> list[str]:
    # "\|" inside a cell is an escaped bar (e.g. |m error|), not a separator.
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def table_points(markdown: str) -> list[dict]:
    """(label, |error| %, seconds) of every table row that puts an error next to a time.

    A table qualifies when one header contains ``error`` and is a percentage (``%`` in the
    header or the cells) and one header names a time unit, ``(s)`` or ``(ms)``; with several
    time columns the last is taken (the whole call rather than a part of it). The label is
    the first column (the method), ``detail`` the second.
    """
    points = []
    lines = markdown.splitlines()
    for k in range(len(lines) - 1):
        if not (lines[k].lstrip().startswith("|") and re.match(r"^\s*\|[\s:|-]+\|\s*$", lines[k + 1])):
            continue
        head = _cells(lines[k])
        err_col = next((i for i, h in enumerate(head) if "error" in h.lower()), None)
        time_cols = [(i, u) for i, h in enumerate(head) for u in _TIME_UNITS if re.search(rf"\({u}\)", h)]
        if err_col is None or not time_cols or any("ratio" in h.lower() for h in head):
            continue  # a ratio table compares rows already plotted
        # The fit's own time column ("time (s)") beats extras such as "verify (s)".
        t_col, unit = next((c for c in time_cols if "time" in head[c[0]].lower()), time_cols[-1])
        for row in lines[k + 2:]:
            if not row.lstrip().startswith("|"):
                break
            cells = _cells(row)
            if len(cells) != len(head):
                continue
            err, t = _NUMBER.search(cells[err_col]), _NUMBER.search(cells[t_col])
            percent = "%" in head[err_col] or "%" in cells[err_col]
            if err and t and percent and float(t.group()) > 0:
                points.append({**_label(head, cells), "error_pct": abs(float(err.group())),
                               "seconds": float(t.group()) * _TIME_UNITS[unit]})
    return points


def _label(head: list[str], cells: list[str]) -> dict:
    """Legend label and point annotation of a row: the method, and what varies with it.

    A numeric first column (e.g. the true m of a sweep) is what varies, not a method: the
    label is then the second column if that names one, else the table's rows share one
    label; each point is annotated with the varying value.
    """
    def numeric(text: str) -> bool:
        return _NUMBER.fullmatch(text.replace("²", "").strip()) is not None

    method = next((i for i, h in enumerate(head) if h.strip().lower() == "method"), None)
    if method is not None:  # e.g. | object | m | … | method |: one series per object and method
        prefix = "" if numeric(cells[0]) else f"{cells[0]} · "
        return {"label": prefix + cells[method], "detail": ""}

    if numeric(cells[0]):
        if len(cells) > 1 and not numeric(cells[1]):  # e.g. | frames | estimator |: the method is second
            return {"label": cells[1], "detail": f"{head[0]} = {cells[0]}"}
        return {"label": f"sweep of {head[0]}", "detail": f"{head[0]} = {cells[0]}"}
    if len(cells) < 2:
        return {"label": cells[0], "detail": ""}
    return {"label": cells[0], "detail": f"{head[1]} = {cells[1]}" if numeric(cells[1]) else cells[1]}


def summary_plot(stages: list[tuple[str, list[dict]]], path: Path) -> Path | None:
    """Error against time, log–log, one panel per stage: the picture to choose settings by."""
    stages = [(name, pts) for name, pts in stages if pts]
    if not stages:
        return None
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(4.8 * len(stages), 4.4), dpi=100)
    for k, (name, pts) in enumerate(stages):
        ax = fig.add_subplot(1, len(stages), k + 1)
        floor = 1e-4  # a printed 0.00 % is below the table's resolution: drawn at the floor
        for label in dict.fromkeys(p["label"] for p in pts):
            sel = [p for p in pts if p["label"] == label]
            ax.loglog([p["seconds"] for p in sel], [max(p["error_pct"], floor) for p in sel], "o", ms=5,
                      alpha=0.8, label=label)
            for p in (sel if len(pts) <= 16 else ()):  # beyond that, labels only hide the points
                ax.annotate(p["detail"], (p["seconds"], max(p["error_pct"], floor)), fontsize=6,
                            xytext=(3, 2), textcoords="offset points", color="0.35")
        ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels overlap on short decades
        ax.set_xlabel("time (s)")
        ax.set_ylabel("|error| (%)")
        ax.set_title(name, fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=6, loc="best")
    fig.suptitle("What accuracy costs in time (every error-and-time table row; lower left is better)", fontsize=10)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png")
    os.replace(tmp, path)
    return path


def _size(cell: str) -> float | None:
    """Points or photosites of a size cell: ``2001²`` → 2001², ``1.5 MP`` → 1.5e6."""
    square = re.fullmatch(r"(\d+)²", cell.strip())
    if square:
        return float(square.group(1)) ** 2
    mp = re.fullmatch(r"([\d.]+) MP", cell.strip())
    return float(mp.group(1)) * 1e6 if mp else None


def floor_points(markdown: str) -> list[dict]:
    """(series, size, seconds) of every table with a ``floor (s)`` column: the floor and the stage beside it."""
    points = []
    lines = markdown.splitlines()
    for k in range(len(lines) - 1):
        head = _cells(lines[k]) if lines[k].lstrip().startswith("|") else []
        if "floor (s)" not in head or not re.match(r"^\s*\|[\s:|-]+\|\s*$", lines[k + 1]):
            continue
        f_col = head.index("floor (s)")
        ours = f_col + 1  # the stage's own time follows its floor (roughness() (s), `hdr.merge` (s))
        for row in lines[k + 2:]:
            if not row.lstrip().startswith("|"):
                break
            cells = _cells(row)
            size_col = next((i for i, c in enumerate(cells) if _size(c) is not None), None)
            if len(cells) != len(head) or size_col is None:
                continue
            name = cells[0] if size_col > 0 else head[ours].replace(" (s)", "").strip("`")
            ours_name = head[ours].replace(" (s)", "").strip("`")
            for series, col in ((f"{name}: floor", f_col), (name if name == ours_name else f"{name}: {ours_name}", ours)):
                points.append({"series": series, "size": _size(cells[size_col]), "seconds": float(cells[col])})
    return points


def floor_plot(points: list[dict], path: Path) -> Path | None:
    """Time against size, log–log, each stage beside its floor: the vertical gap is the ratio, the slope the growth."""
    if not points:
        return None
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    stages = list(dict.fromkeys(p["series"].split(":")[0] for p in points))  # a stage and its floor: one colour
    for series in dict.fromkeys(p["series"] for p in points):
        sel = sorted((p for p in points if p["series"] == series), key=lambda p: p["size"])
        ax.loglog([p["size"] for p in sel], [p["seconds"] for p in sel], "--o" if "floor" in series else "-o",
                  ms=4, label=series, color=f"C{stages.index(series.split(':')[0]) % 10}")
    ax.set_xlabel("grid points / photosites per frame")
    ax.set_ylabel("time (s)")
    ax.set_title("Each stage beside its floor (dashed): gap = ratio, slope = growth", fontsize=9)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png")
    os.replace(tmp, path)
    return path


def _title(markdown: str, name: str) -> str:
    match = re.search(r"^##\s+(.+)$", markdown, re.M)
    return (match.group(1) if match else name).split("(")[0].strip()


_SECTION = re.compile(r"^## .*\(`(bench_\w+)`\)", re.M)


def _kept_sections(path: Path, ran: set[str]) -> list[tuple[str, str]]:
    """Sections of an existing report for modules not run now, so `--only` updates in place."""
    if not path.is_file():
        return []
    text = path.read_text(encoding="utf-8")
    starts = [(m.start(), m.group(1)) for m in _SECTION.finditer(text)]
    ends = [s for s, _ in starts[1:]] + [len(text)]
    return [(name, text[start:end].strip()) for (start, name), end in zip(starts, ends) if name not in ran]


def _in_module_order(sections: list[tuple[str, str]]) -> list[tuple[str, str]]:
    order = {name: k for k, name in enumerate(modules())}
    return sorted(sections, key=lambda item: order.get(item[0], len(order)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="*", default=None, help="run only these benchmark modules")
    parser.add_argument("--repeats", type=int, default=5, help="repeats per row (median reported)")
    parser.add_argument("--out", type=Path, default=ROOT.parent / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)
    plot_dir = args.out.parent / "benchmarks"
    plot_dir.mkdir(parents=True, exist_ok=True)
    machine = _machine()  # first, before any module loads libraries of its own (bpy is version-checked here)
    sections, timing = [], []
    for name in modules():
        if args.only and name not in args.only:
            continue
        started = time.perf_counter()
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        module = importlib.import_module(name)
        section = module.run(plot_dir, args.repeats)
        sections.append((name, section))
        timing.append(f"`{name}` {time.perf_counter() - started:.0f} s")
        print(f"[bench] {name} done in {time.perf_counter() - started:.1f} s", file=sys.stderr, flush=True)
    kept = _kept_sections(args.out, ran={name for name, _ in sections})
    sections = _in_module_order(sections + kept)
    stages = [(_title(md, name), table_points(md)) for name, md in sections]
    summary = summary_plot(stages, plot_dir / "summary.png")
    head = ("# Benchmarks: what accuracy costs in time\n\nGenerated by `make bench` "
            "(`benchmarks/run.py`); every time is the median of the stated repeats, measured in one run.\n\n"
            + machine + f"- modules run (wall time): {', '.join(timing) or 'none'}\n"
            + (f"- kept from an earlier run (`--only`): {', '.join(f'`{n}`' for n, _ in kept)}\n" if kept else "")
            + "\n")
    if summary is not None:
        head += ("## Summary\n\nEvery table row below that gives an error (in %) and a time, one panel per stage, "
                 "log–log: the settings at the lower left are both accurate and fast; moving right buys accuracy "
                 "with time. Errors printed as 0.00 % are drawn at 1e-4 %.\n\n"
                 f"![what accuracy costs in time]({plot_dir.name}/{summary.name})\n\n")
    floors = floor_plot([p for _, md in sections for p in floor_points(md)], plot_dir / "floors.png")
    if floors is not None:
        head += ("## Against the floors\n\nEvery stage with a floor (the same arithmetic once, plain numpy, "
                 "in `benchmarks/`), its time and its floor's against the size, log–log, from the tables below.\n\n"
                 f"![time against size]({plot_dir.name}/{floors.name})\n\n")
    text = head + "\n\n".join(md for _, md in sections) + "\n"
    tmp = args.out.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, args.out)
    print(f"[bench] wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
