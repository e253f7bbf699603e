"""What a campaign leaves in its output folder: library, calibration, report and batch.json.

``library.json`` holds one sample per campaign sample with R (mean over its scans; its standard
error when there are several), m and σ(m) from the flat or curved fit, the options and the
SHA-256 of the input files. ``calibration.json`` is eq. 13 fitted on the samples that have both
R and m (``calibration = "fit"``, needs two), the paper's, or the given file. ``report.html``
shows them with their uncertainties (no true values: this is real data). ``batch.json`` has
every step's status, key, time, warnings and error.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Any, Optional

from ..calibration import library, regression
from ..calibration.load import load_calibration
from ..util.atomic import write_text_atomic
from ..util.report import Section, write_html
from ..version import __version__
from .run import STATE_FORMAT, StepState
from .spec import CampaignSpec, SampleSpec
from .steps import Step


def save_state(path: Path, spec: CampaignSpec, states: dict[str, StepState]) -> None:
    """batch.json, written atomically (the only file a run rewrites while it goes)."""
    rows = [asdict(st) for st in states.values()]
    summary = {k: sum(r["status"] == k for r in rows) for k in ("done", "failed", "blocked", "pending")}
    write_text_atomic(path, json.dumps({"format": STATE_FORMAT, "urushi_version": __version__,
                                        "campaign": str(spec.path), "summary": summary, "steps": rows},
                                       indent=1) + "\n")


def _result(step: Step, states: dict[str, StepState]) -> Optional[dict]:
    if states[step.id].status != "done":
        return None
    return json.loads(step.result.read_text(encoding="utf-8"))


def scan_anisotropy(results: list[dict]) -> dict[str, float]:
    """R_u, R_v, the angle of u and R_u/R_v over a sample's scans (issue 19), as Measure Roughness stores them.

    R_u and R_v are averaged like R; the angle is an axis (θ and θ + 180° are one), so it is the
    angle of the mean of (cos 2θ, sin 2θ), halved. Scans without the numbers give ``{}``.

    >>> scan_anisotropy([{"R_u": 0.05, "R_v": 0.03, "anisotropy_angle_deg": 89.0},
    ...                  {"R_u": 0.07, "R_v": 0.03, "anisotropy_angle_deg": -89.0}])["anisotropy_angle_deg"]
    90.0
    """
    keys = ("R_u", "R_v", "anisotropy_angle_deg")
    got = [r for r in results if all(isinstance(r.get(k), (int, float)) for k in keys)]
    if not got:
        return {}
    R_u = math.fsum(float(r["R_u"]) for r in got) / len(got)
    R_v = math.fsum(float(r["R_v"]) for r in got) / len(got)
    c = math.fsum(math.cos(math.radians(2.0 * r["anisotropy_angle_deg"])) for r in got)
    s = math.fsum(math.sin(math.radians(2.0 * r["anisotropy_angle_deg"])) for r in got)
    angle = round(math.degrees(math.atan2(s, c)) / 2.0, 12)
    out = {"R_u": R_u, "R_v": R_v, "anisotropy_angle_deg": angle}
    if R_v > 0.0:
        out["anisotropy"] = R_u / R_v
    return out


def sample_values(s: SampleSpec, steps: list[Step], states: dict[str, StepState]) -> dict[str, Any]:
    """R, m and their uncertainties and inputs for one sample, from its steps' results."""
    mine = [st for st in steps if st.sample == s.name]
    scans = [(st, r) for st in mine if st.kind == "roughness" and (r := _result(st, states)) is not None]
    out: dict[str, Any] = {"R": None, "R_stderr": None, "m": None, "m_stderr": None, "n_scans": len(scans)}
    if scans:
        Rs = [float(r["R"]) for _, r in scans]
        out["R"] = math.fsum(Rs) / len(Rs)
        if len(Rs) > 1:  # spread of repeated scans, not the scan's own noise model
            mean = out["R"]
            out["R_stderr"] = math.sqrt(math.fsum((x - mean) ** 2 for x in Rs) / (len(Rs) - 1) / len(Rs))
        out["R_input_sha256"] = library.sha256_file(Path(scans[0][0].argv[0]))
        out["anisotropy"] = scan_anisotropy([r for _, r in scans])
    for kind in ("fit_flat", "fit_curved"):
        for st in mine:
            if st.kind == kind and (r := _result(st, states)) is not None:
                out["m"], out["m_stderr"] = float(r["m"]), r.get("m_stderr")
                out["m_kind"] = kind
                image = Path(st.argv[0]) if kind == "fit_flat" else Path(st.argv[st.argv.index("--hdr") + 1])
                out["m_input_sha256"] = library.sha256_file(image)
    if isinstance(out["m_stderr"], float) and not math.isfinite(out["m_stderr"]):
        out["m_stderr"] = None
    return out


def build_library(spec: CampaignSpec, steps: list[Step], states: dict[str, StepState]) -> library.Library:
    samples = []
    for s in spec.samples:
        v = sample_values(s, steps, states)
        if v["R"] is None and v["m"] is None:
            continue
        fields = {k: v[k] for k in ("R", "R_stderr", "m", "m_stderr", "R_input_sha256", "m_input_sha256") if k in v}
        extra = dict(s.fields)
        color = {"rgb": list(extra.pop("color_rgb"))} if "color_rgb" in extra else None
        samples.append(library.make_sample(
            s.name, source="measured", R_settings={**s.options.get("roughness", {}), **v.get("anisotropy", {})},
            m_settings=dict(s.options.get(v.get("m_kind", "fit_flat"), {})), color=color,
            notes=extra.pop("notes", f"urushi batch {spec.path.name}"), **extra, **fields))
    return library.Library(samples=tuple(samples))


def campaign_calibration(spec: CampaignSpec, lib: library.Library) -> tuple[Optional[regression.Calibration], str]:
    """The calibration of the campaign and a sentence saying where it comes from."""
    if spec.calibration == "paper":
        return regression.PAPER, "the paper's eq. 13"
    if spec.calibration != "fit":
        return load_calibration(spec.calibration), f"given: {spec.calibration}"
    pairs = [s for s in lib.samples if s.R is not None and s.m is not None]
    if len(pairs) < 2:
        return None, f"not fitted: {len(pairs)} sample(s) have both R and m, eq. 13 needs 2"
    return (regression.fit([s.R for s in pairs], [s.m for s in pairs], labels=[s.name for s in pairs]),
            f"fitted on {len(pairs)} samples of this campaign")


def _fmt(value: Any, err: Any = None) -> str:
    if value is None:
        return "—"
    return f"{value:.5g}" + (f" ± {err:.2g}" if isinstance(err, float) else "")


def write_report(out: Path, spec: CampaignSpec, lib: library.Library, cal, cal_note: str,
                 states: dict[str, StepState]) -> Path:
    """report.html: samples with R ± σ and m ± σ, the calibration (with its plot), the steps."""
    samples = Section("Samples").paragraph(
        f"{len(lib.samples)} of {len(spec.samples)} samples measured; the values are this campaign's own "
        "measurements (there are no true values to compare with).")
    samples.table([{"sample": s.name, "kind": s.kind, "R": _fmt(s.R, s.R_stderr), "m": _fmt(s.m, s.m_stderr)}
                   for s in lib.samples])
    calib = Section("Calibration (eq. 13)")
    if cal is None:
        calib.paragraph(cal_note)
    else:
        calib.paragraph(f"m = {cal.c0:.5f} + {cal.c1:.5f}·R, r = {cal.r:.4f} — {cal_note}.")
        try:
            from ..calibration.plots import plot_calibration

            calib.figure(plot_calibration(cal, out / "calibration.png"), "R–m calibration (paper Fig. 14)", out)
        except ImportError:
            calib.paragraph("(no plot: matplotlib is not installed)", note=True)
    table = Section("Steps").table([{"step": st.id, "status": st.status + (" (reused)" if st.reused else ""),
                                     "seconds": f"{st.seconds:.1f}", "warnings": len(st.warnings),
                                     "error": st.error} for st in states.values()])
    return write_html(out / "report.html", f"Urushi campaign: {spec.name}", [samples, calib, table],
                      intro=f"Campaign file {spec.path}; Urushi {__version__}.")
