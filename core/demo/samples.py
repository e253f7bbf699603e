"""What ``urushi demo`` measures: synthetic look-alikes of the paper's samples, with their truth.

Every number here is a *choice* for synthetic data (labelled so in the report), not a
measurement. The true R of each sample spans the paper's range (0.03 … 0.26, the sake cup
at the top); the true m is the paper's calibration (eq. 13, m = −0.0023 + 0.0831·R) at the
true R, times ``1 + scatter`` with a fixed, stated scatter of a few per cent, so that the
recovered calibration has something to recover and is not a copy of the paper's line.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..util.results import ResultMixin


@dataclass(frozen=True)
class DemoSample(ResultMixin):
    """One synthetic flat sample: how its height map and its highlight are generated.

    Attributes
    ----------
    name, kind, description
        Library name, library kind (``lacquer`` / ``plastic``) and what it imitates.
    R_true
        Target R of the noiseless surface (eq. 7); the generator scales the surface to it.
    m_scatter
        Relative deviation of the true m from the paper's calibration at ``R_true``.
    correlation_length_m
        Lateral correlation length of the random surface (m).
    base_color
        Diffuse colour (linear Rec.709) of the material and the diffuse floor of the photo.
    seed
        Seed of the surface; the laser and sensor noise use derived seeds.
    """

    name: str
    kind: str
    description: str
    R_true: float
    m_scatter: float
    correlation_length_m: float
    base_color: tuple[float, float, float]
    seed: int


#: Black lacquer plates A–E in the paper's gloss order A > C > E > D > B (its §2), the two
#: plastic boards. R of C, D, acrylic and PVC are the paper's laser values (docs/design.md).
SAMPLES: tuple[DemoSample, ...] = (
    DemoSample("lacquer A", "lacquer", "roiro finish, highest gloss", 0.036, +0.04, 20e-6, (0.010, 0.009, 0.008), 11),
    DemoSample("lacquer C", "lacquer", "glossy painted finish", 0.0554, -0.03, 20e-6, (0.010, 0.009, 0.008), 12),
    DemoSample("lacquer E", "lacquer", "50 % gloss painted finish", 0.085, +0.02, 18e-6, (0.012, 0.011, 0.010), 13),
    DemoSample("lacquer D", "lacquer", "30 % gloss painted finish", 0.1062, -0.04, 16e-6, (0.012, 0.011, 0.010), 14),
    DemoSample("lacquer B", "lacquer", "lowest gloss", 0.20, +0.03, 14e-6, (0.014, 0.013, 0.012), 15),
    DemoSample("acrylic", "plastic", "black acrylic board", 0.0310, +0.05, 30e-6, (0.006, 0.006, 0.006), 16),
    DemoSample("PVC", "plastic", "black PVC board", 0.0740, -0.02, 25e-6, (0.008, 0.008, 0.008), 17),
)

#: ``--quick``: the samples whose highlight the coarser quick camera still resolves.
QUICK_NAMES: tuple[str, ...] = ("lacquer C", "lacquer D", "lacquer B", "PVC")

#: The sake cup's true R: the paper's value for its sake cup (docs/design.md), m from eq. 13.
SAKE_CUP_R_TRUE = 0.2560


@dataclass(frozen=True)
class DemoSettings(ResultMixin):
    """Sizes of the generated data (full run and ``--quick``) and the laser/camera models.

    Laser: white height noise ``laser_noise_m``, random drop-outs ``dropout_fraction`` plus
    ``dropout_blobs`` round holes of radius ``dropout_blob_px`` (no return from dust or
    pores), a mounting tilt ``tilt_deg`` and heights stored in an x3p file as int32 in
    ``height_step_m`` steps. Camera: the paper's co-located flat capture at
    ``distance_m``, ``hdr_px`` square HDR pixels of ``deg_per_px`` (the DNG frames have
    twice as many photosites a side: the merge halves the RGGB mosaic).
    """

    quick: bool
    laser_px: int
    laser_pitch_m: float = 2e-6
    laser_noise_m: float = 8e-9
    dropout_fraction: float = 0.004
    dropout_blobs: int = 6
    dropout_blob_px: float = 4.0
    tilt_deg: float = 0.3
    height_step_m: float = 1e-9
    hdr_px: int = 384
    deg_per_px: float = 0.01
    distance_m: float = 1.16
    f0: float = 0.04
    sensor_gain_dn_per_s: float = 2000.0
    white_exposure_s: float = 4.0
    ev_step: float = 3.0
    max_exposure_s: float = 30.0
    min_exposure_s: float = 1e-5
    cup_px: int = 256
    cup_samples: int = 64
    render_px: int = 160
    render_samples: int = 24


def settings(quick: bool) -> DemoSettings:
    """The full run (paper-sized laser maps, 384² HDR at 0.01°/px) or the quick one."""
    if quick:
        return DemoSettings(quick=True, laser_px=129, hdr_px=192, deg_per_px=0.02, cup_px=128, cup_samples=32,
                            render_px=96, render_samples=12)
    return DemoSettings(quick=False, laser_px=251)


def samples(quick: bool) -> tuple[DemoSample, ...]:
    """The samples of a run."""
    return tuple(s for s in SAMPLES if not quick or s.name in QUICK_NAMES)


def true_m(sample: DemoSample) -> float:
    """True m of a sample: the paper's calibration at its true R, times ``1 + m_scatter``."""
    from ..calibration.regression import PAPER

    return float(PAPER.c0 + PAPER.c1 * sample.R_true) * (1.0 + sample.m_scatter)
