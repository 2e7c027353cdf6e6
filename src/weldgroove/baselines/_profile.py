"""Input validation and index bookkeeping shared by the baseline extractors.

A profile is an (M, 2) array of [x, z] in mm, NaN for an invalid point (DESIGN.md). The baselines
work on the valid points only, in scanner column order, and keep every point's original column
index so that contiguity tests and the noise mask refer to the input's columns.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..features import GrooveFeatures, Status, failed


@dataclass(frozen=True)
class ValidPoints:
    """The valid points of one profile.

    Attributes
    ----------
    points : ndarray, shape (n, 2)
        Valid [x, z] points in column order, mm.
    index : ndarray of int, shape (n,)
        Column index of each valid point in the input profile.
    num_samples : int
        M, the number of columns of the input profile.
    """

    points: np.ndarray
    index: np.ndarray
    num_samples: int


def validate_profile(profile: object) -> tuple[ValidPoints | None, str]:
    """Check a profile and return its valid points, or ``None`` and the reason.

    Parameters
    ----------
    profile : array_like, shape (M, 2)
        [x, z] per column, mm; NaN or ±inf marks an invalid point (a point is invalid when either
        coordinate is).

    Returns
    -------
    valid : ValidPoints or None
        None when the input is not a numeric (M, 2) array with M ≥ 1 or holds no valid point.
    reason : str
        Why ``valid`` is None; empty otherwise.
    """
    try:
        arr = np.asarray(profile)
    except Exception as exc:  # ragged sequences and the like: report, never raise
        return None, f"profile is not an array: {exc}"
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
        return None, f"profile must hold real numbers, got dtype {arr.dtype}"
    if arr.ndim != 2 or arr.shape[1] != 2:
        return None, f"profile must have shape (M, 2), got {arr.shape}"
    if arr.shape[0] == 0:
        return None, "profile is empty (M = 0)"
    arr = arr.astype(float, copy=False)
    ok = np.isfinite(arr).all(axis=1)
    if not ok.any():
        return None, f"profile has no valid point (all {arr.shape[0]} are NaN or inf)"
    idx = np.flatnonzero(ok)
    return ValidPoints(points=arr[idx].copy(), index=idx, num_samples=arr.shape[0]), ""


def num_samples_of(profile: object) -> int:
    """M for the noise mask of a failed result: the row count if it can be read, else 0."""
    try:
        shape = np.shape(profile)
    except Exception:
        return 0
    return int(shape[0]) if len(shape) >= 1 else 0


def invalid_result(
    profile: object, groove_type: str, num_points: int, method: str, reason: str, t0: float
) -> GrooveFeatures:
    """``invalid_input`` result for a profile that could not be validated."""
    return failed(
        Status.INVALID_INPUT,
        groove_type,
        num_points,
        num_samples_of(profile),
        method,
        reason,
        {"total": (time.perf_counter() - t0) * 1e3},
    )


@contextmanager
def stage(timings: dict[str, float], name: str) -> Iterator[None]:
    """Add the wall time of the ``with`` body to ``timings[name]``, in milliseconds."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[name] = timings.get(name, 0.0) + (time.perf_counter() - t0) * 1e3


def contiguous_groups(points: np.ndarray, gap: float, reach: int = 1) -> np.ndarray:
    """Group label of each point: points at most ``gap`` mm apart and at most ``reach`` positions
    apart in profile order are linked, and a group is a connected set of links.

    With ``reach = 1`` these are the runs of the reference (§3.2, step 3: consecutive points at
    most g_gap apart). A larger reach keeps a surface together when another surface's points are
    interleaved with it column by column (a reflection that the scanner picks in every other
    column), or when single columns drop out.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Points in column order, mm.
    gap : float
        g_gap, mm.
    reach : int
        Largest position difference of a link.

    Returns
    -------
    ndarray of int, shape (n,)
        Group labels 0, 1, … numbered in order of each group's first point.
    """
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=int)
    rows, cols = [], []
    for o in range(1, max(1, reach) + 1):
        if o >= n:
            break
        d = np.linalg.norm(points[o:] - points[:-o], axis=1)
        k = np.flatnonzero(d <= gap)
        rows.append(k)
        cols.append(k + o)
    rows_a = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
    cols_a = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
    graph = coo_matrix((np.ones(len(rows_a)), (rows_a, cols_a)), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    # renumber in order of first appearance
    _, first = np.unique(lab, return_index=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[lab]


def runs_falling(profile: object) -> bool:
    """Whether a numeric (M, 2) profile's x falls along its columns (most steps between valid
    points negative): such a profile is read reversed, in rising x, as the CNN extractor reads
    it, so that a result does not depend on the column order."""
    try:
        arr = np.asarray(profile, dtype=float)
    except (TypeError, ValueError):
        return False
    if arr.ndim != 2 or arr.shape[1] != 2:
        return False
    x = arr[np.isfinite(arr).all(axis=1), 0]
    dx = np.diff(x)
    return int((dx < 0).sum()) > int((dx > 0).sum())


def reverse_noise(res: GrooveFeatures) -> GrooveFeatures:
    """A result found on the reversed profile, with its noise mask in the input's column order."""
    return replace(res, noise_mask=np.asarray(res.noise_mask)[::-1].copy())


def mirror_profile(profile: object) -> object:
    """A profile as a scanner mounted the other way round would report it: x → −x, columns
    reversed (so x still increases). Anything that is not a numeric (M, 2) array is returned
    unchanged, for the validation to report."""
    try:
        arr = np.asarray(profile)
    except Exception:
        return profile
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.number):
        return profile
    return arr[::-1].astype(float) * np.array([-1.0, 1.0])


def unmirror_features(res: GrooveFeatures) -> GrooveFeatures:
    """Map a result found on :func:`mirror_profile` output back to the input's frame and columns."""
    flip = np.array([-1.0, 1.0])
    return replace(
        res,
        points=np.asarray(res.points) * flip,
        initial=None if res.initial is None else np.asarray(res.initial) * flip,
        noise_mask=np.asarray(res.noise_mask)[::-1].copy(),
    )
