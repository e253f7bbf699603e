"""The bpy-free steps of ``urushi demo``: generate the data, measure R and m, calibrate.

Steps 1–3 of the demo (docs/demo.md). Each reads the files written by the generator, as a
user's measurement would, and keeps the truth beside the recovered values. Step 4 (the
Blender side) is :mod:`urushi.addon.demo`; step 5 is :mod:`.report`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from .. import fit, hdr, heightmap
from ..calibration import library, regression
from ..util.progress import ProgressCallback, report
from . import anisotropic, data
from .campaign import write_campaign
from .samples import DemoSample, DemoSettings, samples, settings

#: The demo's steps, in order (the numbers of the progress lines and of docs/demo.md).
STEPS: tuple[str, ...] = ("laser height maps → R", "RAW brackets → HDR → m", "R–m calibration",
                          "Blender: materials, sake cup fit-curved, renders", "report")


class StepClock:
    """Progress of the demo on one callback: ``step k/5 <title>: <message>`` and step times."""

    def __init__(self, progress: Optional[ProgressCallback]):
        self.progress = progress
        self.seconds: dict[str, float] = {}
        self._step = 0
        self._t0 = time.perf_counter()

    def start(self, step: int) -> None:
        self._step, self._t0 = step, time.perf_counter()
        self.tick(0.0, "started")

    def tick(self, fraction: float, message: str) -> None:
        """Progress inside the current step (``fraction`` of it done)."""
        overall = (self._step - 1 + min(max(fraction, 0.0), 1.0)) / len(STEPS)
        report(self.progress, overall, f"step {self._step}/{len(STEPS)} {STEPS[self._step - 1]}: {message}")

    def done(self, summary: str) -> None:
        seconds = time.perf_counter() - self._t0
        self.seconds[STEPS[self._step - 1]] = seconds
        self.tick(1.0, f"done in {seconds:.1f} s — {summary}")

    def scaled(self, lo: float, hi: float, prefix: str) -> ProgressCallback:
        """A callback for a sub-computation that covers ``lo … hi`` of the current step."""
        return lambda f, msg: self.tick(lo + (hi - lo) * f, f"{prefix}: {msg}")


@dataclass
class SampleRun:
    """One flat sample through steps 1–2: its definition, truth, files and results."""

    sample: DemoSample
    scan_truth: dict[str, Any]
    scan_file: Path
    roughness: Any                    #: heightmap.RoughnessResult (arrays kept for the plots)
    hdr_truth: dict[str, Any] = field(default_factory=dict)
    raw_files: list[Path] = field(default_factory=list)
    hdr_file: Optional[Path] = None
    clipped_fraction: float = 0.0
    fit: Any = None                   #: fit.FlatFit (curves kept for the plots)

    @property
    def R_true(self) -> float:
        return float(self.scan_truth["R"])

    @property
    def m_true(self) -> float:
        return float(self.hdr_truth["m"])


@dataclass
class DemoRun:
    """Everything the demo made, for the Blender step and the report."""

    out: Path
    cfg: DemoSettings
    clock: StepClock
    samples: list[SampleRun] = field(default_factory=list)
    white_files: list[Path] = field(default_factory=list)
    calibration: Any = None           #: regression.Calibration of the recovered pairs
    library_file: Optional[Path] = None
    calibration_file: Optional[Path] = None
    campaign_file: Optional[Path] = None       #: campaign.toml of the flat samples (urushi batch)
    anisotropic: dict[str, Any] = field(default_factory=dict)   #: the anisotropic sample (:mod:`.anisotropic`)
    blender: dict[str, Any] = field(default_factory=dict)   #: filled by urushi.addon.demo
    warnings: list[str] = field(default_factory=list)


#: Roughness settings of step 1: the paper's PCA k = 6 normals after removing the tilt.
ROUGHNESS_OPTIONS = {"detrend": "plane", "normals": "pca", "k": 6}
#: Fit settings of step 2: paper geometry, free amplitude, a constant for the diffuse floor.
FIT_OPTIONS = {"model": "beckmann", "amplitude": "free", "offset": True, "grid_full": False}
#: The same options as command-line flags, for campaign.toml (``urushi batch``).
CAMPAIGN_ROUGHNESS = {"detrend": "plane", "normals": "pca", "k": 6}
CAMPAIGN_FIT = {"model": "beckmann", "amplitude": "free", "offset": True}


def step_roughness(run: DemoRun) -> None:
    """Step 1: write each sample's laser scan (x3p), read it back, R (eqs. 1–7)."""
    clock = run.clock
    clock.start(1)
    folder = run.out / "data" / "laser"
    folder.mkdir(parents=True, exist_ok=True)
    todo = samples(run.cfg.quick)
    for k, sample in enumerate(todo):
        frac = k / len(todo)
        clock.tick(frac, f"{sample.name} ({k + 1}/{len(todo)}): generating a {run.cfg.laser_px}² scan")
        truth, z = data.laser_scan(sample, run.cfg)
        path = data.write_scan(z, run.cfg, folder / f"{_slug(sample.name)}.x3p")
        hm = heightmap.load(path)
        res = heightmap.roughness(hm, **ROUGHNESS_OPTIONS,
                                  progress=clock.scaled(frac + 0.2 / len(todo), (k + 1) / len(todo), sample.name))
        run.samples.append(SampleRun(sample, data.scan_truth(truth, run.cfg), path, res))
    worst = max(abs(s.roughness.R / s.R_true - 1) for s in run.samples)
    clock.done(f"{len(run.samples)} samples, largest |R/R_true − 1| = {100 * worst:.2f} %")


def step_hdr(run: DemoRun) -> None:
    """Step 2: RAW bracket per sample + white reference → HDR EXR → Beckmann m (eqs. 10–12)."""
    clock = run.clock
    clock.start(2)
    cfg = run.cfg
    raw = run.out / "data" / "raw"
    clock.tick(0.0, "white reference bracket")
    run.white_files = data.write_white_bracket(cfg, raw / "white")
    (run.out / "data" / "hdr").mkdir(parents=True, exist_ok=True)
    n = len(run.samples)
    for k, s in enumerate(run.samples):
        lo, hi = k / n, (k + 1) / n
        name = s.sample.name
        clock.tick(lo, f"{name} ({k + 1}/{n}): rendering the highlight, writing DNG frames")
        s.raw_files, s.hdr_truth = data.write_sample_bracket(s.sample, cfg, raw / _slug(name))
        image = hdr.merge(s.raw_files, white=run.white_files,
                          progress=clock.scaled(lo + 0.3 * (hi - lo), lo + 0.8 * (hi - lo), f"{name}: merge"),
                          warn=lambda msg, name=name: run.warnings.append(f"{name}: {msg}"))
        s.hdr_file = image.write(run.out / "data" / "hdr" / f"{_slug(name)}.exr")
        s.clipped_fraction = image.clipped_fraction
        clock.tick(lo + 0.85 * (hi - lo), f"{name}: fitting m")
        s.fit = fit.fit_flat(s.hdr_file, cfg.deg_per_px, distance_m=cfg.distance_m, **FIT_OPTIONS)
        run.warnings.extend(f"{name}: {w}" for w in s.fit.warnings)
    worst = max(abs(s.fit.m / s.m_true - 1) for s in run.samples)
    clock.done(f"{n} HDR images, largest |m/m_true − 1| = {100 * worst:.2f} %")


def step_calibration(run: DemoRun) -> None:
    """Step 3: m = c0 + c1·R over the recovered pairs (eq. 13); library and calibration files."""
    clock = run.clock
    clock.start(3)
    R = [s.roughness.R for s in run.samples]
    m = [s.fit.m for s in run.samples]
    names = [s.sample.name for s in run.samples]
    run.calibration = regression.fit(R, m, labels=names)
    run.calibration_file = run.calibration.save(run.out / "calibration.json")
    lib = library.Library(samples=tuple(
        library.make_sample(s.sample.name, kind=s.sample.kind, source="synthetic", R=s.roughness.R,
                            R_settings=dict(ROUGHNESS_OPTIONS), R_input_sha256=library.sha256_file(s.scan_file),
                            m=s.fit.m, m_stderr=s.fit.m_stderr,
                            m_settings={**FIT_OPTIONS, "deg_per_px": run.cfg.deg_per_px,
                                        "distance_m": run.cfg.distance_m},
                            m_input_sha256=library.sha256_file(s.hdr_file), ior=1.5,
                            color={"rgb": list(s.sample.base_color)},
                            notes=f"SYNTHETIC ({s.sample.description}); generated by urushi demo")
        for s in run.samples))
    run.library_file = library.save(lib, run.out / "library.json")
    run.campaign_file = write_campaign(run, CAMPAIGN_ROUGHNESS, {
        "deg_per_px": run.cfg.deg_per_px, "distance_mm": run.cfg.distance_m * 1000.0, **CAMPAIGN_FIT})
    clock.tick(0.8, f"{anisotropic.NAME}: R_u, R_v → m_u, m_v per axis, fit-flat --anisotropic")
    run.anisotropic = anisotropic.run_sample(run.out, run.cfg, run.calibration)
    cal = run.calibration
    clock.done(f"m = {cal.c0:.5f} + {cal.c1:.5f}·R, r = {cal.r:.4f} (paper: {regression.PAPER.c0} + "
               f"{regression.PAPER.c1}·R)")


def run_measurements(out: Path, quick: bool = False, progress: Optional[ProgressCallback] = None) -> DemoRun:
    """Steps 1–3 into ``out`` (created); returns the run for the Blender step and the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = DemoRun(out=out, cfg=settings(quick), clock=StepClock(progress))
    step_roughness(run)
    step_hdr(run)
    step_calibration(run)
    return run


def _slug(name: str) -> str:
    return name.lower().replace(" ", "_")
