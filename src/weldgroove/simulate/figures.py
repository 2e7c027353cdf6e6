"""Plots of simulated profiles: raw points, ideal profile and feature points, equal axes."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_profile", "plot_sections"]


def _draw(ax, raw, ideal, feats, deriv, names, title):
    ax.plot(raw[:, 0], raw[:, 1], ".", ms=2.0, color="0.45", label="raw")
    if ideal is not None:
        ax.plot(ideal[:, 0], ideal[:, 1], "-", lw=0.9, color="tab:blue", label="ideal")
    if feats is not None:
        ax.plot(feats[:, 0], feats[:, 1], "o", mfc="none", mec="tab:green", ms=7, label="truth")
        for (x, z), nm in zip(feats, names, strict=False):
            if np.isfinite(x):
                ax.annotate(nm, (x, z), textcoords="offset points", xytext=(4, -10), fontsize=7)
    if deriv is not None:
        ax.plot(deriv[:, 0], deriv[:, 1], "x", color="tab:red", ms=6, label="2nd-derivative label")
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()  # z grows away from the sensor: draw it downwards
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)


def _title(meta: dict, i: int, groove: str) -> str:
    def g(k, fmt):
        return format(float(meta[k][i]), fmt) if k in meta else "?"

    if groove == "tjoint":
        return (
            f"φ={g('phi_deg', '.1f')}° ψ={g('psi_deg', '.1f')}° section {g('section', '.0f')} | "
            f"R={g('R', '.0f')} r={g('r', '.0f')} θ={g('theta', '.1f')}° t_b={g('t_b', '.1f')} | "
            f"groove {g('groove_angle', '.1f')}° bead {g('root_width', '.1f')} mm"
        )
    return (
        f"t={g('t_b', '.1f')} groove {g('groove_angle', '.1f')}° root {g('root_width', '.1f')} mm"
    )


def plot_profile(ds, i: int = 0):
    """Figure of row ``i`` of a :class:`~weldgroove.io.dataset.Dataset`."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    ideal = ds.ideal[i] if ds.ideal is not None else None
    deriv = ds.features_derivative[i] if ds.features_derivative is not None else None
    _draw(
        ax,
        ds.profiles[i],
        ideal,
        ds.features[i],
        deriv,
        ds.point_names,
        _title(ds.meta, i, ds.groove_type),
    )
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def plot_sections(ds, rows, ncols: int = 3):
    """Grid of profiles (e.g. one per joint section, heel → saddle → toe)."""
    import matplotlib.pyplot as plt

    rows = list(rows)
    nr = int(np.ceil(len(rows) / ncols))
    fig, axs = plt.subplots(nr, ncols, figsize=(5 * ncols, 4.2 * nr), squeeze=False)
    names = ("heel", "heel side", "saddle, heel side", "saddle, toe side", "toe side", "toe")
    for ax, i in zip(axs.flat, rows, strict=False):
        ideal = ds.ideal[i] if ds.ideal is not None else None
        m = ds.meta
        sec = int(m["section"][i]) if "section" in m else -1
        title = (
            f"section {sec} ({names[sec] if 0 <= sec < 6 else '?'}): φ={float(m['phi_deg'][i]):.0f}°, "
            f"ψ={float(m['psi_deg'][i]):.0f}°, groove {float(m['groove_angle'][i]):.0f}°, "
            f"bead {float(m['root_width'][i]):.1f} mm"
            if ds.groove_type == "tjoint"
            else _title(m, i, ds.groove_type)
        )
        _draw(
            ax,
            ds.profiles[i],
            ideal,
            ds.features[i],
            None,
            ds.point_names,
            title,
        )
    for ax in list(axs.flat)[len(rows) :]:
        ax.set_visible(False)
    axs.flat[0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


#: The joint of the README figure: a 1000 mm leg, β = 0.6, θ = 75°, 25 mm brace wall.
FIGURE_JOINT = {
    "leg_diameter": [1000.0, 1000.0],
    "beta": [0.6, 0.6],
    "theta": [75.0, 75.0],
    "brace_wall": [25.0, 25.0],
    "bead_width": [6.0, 6.0],
    "bead_width_variation": [1.0, 1.0],
    "bead_convexity": [0.8, 0.8],
    "toe_radius": [0.8, 0.8],
    "waviness_amplitude": [0.15, 0.15],
}


def sections_figure(out, seed: int = 3, preset: str | None = None):
    """Raw and ideal profiles from the six sections of one joint, heel → saddle → toe.

    Scans the half joint φ = 0…180° (181 poses, the demo's scan plan) and plots the poses at
    φ = 15°, 45°, …, 165°, one per section of :func:`weldgroove.geometry.section_index`.
    """
    import tempfile
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    from ..io.dataset import load_dataset
    from .config import load_config
    from .generate import generate_dataset

    cfg = load_config(
        "train",
        preset=preset,
        overrides={"tjoint": FIGURE_JOINT, "scan": {"phi_start": 0.0, "phi_end": 180.0}},
    )
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "half_joint.h5"
        generate_dataset(cfg, path, 181, seed=seed, scan="sector")
        ds = load_dataset(path)
    rows = [int(np.argmin(np.abs(ds.meta["phi_deg"] - p))) for p in range(15, 180, 30)]
    fig = plot_sections(ds, rows, ncols=3)
    fig.suptitle(
        "One T-joint (leg Ø1000 mm, β = 0.6, θ = 75°, t_b = 25 mm) scanned heel → saddle → toe:\n"
        "raw scanner points (grey), ideal profile (blue), geometric feature points (green)",
        fontsize=10,
    )
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return fig


if __name__ == "__main__":
    import sys

    sections_figure(sys.argv[1] if len(sys.argv) > 1 else "docs/figures/sections.png")
