"""Accuracy per section of a joint scan and per noise level (the paper's Fig. 6 and beyond).

Pure functions over arrays: errors (N, K) in mm, one row a profile, one column a feature point.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from .metrics import error_stats


def section_table(
    errors: np.ndarray,
    sections: np.ndarray,
    inner: Sequence[int] = (1, 3),
    names: Sequence[str] | None = None,
) -> list[dict[str, object]]:
    """Error statistics per section of a joint scan.

    Parameters
    ----------
    errors : ndarray, shape (N, K)
        Per-point errors, mm (NaN = no point placed; counted in ``missing``).
    sections : ndarray of int, shape (N,)
        Section index of each profile (the simulator's ``meta/section``).
    inner : sequence of int
        Columns of the inner corners (P2, P4), reported first as in the paper.
    names : sequence of str, optional
        Display name per section index.

    Returns
    -------
    list of dict
        One entry per section present, ordered by index: ``section``, ``name``, ``n_profiles``,
        ``inner`` and ``all`` (each the statistics of :func:`~weldgroove.evaluate.metrics.error_stats`), ``missing`` (share of inner
        points not placed).
    """
    errors = np.asarray(errors, float)
    sections = np.asarray(sections).astype(int)
    if len(errors) != len(sections):
        raise ValueError(f"{len(errors)} error rows but {len(sections)} section labels")
    rows = []
    for s in np.unique(sections):
        e = errors[sections == s]
        ein = e[:, list(inner)]
        rows.append(
            {
                "section": int(s),
                "name": names[s] if names is not None and 0 <= s < len(names) else f"S{s + 1}",
                "n_profiles": len(e),
                "inner": error_stats(ein),
                "all": error_stats(e),
                "missing": float(np.mean(~np.isfinite(ein))) if ein.size else float("nan"),
            }
        )
    return rows


def noise_level(profiles: np.ndarray, ideal: np.ndarray, tol_mm: float = 0.2) -> np.ndarray:
    """Per-profile share of corrupted points: raw points more than ``tol_mm`` from the ideal point
    of the same column, or lost (invalid in the raw profile but valid in the ideal one), or added
    (valid in the raw profile where the ideal one has no surface).

    Parameters
    ----------
    profiles, ideal : ndarray, shape (N, M, 2)

    Returns
    -------
    ndarray, shape (N,), values in [0, 1]
    """
    profiles = np.asarray(profiles, float)
    ideal = np.asarray(ideal, float)
    rv = np.isfinite(profiles).all(-1)
    iv = np.isfinite(ideal).all(-1)
    d = np.linalg.norm(profiles - ideal, axis=-1)
    bad = (rv & iv & (d > tol_mm)) | (iv & ~rv) | (rv & ~iv)
    denom = np.maximum((rv | iv).sum(axis=1), 1)
    return bad.sum(axis=1) / denom


def error_by_level(
    errors: np.ndarray,
    level: np.ndarray,
    edges: Sequence[float] = (0.0, 0.02, 0.05, 0.1, 0.2, 1.0),
    inner: Sequence[int] = (1, 3),
) -> list[dict[str, object]]:
    """Inner-corner error statistics binned by a per-profile noise level (see :func:`noise_level`)."""
    errors = np.asarray(errors, float)
    level = np.asarray(level, float)
    out = []
    for lo, hi in itertools.pairwise(edges):
        sel = (level >= lo) & (level < hi) if hi < edges[-1] else (level >= lo) & (level <= hi)
        if not sel.any():
            continue
        out.append(
            {
                "lo": float(lo),
                "hi": float(hi),
                "n_profiles": int(sel.sum()),
                "inner": error_stats(errors[sel][:, list(inner)]),
            }
        )
    return out
