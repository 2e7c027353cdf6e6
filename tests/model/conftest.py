"""Fixtures of the network tests: clean profiles of known V-groove-like geometry.

The profiles are exact scans (``simulate.profile2d.scan_polyline``) of random polylines, so the
five labels are known exactly; they stand in for simulator datasets where a test must not depend
on the simulator.
"""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.simulate.profile2d import scan_polyline


def synthetic_grooves(
    n: int, rng: np.random.Generator, m: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Scans of random V-grooves with a root bead, the labels P1…P5 exactly known.

    Returns
    -------
    profiles : ndarray of float32, shape (N, 640, 2)
    labels : ndarray of float32, shape (N, 5, 2)
    """
    from weldgroove.sensor import ScannerSpec

    spec = ScannerSpec() if m is None else ScannerSpec(n_points=m)
    profiles = np.empty((n, spec.n_points, 2), dtype=np.float32)
    labels = np.empty((n, 5, 2), dtype=np.float32)
    for i in range(n):
        z0 = rng.uniform(220, 280)
        xc = rng.uniform(-8, 8)
        half_top = rng.uniform(8, 16)
        depth = rng.uniform(6, 14)
        half_root = rng.uniform(1.5, 4)
        bead = rng.uniform(-1.0, 1.5)
        tilt = np.radians(rng.uniform(-8, 8))
        p1 = [xc - half_top, z0]
        p2 = [xc - half_root, z0 + depth]
        p3 = [xc, z0 + depth - bead]
        p4 = [xc + half_root, z0 + depth]
        p5 = [xc + half_top, z0]
        v = np.array([[xc - 200, z0], p1, p2, p3, p4, p5, [xc + 200, z0]], dtype=float)
        c = np.array([xc, z0])
        rot = np.array([[np.cos(tilt), -np.sin(tilt)], [np.sin(tilt), np.cos(tilt)]])
        v = c + (v - c) @ rot.T
        prof, _ = scan_polyline(v, spec)
        profiles[i] = prof
        labels[i] = v[1:6]
    return profiles, labels


@pytest.fixture(scope="session")
def grooves() -> tuple[np.ndarray, np.ndarray]:
    """400 synthetic V-groove profiles (640 points) and their labels, seed 7."""
    return synthetic_grooves(400, np.random.default_rng(7))


@pytest.fixture(scope="session")
def make_grooves():
    """The generator itself: ``make_grooves(n, rng, m=None)``."""
    return synthetic_grooves
