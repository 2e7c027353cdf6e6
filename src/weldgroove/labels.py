"""The paper's automatic labeller: groove corners from second-derivative (curvature) peaks.

:func:`derivative_corners` resamples a profile by arc length, smooths it, computes its signed
curvature (the derivative of the tangent angle, i.e. the second derivative of the curve by arc
length) and matches the curvature peaks to the groove's feature points by order and sign. In the
sensor frame (x right, z away from the sensor) and walking with x increasing, a convex (outer) corner
turns the tangent towards +z (positive curvature), a concave (inner) corner negative.

- T-joint: P2 and P4 are the two strongest concave peaks, P1 the strongest convex peak before P2,
  P3 the point half way (arc length) from P2 to P4 along the profile, P5 the line fitted to the
  brace wall before P1, intersected with the profile after P4 (DESIGN.md's definition of P5).
- V-groove: P1 / P5 the strongest convex peaks before / after the groove's bottom (the point
  deepest below the chord between the profile's ends, wherever the groove lies in the field of
  view), P2 / P4 the two strongest concave peaks between them (one peak, or a stretch of columns
  without data at the bottom: the open-root gap, P2 = P3 = P4), P3 half way from P2 to P4.

On ideal profiles this is the paper's label generator; on raw profiles it is the naive baseline:
it never raises for bad data and returns NaN rows for points it cannot place.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, median_filter
from scipy.signal import find_peaks

from .fit import fit_line
from .grooves import get_groove

__all__ = ["derivative_corners", "resample_by_arclength"]


def resample_by_arclength(
    points: np.ndarray, spacing: float, max_gap: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Resample a polyline at equal arc-length steps.

    Parameters
    ----------
    points : ndarray (N, 2)
        Finite [x, z] points in order, mm.
    spacing : float
        Step, mm.
    max_gap : float
        Segments longer than this (jumps over missing data) are bridged by a straight line as well
        but flagged in the returned mask.

    Returns
    -------
    resampled : ndarray (L, 2)
    bridged : ndarray (L,) bool
        True for samples on a bridged gap.
    """
    curve, seg, k = _resample(points, spacing)
    return curve, seg[k] > max_gap


def _resample(points: np.ndarray, spacing: float):
    """:func:`resample_by_arclength` and, per sample, the input segment it lies on."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(np.floor(s[-1] / spacing)) + 1, 2)
    t = np.linspace(0.0, s[-1], n)
    x = np.interp(t, s, points[:, 0])
    z = np.interp(t, s, points[:, 1])
    k = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(seg) - 1)
    return np.stack([x, z], axis=1), seg, k


def _clean(points: np.ndarray, window: int = 7, tol: float = 1.0) -> np.ndarray:
    """Drop isolated outliers (spikes) whose z departs from the running median by more than tol."""
    return points[_clean_mask(points, window, tol)]


def _clean_mask(points: np.ndarray, window: int = 7, tol: float = 1.0) -> np.ndarray:
    """The points :func:`_clean` keeps, as a mask."""
    if len(points) < window:
        return np.ones(len(points), dtype=bool)
    med = median_filter(points[:, 1], size=window, mode="nearest")
    return np.abs(points[:, 1] - med) <= tol


def _corners(kappa: np.ndarray, sign: float, spacing: float, min_turn: float):
    """Corners of one sign: curvature peaks with the turning angle of their lobe.

    Each peak of ``sign·kappa`` owns the stretch between the nearest minima of that signal on
    either side (or zero crossings); its turning angle is the integral of the curvature there, and
    its position is where half of that turning is reached (the centre of a smoothed sharp corner or
    of a fillet arc).

    Returns
    -------
    idx : ndarray (C,) int
        Sample index of each corner.
    turn : ndarray (C,)
        Turning angle, radians (≥ min_turn).
    """
    sig = np.maximum(sign * kappa, 0.0)
    peaks, _ = find_peaks(sig)
    if len(peaks) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    # stretch boundaries: local minima (plateaus included) and zeros of the one-signed signal
    inner = (sig[1:-1] <= sig[:-2]) & (sig[1:-1] <= sig[2:])
    bounds = np.flatnonzero(np.concatenate([[sig[0] == 0], inner, [sig[-1] == 0]]) | (sig == 0))
    acc = np.concatenate([[0.0], np.cumsum(sig) * spacing])
    k = np.searchsorted(bounds, peaks)
    lo = np.where(k > 0, bounds[np.maximum(k - 1, 0)], 0)
    hi = np.where(k < len(bounds), bounds[np.minimum(k, len(bounds) - 1)], len(sig) - 1)
    turn = acc[hi + 1] - acc[lo]
    mid = np.searchsorted(acc, 0.5 * (acc[hi + 1] + acc[lo])) - 1
    keep = turn >= min_turn
    return np.clip(mid[keep], 0, len(sig) - 1), turn[keep]


def _line_profile_crossing(p0, d, curve):
    """First crossing of the line p0 + t·d with the polyline ``curve`` (L, 2); NaN if none."""
    n = np.array([-d[1], d[0]])
    sd = (curve - p0) @ n
    sgn = np.sign(sd)
    ch = np.flatnonzero(sgn[:-1] * sgn[1:] <= 0)
    if len(ch) == 0:
        return np.full(2, np.nan)
    k = ch[0]
    a, b = sd[k], sd[k + 1]
    w = 0.5 if a == b else a / (a - b)
    return curve[k] + w * (curve[k + 1] - curve[k])


def derivative_corners(
    profile: np.ndarray,
    groove_type: str = "tjoint",
    spacing: float = 0.1,
    smooth: float = 0.25,
    min_points: int = 30,
    min_turn_deg: float = 8.0,
    wall_fit_length: float = 8.0,
    min_bead: float = 1.5,
    max_bead: float = 25.0,
) -> np.ndarray:
    """Feature points of one profile from second-derivative peaks.

    Parameters
    ----------
    profile : ndarray (M, 2)
        [x, z] in the sensor frame, mm, column order; NaN rows are invalid points. Keep them: a
        V-groove's open root is recognised by its missing columns.
    groove_type : str
        ``"tjoint"`` or ``"vgroove"``.
    spacing : float
        Arc-length resampling step, mm.
    smooth : float
        Gaussian smoothing of the resampled curve before differentiating, σ in mm.
    min_points : int
        Fewer valid points than this give all-NaN output.
    min_turn_deg : float
        Smallest turning angle of a curvature peak that counts as a corner, degrees.
    wall_fit_length : float
        Length of the brace wall (before P1) used for the P5 line, mm.
    min_bead, max_bead : float
        Arc-length range between the two T-joint bead toes, mm.

    Returns
    -------
    ndarray (K, 2)
        P1…PK [x, z], mm; NaN rows where a point could not be placed.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.linspace(-20, 20, 401)
    >>> z = 250 + np.clip(10 - np.abs(x), 0, None)   # a V: corners at x = -10, 0, 10
    >>> pts = derivative_corners(np.stack([x, z], 1), "vgroove")
    >>> np.abs(np.round(pts[:, 0], 1)).tolist()
    [10.0, 0.0, 0.0, 0.0, 10.0]
    """
    g = get_groove(groove_type)
    K = g.num_points
    out = np.full((K, 2), np.nan)
    prof = np.asarray(profile, float)
    if prof.ndim != 2 or prof.shape[1] != 2:
        raise ValueError(f"profile must have shape (M, 2), got {prof.shape}")
    col = np.flatnonzero(np.all(np.isfinite(prof), axis=1))  # column of each valid point
    if len(col) < min_points:
        return out
    col = col[_clean_mask(prof[col])]
    pts = prof[col]
    if len(pts) < min_points:
        return out
    curve, seg_len, seg_of = _resample(pts, spacing)
    bridged = seg_len[seg_of] > 1.0
    # a bridge over columns without data (rays through an open root, dropouts), not merely over
    # a steep face that the columns sample sparsely
    hole = bridged & (np.diff(col) > 1)[seg_of]
    L = len(curve)
    if L < 20:
        return out
    sig = max(smooth / spacing, 0.5)
    sm = gaussian_filter1d(curve, sig, axis=0, mode="nearest")
    d = np.gradient(sm, axis=0)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    kappa = np.gradient(theta) / spacing  # 1/mm
    kappa[bridged] = 0.0  # no corners on straight bridges over missing data
    half = int(np.ceil(3 * sig))
    min_turn = np.radians(min_turn_deg)
    cc, tc = _corners(kappa, -1.0, spacing, min_turn)
    cv, tv = _corners(kappa, 1.0, spacing, min_turn)
    s = np.arange(L) * spacing

    def at(i):
        return curve[int(i)]

    def halfway(i, j):
        return curve[round(0.5 * (i + j))]

    if g.name == "tjoint":
        if len(cc) < 2:
            return out
        # the two toes: the strongest pair of concave corners a bead width apart
        sep = (cc[None, :] - cc[:, None]) * spacing
        score = tc[:, None] + tc[None, :]
        score = np.where((sep >= min_bead) & (sep <= max_bead), score, -np.inf)
        if not np.isfinite(score.max()):
            return out
        a, b = np.unravel_index(np.argmax(score), score.shape)
        i2, i4 = int(cc[a]), int(cc[b])
        out[1], out[3] = at(i2), at(i4)
        out[2] = halfway(i2, i4)
        left = cv < i2
        if np.any(left):
            i1 = int(cv[left][np.argmax(tv[left])])
            out[0] = at(i1)
            # P5: the brace wall line through P1 (fitted before P1) ∩ the profile after P4
            lo = np.searchsorted(s, s[i1] - wall_fit_length - 3 * smooth)
            hi = np.searchsorted(s, s[i1] - 3 * smooth)
            seg = curve[lo:hi]
            if len(seg) >= 5:
                dl = fit_line(seg).u
                out[4] = _line_profile_crossing(out[0], dl, curve[i4 + half :])
        return out
    # V-groove
    if len(cv) < 2:
        return out
    # P1 / P5 either side of the groove's bottom: the point deepest below the chord between the
    # profile's ends (not the middle of the field of view: the groove need not be centred in it)
    chord = sm[-1] - sm[0]
    nrm = np.array([-chord[1], chord[0]]) * (1.0 if chord[0] >= 0 else -1.0)
    i_deep = int(np.argmax((sm - sm[0]) @ nrm))
    left, right = cv < i_deep, cv > i_deep
    if not (np.any(left) and np.any(right)):
        return out
    i1 = int(cv[left][np.argmax(tv[left])])
    i5 = int(cv[right][np.argmax(tv[right])])
    out[0], out[4] = at(i1), at(i5)
    inner = (cc > i1) & (cc < i5)
    # an open root: a stretch without data at the groove's bottom (one elsewhere, e.g. a bevel
    # the camera cannot see, is no root gap)
    gap = np.flatnonzero(hole[i1:i5]) + i1
    if len(gap):
        runs = np.split(gap, np.flatnonzero(np.diff(gap) > 1) + 1)
        near = [r for r in runs if r[0] - 1 - half <= i_deep <= r[-1] + 1 + half]
        gap = near[0] if near else gap[:0]
    if np.sum(inner) >= 2 and len(gap) == 0:
        ci, ti = cc[inner], tc[inner]
        top = np.sort(ci[np.argsort(ti)[-2:]])
        i2, i4 = int(top[0]), int(top[1])
        # a single V bottom splits into two close peaks only by noise: merge them
        if s[i4] - s[i2] < 4 * smooth:
            i2 = i4 = round(0.5 * (i2 + i4))
        out[1], out[3] = at(i2), at(i4)
        out[2] = halfway(i2, i4)
    elif len(gap):
        out[1] = out[2] = out[3] = 0.5 * (curve[gap[0]] + curve[gap[-1]])
    elif np.sum(inner) == 1:
        out[1] = out[2] = out[3] = at(cc[inner][0])
    return out
