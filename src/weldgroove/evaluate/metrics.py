"""Accuracy metrics of feature points against ground truth: pure functions, arrays in, dicts out.

The layout of ``metrics.json`` written by ``weldgroove evaluate`` is :func:`method_metrics` per
method. Errors are Euclidean distances in the sensor frame, mm. A profile whose method returned no
point (NaN) is left out of the distance statistics and counted in ``n_missing``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from ..features import GrooveFeatures, Status

__all__ = [
    "WRONG_MM",
    "error_stats",
    "json_safe",
    "method_metrics",
    "point_errors",
    "results_arrays",
    "status_counts",
    "wrong_ok_rate",
]

WRONG_MM = 2.0
"""A profile with status ``ok`` and some point farther than this from the truth is a wrong ok."""


def point_errors(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Euclidean error of every point, mm.

    Parameters
    ----------
    pred, truth : ndarray, shape (..., K, 2)
        Predicted and true points, mm, e.g. (N, K, 2) or (K, 2); NaN where a method gave no point.

    Returns
    -------
    ndarray, shape (..., K)
        Distances, NaN where either side is NaN.

    >>> point_errors(np.zeros((1, 2, 2)), np.array([[[3.0, 4.0], [0.0, 1.0]]])).tolist()
    [[5.0, 1.0]]
    """
    pred = np.asarray(pred, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if pred.shape != truth.shape or pred.ndim < 2 or pred.shape[-1] != 2:
        raise ValueError(f"pred {pred.shape} and truth {truth.shape} must both be (..., K, 2)")
    return np.hypot(pred[..., 0] - truth[..., 0], pred[..., 1] - truth[..., 1])


def error_stats(errors: np.ndarray) -> dict[str, float | int]:
    """``mean_mm``, ``std_mm``, ``p50_mm``, ``p95_mm``, ``max_mm`` of the finite errors, with ``n``
    and ``n_missing``; the statistics are NaN when no error is finite.

    >>> error_stats(np.array([0.1, 0.3, np.nan]))["mean_mm"]
    0.2
    """
    e = np.asarray(errors, dtype=np.float64).ravel()
    fin = e[np.isfinite(e)]
    if fin.size == 0:
        nan = float("nan")
        return {
            "mean_mm": nan,
            "std_mm": nan,
            "p50_mm": nan,
            "p95_mm": nan,
            "max_mm": nan,
            "n": 0,
            "n_missing": int(e.size),
        }
    return {
        "mean_mm": round(float(fin.mean()), 6),
        "std_mm": round(float(fin.std()), 6),
        "p50_mm": round(float(np.percentile(fin, 50)), 6),
        "p95_mm": round(float(np.percentile(fin, 95)), 6),
        "max_mm": round(float(fin.max()), 6),
        "n": int(fin.size),
        "n_missing": int(e.size - fin.size),
    }


def status_counts(statuses: Sequence[Status | str]) -> dict[str, int]:
    """Count of every status (all six keys present, zeros included)."""
    c = Counter(str(getattr(s, "value", s)) for s in statuses)
    return {s.value: int(c.get(s.value, 0)) for s in Status}


def wrong_ok_rate(
    errors: np.ndarray, statuses: Sequence[Status | str], wrong_mm: float = WRONG_MM
) -> float:
    """Share of all profiles with status ``ok`` and some point more than ``wrong_mm`` off.

    Parameters
    ----------
    errors : ndarray, shape (N, K)
        Point errors, mm (NaN counts as off: an ``ok`` without a point is wrong).
    statuses : sequence of Status or str, length N
    wrong_mm : float
        Threshold, mm.
    """
    e = np.asarray(errors, dtype=np.float64)
    if len(e) == 0:
        return float("nan")
    ok = np.array([str(getattr(s, "value", s)) == Status.OK.value for s in statuses])
    off = ~(np.nan_to_num(e, nan=np.inf) <= wrong_mm).all(axis=1)
    return float(np.count_nonzero(ok & off) / len(e))


def method_metrics(
    pred: np.ndarray,
    truth: np.ndarray,
    statuses: Sequence[Status | str],
    point_names: Sequence[str],
    inner: Sequence[int] = (1, 3),
    wrong_mm: float = WRONG_MM,
) -> dict[str, object]:
    """All metrics of one method on one dataset (one entry of ``metrics.json``).

    Parameters
    ----------
    pred, truth : ndarray, shape (N, K, 2)
        Predicted and true points, mm.
    statuses : sequence of Status or str, length N
    point_names : sequence of str, length K
    inner : sequence of int
        Indices of the inner corners (P2, P4).
    wrong_mm : float
        Threshold of a wrong ``ok``.

    Returns
    -------
    dict
        ``n_profiles``; ``inner`` and ``all`` (:func:`error_stats` over every profile with points);
        ``inner_ok`` and ``all_ok`` (over profiles with status ``ok``); ``points`` (per point name);
        ``status_counts``; ``ok_rate``; ``wrong_ok_rate``; ``wrong_ok_mm``.
    """
    err = point_errors(pred, truth)
    if len(statuses) != len(err):
        raise ValueError(f"{len(statuses)} statuses for {len(err)} profiles")
    inner = list(inner)
    ok = np.array([str(getattr(s, "value", s)) == Status.OK.value for s in statuses], bool)
    counts = status_counts(statuses)
    return {
        "n_profiles": len(err),
        "inner": error_stats(err[:, inner]),
        "all": error_stats(err),
        "inner_ok": error_stats(err[ok][:, inner]),
        "all_ok": error_stats(err[ok]),
        "points": {name: error_stats(err[:, k]) for k, name in enumerate(point_names)},
        "status_counts": counts,
        "ok_rate": float(ok.mean()) if len(ok) else float("nan"),
        "wrong_ok_rate": wrong_ok_rate(err, statuses, wrong_mm),
        "wrong_ok_mm": wrong_mm,
    }


def results_arrays(results: Sequence[GrooveFeatures]) -> tuple[np.ndarray, list[Status]]:
    """Points (N, K, 2) and statuses of a list of results, for :func:`method_metrics`."""
    return np.stack([np.asarray(r.points, dtype=np.float64) for r in results]), [
        r.status for r in results
    ]


def json_safe(obj: object) -> object:
    """A copy of nested dicts/lists fit for strict JSON: NaN and ±inf become None, numpy scalars
    Python numbers, keys strings (``metrics.json`` is read by tools that reject NaN)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
