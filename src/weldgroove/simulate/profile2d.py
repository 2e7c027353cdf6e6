"""Scan a 2D polyline with the scanner's fan: clean profiles of known geometry.

This is the exact, dependency-free path for prismatic grooves and for tests ("known geometry in,
known corners out"). The 3D Embree ray caster (``raycast.py``) is what datasets use.
"""

from __future__ import annotations

import numpy as np

from ..sensor import ScannerSpec


def scan_polyline(
    vertices: np.ndarray,
    spec: ScannerSpec | None = None,
    edge_labels: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """First hits of the scanner's laser fan on a polyline in the laser plane.

    Parameters
    ----------
    vertices : ndarray, shape (V, 2)
        Polyline [x, z] in the sensor frame, mm.
    spec : ScannerSpec, optional
        The scanner (default scanCONTROL 2610-100).
    edge_labels : ndarray of int, shape (V - 1,), optional
        A label per edge (e.g. segment index); returned per column for the edge that was hit.

    Returns
    -------
    profile : ndarray, shape (M, 2)
        [x, z] per column, NaN where the ray misses or the hit is outside the field of view.
    labels : ndarray of int, shape (M,)
        The hit edge's label (or its index if no labels were given), -1 for a miss.

    No camera occlusion is modelled here: a polyline seen from inside the laser plane has none
    except behind overhangs, which this function does not check.
    """
    spec = spec or ScannerSpec()
    v = np.asarray(vertices, float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 2:
        raise ValueError(f"vertices must be (V >= 2, 2), got {v.shape}")
    o = np.array([0.0, spec.fan_origin_z])
    ang = spec.column_angles
    d = np.stack([np.sin(ang), np.cos(ang)], axis=1)  # (M, 2)
    a, b = v[:-1], v[1:]
    e = b - a  # (E, 2)
    w = a - o  # (E, 2)
    # Solve o + t d = a + s e  for every (ray, edge) pair.
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # (M, E)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        s = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
    t = np.where(ok, t, np.inf)
    k = np.argmin(t, axis=1)
    tk = t[np.arange(len(t)), k]
    hit = np.isfinite(tk)
    pts = o + tk[:, None] * d
    pts[~hit] = np.nan
    inside = spec.in_field(pts[:, 0], pts[:, 1])
    pts[~inside] = np.nan
    lab = np.asarray(edge_labels) if edge_labels is not None else np.arange(len(e))
    labels = np.where(hit & inside, lab[k], -1)
    return pts, labels
