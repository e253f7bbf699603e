"""Captured vs fitted highlight profile of a curved fit, as a PNG."""

from __future__ import annotations

from .result import CurvedFit


def plot_profiles(result: CurvedFit, path, title: str = "") -> None:
    """Captured vs fitted profile (and residuals) as a PNG, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...util.atomic import atomic_path

    fig, (ax, axr) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    x = result.profile_offsets_px
    ax.plot(x, result.profile_photo, "k.", ms=4, label="photo")
    ax.plot(x, result.profile_model, "r-", lw=1.5,
            label=f"fit ({result.method}): m = {result.m:.4g} ± {result.m_stderr:.2g}")
    ax.set_ylabel("luminance (photo units)")
    ax.legend(loc="upper right", fontsize=8)
    xlabel = ("position across the highlight line [px]" if result.profile == "line" else "pixel index in the mask")
    ax.set_title(title or f"Curved-object fit, {result.profile} profile")
    axr.plot(x, result.residuals, "b.", ms=3)
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.set_xlabel(xlabel)
    axr.set_ylabel("residual")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
