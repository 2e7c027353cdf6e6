"""Reusable timing and accuracy measurements for any extractor with ``__call__(profile)``.

Used by ``benchmarks/bench_baselines.py``; ``weldgroove bench`` can call the same functions to put
the baselines beside CNN + correction in one table.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..evaluate.metrics import point_errors
from ..features import GrooveFeatures, Status
from .synthetic import corrupt, random_groove


def accuracy(
    errors: np.ndarray,
    statuses: Sequence[Status] | None = None,
    inner: Sequence[int] = (1, 3),
    fail_mm: float = 1.0,
) -> dict[str, float]:
    """Summary of per-point errors (N, K), inner corners first (the paper reports P2, P4).

    A profile fails when an inner corner is missing (NaN) or off by more than ``fail_mm``.
    Error statistics are over placed points only; ``ok_rate`` is the fraction of ``ok`` statuses,
    ``ok_wrong`` the fraction reported ``ok`` that failed.

    Returns
    -------
    dict
        ``inner_mean_mm``, ``inner_median_mm``, ``inner_p95_mm``, ``inner_max_mm``,
        ``all_mean_mm``, ``fail_rate``, and with statuses ``ok_rate`` and ``ok_wrong``.
    """
    e = np.asarray(errors, float)
    ei = e[:, list(inner)]
    fin = ei[np.isfinite(ei)]
    fail = ~(np.where(np.isnan(ei), np.inf, ei) <= fail_mm).all(axis=1)

    def stat(f: Callable[[np.ndarray], Any], v: np.ndarray) -> float:
        return float(f(v)) if v.size else float("nan")

    out = {
        "inner_mean_mm": stat(np.mean, fin),
        "inner_median_mm": stat(np.median, fin),
        "inner_p95_mm": stat(lambda v: np.percentile(v, 95), fin),
        "inner_max_mm": stat(np.max, fin),
        "all_mean_mm": stat(np.mean, e[np.isfinite(e)]),
        "fail_rate": float(fail.mean()) if len(fail) else float("nan"),
    }
    if statuses is not None:
        ok = np.array([s is Status.OK for s in statuses])
        out["ok_rate"] = float(ok.mean()) if len(ok) else float("nan")
        out["ok_wrong"] = float((ok & fail).mean()) if len(ok) else float("nan")
    return out


def time_method(
    extractor: Callable[[np.ndarray], GrooveFeatures],
    profiles: np.ndarray | Sequence[np.ndarray],
    warmup: int = 3,
) -> tuple[dict[str, float], list[GrooveFeatures]]:
    """Wall time per profile of ``extractor(profile)``, one call at a time, after ``warmup`` calls.

    Returns
    -------
    timing : dict
        ``median_ms``, ``p95_ms``, ``p99_ms``, ``mean_ms``, ``max_ms``, ``n``.
    results : list of GrooveFeatures
        One per profile, in order.
    """
    n = len(profiles)
    for i in range(min(warmup, n)):
        extractor(profiles[i])
    t = np.empty(n)
    results: list[GrooveFeatures] = []
    for i in range(n):
        t0 = time.perf_counter()
        results.append(extractor(profiles[i]))
        t[i] = (time.perf_counter() - t0) * 1e3
    timing = {
        "median_ms": float(np.median(t)) if n else float("nan"),
        "p95_ms": float(np.percentile(t, 95)) if n else float("nan"),
        "p99_ms": float(np.percentile(t, 99)) if n else float("nan"),
        "mean_ms": float(np.mean(t)) if n else float("nan"),
        "max_ms": float(np.max(t)) if n else float("nan"),
        "n": n,
    }
    return timing, results


def data_fit(results: Sequence[Any]) -> dict[str, float]:
    """The reference's §5 data-fit figures over :class:`~weldgroove.baselines.ransac.RansacResult`
    objects (``RansacExtractor.fit``): per profile with a fitted template, the RMS and the maximum
    of d_j = min_i d_ji (the distance to the final template polyline) over the points not removed
    as noise, and the fraction of valid points removed as noise.

    Returns
    -------
    dict
        ``fit_rms_mm`` and ``fit_max_mm`` (medians over the fitted profiles), ``fit_max_p95_mm``,
        ``removed_frac`` (mean), ``fitted`` (the number of profiles with a template fit).
    """
    rms, dmax, removed = [], [], []
    for r in results:
        if not np.isfinite(r.fit_max_mm):
            continue
        rms.append(r.features.rms_mm)
        dmax.append(r.fit_max_mm)
        removed.append(int(r.features.noise_mask.sum()) / max(len(r.valid_index), 1))
    nan = float("nan")
    return {
        "fit_rms_mm": float(np.median(rms)) if rms else nan,
        "fit_max_mm": float(np.median(dmax)) if dmax else nan,
        "fit_max_p95_mm": float(np.percentile(dmax, 95)) if dmax else nan,
        "removed_frac": float(np.mean(removed)) if removed else nan,
        "fitted": len(rms),
    }


class _Recorder:
    """Calls ``extractor.fit`` and keeps the last ``keep`` full results (``__call__`` returns the
    features, as the extractor's own ``__call__`` does, at the same cost)."""

    def __init__(self, extractor: Any, keep: int) -> None:
        self.extractor, self.keep, self.results = extractor, keep, []

    def __call__(self, profile: np.ndarray) -> GrooveFeatures:
        r = self.extractor.fit(profile)
        self.results.append(r)
        del self.results[: -self.keep]
        return r.features


def compare_methods(
    methods: dict[str, Callable[[np.ndarray], GrooveFeatures]],
    profiles: np.ndarray,
    truth: np.ndarray,
    reference: str | None = None,
    warmup: int = 3,
) -> list[dict[str, Any]]:
    """Time and accuracy of each method on the same profiles.

    Parameters
    ----------
    methods : dict of str to extractor
    profiles : ndarray, shape (N, M, 2)
    truth : ndarray, shape (N, K, 2)
    reference : str, optional
        Method whose median time is the denominator of ``time_ratio`` (default: the first).

    Returns
    -------
    list of dict
        One row per method: ``method``, the :func:`time_method` timing and the :func:`accuracy`
        summary, ``time_ratio`` (median time / the reference's); for the RANSAC methods (those
        with a ``fit`` method returning a ``RansacResult``) also the :func:`data_fit` figures.
    """
    rows = []
    for name, ex in methods.items():
        rec = _Recorder(ex, len(profiles)) if _has_fit(ex) else None
        timing, res = time_method(rec or ex, profiles, warmup)
        pred = np.stack([r.points for r in res])
        acc = accuracy(point_errors(pred, truth), [r.status for r in res])
        fit = data_fit(rec.results) if rec is not None else {}
        rows.append({"method": name, **timing, **acc, **fit})
    ref = reference if reference is not None else rows[0]["method"] if rows else None
    ref_t = next((r["median_ms"] for r in rows if r["method"] == ref), float("nan"))
    for r in rows:
        r["time_ratio"] = r["median_ms"] / ref_t if ref_t else float("nan")
        r["reference"] = ref
    return rows


def _has_fit(ex: Any) -> bool:
    from .ransac import RansacExtractor

    return isinstance(ex, RansacExtractor)


def format_table(rows: list[dict[str, Any]]) -> str:
    """One plain-text table of :func:`compare_methods` rows (with a leading ``set`` column when the
    rows carry one); a value a row lacks (the data fit of a method that is not RANSAC) is "—"."""
    cols = [
        ("method", "{:<20}", "method"),
        ("median_ms", "{:>10.2f}", "median ms"),
        ("p95_ms", "{:>9.2f}", "p95 ms"),
        ("p99_ms", "{:>9.2f}", "p99 ms"),
        ("time_ratio", "{:>9.3f}", "× ref"),
        ("inner_mean_mm", "{:>13.3f}", "P2/P4 mean"),
        ("inner_median_mm", "{:>11.3f}", "P2/P4 med"),
        ("inner_p95_mm", "{:>10.3f}", "P2/P4 p95"),
        ("all_mean_mm", "{:>10.3f}", "all mean"),
        ("fail_rate", "{:>8.2f}", "fail"),
        ("ok_rate", "{:>6.2f}", "ok"),
        ("ok_wrong", "{:>9.2f}", "ok&fail"),
    ]
    if any("fit_rms_mm" in r for r in rows):
        cols += [
            ("fit_rms_mm", "{:>9.3f}", "fit rms"),
            ("fit_max_mm", "{:>9.3f}", "fit max"),
            ("removed_frac", "{:>9.3f}", "removed"),
        ]
    if any("set" in r for r in rows):
        width = max(len(str(r.get("set", ""))) for r in rows) + 2
        cols.insert(0, ("set", f"{{:<{width}}}", "set"))
    head = "".join(
        f"{h:<{len(fmt.format(''))}}" if k in ("method", "set") else f"{h:>{len(fmt.format(0.0))}}"
        for k, fmt, h in cols
    )
    lines = [head]

    def cell(k: str, fmt: str, r: dict[str, Any]) -> str:
        if k in r:
            return fmt.format(r[k])
        return f"{'—':>{len(fmt.format(0.0))}}"

    for r in rows:
        lines.append("".join(cell(k, fmt, r) for k, fmt, _ in cols))
    return "\n".join(lines)


def synthetic_set(
    groove_type: str, n: int, seed: int = 0, noise: str = "ghosts"
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random known grooves (:func:`~weldgroove.baselines.synthetic.random_groove`).

    Parameters
    ----------
    noise : {"clean", "rough", "ghosts"}
        Exact profiles; σ = 0.02 mm roughness; roughness plus one ghost run and 6 spikes.

    Returns
    -------
    profiles : ndarray, shape (n, M, 2)
    truth : ndarray, shape (n, 5, 2)
    """
    if noise not in ("clean", "rough", "ghosts"):
        raise ValueError(f"noise must be clean, rough or ghosts, got {noise!r}")
    rng = np.random.default_rng(seed)
    profiles, truth = [], []
    for _ in range(n):
        g = random_groove(groove_type, rng)
        prof, lab = g.scan_labelled()
        if noise == "rough":
            prof, _ = corrupt(prof, lab, rng, sigma=0.02, ghosts=0, spikes=0)
        elif noise == "ghosts":
            prof, _ = corrupt(prof, lab, rng, sigma=0.02, ghosts=1, spikes=6)
        profiles.append(prof)
        truth.append(g.points)
    return np.stack(profiles), np.stack(truth)
