"""Constructed grooves with exactly known feature points, scanned with the exact 2D scanner.

``tjoint_groove`` follows the cross-section recipe of ``docs/reference/tjoint_geometry.md`` §7 (leg
ellipse arc, brace root face, bevel, outer wall, circular root bead); ``vgroove_groove`` a single-V
butt joint. Both return the profile, the true points (K, 2) and the polyline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from weldgroove.simulate.profile2d import scan_polyline


@dataclass(frozen=True)
class Groove:
    profile: np.ndarray  # (M, 2)
    truth: np.ndarray  # (5, 2)
    vertices: np.ndarray  # (V, 2) sensor frame
    labels: np.ndarray  # (M,) edge index hit


def _arc(p0, p1, sagitta, side, n=80):
    """Points of the circular arc from p0 to p1 bulging by ``sagitta`` towards ``side`` (unit)."""
    p0 = np.asarray(p0, float)
    p1 = np.asarray(p1, float)
    if abs(sagitta) < 1e-9:
        return np.linspace(p0, p1, n), 0.5 * (p0 + p1)
    chord = p1 - p0
    w = np.linalg.norm(chord)
    nrm = np.array([-chord[1], chord[0]]) / w
    if nrm @ side < 0:
        nrm = -nrm
    r = (w**2 / 4 + sagitta**2) / (2 * sagitta)
    centre = 0.5 * (p0 + p1) - (r - sagitta) * nrm
    a0 = np.arctan2(*(p0 - centre)[::-1])
    a1 = np.arctan2(*(p1 - centre)[::-1])
    am = np.arctan2(*(0.5 * (p0 + p1) + sagitta * nrm - centre)[::-1])
    # go from a0 to a1 through am
    d1 = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    dm = (am - a0 + np.pi) % (2 * np.pi) - np.pi
    if np.sign(d1) != np.sign(dm) or abs(dm) > abs(d1):
        d1 = d1 - np.sign(d1) * 2 * np.pi
    t = a0 + np.linspace(0, d1, n)
    return centre + abs(r) * np.c_[np.cos(t), np.sin(t)], centre + abs(r) * np.array(
        [np.cos(a0 + d1 / 2), np.sin(a0 + d1 / 2)]
    )


def _fillet(prev, corner, nxt, rho, n=20):
    """Arc of radius rho tangent to the edges prev→corner and corner→nxt (replaces the corner)."""
    a = (prev - corner) / np.linalg.norm(prev - corner)
    b = (nxt - corner) / np.linalg.norm(nxt - corner)
    half = 0.5 * np.arccos(np.clip(a @ b, -1, 1))
    t = rho / np.tan(half)
    bis = (a + b) / np.linalg.norm(a + b)
    centre = corner + bis * rho / np.sin(half)
    ta = corner + a * t
    tb = corner + b * t
    a0 = np.arctan2(*(ta - centre)[::-1])
    a1 = np.arctan2(*(tb - centre)[::-1])
    d = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    ang = a0 + np.linspace(0, d, n)
    return centre + rho * np.c_[np.cos(ang), np.sin(ang)]


def tjoint_groove(
    psi=100.0,
    phi_g=45.0,
    t_b=12.0,
    f=1.0,
    g=3.0,
    lam=3.0,
    w_r=6.0,
    e_r=0.8,
    R=600.0,
    c=1.0,
    rho_edge=0.0,
    z0=250.0,
    tilt=0.0,
    spec=None,
) -> Groove:
    """A T-joint groove section (recipe §7) seen along the wedge bisector (tilted by ``tilt`` deg)."""
    psi_r, phg = np.radians(psi), np.radians(phi_g)

    def leg(s):
        s = np.asarray(s, float)
        return np.stack([s, -R + np.sqrt(R**2 - c**2 * s**2)], axis=-1)

    n_w = np.array([np.sin(psi_r), -np.cos(psi_r)])
    d_g = np.array([np.cos(phg), np.sin(phg)])
    d_w = np.array([np.cos(psi_r), np.sin(psi_r)])
    o_f = np.array([0.0, g]) + f * n_w
    l_b = (t_b - f) / np.sin(psi_r - phg)
    w = o_f + l_b * d_g
    b_r = o_f + lam * d_g
    lo, hi = b_r[0], b_r[0] + w_r + 1
    for _ in range(200):  # |leg(s) - B_r| = w_r
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.linalg.norm(leg(mid) - b_r) < w_r else (lo, mid)
    s_c = 0.5 * (lo + hi)
    c_r = leg(s_c)
    # P5: the outer-wall line through W meets the leg: w + t d_w = leg(s)
    lo, hi = s_c, w[0] + 40
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        t = (mid - w[0]) / d_w[0]
        above = w[1] + t * d_w[1] - leg(mid)[1]
        lo, hi = (mid, hi) if above > 0 else (lo, mid)
    p5 = leg(0.5 * (lo + hi))
    bis = np.array([np.cos(phg / 2), np.sin(phg / 2)])
    bead, p3 = _arc(b_r, c_r, e_r, bis)
    leg_pts = leg(np.linspace(s_c, s_c + 90, 400))
    top = w + 90 * d_w
    if rho_edge > 0:
        edge = _fillet(top, w, b_r, rho_edge)
        brace = np.r_[top[None], edge]
    else:
        brace = np.r_[top[None], w[None]]
    poly = np.r_[brace, bead, leg_pts[1:]]
    truth = np.array([w, b_r, p3, c_r, p5])
    # Sensor frame: look along the (tilted) bisector, brace on -x.
    view = -np.array([np.cos(phg / 2 + np.radians(tilt)), np.sin(phg / 2 + np.radians(tilt))])
    xh = np.array([-view[1], view[0]])
    if xh[0] < 0:
        xh = -xh
    origin = 0.5 * (b_r + c_r)

    def to_sensor(p):
        q = np.asarray(p) - origin
        return np.stack([q @ xh, z0 + q @ view], axis=-1)

    v = to_sensor(poly)
    profile, labels = scan_polyline(v, spec)
    return Groove(profile=profile, truth=to_sensor(truth), vertices=v, labels=labels)


def vgroove_groove(
    half_angle=30.0,
    depth=10.0,
    root_width=4.0,
    e_r=0.5,
    surface_slope=0.0,
    z0=250.0,
    x0=0.0,
    rho_edge=0.0,
    spec=None,
) -> Groove:
    """A single-V butt groove with a root bead (root_width 0: open V, P2 = P3 = P4)."""
    t = np.tan(np.radians(half_angle))
    zb = z0
    zt = z0 - depth
    p2 = np.array([x0 - root_width / 2, zb])
    p4 = np.array([x0 + root_width / 2, zb])
    p1 = np.array([p2[0] - depth * t, zt])
    p5 = np.array([p4[0] + depth * t, zt])
    far_l = p1 + np.array([-80.0, 80.0 * surface_slope])
    far_r = p5 + np.array([80.0, -80.0 * surface_slope])
    if root_width > 0:
        bead, p3 = _arc(p2, p4, e_r, np.array([0.0, -1.0]))
    else:
        bead, p3 = p2[None], p2
    left = [far_l[None]]
    right = [far_r[None]]
    if rho_edge > 0:
        left.append(_fillet(far_l, p1, p2, rho_edge))
        right.insert(0, _fillet(p4, p5, far_r, rho_edge))
    else:
        left.append(p1[None])
        right.insert(0, p5[None])
    poly = np.r_[np.concatenate(left), bead, np.concatenate(right)]
    profile, labels = scan_polyline(poly, spec)
    return Groove(
        profile=profile, truth=np.array([p1, p2, p3, p4, p5]), vertices=poly, labels=labels
    )


@pytest.fixture(scope="session")
def make_tjoint():
    return tjoint_groove


@pytest.fixture(scope="session")
def make_vgroove():
    return vgroove_groove


class PerturbedTruth:
    """An initial estimator for tests: the true points of known profiles plus a seeded offset.

    ``predict`` matches each incoming profile (after the extractor's preprocessing, so mirrored
    ones too) against the registered profiles; an unknown profile gets ``default``.
    """

    groove_type = "tjoint"
    point_names = ("P1", "P2", "P3", "P4", "P5")

    def __init__(self, amp_mm=1.0, seed=0, default=None, groove_type="tjoint"):
        self.amp = amp_mm
        self.seed = seed
        self.groove_type = groove_type
        self.default = default
        self._known = []

    def add(self, profile, truth, mirror=False):
        p = np.array(profile, dtype=float)
        p[~np.isfinite(p).all(axis=1)] = np.nan
        t = np.array(truth, dtype=float)
        if mirror:
            p = p[::-1].copy()
            p[:, 0] = -p[:, 0]
            t = t.copy()
            t[:, 0] = -t[:, 0]
        self._known.append((np.nan_to_num(p, nan=-1e9), t))
        return self

    def predict(self, profiles):
        profiles = np.asarray(profiles, dtype=float)
        out = np.empty((len(profiles), 5, 2))
        for i, p in enumerate(profiles):
            key = np.nan_to_num(p, nan=-1e9)
            for j, (q, t) in enumerate(self._known):
                if q.shape == key.shape and np.array_equal(q, key):
                    rng = np.random.default_rng([self.seed, j])
                    out[i] = t + rng.uniform(-self.amp, self.amp, t.shape)
                    break
            else:
                if self.default is None:
                    # Something plausible: five valid points spread along the profile.
                    v = p[np.isfinite(p).all(axis=1)]
                    if len(v) < 5:
                        out[i] = np.nan
                    else:
                        out[i] = v[np.linspace(0, len(v) - 1, 5).astype(int)]
                else:
                    out[i] = self.default
        return out


@pytest.fixture(scope="session")
def oracle():
    return PerturbedTruth
