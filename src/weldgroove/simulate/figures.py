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
    for ax, i in zip(axs.flat, rows, strict=False):
        ideal = ds.ideal[i] if ds.ideal is not None else None
        _draw(
            ax,
            ds.profiles[i],
            ideal,
            ds.features[i],
            None,
            ds.point_names,
            _title(ds.meta, i, ds.groove_type),
        )
    for ax in list(axs.flat)[len(rows) :]:
        ax.set_visible(False)
    axs.flat[0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig
