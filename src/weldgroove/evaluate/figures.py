"""Figures of the evaluation, after the paper's Figs. 4–6.

Axes are the sensor frame in mm with equal scaling; z grows away from the sensor and is drawn
downwards, as a scanner's profile viewer shows it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..features import GrooveFeatures

_METHOD_STYLE = {
    "cnn-only": dict(color="tab:blue", marker="o", ms=6, mfc="none", label="CNN estimate"),
    "cnn": dict(color="tab:red", marker="o", ms=5, label="CNN + correction"),
    "ransac": dict(color="black", marker="x", ms=7, label="RANSAC [7]"),
    "ransac-conventional": dict(color="tab:purple", marker="+", ms=7, label="conventional RANSAC"),
    "derivative": dict(color="tab:green", marker="^", ms=5, mfc="none", label="2nd derivative"),
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _draw(ax, profile, truth, results, noise_from, ideal=None):
    p = np.asarray(profile, float)
    noise = results[noise_from].noise_mask if noise_from in results else np.zeros(len(p), bool)
    ax.plot(p[~noise, 0], p[~noise, 1], ".", color="0.55", ms=2, label="profile")
    if noise.any():
        ax.plot(p[noise, 0], p[noise, 1], ".", color="0.8", ms=3, label="flagged as noise")
    if ideal is not None:
        ax.plot(ideal[:, 0], ideal[:, 1], "-", color="tab:cyan", lw=0.8, label="ideal")
    if truth is not None:
        ax.plot(
            truth[:, 0],
            truth[:, 1],
            "s",
            color="gold",
            mec="k",
            ms=6,
            label="ground truth",
            zorder=3,
        )
    for name, res in results.items():
        style = _METHOD_STYLE.get(name, dict(marker="d", label=name))
        pts = res.initial if name == "cnn-only" and res.initial is not None else res.points
        ax.plot(pts[:, 0], pts[:, 1], ls="none", zorder=4, **style)
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.grid(True, lw=0.3)


def figure_profile(
    path: str | Path,
    profile: np.ndarray,
    results: Mapping[str, GrooveFeatures],
    truth: np.ndarray | None = None,
    ideal: np.ndarray | None = None,
    title: str = "",
    closeup: Sequence[int] = (1, 3),
    margin_mm: float = 3.0,
) -> Path:
    """A profile with every method's points, noise in grey, and a close-up of the inner corners
    (the paper's Figs. 4 and 5).

    Parameters
    ----------
    path : path
        PNG to write.
    profile : ndarray, shape (M, 2)
        Measured profile, mm.
    results : mapping of method name to GrooveFeatures
        ``"cnn"`` results also draw their ``initial`` (the CNN estimate) under the name ``cnn-only``.
    truth, ideal : ndarray, optional
        Ground-truth points (K, 2) and the ideal profile (M, 2).
    closeup : sequence of int
        Points framed by the close-up panel.
    """
    plt = _pyplot()
    results = dict(results)
    if "cnn" in results and "cnn-only" not in results and results["cnn"].initial is not None:
        results = {"cnn-only": results["cnn"], **results}
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.6, 1]})
    noise_from = "cnn" if "cnn" in results else next(iter(results), "")
    _draw(a0, profile, truth, results, noise_from, ideal)
    _draw(a1, profile, truth, results, noise_from, ideal)
    ref = truth if truth is not None else next(iter(results.values())).points
    sel = np.asarray(ref)[list(closeup)]
    sel = sel[np.isfinite(sel).all(1)]
    if len(sel):
        lo, hi = sel.min(0) - margin_mm, sel.max(0) + margin_mm
        a1.set_aspect("equal", adjustable="box")
        a1.set_xlim(lo[0], hi[0])
        a1.set_ylim(hi[1], lo[1])
    a1.set_title("close-up: inner corners")
    a0.set_title(title)
    handles, labels = a0.get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="lower center", ncol=min(len(labels), 7), fontsize=8, frameon=False
    )
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def figure_sections(
    path: str | Path,
    tables: Mapping[str, Sequence[Mapping[str, object]]],
    what: str = "inner",
    title: str = "Inner-corner error per section (mean ± std)",
) -> Path:
    """Bars of mean ± std error per section and method (the paper's Fig. 6).

    ``tables`` maps a method name to the output of :func:`weldgroove.evaluate.sections.section_table`.
    """
    plt = _pyplot()
    methods = list(tables)
    names = [str(r["name"]) for r in tables[methods[0]]]
    x = np.arange(len(names))
    w = 0.8 / max(len(methods), 1)
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(names) * max(len(methods), 1) * 0.6), 4))
    for i, m in enumerate(methods):
        mean = np.array([r[what]["mean_mm"] for r in tables[m]], dtype=float)
        std = np.array([r[what]["std_mm"] for r in tables[m]], dtype=float)
        color = _METHOD_STYLE.get(m, {}).get("color")
        # Methods differ by orders of magnitude: a log axis, the lower bar stopping above zero.
        yerr = np.stack([np.minimum(std, 0.9 * mean), std])
        ax.bar(
            x + (i - (len(methods) - 1) / 2) * w,
            mean,
            w,
            yerr=yerr,
            capsize=3,
            label=m,
            color=color,
        )
    ax.set_yscale("log")
    ax.set_xticks(x, names)
    ax.set_ylabel("error [mm] (log scale)")
    ax.set_title(title)
    ax.grid(True, axis="y", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def figure_error_vs_noise(
    path: str | Path, tables: Mapping[str, Sequence[Mapping[str, object]]]
) -> Path:
    """Inner-corner mean error against the binned noise level, one line per method.

    ``tables`` maps a method to :func:`weldgroove.evaluate.sections.error_by_level` output.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for m, rows in tables.items():
        mid = [100 * 0.5 * (r["lo"] + r["hi"]) for r in rows]
        mean = [r["inner"]["mean_mm"] for r in rows]
        p95 = [r["inner"]["p95_mm"] for r in rows]
        color = _METHOD_STYLE.get(m, {}).get("color")
        ax.plot(mid, mean, "o-", color=color, label=f"{m} mean")
        ax.plot(mid, p95, "--", color=color, alpha=0.6, label=f"{m} p95")
    ax.set_xlabel("corrupted points in the profile [%] (bin centre)")
    ax.set_ylabel("inner-corner error [mm]")
    ax.set_yscale("log")
    ax.grid(True, lw=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
