"""Known groove geometry for tests and benchmarks: piecewise-linear grooves in the sensor frame.

Each builder returns the polyline (for :func:`weldgroove.simulate.profile2d.scan_polyline`) and the
exact feature points P1…P5 of :mod:`weldgroove.grooves`. The section recipe follows
``tjoint_geometry.md`` §7 without toe radii, root face or bead sagitta, so every corner is sharp
and the true corners are known exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sensor import ScannerSpec
from ..simulate.profile2d import scan_polyline


@dataclass(frozen=True)
class KnownGroove:
    """A groove polyline and its true feature points.

    Attributes
    ----------
    vertices : ndarray, shape (V, 2)
        Polyline [x, z], sensor frame, mm, from −x to +x.
    points : ndarray, shape (5, 2)
        True P1…P5, sensor frame, mm.
    groove_type : str
        ``"tjoint"`` or ``"vgroove"``.
    """

    vertices: np.ndarray
    points: np.ndarray
    groove_type: str

    def scan(self, spec: ScannerSpec | None = None) -> np.ndarray:
        """Exact clean profile (M, 2) of the polyline."""
        return scan_polyline(self.vertices, spec)[0]


def _rot(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def tjoint_groove(
    psi: float = 100.0,
    groove_angle: float = 45.0,
    wall_thickness: float = 12.0,
    root_gap: float = 2.0,
    root_width: float = 5.0,
    fill: float = 2.0,
    leg_radius: float | None = None,
    leg_length: float = 30.0,
    wall_length: float = 15.0,
    tilt: float = 0.0,
    offset: tuple[float, float] = (0.0, 250.0),
) -> KnownGroove:
    """A stub-joint groove section (tjoint_geometry.md §7), scanned along the wedge bisector.

    Parameters
    ----------
    psi : float
        Local dihedral angle ψ between brace outer wall and leg surface, degrees.
    groove_angle : float
        Included angle φ_g between bevel face and leg surface, degrees (< ψ).
    wall_thickness : float
        Brace wall thickness t_b, mm (fixes the bevel length).
    root_gap : float
        Gap g between the brace's inner-wall corner and the leg, mm.
    root_width : float
        Root bead width |P4 − P2|, mm; 0 for no bead (then P2 = P3 = P4 = bevel ∩ leg).
    fill : float
        Distance of the bead's brace-side toe from the brace corner along the bevel, mm.
    leg_radius : float, optional
        Radius of the leg section near the root, mm (a circular arc bending away from the sensor);
        None for a straight leg.
    leg_length, wall_length : float
        Extent of the leg and the brace wall in the section, mm.
    tilt : float
        Extra rotation of the section about the root in the sensor frame, degrees.
    offset : (float, float)
        Sensor-frame position [x, z] of the root (the bevel ∩ leg apex), mm.
    """

    # Section frame: s along the leg (away from the brace), h along the leg normal.
    def leg(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, float)
        h = np.zeros_like(s) if leg_radius is None else -leg_radius + np.sqrt(leg_radius**2 - s**2)
        return np.stack([s, h], axis=-1)

    d_g = np.array([np.cos(np.radians(groove_angle)), np.sin(np.radians(groove_angle))])
    d_w = np.array([np.cos(np.radians(psi)), np.sin(np.radians(psi))])
    o_b = np.array([0.0, root_gap])
    w = o_b + wall_thickness / np.sin(np.radians(psi - groove_angle)) * d_g  # P1
    wall_end = w + wall_length * d_w
    # P5: the outer-wall line through W meets the leg (bisection on the leg parameter).
    s5 = _solve_on_leg(leg, lambda p: _side(p, w, d_w), 0.0, leg_length)
    p5 = leg(s5)
    if root_width > 0:
        b_r = o_b + fill * d_g  # P2
        s4 = _solve_on_leg(leg, lambda p: np.linalg.norm(p - b_r) - root_width, 0.0, leg_length)
        c_r = leg(s4)  # P4
        inner = [b_r, c_r]
        p2, p4 = b_r, c_r
    else:
        s4 = _solve_on_leg(leg, lambda p: _side(p, o_b, d_g), -5.0, leg_length)
        apex = leg(s4)
        inner = [apex]
        p2 = p4 = apex
    s_leg = np.linspace(s4, leg_length, 2 if leg_radius is None else 400)[1:]
    poly = np.vstack([wall_end, w, *inner, leg(s_leg)])
    pts = np.stack([w, p2, 0.5 * (p2 + p4), p4, p5])
    # Sensor frame: the wedge bisector points at the sensor (−z), the brace lies on −x.
    bis = np.radians(0.5 * groove_angle)
    m = _rot(tilt) @ _rot(-90.0 - np.degrees(bis))  # bisector (cos, sin)(φ_g/2) -> (0, -1)
    apex0 = leg(_solve_on_leg(leg, lambda p: _side(p, o_b, d_g), -5.0, leg_length))
    xf = lambda p: (np.asarray(p) - apex0) @ m.T + np.asarray(offset)  # noqa: E731
    poly, pts = xf(poly), xf(pts)
    if poly[0, 0] > poly[-1, 0]:  # keep the brace on −x
        mir = np.array([-1.0, 1.0])
        c = np.array([offset[0], 0.0])
        poly, pts = (poly - c) * mir + c, (pts - c) * mir + c
    return KnownGroove(poly, pts, "tjoint")


def _side(p: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Signed distance of p from the line origin + t·direction."""
    d = p - origin
    return float(d[0] * direction[1] - d[1] * direction[0])


def _solve_on_leg(leg, f, lo: float, hi: float) -> float:
    """Root of f(leg(s)) for s in [lo, hi] by bisection (f changes sign on the interval)."""
    flo = f(leg(lo))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(leg(mid))
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def vgroove(
    bevel_angle: float = 30.0,
    depth: float = 10.0,
    root_width: float = 4.0,
    surface_length: float = 15.0,
    tilt: float = 0.0,
    offset: tuple[float, float] = (0.0, 250.0),
) -> KnownGroove:
    """A single-V butt-joint groove with a flat root bead (or an open V with ``root_width=0``).

    Parameters
    ----------
    bevel_angle : float
        Angle of each bevel face from the plate normal, degrees (half the included angle).
    depth : float
        Depth of the root below the plate surfaces, mm.
    root_width : float
        Width of the root bead |P4 − P2|, mm; 0 for an open V (P2 = P3 = P4 = the apex).
    surface_length : float
        Extent of each plate surface beyond the groove edge, mm.
    tilt : float
        Rotation of the section about the root in the sensor frame, degrees.
    offset : (float, float)
        Sensor-frame position of the root centre, mm.
    """
    half_top = 0.5 * root_width + depth * np.tan(np.radians(bevel_angle))
    p1 = np.array([-half_top, -depth])
    p5 = np.array([half_top, -depth])
    p2 = np.array([-0.5 * root_width, 0.0])
    p4 = np.array([0.5 * root_width, 0.0])
    inner = [p2, p4] if root_width > 0 else [p2]
    ext = np.array([surface_length, 0.0])
    poly = np.vstack([p1 - ext, p1, *inner, p5, p5 + ext])
    pts = np.stack([p1, p2, 0.5 * (p2 + p4), p4, p5])
    m = _rot(tilt)
    xf = lambda p: np.asarray(p) @ m.T + np.asarray(offset)  # noqa: E731
    return KnownGroove(xf(poly), xf(pts), "vgroove")
