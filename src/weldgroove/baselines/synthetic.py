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

    def scan_labelled(self, spec: ScannerSpec | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Clean profile (M, 2) and the polyline edge hit by each column (M,), −1 for a miss."""
        return scan_polyline(self.vertices, spec)


def _rot(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def tjoint_groove(
    psi: float = 100.0,
    groove_angle: float = 45.0,
    wall_thickness: float = 12.0,
    root_gap: float = 1.0,
    root_width: float = 5.0,
    fill: float = 1.0,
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
        Root bead width |P4 − P2|, mm; 0 for no bead (then P2 = P3 = P4 = bevel ∩ leg). Must
        exceed the toe's height above the leg, root_gap + fill·sin(groove_angle).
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
        if root_width <= b_r[1] + 0.1:
            raise ValueError(
                f"root_width {root_width} mm cannot reach the leg from the bevel toe "
                f"{b_r[1]:.2f} mm above it; lower root_gap or fill"
            )
        s4 = _solve_on_leg(
            leg, lambda p: np.linalg.norm(p - b_r) - root_width, float(b_r[0]), leg_length
        )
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


# --------------------------------------------------------------------------------------------
# Injected noise: known corruptions of a clean profile, with the columns they touched.
# --------------------------------------------------------------------------------------------


def add_roughness(profile: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise of ``sigma`` mm on z (speckle and roughness band); NaN stays NaN."""
    out = np.array(profile, float)
    out[:, 1] += rng.normal(0.0, sigma, len(out))
    return out


def inject_ghost(
    profile: np.ndarray,
    columns: tuple[int, int],
    offset: float,
    slope: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Replace columns ``[c0, c1)`` by a straight ghost run behind the true surface.

    The ghost point of column j is the true point pushed away from the sensor by
    ``offset + slope·(x_j − x_c0)`` mm in z: a short straight run displaced behind the wall, as a
    secondary reflection seen in a glossy wall gives (tjoint_geometry.md §8.2).

    Returns
    -------
    profile : ndarray, shape (M, 2)
    columns : ndarray of int
        The replaced columns that held a valid point.
    """
    out = np.array(profile, float)
    c0, c1 = columns
    cols = np.arange(c0, c1)
    cols = cols[np.isfinite(out[cols]).all(axis=1)]
    if len(cols):
        x0 = out[cols[0], 0]
        out[cols, 1] += offset + slope * (out[cols, 0] - x0)
    return out, cols


def inject_spikes(
    profile: np.ndarray, count: int, rng: np.random.Generator, height: tuple[float, float] = (2, 6)
) -> tuple[np.ndarray, np.ndarray]:
    """Make ``count`` random valid columns (single points or clusters of up to 3) jump in z by a
    random ±``height`` mm, like glints on ground facets.

    Returns
    -------
    profile : ndarray, shape (M, 2)
    columns : ndarray of int
        The columns that were moved, increasing.
    """
    out = np.array(profile, float)
    valid = np.flatnonzero(np.isfinite(out).all(axis=1))
    hit: list[int] = []
    while len(hit) < count and len(valid):
        c = int(rng.choice(valid))
        width = int(rng.integers(1, 4))
        jump = rng.choice([-1.0, 1.0]) * rng.uniform(*height)
        for j in range(c, min(c + width, len(out))):
            if np.isfinite(out[j]).all() and j not in hit:
                out[j, 1] += jump
                hit.append(j)
    return out, np.array(sorted(hit[:count] if len(hit) > count else hit), dtype=int)


def random_groove(groove_type: str, rng: np.random.Generator) -> KnownGroove:
    """A random groove of the kind the tests and the benchmark fall back to.

    T-joint: ψ ∈ [90, 125]°, φ_g ∈ [40, 60]°, root width 3–8 mm, straight leg or a leg of radius
    300–600 mm, tilt ±8°. V-groove: bevel 25–35°, depth 8–14 mm, root width 0 (open V) or 2–8 mm,
    tilt ±10°. The root lies at x ∈ [−10, 10] mm, z ∈ [200, 300] mm.
    """
    offset = (float(rng.uniform(-10, 10)), float(rng.uniform(200, 300)))
    if groove_type == "tjoint":
        radius = None if rng.random() < 0.5 else float(rng.uniform(300, 600))
        return tjoint_groove(
            psi=float(rng.uniform(90, 125)),
            groove_angle=float(rng.uniform(40, 60)),
            root_width=float(rng.uniform(3, 8)),
            leg_radius=radius,
            tilt=float(rng.uniform(-8, 8)),
            offset=offset,
        )
    if groove_type == "vgroove":
        width = 0.0 if rng.random() < 0.2 else float(rng.uniform(2, 8))
        return vgroove(
            bevel_angle=float(rng.uniform(25, 35)),
            depth=float(rng.uniform(8, 14)),
            root_width=width,
            tilt=float(rng.uniform(-10, 10)),
            offset=offset,
        )
    raise ValueError(f"unknown groove type {groove_type!r}; known: tjoint, vgroove")


def corrupt(
    profile: np.ndarray,
    labels: np.ndarray,
    rng: np.random.Generator,
    *,
    sigma: float = 0.02,
    ghosts: int = 1,
    spikes: int = 6,
    ghost_share: float = 0.4,
) -> tuple[np.ndarray, np.ndarray]:
    """Roughness, ghost runs and spikes on a clean profile.

    Each ghost covers a random stretch of ``ghost_share`` of one randomly chosen polyline edge with
    at least 30 columns, pushed 1–3 mm behind it with a slope of ±0.3.

    Parameters
    ----------
    profile : ndarray, shape (M, 2)
    labels : ndarray of int, shape (M,)
        Edge per column, as :meth:`KnownGroove.scan_labelled` returns.
    rng : numpy.random.Generator

    Returns
    -------
    profile : ndarray, shape (M, 2)
    injected : ndarray of int
        Columns holding a ghost or spike point.
    """
    out = add_roughness(profile, sigma, rng) if sigma > 0 else np.array(profile, float)
    injected: list[np.ndarray] = []
    edges, counts = np.unique(labels[labels >= 0], return_counts=True)
    long_edges = edges[counts >= 30]
    for _ in range(ghosts if len(long_edges) else 0):
        e = int(rng.choice(long_edges))
        cols = np.flatnonzero(labels == e)
        span = max(int(ghost_share * len(cols)), 15)
        c0 = int(cols[0] + rng.integers(0, len(cols) - span + 1))
        out, g = inject_ghost(
            out, (c0, c0 + span), float(rng.uniform(1, 3)), float(rng.uniform(-0.3, 0.3))
        )
        injected.append(g)
    if spikes:
        out, s = inject_spikes(out, spikes, rng)
        injected.append(s)
    cols = np.unique(np.concatenate(injected)) if injected else np.zeros(0, dtype=int)
    return out, cols
