"""Sequential RANSAC line segments on a profile (reference §3.4 and the §3.9 comparator).

The hypotheses of one RANSAC round are scored all at once: an (H, n) matrix of point-to-line
distances, its inlier mask, and, for the contiguity rule, the length of the longest contiguous run
of inliers per hypothesis, all as whole-array numpy operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fit import Line, fit_line


@dataclass(frozen=True)
class Segment:
    """A straight piece of the profile found by RANSAC.

    Attributes
    ----------
    members : ndarray of int, shape (k,)
        Positions of its points in the valid-point arrays, increasing (profile order).
    line : Line
        TLS line fit of those points (:func:`weldgroove.fit.fit_line`).
    a, b : ndarray, shape (2,)
        Extent: the projections of the extreme members onto the line (a before b along ``u``), mm.
    """

    members: np.ndarray
    line: Line
    a: np.ndarray
    b: np.ndarray

    @property
    def size(self) -> int:
        return len(self.members)

    @property
    def angle(self) -> float:
        """Direction angle atan2(u_z, u_x) in degrees, in (-90, 90]; > 0 descends (z grows with x)."""
        return float(np.degrees(np.arctan2(self.line.u[1], self.line.u[0])))


def make_segment(points: np.ndarray, members: np.ndarray) -> Segment:
    """Fit a :class:`Segment` to ``points[members]`` (≥ 2 members)."""
    members = np.unique(np.asarray(members, dtype=int))
    p = points[members]
    line = fit_line(p)
    s = (p - line.m) @ line.u
    return Segment(members, line, line.m + s.min() * line.u, line.m + s.max() * line.u)


def adaptive_count(inlier_fraction: float, confidence: float, cap: int) -> int:
    """Hypotheses needed to draw one all-inlier pair with probability ``confidence``.

    N = log(1 − P) / log(1 − w²), capped at ``cap`` (reference §3.4).

    >>> adaptive_count(0.5, 0.99, 500)
    17
    """
    w2 = float(np.clip(inlier_fraction, 0.0, 1.0)) ** 2
    if w2 >= 1.0:
        return 1
    if w2 <= 0.0:
        return cap
    return int(min(cap, np.ceil(np.log(1.0 - confidence) / np.log1p(-w2))))


def sample_pairs(
    points: np.ndarray, count: int, min_distance: float, rng: np.random.Generator
) -> np.ndarray:
    """Draw up to ``count`` pairs of distinct point positions at least ``min_distance`` apart.

    Returns
    -------
    ndarray of int, shape (H, 2), H ≤ count
        Fewer pairs only if the points are too clustered to find ``count`` in a few rounds.
    """
    n = len(points)
    out: list[np.ndarray] = []
    have = 0
    for _ in range(4):
        ij = rng.integers(0, n, size=(2 * (count - have) + 8, 2))
        d = np.linalg.norm(points[ij[:, 0]] - points[ij[:, 1]], axis=1)
        ij = ij[(ij[:, 0] != ij[:, 1]) & (d >= min_distance)][: count - have]
        out.append(ij)
        have += len(ij)
        if have >= count:
            break
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=int)


def hypothesis_distances(points: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Perpendicular distances of all points to the lines through each pair, shape (H, n), mm.

    One matrix product: each line as (n_x, n_z, −n·p₁) against the points as [x, z, 1], with the
    points centred first for conditioning.
    """
    centre = points.mean(axis=0)
    q = points - centre
    p1 = q[pairs[:, 0]]
    d = q[pairs[:, 1]] - p1
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)  # (H, 2)
    offset = -(normal * p1).sum(axis=1)
    return np.abs(normal @ q.T + offset[:, None])


def run_labels(
    inliers: np.ndarray, points: np.ndarray, index: np.ndarray, gap: float, index_gap: int = 1
) -> np.ndarray:
    """Contiguous-run labels of the inliers of each hypothesis.

    Consecutive inliers (in profile order, skipping outliers between them) share a run when their
    column indices differ by at most ``index_gap`` (index neighbours across a few dropped columns)
    or they are at most ``gap`` mm apart.

    Parameters
    ----------
    inliers : ndarray of bool, shape (H, n)
    points : ndarray, shape (n, 2)
    index : ndarray of int, shape (n,)
        Column indices of the points.
    gap : float
        g_gap, mm.
    index_gap : int
        Largest column-index difference that still counts as neighbours.

    Returns
    -------
    ndarray of int, shape (H, n)
        Run label ≥ 1 at inliers (numbered per row from 1), 0 at outliers.
    """
    h, n = inliers.shape
    pos = np.where(inliers, np.arange(n), -1)
    prev = np.maximum.accumulate(pos, axis=1)
    prev = np.concatenate([np.full((h, 1), -1), prev[:, :-1]], axis=1)  # previous inlier, exclusive
    has_prev = prev >= 0
    pp = np.maximum(prev, 0)
    step2 = ((points[None, :, :] - points[pp]) ** 2).sum(axis=-1)
    linked = has_prev & ((step2 <= gap * gap) | (index[None, :] - index[pp] <= index_gap))
    starts = inliers & ~linked
    return np.where(inliers, np.cumsum(starts, axis=1), 0)


def longest_runs(
    inliers: np.ndarray, points: np.ndarray, index: np.ndarray, gap: float, index_gap: int = 1
) -> np.ndarray:
    """Size of the longest contiguous run of inliers per hypothesis (the :func:`run_labels` rule).

    Works on the flat list of inliers only (``np.nonzero`` order: by hypothesis, then profile
    order), so its cost grows with the number of inliers, not with H × n.

    Returns
    -------
    ndarray of int, shape (H,)
    """
    h = inliers.shape[0]
    rows, cols = np.nonzero(inliers)
    best = np.zeros(h, dtype=int)
    if len(rows) == 0:
        return best
    step = points[cols[1:]] - points[cols[:-1]]
    linked = (rows[1:] == rows[:-1]) & (
        (np.einsum("ij,ij->i", step, step) <= gap * gap)
        | (index[cols[1:]] - index[cols[:-1]] <= index_gap)
    )
    start = np.concatenate([[True], ~linked])
    run_len = np.diff(np.append(np.flatnonzero(start), len(rows)))
    run_row = rows[start]
    uniq, first = np.unique(run_row, return_index=True)
    best[uniq] = np.maximum.reduceat(run_len, first)
    return best


def _refine(
    points: np.ndarray,
    index: np.ndarray,
    pool: np.ndarray,
    run: np.ndarray,
    tau_in: float,
    gap: float,
    index_gap: int,
    contiguous: bool,
) -> np.ndarray:
    """Refit TLS to ``run`` (positions in ``pool``), re-collect the inliers contiguous with it, and
    return the final member positions (in ``pool``) after one more refit (reference §3.4 step 2)."""
    members = run
    for _ in range(2):
        if len(members) < 2:
            break
        line = fit_line(points[pool[members]])
        inl = line.distance(points[pool]) < tau_in
        if not contiguous:
            members = np.flatnonzero(inl)
            continue
        lab = run_labels(inl[None, :], points[pool], index[pool], gap, index_gap)[0]
        # keep the run that shares the most points with the current members
        shared = np.bincount(lab[members], minlength=lab.max() + 1)
        shared[0] = 0
        if shared.max() == 0:
            break
        members = np.flatnonzero(lab == shared.argmax())
    return members


def ransac_segments(
    points: np.ndarray,
    index: np.ndarray,
    rng: np.random.Generator,
    *,
    tau_in: float,
    gap: float,
    n_iter: int,
    n_iter_max: int,
    confidence: float,
    d_sample: float,
    n_min: int,
    k_max: int,
    index_gap: int = 1,
    contiguous: bool = True,
) -> list[Segment]:
    """Sequential RANSAC line segments (reference §3.4; with ``contiguous=False`` the §3.9 plain
    sequential RANSAC that scores a line by all its inliers).

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Candidate points in profile order, mm.
    index : ndarray of int, shape (n,)
        Their column indices (for the contiguity rule).
    rng : numpy.random.Generator
        Source of the hypotheses.
    tau_in : float
        Inlier distance τ_in, mm.
    gap : float
        Contiguity gap g_gap, mm.
    n_iter, n_iter_max : int
        Hypotheses drawn first per segment, and the cap of the adaptive count.
    confidence : float
        P of the adaptive count N = log(1 − P) / log(1 − w²).
    d_sample : float
        Minimum distance between the two sampled points, mm.
    n_min : int
        Minimum segment size (points).
    k_max : int
        Maximum number of segments.
    index_gap : int
        Consecutive inliers at most this many columns apart are contiguous whatever their distance.
    contiguous : bool
        Score by the longest contiguous run of inliers (True) or by the inlier count (False).

    Returns
    -------
    list of Segment
        In the order they were found (best supported first); ``members`` index ``points``.
    """
    pool = np.arange(len(points))
    segments: list[Segment] = []
    while len(segments) < k_max and len(pool) >= max(n_min, 2):
        pp, pi = points[pool], index[pool]
        pairs = sample_pairs(pp, n_iter, d_sample, rng)
        if len(pairs) == 0:
            break
        best_size, best_members = 0, np.zeros(0, dtype=int)
        drawn = 0
        target = n_iter
        while True:
            inl = hypothesis_distances(pp, pairs) < tau_in
            if contiguous:
                sizes = longest_runs(inl, pp, pi, gap, index_gap)
            else:
                sizes = inl.sum(axis=1)
            h = int(np.argmax(sizes))
            if sizes[h] > best_size:
                best_size = int(sizes[h])
                if contiguous:
                    lab = run_labels(inl[h : h + 1], pp, pi, gap, index_gap)[0]
                    counts = np.bincount(lab)
                    counts[0] = 0
                    best_members = np.flatnonzero(lab == counts.argmax())
                else:
                    best_members = np.flatnonzero(inl[h])
            drawn += len(pairs)
            target = max(n_iter, adaptive_count(best_size / len(pool), confidence, n_iter_max))
            if drawn >= min(target, n_iter_max):
                break
            pairs = sample_pairs(pp, min(target, n_iter_max) - drawn, d_sample, rng)
            if len(pairs) == 0:
                break
        if best_size < n_min:
            break
        members = _refine(points, index, pool, best_members, tau_in, gap, index_gap, contiguous)
        if len(members) < n_min:
            break
        segments.append(make_segment(points, pool[members]))
        pool = np.delete(pool, members)
    return segments


def merge_segments(
    points: np.ndarray, segments: list[Segment], theta_merge: float, tau_merge: float
) -> list[Segment]:
    """Merge neighbours in profile order that lie on one line (reference §3.4, "Merging").

    Two segments adjacent in the order of their centroids' x merge (and are refitted) when their
    directions differ by less than ``theta_merge`` degrees and each centroid lies within
    ``tau_merge`` mm of the other's line; repeated until nothing merges.

    Returns
    -------
    list of Segment
        Sorted by centroid x.
    """
    segs = sorted(segments, key=lambda s: s.line.m[0])
    cos_merge = np.cos(np.radians(theta_merge))
    merged = True
    while merged and len(segs) > 1:
        merged = False
        for k in range(len(segs) - 1):
            a, b = segs[k], segs[k + 1]
            if (
                abs(float(a.line.u @ b.line.u)) > cos_merge
                and float(a.line.distance(b.line.m)) < tau_merge
                and float(b.line.distance(a.line.m)) < tau_merge
            ):
                segs[k : k + 2] = [make_segment(points, np.concatenate([a.members, b.members]))]
                merged = True
                break
    return segs
