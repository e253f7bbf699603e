"""The demo's Blender step for its anisotropic sample (issue 19): the brushed lacquer as an anisotropic material.

:mod:`urushi.core.demo.anisotropic` fits the brushed lacquer's HDR image with
``fit-flat --anisotropic``; here its m_u, m_v and angle become a Cook–Torrance material
(``build_material(m_u, m_v=…, anisotropy_angle_deg=…)``, the tangent along the plane's UV u = +x)
and the flat capture renders it beside the isotropic fit of the same image: the anisotropic
highlight is an ellipse whose long axis lies along the angle of u, the isotropic one a disc.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import bpy
import numpy as np

from ..core.demo import plots
from ..core.demo.pipeline import DemoRun
from . import materials, render, scenes

#: The render's field of view in units of m_u (radians): the highlight's long axis spans about a third of it.
FIELD_PER_M_U = 8.0


def brushed_lacquer(run: DemoRun, scene: bpy.types.Scene, plots_dir: Path) -> dict[str, Any]:
    """Build the brushed lacquer's material and render it beside its isotropic fit; the report's entry.

    Parameters
    ----------
    run
        The demo run (``run.anisotropic`` holds the fit of :func:`urushi.core.demo.anisotropic.run_sample`).
    scene
        A new, empty scene for the flat capture.
    plots_dir
        Where ``brushed.png`` goes.
    """
    a = run.anisotropic
    fit = a["fit"]
    m_u, m_v, angle = float(fit["m_u"]), float(fit["m_v"]), float(fit["angle_deg"])
    provenance = {"calibration": "urushi demo (fit-flat --anisotropic)", "sample": a["name"],
                  "source_files": [str(run.out / a["scan"]), str(run.out / a["hdr"])]}
    brushed = materials.build_material(f"Urushi {a['name']}", m_u, m_v=m_v, anisotropy_angle_deg=angle,
                                       provenance=provenance)
    isotropic = materials.build_material(f"Urushi {a['name']} (isotropic fit)", float(a["isotropic_m"]),
                                         provenance=provenance)
    px = run.cfg.render_px
    deg_per_px = math.degrees(FIELD_PER_M_U * m_u) / px
    cap = scenes.build_flat_capture(scene, distance_m=run.cfg.distance_m, deg_per_px=deg_per_px, width=px, height=px,
                                    samples=run.cfg.render_samples)
    images = []
    for mat in (isotropic, brushed):
        mat.use_fake_user = True
        cap.plane.data.materials.clear()
        cap.plane.data.materials.append(mat)
        images.append(render.render_to_array(scene)[..., :3].astype(np.float64))
    png = plots.montage(images, [f"isotropic fit: m = {a['isotropic_m']:.3g}",
                                 f"m_u = {m_u:.3g}, m_v = {m_v:.3g} at {angle:.1f}°"], plots_dir / "brushed.png")
    return {"material": brushed.name, "png": str(png.relative_to(run.out)), "m_u": m_u, "m_v": m_v,
            "angle_deg": angle,
            "caption": (f"Flat capture ({px}² px of {deg_per_px:.3g}°, {run.cfg.render_samples} spp) of the {a['name']}: "
                        "left the isotropic fit of its image as one m, right the anisotropic Cook–Torrance material "
                        "of fit-flat --anisotropic (Glossy BSDF, Anisotropy and Rotation, tangent along the scan's "
                        f"+x): the highlight stretches along the grooves' slope axis u at {angle:.1f}° from +x")}
