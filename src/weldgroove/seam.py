"""From per-profile feature points to the robot's seam path.

A scan plan steps the scanner along the seam and records each pose ``T_world_sensor``. The feature
points of each profile (sensor frame [x, z], laser plane y = 0) become world points through that
pose; ordered along the scan they trace one curve per feature point. The root centre P3 is the path
of the root pass' successor; P1 and P5 bound the groove and give its width, depth and the approach
direction (the torch axis points from the root centre out of the groove, towards the middle of the
mouth P1–P5).

Each coordinate of each curve is fitted with a smoothing spline whose smoothing is chosen by
generalised cross-validation (:func:`scipy.interpolate.make_smoothing_spline`), on the profiles
the caller marks valid (``weldgroove seam``: status ``ok`` or ``low_confidence``) less, robustly,
those far from a first fit. The path is parametrised by the arc length of a running median of the
root centres. A closed scan (a full joint) is fitted with wrap-around padding so the path has no
end effects at the seam's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.ndimage import median_filter


def to_world(points: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Sensor-frame feature points to world coordinates.

    Parameters
    ----------
    points : ndarray, shape (N, K, 2)
        [x, z] in the sensor frame, mm (laser plane y = 0).
    poses : ndarray, shape (N, 4, 4)
        ``T_world_sensor`` of each profile.

    Returns
    -------
    ndarray, shape (N, K, 3)
        World points, mm; NaN where the input is NaN.
    """
    points = np.asarray(points, float)
    poses = np.asarray(poses, float)
    if points.ndim != 3 or points.shape[-1] != 2 or poses.shape != (len(points), 4, 4):
        raise ValueError(
            f"need points (N, K, 2) and poses (N, 4, 4), got {points.shape}, {poses.shape}"
        )
    rot = poses[:, :3, :3]
    finite = np.isfinite(poses).all(axis=(1, 2))
    err = np.abs(np.einsum("nji,njk->nik", rot, rot) - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero(
        finite & ((err > 1e-3) | (np.abs(poses[:, 3] - [0, 0, 0, 1]).max(1) > 1e-9))
    )
    if len(bad):
        raise ValueError(
            f"pose {bad[0]} is not a rigid transform (rotation part not orthonormal, or last row "
            f"not [0, 0, 0, 1]); {len(bad)} of {len(poses)} poses are not"
        )
    p = np.stack([points[..., 0], np.zeros(points.shape[:2]), points[..., 1]], axis=-1)
    return np.einsum("nij,nkj->nki", poses[:, :3, :3], p) + poses[:, None, :3, 3]


@dataclass(frozen=True)
class SeamPath:
    """A seam path resampled at even arc length along the root centre.

    Attributes
    ----------
    s : ndarray, shape (S,)
        Arc length along the root-centre curve, mm.
    points : ndarray, shape (S, K, 3)
        Every feature point's fitted curve at ``s``, world mm.
    tangent : ndarray, shape (S, 3)
        Unit tangent of the root-centre curve (direction of travel).
    approach : ndarray, shape (S, 3)
        Unit vector from the root centre towards the middle of the groove mouth (P1–P5), made
        orthogonal to the tangent: the torch axis points along −approach.
    width : ndarray, shape (S,)
        Groove mouth width |P5 − P1|, mm.
    depth : ndarray, shape (S,)
        Distance of the root centre from the mouth line P1–P5, mm.
    used : ndarray of bool, shape (N,)
        Profiles that contributed to the fit.
    closed : bool
        Whether the path was fitted as a closed loop.
    max_gap_mm : float
        Longest stretch of the path (arc length, mm) between two consecutive contributing profiles:
        there the path is bridged by the spline, not measured.
    support_mm : ndarray, shape (S,)
        Arc length from each station to the nearest contributing profile, mm: about half the
        profile spacing where the path is measured, up to half of ``max_gap_mm`` in the middle of
        a bridged stretch. A cell should not weld on stations it does not trust.
    """

    s: np.ndarray
    points: np.ndarray
    tangent: np.ndarray
    approach: np.ndarray
    width: np.ndarray
    depth: np.ndarray
    used: np.ndarray
    closed: bool
    max_gap_mm: float = 0.0
    support_mm: np.ndarray | None = None

    @property
    def root(self) -> np.ndarray:
        """Root-centre curve (S, 3): the points of P3."""
        return self.points[:, 2]

    def as_table(self) -> dict[str, np.ndarray]:
        """Columns for a CSV: ``s``, ``p{k}_{x,y,z}``, ``t_{x,y,z}``, ``a_{x,y,z}``, ``width``,
        ``depth``, ``support_mm``."""
        cols: dict[str, np.ndarray] = {"s": self.s}
        for k in range(self.points.shape[1]):
            for j, c in enumerate("xyz"):
                cols[f"p{k + 1}_{c}"] = self.points[:, k, j]
        for name, v in (("t", self.tangent), ("a", self.approach)):
            for j, c in enumerate("xyz"):
                cols[f"{name}_{c}"] = v[:, j]
        cols["width"] = self.width
        cols["depth"] = self.depth
        if self.support_mm is not None:
            cols["support_mm"] = self.support_mm
        return cols


def _fit(t: np.ndarray, y: np.ndarray, period: float | None):
    """Smoothing spline (GCV) of y(t); periodic data padded by a third each side."""
    if period is not None:
        pad = t < t[0] + period / 3
        pad_hi = t > t[-1] - period / 3
        t = np.concatenate([t[pad_hi] - period, t, t[pad] + period])
        y = np.concatenate([y[pad_hi], y, y[pad]])
    return make_smoothing_spline(t, y)


def fit_seam(
    world: np.ndarray,
    valid: np.ndarray | None = None,
    closed: bool = False,
    spacing_mm: float = 2.0,
    outlier_k: float = 5.0,
    min_outlier_mm: float = 1.0,
    median_window: int = 7,
    root_index: int = 2,
) -> SeamPath:
    """Fit a smooth seam path through per-profile feature points in scan order.

    Parameters
    ----------
    world : ndarray, shape (N, K, 3)
        Feature points of consecutive profiles in world coordinates, mm (see :func:`to_world`).
    valid : ndarray of bool, shape (N,), optional
        Profiles to use (e.g. status ``ok``); rows with a NaN point are dropped in any case.
    closed : bool
        The scan goes once round a closed seam (a full joint).
    spacing_mm : float
        Arc-length step of the output path, mm.
    outlier_k : float
        Profiles with a point farther than ``outlier_k`` robust sigmas (and at least
        ``min_outlier_mm``) from the fit are dropped and the path refitted (up to three rounds).
    min_outlier_mm : float
        Smallest distance from the first fit that counts as an outlier, mm.
    median_window : int
        Profiles in the running median whose arc length parametrises the path (odd).
    root_index : int
        Index of the root-centre point (P3) that parametrises the path.

    Returns
    -------
    SeamPath

    Raises
    ------
    ValueError
        Fewer than 8 usable profiles (or fewer than 8 distinct positions along the scan), a
        non-positive spacing, or one that leaves fewer than three stations.
    """
    world = np.asarray(world, float)
    if world.ndim != 3 or world.shape[-1] != 3:
        raise ValueError(f"world must be (N, K, 3), got {world.shape}")
    if spacing_mm <= 0:
        raise ValueError(f"spacing_mm must be positive, got {spacing_mm}")
    n, k, _ = world.shape
    use = np.isfinite(world).all(axis=(1, 2))
    if valid is not None:
        use &= np.asarray(valid, bool)
    idx = np.flatnonzero(use)
    if len(idx) < 8:
        raise ValueError(f"a seam path needs at least 8 usable profiles, got {len(idx)}")
    # The path is parametrised by the arc length of a running median along the scan: the chord
    # length of the noisy points themselves would grow with the noise and with every outlier.
    w = world[idx]
    ref = median_filter(
        w[:, root_index], size=(median_window, 1), mode="wrap" if closed else "nearest"
    )
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    inc = np.concatenate([[True], step > 1e-9])  # the spline needs increasing t
    t = np.concatenate([[0.0], np.cumsum(step)])[inc]
    idx, w = idx[inc], w[inc]
    if len(idx) < 8:
        raise ValueError(
            f"a seam path needs at least 8 usable profiles at distinct positions along the scan, "
            f"got {len(idx)} (are the poses those of a scan?)"
        )
    period = t[-1] + float(np.linalg.norm(ref[-1] - ref[0])) if closed else None

    fits: dict[bytes, list] = {}  # one fit per set of profiles: the last judged is the final

    def curves_at(sel: np.ndarray, t_out: np.ndarray) -> np.ndarray:
        key = sel.tobytes()
        if key not in fits:
            fits[key] = [[_fit(t[sel], w[sel, j, c], period) for c in range(3)] for j in range(k)]
        return np.stack([np.stack([f(t_out) for f in row], -1) for row in fits[key]], axis=1)

    # Robustness: judge every profile against a fit, drop the far ones, refit without them, and
    # judge again (an outlier drags its neighbours' first fit; they come back in the next round).
    keep = np.ones(len(t), bool)
    for _ in range(3):
        resid = np.linalg.norm(w - curves_at(keep, t), axis=-1).max(axis=1)
        r_in = resid[keep]
        mad = 1.4826 * np.median(np.abs(r_in - np.median(r_in)))
        new = resid <= max(np.median(r_in) + outlier_k * mad, min_outlier_mm)
        if new.sum() < 8:
            raise ValueError(
                f"a seam path needs at least 8 usable profiles, got {new.sum()} after outliers"
            )
        if np.array_equal(new, keep):
            break
        keep = new
    if closed:
        t_out = np.arange(max(int(np.floor(period / spacing_mm)), 1)) * spacing_mm
    else:
        t_out = np.arange(int(np.floor(t[-1] / spacing_mm)) + 1) * spacing_mm
        if not np.isclose(t_out[-1], t[-1]):
            t_out = np.append(t_out, t[-1])  # end on the last profile
    if len(t_out) < 3:
        length = period if closed else t[-1]
        raise ValueError(
            f"spacing_mm {spacing_mm:g} leaves fewer than three stations on the {length:.0f} mm path"
        )
    curves = curves_at(keep, t_out)
    idx = idx[keep]
    tk = t[keep]
    gaps = np.diff(tk)
    if closed:
        gaps = np.append(gaps, period - tk[-1] + tk[0])
    max_gap = float(gaps.max()) if gaps.size else 0.0
    support = _support(t_out, tk, period)
    root = curves[:, root_index]
    tan = np.gradient(root, t_out, axis=0)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    mouth_mid = 0.5 * (curves[:, 0] + curves[:, -1])
    a = mouth_mid - root
    a -= (a * tan).sum(1, keepdims=True) * tan
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    mouth = curves[:, -1] - curves[:, 0]
    width = np.linalg.norm(mouth, axis=1)
    depth = np.linalg.norm(np.cross(mouth, root - curves[:, 0]), axis=1) / np.maximum(width, 1e-12)
    used = np.zeros(n, bool)
    used[idx] = True
    return SeamPath(
        s=t_out,
        points=curves,
        tangent=tan,
        approach=a,
        width=width,
        depth=depth,
        used=used,
        closed=closed,
        max_gap_mm=max_gap,
        support_mm=support,
    )


def _support(t_out: np.ndarray, tk: np.ndarray, period: float | None) -> np.ndarray:
    """Distance (arc length) from each station to the nearest of the sorted profile positions
    ``tk``; around the loop when ``period`` is given."""
    j = np.clip(np.searchsorted(tk, t_out), 1, len(tk) - 1)
    d = np.minimum(np.abs(t_out - tk[j - 1]), np.abs(tk[j] - t_out))
    if period is not None:
        # Across the loop's start: the first profile seen from the end and the last from the start.
        d = np.minimum(d, np.abs(t_out - (tk[0] + period)))
        d = np.minimum(d, np.abs(t_out - (tk[-1] - period)))
    return d


def path_deviation(path: SeamPath, reference: np.ndarray, point: int = 2) -> dict[str, float]:
    """Distance from reference world points (N, 3) of one feature point to the fitted curve of that
    point (nearest resampled station, refined on the segment), mm: ``rms_mm``, ``p95_mm``, ``max_mm``."""
    ref = np.asarray(reference, float)
    ref = ref[np.isfinite(ref).all(1)]
    c = path.points[:, point]
    a, b = c[:-1], c[1:]
    if path.closed:
        a, b = np.vstack([a, c[-1:]]), np.vstack([b, c[:1]])
    ab = b - a
    d = np.empty(len(ref))
    for lo in range(0, len(ref), 256):  # (chunk, S) distance matrix, bounded memory
        r = ref[lo : lo + 256, None, :]
        tt = np.clip(((r - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
        d[lo : lo + 256] = np.linalg.norm(r - (a + tt[..., None] * ab), axis=-1).min(axis=1)
    return {
        "rms_mm": float(np.sqrt(np.mean(d**2))),
        "p95_mm": float(np.percentile(d, 95)),
        "max_mm": float(d.max()),
    }
