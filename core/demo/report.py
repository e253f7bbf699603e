"""Step 5 of ``urushi demo``: ``report.html`` (tables, figures) and ``results.json``.

The report states on top that every input is SYNTHETIC, and every table puts the true
value used by the generator next to the recovered one.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

from ..version import __version__
from ..calibration import regression
from ..util.atomic import write_text_atomic
from ..util.report import Section, write_html
from ..util.results import to_jsonable
from . import plots
from .pipeline import FIT_OPTIONS, ROUGHNESS_OPTIONS, DemoRun


def _tie_range(roughness: Any) -> str:
    """``R_tie_range`` as "lo … hi" (or a dash where the estimator has no ties)."""
    tie = getattr(roughness, "R_tie_range", None)
    return "—" if tie is None else f"{tie[0]:.5f} … {tie[1]:.5f}"


def _rel(value: float, truth: float) -> str:
    return f"{100 * (value / truth - 1):+.2f} %"


def sample_rows(run: DemoRun) -> list[dict[str, Any]]:
    """One row per flat sample: true and recovered R and m."""
    rows = []
    for s in run.samples:
        rows.append({"sample": s.sample.name, "imitates": s.sample.description,
                     "R true": s.R_true, "R recovered": s.roughness.R, "R error": _rel(s.roughness.R, s.R_true),
                     "m true": s.m_true, "m recovered": s.fit.m, "m ± (1σ)": s.fit.m_stderr,
                     "m error": _rel(s.fit.m, s.m_true), "paper grid m = 1/i": s.fit.grid.grid_m})
    return rows


def results_dict(run: DemoRun, seconds_total: float) -> dict[str, Any]:
    """Everything of the run as plain JSON (``results.json``)."""
    cal = run.calibration
    true_cal = regression.fit([s.R_true for s in run.samples], [s.m_true for s in run.samples])
    return to_jsonable({
        "synthetic": True,
        "urushi": __version__, "python": platform.python_version(), "quick": run.cfg.quick,
        "settings": run.cfg.to_dict(), "roughness_options": ROUGHNESS_OPTIONS, "fit_options": FIT_OPTIONS,
        "true_m_rule": "m_true = (-0.0023 + 0.0831 * R_true) * (1 + m_scatter) (paper's eq. 13 plus a stated scatter)",
        "samples": [{
            "name": s.sample.name, "definition": s.sample.to_dict(),
            "truth": {"R": s.R_true, "m": s.m_true, "scan": s.scan_truth, "hdr": s.hdr_truth},
            "recovered": {"roughness": s.roughness.to_dict(), "fit": s.fit.to_dict(),
                          "hdr_clipped_fraction": s.clipped_fraction},
            "files": {"scan": s.scan_file.relative_to(run.out), "hdr": s.hdr_file.relative_to(run.out),
                      "raw": [p.relative_to(run.out) for p in s.raw_files]},
        } for s in run.samples],
        "white_reference": [p.relative_to(run.out) for p in run.white_files],
        "calibration": {"recovered": cal.to_dict(), "from_true_pairs": true_cal.to_dict(),
                        "paper": regression.PAPER.to_dict()},
        "anisotropic_sample": run.anisotropic,
        "blender": run.blender,
        "step_seconds": run.clock.seconds, "seconds_total": seconds_total,
        "warnings": run.warnings,
    })


def _figures(run: DemoRun) -> dict[str, Path]:
    folder = run.out / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    cup = run.blender.get("cup") or {}
    extra = []
    if cup.get("m_fit") is not None and cup.get("R_from_recovered") is not None:
        extra.append((f"sake cup (fit-curved m, R via recovered line)", cup["R_from_recovered"], cup["m_fit"]))
    return {
        "height_maps": plots.height_maps(run.samples, folder / "height_maps.png"),
        "normals": plots.normal_distributions(run.samples, folder / "normal_distributions.png"),
        "hdr_images": plots.hdr_images(run.samples, folder / "hdr_images.png"),
        "hdr_profiles": plots.hdr_profiles(run.samples, folder / "hdr_profiles.png"),
        "grid": plots.grid_errors(run.samples, folder / "grid_E.png"),
        "calibration": plots.calibration(run.calibration, run.samples, folder / "calibration.png", extra),
        "errors": plots.recovered_vs_true(run.samples, folder / "recovered_vs_true.png"),
    }


def _intro_section(run: DemoRun, started: float) -> Section:
    """What the demo is (synthetic data), its samples and the time of each step."""
    cfg = run.cfg
    intro = Section("What this is")
    intro.paragraph("SYNTHETIC DATA. Every laser scan, RAW photograph and rendering in this report was generated "
                    "by Urushi's own code (urushi.core.demo, urushi.core.synthetic) with fixed seeds; none is a "
                    "measurement of a real object. The true values used to generate the data are shown next to "
                    "the values the pipeline recovered from the files.", note=True)
    intro.paragraph("The samples imitate those of Tominaga, Doi & Sakai (J. Imaging 2025): black lacquer plates "
                    "A–E (gloss A > C > E > D > B), an acrylic and a PVC board, and a red lacquer sake cup. "
                    "True R spans the paper's range; the true m of each flat sample is the paper's calibration "
                    "(eq. 13, m = −0.0023 + 0.0831·R) at its true R times (1 + scatter), the scatter stated per "
                    "sample below (a few per cent), so the calibration step has a line to recover.")
    intro.table([{"sample": s.sample.name, "kind": s.sample.kind, "imitates": s.sample.description,
                  "R true": s.R_true, "m scatter": f"{100 * s.sample.m_scatter:+.0f} %", "m true": s.m_true,
                  "correlation length (µm)": s.sample.correlation_length_m * 1e6} for s in run.samples])
    timing = [{"step": k, "seconds": v} for k, v in run.clock.seconds.items()]
    timing.append({"step": "total up to the report", "seconds": time.perf_counter() - started})
    intro.paragraph(f"Run: {'--quick' if cfg.quick else 'full'}; Urushi {__version__}; Python "
                    f"{platform.python_version()}; {platform.machine()}.")
    intro.table(timing, digits=3)
    return intro


def _roughness_section(run: DemoRun, figs: dict[str, Path]) -> Section:
    """Step 1: the laser height maps and R recovered from them."""
    cfg, out = run.cfg, run.out
    s1 = Section("1. Laser height maps → R")
    s1.paragraph(f"Each sample is a periodic Gaussian random surface scaled to its true R, scanned on a "
                 f"{cfg.laser_px} × {cfg.laser_px} grid at {cfg.laser_pitch_m * 1e6:g} µm pitch (the paper's Keyence "
                 f"scan), with {cfg.laser_noise_m * 1e9:g} nm white height noise, {100 * cfg.dropout_fraction:g} % "
                 f"random drop-outs plus {cfg.dropout_blobs} round holes of {cfg.dropout_blob_px:g} px radius, a "
                 f"{cfg.tilt_deg:g}° mounting tilt, stored as x3p with {cfg.height_step_m * 1e9:g} nm height steps. "
                 f"R from the files: plane detrend, PCA normals with k = 6 (the paper's pcnormals), eq. 7. "
                 f"The R error is the PCA estimator's known smoothing bias (it grows as the correlation length "
                 f"approaches the pitch; docs/benchmarks.md) plus the noise. The PCA tie range is R over the four "
                 f"equally near diagonals a 6th neighbour can be on a square grid (a systematic uncertainty of "
                 f"the estimator; docs/roughness.md).")
    s1.table([{"sample": s.sample.name, "R true": s.R_true, "R recovered": s.roughness.R,
               "error": _rel(s.roughness.R, s.R_true), "PCA tie range": _tie_range(s.roughness),
               "noise-corrected R": s.roughness.R_noise_corrected,
               "Sdq": s.roughness.Sdq, "Sq (nm)": s.roughness.Sq_m * 1e9, "valid normals": s.roughness.n_valid,
               "invalid heights": s.roughness.n_invalid_heights} for s in run.samples])
    s1.figure(figs["height_maps"], "Height deviation after plane detrend (drop-outs blank)", out)
    s1.figure(figs["normals"], "Normals about their mean n0 (equal-area, log counts); cyan ring at θ = asin R", out)
    return s1


def _hdr_section(run: DemoRun, figs: dict[str, Path]) -> Section:
    """Step 2: the RAW brackets, their HDR merge and m fitted to it."""
    cfg, out = run.cfg, run.out
    s2 = Section("2. RAW brackets → HDR → m")
    s2.paragraph(f"The flat capture of the paper's Fig. 9: camera and point light co-located at "
                 f"{cfg.distance_m * 1000:g} mm, {cfg.hdr_px} × {cfg.hdr_px} HDR pixels of {cfg.deg_per_px:g}° "
                 f"(a longer lens than the paper's 0.0246°/px, so that the acrylic's narrow lobe still spans "
                 f"pixels). Radiance = F0·Beckmann lobe (F0 = {cfg.f0:g}, pixel footprint integrated) + the "
                 f"sample's diffuse colour, relative to a white standard. Each bracket is written as 14-bit DNG "
                 f"frames ({2 * cfg.hdr_px}² RGGB photosites, Poisson shot noise, 2 DN read noise) in "
                 f"{cfg.ev_step:g}-EV steps from the peak at half scale to ≤ {cfg.max_exposure_s:g} s, plus a "
                 f"2-frame white-reference bracket. The merge (Σy/Σt) divides by the white; fit_flat fits the "
                 f"radial profile with free amplitude and a constant floor, reporting also the paper's grid m = 1/i.")
    s2.table([{"sample": s.sample.name, "frames": len(s.raw_files),
               "exposures (s)": f"{s.hdr_truth['exposures_s'][0]:.3g} … {s.hdr_truth['exposures_s'][-1]:.3g}",
               "clipped": f"{100 * s.clipped_fraction:.2f} %", "m true": s.m_true, "m recovered": s.fit.m,
               "± (1σ)": s.fit.m_stderr, "error": _rel(s.fit.m, s.m_true), "grid i": s.fit.grid.grid_i,
               "E(i) min": s.fit.grid.E_min, "HWHM (px)": s.fit.region.hwhm_px,
               "amplitude (F0)": s.fit.linear.amplitude,
               "floor": s.fit.linear.offset} for s in run.samples])
    s2.figure(figs["hdr_images"], "Merged HDR images, log10 luminance relative to the white standard", out)
    s2.figure(figs["hdr_profiles"], "HDR profiles (black) and Beckmann fits (red) against φ", out)
    s2.figure(figs["grid"], "E(i) of the paper's grid m = 1/i (eq. 12), minimum in red", out)
    return s2


def _calibration_section(run: DemoRun, figs: dict[str, Path]) -> Section:
    """Step 3: the recovered calibration line beside the true pairs' and the paper's (eq. 13)."""
    out = run.out
    cal, paper = run.calibration, regression.PAPER
    true_cal = regression.fit([s.R_true for s in run.samples], [s.m_true for s in run.samples])
    s3 = Section("3. R–m calibration")
    s3.paragraph("Ordinary least squares of m on R over the recovered pairs (eq. 13), beside the paper's line and "
                 "the line through the true pairs (which differs from the paper's only by the stated scatter). "
                 "The recovered slope is steeper than the true one where R is under-estimated at high R.")
    s3.table([{"line": "recovered (this run)", "c0": cal.c0, "c1": cal.c1, "r": cal.r, "r²": cal.r2, "n": cal.n},
              {"line": "true pairs", "c0": true_cal.c0, "c1": true_cal.c1, "r": true_cal.r, "r²": true_cal.r2,
               "n": true_cal.n},
              {"line": "paper (eq. 13, ten real samples)", "c0": paper.c0, "c1": paper.c1, "r": paper.r,
               "r²": paper.r2, "n": paper.n}], digits=5)
    s3.figure(figs["calibration"], "R–m: recovered points and line with prediction band, the paper's line, true points", out)
    s3.figure(figs["errors"], "Recovered / true − 1 per sample", out)
    return s3


def _files_section() -> Section:
    """The files of the run's folder."""
    files = Section("Files")
    files.paragraph("All paths relative to this report's folder.")
    files.table([{"file": "results.json", "what": "every number of this report, truth and settings"},
                 {"file": "library.json", "what": "the recovered samples as an Urushi sample library"},
                 {"file": "calibration.json", "what": "the recovered calibration (urushi predict --calibration)"},
                 {"file": "demo.blend", "what": "materials per sample, the capture scenes"},
                 {"file": "data/laser/*.x3p", "what": "synthetic laser scans"},
                 {"file": "data/raw/*/*.dng", "what": "synthetic RAW brackets and the white reference"},
                 {"file": "data/hdr/*.exr", "what": "merged HDR images (+ variance side files)"}])
    return files


def write_report(run: DemoRun, started: float) -> dict[str, Path]:
    """Write the figures, ``report.html`` and ``results.json`` into the run's folder.

    ``started``: ``time.perf_counter()`` at the start of the run (for the total time).
    """
    out = run.out
    figs = _figures(run)
    sections = [_intro_section(run, started), _roughness_section(run, figs), _hdr_section(run, figs),
                _calibration_section(run, figs), _anisotropic_section(run), _blender_section(run), _files_section()]
    if run.warnings:
        w = Section("Warnings")
        for line in run.warnings:
            w.paragraph(line)
        sections.append(w)
    report = write_html(out / "report.html", "Urushi demo — SYNTHETIC samples, true vs recovered", sections)
    results = write_text_atomic(out / "results.json", json.dumps(results_dict(run, time.perf_counter() - started), indent=2) + "\n")
    return {"report": report, "results": results, **figs}


def _blender_section(run: DemoRun) -> Section:
    sec = Section("4. Blender: materials, sake cup (fit-curved), renders")
    b = run.blender
    if not b:
        sec.paragraph("The Blender step did not run (no bpy module in this Python): no materials, no sake-cup fit, "
                      "no renders. Run the demo with the project's .venv (`make demo`) or inside Blender.", note=True)
        return sec
    sec.paragraph(b.get("summary", ""))
    if b.get("materials"):
        sec.table(b["materials"])
    cup = b.get("cup") or {}
    if cup:
        sec.paragraph(cup.get("description", ""))
        sec.table([{"quantity": "m (Beckmann)", "true": cup.get("m_true"), "recovered (fit-curved)": cup.get("m_fit"),
                    "±": cup.get("m_stderr"), "error": _rel(cup["m_fit"], cup["m_true"]) if cup.get("m_fit") else None},
                   {"quantity": "R via the paper's eq. 13", "true": cup.get("R_true"),
                    "recovered (fit-curved)": cup.get("R_from_paper"), "±": None,
                    "error": _rel(cup["R_from_paper"], cup["R_true"]) if cup.get("R_from_paper") else None},
                   {"quantity": "R via this run's calibration", "true": cup.get("R_true"),
                    "recovered (fit-curved)": cup.get("R_from_recovered"), "±": None,
                    "error": _rel(cup["R_from_recovered"], cup["R_true"]) if cup.get("R_from_recovered") else None}])
        for key, caption in (("photo_png", "The sake cup's synthetic photo (Cycles, true m, red lacquer)"),
                             ("profile_png", "fit-curved: photo profile across the highlight and the fitted model")):
            if cup.get(key):
                sec.figure(run.out / cup[key], caption, run.out)
    if b.get("concave"):
        sec.paragraph("Concave objects (issue 21): the same photo fitted with direct light only (the analytic "
                      "model) and interreflection-aware (analytic direct light plus a rendered correction, "
                      "docs/capture.md). The interreflection share is that of the light in the fitted region "
                      "which reached the camera after more than one reflection; every render is listed.")
        sec.table(b["concave"])
    for r in b.get("renders", []):
        sec.figure(run.out / r["png"], r["caption"], run.out)
    tex = b.get("textured") or {}
    if tex:
        sec.paragraph("A textured material (issue 19, docs/maps.md): a synthetic orange-peel lacquer scan "
                      f"({tex['scan']}) through `urushi maps` ({tex['maps']}): the spread of its normals over the "
                      "102 µm window goes into the normal map, the spread within it into the m map.")
        sec.table(tex["rows"])
        sec.figure(run.out / tex["png"], tex["caption"], run.out)
    brushed = b.get("anisotropic") or {}
    if brushed:
        sec.figure(run.out / brushed["png"], brushed["caption"], run.out)
    return sec


def _anisotropic_section(run: DemoRun) -> Section:
    a = run.anisotropic
    sec = Section(f"3b. Anisotropic sample ({a['name']})")
    sec.paragraph("A brushed-lacquer-like scan: plane waves whose slopes differ per axis (grooves along ~30°, a weaker "
                  "ripple across them), scanned and read back like the others; R_u, R_v and the angle of R_u from the "
                  "scan (urushi roughness). Its true m_u, m_v are the paper's line applied per axis at the true "
                  "R_u, R_v (m_axis = c0 + c1·√2·R_axis, docs/calibration.md); its HDR image comes straight from the "
                  "anisotropic forward model (0.2 % read noise, a diffuse floor; no RAW bracket) and is fitted with "
                  "fit-flat --anisotropic. The last two rows predict m_u, m_v from the recovered R_u, R_v through this "
                  "run's calibration, per axis.")
    sec.table(a["rows"], columns=("quantity", "true", "recovered", "±", "error"), digits=5)
    sec.paragraph(f"Isotropic fit of the same image: m = {a['isotropic_m']:.5g}; ΔAIC (isotropic − anisotropic) = "
                  f"{a['delta_aic']:.4g}: anisotropy {'supported' if a['supported'] else 'not supported'} by the data. "
                  f"The isotropic line applied per axis does not conserve the total spread by "
                  f"{100 * a['isotropic_consistency']:+.1f} % (isotropic_consistency).")
    return sec
