"""Accuracy of predicted feature points: per-point Euclidean errors and their summary.

Pure numpy; used by training (validation error), export (held-out metrics in the model card) and
the benchmarks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..evaluate.metrics import point_errors

__all__ = ["format_table", "point_errors", "summarize"]


def summarize(
    errors: np.ndarray,
    point_names: Sequence[str],
    inner: Sequence[int] = (1, 3),
) -> dict[str, Any]:
    """Summary statistics of point errors, as stored in model cards.

    Parameters
    ----------
    errors : ndarray, shape (N, K)
        From :func:`point_errors`, mm. Rows with any NaN count as failed and are left out of the
        statistics.
    point_names : sequence of str
        K names, e.g. ``("P1", …, "P5")``.
    inner : sequence of int
        Indices of the inner corners (P2, P4), reported first.

    Returns
    -------
    dict
        ``n``, ``n_failed``, ``inner_mean_mm``, ``all_mean_mm`` and ``per_point``: for each name
        ``mean_mm``, ``p50_mm``, ``p95_mm``, ``max_mm``.
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 2 or e.shape[1] != len(point_names):
        raise ValueError(f"errors must be (N, {len(point_names)}), got {e.shape}")
    ok = np.isfinite(e).all(axis=1)
    e = e[ok]
    out: dict[str, Any] = {"n": int(ok.sum()), "n_failed": int((~ok).sum())}
    if len(e) == 0:
        out.update(inner_mean_mm=None, all_mean_mm=None, per_point={})
        return out
    out["inner_mean_mm"] = float(e[:, list(inner)].mean()) if len(inner) else None
    out["all_mean_mm"] = float(e.mean())
    out["per_point"] = {
        name: {
            "mean_mm": float(e[:, k].mean()),
            "p50_mm": float(np.percentile(e[:, k], 50)),
            "p95_mm": float(np.percentile(e[:, k], 95)),
            "max_mm": float(e[:, k].max()),
        }
        for k, name in enumerate(point_names)
    }
    return out


def format_table(summary: dict[str, Any]) -> str:
    """A plain-text table of :func:`summarize`'s output (one row per point, mm)."""
    lines = [f"{'point':<6}{'mean':>8}{'p50':>8}{'p95':>8}{'max':>8}"]
    for name, s in summary.get("per_point", {}).items():
        lines.append(
            f"{name:<6}{s['mean_mm']:8.3f}{s['p50_mm']:8.3f}{s['p95_mm']:8.3f}{s['max_mm']:8.3f}"
        )
    if summary.get("all_mean_mm") is not None:
        lines.append(
            f"inner (P2, P4) mean {summary['inner_mean_mm']:.3f} mm, all points mean "
            f"{summary['all_mean_mm']:.3f} mm, n = {summary['n']} ({summary['n_failed']} failed)"
        )
    return "\n".join(lines)
