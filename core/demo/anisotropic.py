"""The demo's anisotropic sample: a brushed-lacquer-like scan → R_u, R_v, angle → m_u, m_v → ``fit-flat --anisotropic``.

A sum of plane waves whose slopes differ per axis (grooves along 30°, a weaker ripple across
them) is scanned like the other samples (x3p, laser noise), read back and reduced to R_u, R_v
and the angle of R_u (``urushi roughness``). Its true m_u, m_v are the paper's line applied
per axis at the true R_u, R_v (:func:`urushi.core.calibration.anisotropic.isotropic_per_axis`);
its HDR image is generated directly from the anisotropic forward model
(:func:`urushi.core.synthetic.highlight_aniso.flat_highlight_anisotropic`, read noise 0.2 % of
the peak, a diffuse floor), not through a RAW bracket, and fitted with ``anisotropic=True``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .. import fit, heightmap
from ..calibration import anisotropic as axes
from ..calibration import regression
from ..heightmap.statistics import spread
from ..synthetic import highlight_aniso, surfaces
from . import data
from .samples import DemoSettings

NAME = "brushed lacquer"
#: Plane waves (slope RMS, wavelength m, direction °, phase): grooves along 30°, a ripple across.
WAVES = ((0.085, 40e-6, 30.0, 0.0), (0.085, 31e-6, 33.0, 1.0), (0.05, 47e-6, 120.0, 2.0))
F0, FLOOR, NOISE = 0.04, 0.01, 0.002


def _surface(cfg: DemoSettings) -> surfaces.Surface:
    """The noiseless surface: each wave's amplitude from its slope RMS, A = s·√2 / k."""
    comps = [(s * math.sqrt(2.0) * lam / (2 * math.pi), lam, d, ph) for s, lam, d, ph in WAVES]
    return surfaces.sinusoids((cfg.laser_px, cfg.laser_px), (cfg.laser_pitch_m, cfg.laser_pitch_m), comps)


def _axis_angle(deg: float) -> float:
    """An axis direction (degrees, modulo 180) in (−90°, 90°], the fit's convention."""
    a = math.remainder(deg, 180.0)
    return a + 180.0 if a <= -90.0 else a


def run_sample(out: Path, cfg: DemoSettings, calibration: regression.Calibration) -> dict[str, Any]:
    """Scan, R_u/R_v, true m_u/m_v, HDR image and the anisotropic fit; the rows for the report and results.json."""
    truth = _surface(cfg)
    exact = spread(truth.normals[truth.mask])
    noisy = surfaces.with_laser(truth, cfg.laser_noise_m, 0.0, seed=31)
    scan = data.write_scan(noisy.z, cfg, out / "data" / "laser" / "brushed_lacquer.x3p")
    rough = heightmap.roughness(heightmap.load(scan), detrend="plane", normals="pca", k=6)
    true_m = axes.isotropic_per_axis(regression.PAPER).predict_m(exact.R_u, exact.R_v)
    angle_true = _axis_angle(exact.angle_deg)
    image = highlight_aniso.flat_highlight_anisotropic(
        true_m.u.m, true_m.v.m, angle_true, width=cfg.hdr_px, height=cfg.hdr_px, deg_per_px=cfg.deg_per_px,
        distance_m=cfg.distance_m, amplitude=F0, offset=FLOOR, noise_rel=NOISE, seed=32)
    hdr_file = image.write(out / "data" / "hdr" / "brushed_lacquer.exr")
    res = fit.fit_flat(hdr_file, cfg.deg_per_px, distance_m=cfg.distance_m, offset=True, anisotropic=True)
    an = res.anisotropic
    predicted = axes.isotropic_per_axis(calibration).predict_m(rough.R_u, max(rough.R_v, 0.0))
    rows = [
        {"quantity": "R_u (scan)", "true": exact.R_u, "recovered": rough.R_u, "±": None},
        {"quantity": "R_v (scan)", "true": exact.R_v, "recovered": rough.R_v, "±": None},
        {"quantity": "angle of R_u (scan, °)", "true": angle_true, "recovered": _axis_angle(rough.anisotropy_angle_deg),
         "±": None},
        {"quantity": "m_u (fit-flat --anisotropic)", "true": true_m.u.m, "recovered": an.m_u, "±": an.m_u_stderr},
        {"quantity": "m_v (fit-flat --anisotropic)", "true": true_m.v.m, "recovered": an.m_v, "±": an.m_v_stderr},
        {"quantity": "angle of m_u (fit, °)", "true": angle_true, "recovered": an.angle_deg, "±": an.angle_stderr_deg},
        {"quantity": "m_u from recovered R_u (this run's line per axis)", "true": true_m.u.m, "recovered": predicted.u.m,
         "±": None},
        {"quantity": "m_v from recovered R_v (this run's line per axis)", "true": true_m.v.m, "recovered": predicted.v.m,
         "±": None},
    ]
    return {"name": NAME, "rows": _with_errors(rows), "scan": str(scan.relative_to(out)), "hdr": str(hdr_file.relative_to(out)),
            "waves": [list(w) for w in WAVES], "isotropic_m": res.m, "delta_aic": an.delta_aic,
            "supported": an.supported, "isotropic_consistency": predicted.isotropic_consistency,
            "fit": an.to_dict()}


def _with_errors(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each row with its error: degrees (modulo 180) for an angle, per cent otherwise."""
    for r in rows:
        if "°" in r["quantity"]:
            r["error"] = f"{angle_error_deg(r['recovered'], r['true']):+.2f}°"
        else:
            r["error"] = f"{100 * (r['recovered'] / r['true'] - 1):+.2f} %"
    return rows


def angle_error_deg(a: float, b: float) -> float:
    """Difference of two axis angles in degrees, modulo 180."""
    return float((a - b + 90.0) % 180.0 - 90.0)
