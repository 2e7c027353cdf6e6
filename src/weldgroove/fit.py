"""Small geometric fits shared by corner correction and the baselines.

Plain numpy, vectorised over points. Everything is in the 2D sensor frame [x, z], mm. These are
the reference implementations; hot loops may compile their own copies (see ``correct.py``), and the
tests check that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Line:
    """A total-least-squares line: centroid ``m``, unit direction ``u`` (x-component ≥ 0), unit
    normal ``n`` (n·ẑ ≥ 0, pointing away from the sensor), residual ``rms`` (mm) and support ``n_pts``."""

    m: np.ndarray
    u: np.ndarray
    n: np.ndarray
    rms: float
    n_pts: int

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Unsigned perpendicular distance of points ``p`` (…, 2) to the line, mm."""
        return np.abs((np.asarray(p) - self.m) @ self.n)

    def project(self, p: np.ndarray) -> np.ndarray:
        """Orthogonal projection of points ``p`` (…, 2) onto the line."""
        p = np.asarray(p, float)
        return self.m + ((p - self.m) @ self.u)[..., None] * self.u


@dataclass(frozen=True)
class Circle:
    """A circle fit: centre ``c`` (2,), radius ``r`` (mm), residual ``rms`` (mm), support ``n_pts``."""

    c: np.ndarray
    r: float
    rms: float
    n_pts: int

    def distance(self, p: np.ndarray) -> np.ndarray:
        return np.abs(np.linalg.norm(np.asarray(p) - self.c, axis=-1) - self.r)


def fit_line(points: np.ndarray) -> Line:
    """Total-least-squares line through ``points`` (N, 2), N ≥ 2.

    >>> import numpy as np
    >>> ln = fit_line(np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 3.0]]))
    >>> bool(np.allclose(ln.u, np.array([1, 1]) / np.sqrt(2)))
    True
    """
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError(f"fit_line needs an (N >= 2, 2) array, got shape {p.shape}")
    m = p.mean(axis=0)
    d = p - m
    sxx, szz, sxz = (d[:, 0] ** 2).sum(), (d[:, 1] ** 2).sum(), (d[:, 0] * d[:, 1]).sum()
    # Closed-form principal direction of the 2x2 scatter matrix.
    theta = 0.5 * np.arctan2(2 * sxz, sxx - szz)
    u = np.array([np.cos(theta), np.sin(theta)])
    if u[0] < 0:
        u = -u
    n = np.array([-u[1], u[0]])
    if n[1] < 0:
        n = -n
    lam_min = max(0.0, 0.5 * (sxx + szz) - np.hypot(0.5 * (sxx - szz), sxz))
    return Line(m=m, u=u, n=n, rms=float(np.sqrt(lam_min / len(p))), n_pts=len(p))


def fit_circle(points: np.ndarray) -> Circle:
    """Least-squares circle through ``points`` (N, 2), N ≥ 3: algebraic (Kåsa) fit, then Gauss–Newton
    on the geometric distance. Raises ``ValueError`` for collinear points."""
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ValueError(f"fit_circle needs an (N >= 3, 2) array, got shape {p.shape}")
    m = p.mean(axis=0)
    q = p - m  # centre for conditioning
    ext = float(np.abs(q).max())
    if ext == 0 or fit_line(p).rms <= 1e-9 * ext:
        raise ValueError("fit_circle: points are collinear")
    a = np.column_stack([q, np.ones(len(q))])
    b = (q**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:2] / 2
    r2 = sol[2] + c @ c
    if not np.isfinite(r2) or r2 <= 0:
        raise ValueError("fit_circle: points are collinear")
    r = np.sqrt(r2)
    for _ in range(5):
        d = q - c
        dist = np.linalg.norm(d, axis=1)
        if np.any(dist == 0):
            break
        jac = np.column_stack([-d / dist[:, None], -np.ones(len(q))])
        res = dist - r
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
        if np.abs(step).max() < 1e-9:
            break
    res = np.linalg.norm(q - c, axis=1) - r
    return Circle(c=c + m, r=float(abs(r)), rms=float(np.sqrt(np.mean(res**2))), n_pts=len(p))


def intersect_lines(a: Line, b: Line, min_sin: float = 0.0) -> np.ndarray | None:
    """Intersection point of two lines, or None if |sin(angle)| ≤ ``min_sin`` (near parallel)."""
    cross = a.u[0] * b.u[1] - a.u[1] * b.u[0]
    if abs(cross) <= max(min_sin, 1e-12):
        return None
    d = b.m - a.m
    s = (d[0] * b.u[1] - d[1] * b.u[0]) / cross
    return a.m + s * a.u


def intersect_line_circle(line: Line, circle: Circle, near: np.ndarray) -> np.ndarray | None:
    """The intersection of ``line`` and ``circle`` nearest to ``near``; None if they miss."""
    f = line.m - circle.c
    bq = f @ line.u
    cq = f @ f - circle.r**2
    disc = bq * bq - cq
    if disc < 0:
        return None
    sq = np.sqrt(disc)
    cands = np.stack([line.m + (-bq - sq) * line.u, line.m + (-bq + sq) * line.u])
    return cands[np.argmin(np.linalg.norm(cands - np.asarray(near, float), axis=1))]


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``p`` (N, 2) to the segment a–b, with the three cases of the RANSAC
    reference (beyond a, beyond b, foot inside)."""
    p = np.asarray(p, float)
    ab = np.asarray(b, float) - np.asarray(a, float)
    denom = float(ab @ ab)
    if denom == 0:
        return np.linalg.norm(p - a, axis=-1)
    t = np.clip(((p - a) @ ab) / denom, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)
