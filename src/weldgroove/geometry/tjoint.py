"""Tubular T/Y joint: saddle curve, dihedral angle, section frames and the prepared groove.

Frames and formulas follow ``docs/reference/tjoint_geometry.md`` §1–§7. The chord (leg) axis is
world x, the leg surface y² + z² = R², the brace on the +z side with axis
a = (cos θ, 0, sin θ) through (0, e, 0). φ is the brace circumferential angle from the heel crown
(φ = 0, acute side, ψ = θ) through the saddle (φ = ±90°) to the toe crown (φ = 180°).

The groove at angle φ is built in the normal section plane Π(φ) of the (outer) saddle curve, with
2D coordinates (s, h): origin at the saddle point P(φ) on both outer surfaces, s along u_c (on the
leg surface, away from the brace), h along the leg's outward normal n_c. The leg is the exact
ellipse arc h = −R + sqrt(R² − c²s²); the brace outer wall is the exact brace cylinder. The brace
inner wall is *not* the r − t_b cylinder: it is the straight line in Π parallel to the outer wall's
tangent at the saddle point P(φ), offset by t_b into the brace (the tangent plane of the outer wall
moved inwards). It fixes only the brace root O_b (where that line is the root gap g above the leg)
and is hidden under the bead, so it never reaches a profile. At the crowns and, for a T joint, at the
saddle it coincides with the inner cylinder; elsewhere it departs from it as the outer wall curves
away from its tangent in Π (e.g. O_b is ≈ 3 mm off the r − t_b cylinder at R = 300, r = 270,
θ = 60°, t_b = 40, φ = 85°). Units: mm and degrees in the public API.

Limits (refused with a ValueError that names the values): a brace too close in size to the leg for
its wall thickness (:func:`saddle_fold_margin`: near the saddle the sections would fold back) and a
``min_wall_angle`` that the joint's smallest dihedral angle cannot honour
(:func:`max_wall_angle`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bead import bead_section

__all__ = [
    "MIN_FOLD_MARGIN",
    "GroovePrep",
    "SectionFrame",
    "TJointSections",
    "TJointSpec",
    "brace_normal",
    "dihedral_angle",
    "groove_angle_for",
    "leg_normal",
    "max_wall_angle",
    "saddle_fold_margin",
    "saddle_point",
    "saddle_tangent",
    "section_frame",
    "section_index",
    "tjoint_sections",
]


@dataclass(frozen=True)
class TJointSpec:
    """A tubular T/Y joint.

    Parameters
    ----------
    R : float
        Leg (chord) outer radius, mm.
    r : float
        Brace outer radius, mm (β = r/R ≤ 1).
    theta : float
        Angle between brace axis and leg axis, degrees (90 = T joint, < 90 = Y joint).
    t_b : float
        Brace wall thickness, mm.
    e : float
        Out-of-plane eccentricity of the brace axis, mm (|e| + r < R).

    A joint whose brace wall would fold the normal sections near the saddle is refused:
    :func:`saddle_fold_margin` (with no root gap) must be at least :data:`MIN_FOLD_MARGIN`, which
    bounds β = r/R from above for a given t_b/R (β ≤ 0.942 for R = 300, t_b = 40; ≤ 0.984 for
    R = 300, t_b = 12 or R = 1000, t_b = 40).
    """

    R: float = 600.0
    r: float = 300.0
    theta: float = 90.0
    t_b: float = 20.0
    e: float = 0.0

    def __post_init__(self) -> None:
        if not (self.R > 0 and self.r > 0):
            raise ValueError(f"radii must be positive, got R={self.R}, r={self.r}")
        if abs(self.e) + self.r >= self.R:
            raise ValueError(
                f"need |e| + r < R for a saddle curve on the leg, got e={self.e}, r={self.r}, R={self.R}"
            )
        if not (15.0 <= self.theta <= 90.0):
            raise ValueError(f"theta must be in [15, 90] degrees, got {self.theta}")
        if not (0 < self.t_b < 0.5 * self.r):
            raise ValueError(f"brace wall t_b must be in (0, r/2), got {self.t_b} for r={self.r}")
        _check_fold(self, 0.0)

    @property
    def beta(self) -> float:
        """Diameter ratio r/R."""
        return self.r / self.R

    @property
    def brace_axis(self) -> np.ndarray:
        """Unit brace axis a, pointing away from the leg."""
        th = np.radians(self.theta)
        return np.array([np.cos(th), 0.0, np.sin(th)])

    @property
    def brace_basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(e1, e2): the brace cross-section basis of tjoint_geometry.md §1."""
        th = np.radians(self.theta)
        return np.array([np.sin(th), 0.0, -np.cos(th)]), np.array([0.0, 1.0, 0.0])


# --- saddle curve and normals (§2) ----------------------------------------------------------------


def saddle_point(spec: TJointSpec, phi: np.ndarray, radius: float | None = None) -> np.ndarray:
    """Points P(φ) of the brace/leg intersection curve.

    Parameters
    ----------
    spec : TJointSpec
    phi : array_like
        Brace circumferential angle(s), degrees.
    radius : float, optional
        Brace radius to intersect (default the outer radius ``spec.r``).

    Returns
    -------
    ndarray, shape (..., 3)
        World coordinates, mm.
    """
    r = spec.r if radius is None else radius
    ph = np.radians(np.asarray(phi, float))
    th = np.radians(spec.theta)
    y = spec.e + r * np.sin(ph)
    z = np.sqrt(spec.R**2 - y**2)
    x = r * np.cos(ph) / np.sin(th) + z / np.tan(th)
    return np.stack([x, y, z], axis=-1)


def _saddle_derivative(spec: TJointSpec, phi: np.ndarray, radius: float | None = None):
    r = spec.r if radius is None else radius
    ph = np.radians(np.asarray(phi, float))
    th = np.radians(spec.theta)
    y = spec.e + r * np.sin(ph)
    z = np.sqrt(spec.R**2 - y**2)
    dy = r * np.cos(ph)
    dz = -y * dy / z
    dx = -r * np.sin(ph) / np.sin(th) + dz / np.tan(th)
    return np.stack([dx, dy, dz], axis=-1)  # per radian


def saddle_tangent(spec: TJointSpec, phi: np.ndarray, radius: float | None = None) -> np.ndarray:
    """Unit tangent dP/dφ / |dP/dφ| of the saddle curve, shape (..., 3)."""
    d = _saddle_derivative(spec, phi, radius)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def leg_normal(spec: TJointSpec, phi: np.ndarray, radius: float | None = None) -> np.ndarray:
    """Outward unit normal of the leg, n_c = (0, y, z)/R, at P(φ); shape (..., 3)."""
    p = saddle_point(spec, phi, radius)
    n = p.copy()
    n[..., 0] = 0.0
    return n / spec.R


def brace_normal(spec: TJointSpec, phi: np.ndarray) -> np.ndarray:
    """Outward unit normal of the brace, n_b = cos φ·e1 + sin φ·e2; shape (..., 3)."""
    ph = np.radians(np.asarray(phi, float))[..., None]
    e1, e2 = spec.brace_basis
    return np.cos(ph) * e1 + np.sin(ph) * e2


def dihedral_angle(spec: TJointSpec, phi: np.ndarray) -> np.ndarray:
    """Local dihedral angle ψ(φ) between brace outer wall and leg surface, degrees (§4).

    cos ψ = (z·cos θ·cos φ − y·sin φ)/R with (y, z) of P(φ).

    >>> spec = TJointSpec(R=600, r=300, theta=45, t_b=20)
    >>> [round(float(v), 1) for v in dihedral_angle(spec, [0, 45, 90, 135, 180])]
    [45.0, 77.4, 120.0, 135.9, 135.0]
    """
    ph = np.radians(np.asarray(phi, float))
    th = np.radians(spec.theta)
    p = saddle_point(spec, phi)
    cos_psi = (p[..., 2] * np.cos(th) * np.cos(ph) - p[..., 1] * np.sin(ph)) / spec.R
    return np.degrees(np.arccos(np.clip(cos_psi, -1.0, 1.0)))


#: Least :func:`saddle_fold_margin` of a joint (with its root gap) that is simulated: near the
#: saddle the groove root must still move along the seam at a tenth of the outer saddle curve's
#: speed. Below zero the swept sections fold back and the labels are wrong (measured: 0.4–2.2 mm
#: off their own section at fold margin −0.05; exact at 0.00 and above).
MIN_FOLD_MARGIN = 0.1


def _fold(R, r, t_b, e=0.0, root_gap=0.0):
    """(margin, s_b, ρ) of :func:`saddle_fold_margin`, broadcast over the arguments."""
    R, r, t_b, e, g = np.broadcast_arrays(*(np.asarray(v, float) for v in (R, r, t_b, e, root_gap)))
    y_s = np.abs(e) + r
    b = y_s / R
    with np.errstate(invalid="ignore", divide="ignore"):
        ca = np.sqrt(1.0 - b * b)
        z_b = np.sqrt((R + g) ** 2 - (y_s - t_b) ** 2)
        s_b = -t_b * ca - b * (z_b - R * ca)
        rho = r * ca
        margin = 1.0 + s_b / rho
    margin = np.where(np.isfinite(margin) & (b < 1), margin, -np.inf)
    return margin, s_b, rho


def saddle_fold_margin(R, r, t_b, e=0.0, root_gap=0.0) -> np.ndarray:
    """How far the normal sections of a joint are from folding back near the saddle (1 = not at
    all, ≤ 0 = folded); scalars or arrays (broadcast).

    The groove is built in the normal sections Π(φ) of the *outer* saddle curve. A point at
    s (along u_c; s < 0 towards the brace) moves along the seam at 1 − s·κ_u times the curve's
    speed, κ_u the curve's curvature towards u_c. The groove root O_b, where the inner-wall line
    meets the leg (a root gap g above it), is the point of a section farthest on the brace side;
    where the margin 1 − s_b·κ_u reaches zero, neighbouring sections cross before it and the swept
    bevel, root face and bead fold back over themselves (their feature curves cross a laser
    plane three times). Closed form at the saddle of a T joint (θ = 90°, φ = ±90°), where Π is
    perpendicular to the leg axis: the walls are the lines y = y_s and y = y_s − t_b with
    y_s = |e| + r, the leg the circle of radius R, the curve's radius of curvature
    ρ = r·cos α with sin α = y_s/R, and

        s_b = −t_b·cos α − sin α·(√((R + g)² − (y_s − t_b)²) − R·cos α),  margin = 1 + s_b/ρ.

    It is the minimum over φ for a T joint (within 0.005 of the swept sections' own fold, checked
    numerically on 103 joints near the limit, eccentric braces included); for a Y joint (θ < 90°)
    the minimum lies a few degrees from the saddle and is 0.000–0.055 larger (97 joints, θ
    45–90°), so the T-joint value bounds it. It falls as β = r/R → 1, with t_b/R and with g/R; in the dimensionless form
    (e = g = 0, τ = t_b/R) margin = 2 − τ/β − √(1 − (β − τ)²)/√(1 − β²).

    >>> round(float(saddle_fold_margin(300, 270, 40, root_gap=3)), 3)   # β = 0.9
    0.343
    >>> round(float(saddle_fold_margin(300, 291, 40, root_gap=3)), 3)   # β = 0.97: folded
    -0.465
    """
    return _fold(R, r, t_b, e, root_gap)[0]


def _largest_beta(R: float, t_b: float, e: float, root_gap: float) -> float | None:
    """The largest β (with R, t_b, e, g kept) whose fold margin reaches MIN_FOLD_MARGIN."""
    b = np.linspace(2.0 * t_b / R, 1.0 - abs(e) / R, 4001)[1:-1]
    ok = _fold(R, b * R, t_b, e, root_gap)[0] >= MIN_FOLD_MARGIN
    return float(b[ok].max()) if np.any(ok) else None


def _check_fold(spec: TJointSpec, root_gap: float) -> None:
    margin, s_b, rho = (float(v) for v in _fold(spec.R, spec.r, spec.t_b, spec.e, root_gap))
    if margin >= MIN_FOLD_MARGIN:
        return
    gap = f", root gap {root_gap:g} mm" if root_gap else ""
    best = _largest_beta(spec.R, spec.t_b, spec.e, root_gap)
    hint = f"beta <= {best:.3f} for this R, t_b and e" if best else "a thinner wall"
    raise ValueError(
        f"joint R={spec.R:g}, r={spec.r:g}, t_b={spec.t_b:g}, e={spec.e:g}{gap} cannot be "
        f"simulated: beta = {spec.beta:.3f} is too close to 1 for this wall; near the saddle the "
        f"groove root lies {-s_b:.1f} mm from the outer saddle curve, whose radius of curvature "
        f"there is {rho:.1f} mm, so the normal sections fold back or come within the safety "
        f"band of it (fold margin {margin:.2f}, need "
        f">= {MIN_FOLD_MARGIN}); use {hint}"
    )


def section_index(phi: np.ndarray, n_sections: int = 6) -> np.ndarray:
    """Section of the joint (0 = heel … n−1 = toe) for angle(s) φ, degrees.

    The angle is folded by the joint's symmetry about its plane (φ and 360° − φ are alike) into
    [0°, 180°] and cut into ``n_sections`` equal bands: with six, 0–30° heel, 30–60°, 60–90° and
    90–120° either side of the saddle, 120–150°, 150–180° toe (the paper's Fig. 3 sections of a
    half-joint scan). That symmetry holds for a centred brace only: with an eccentricity e ≠ 0
    the two sides differ (ψ = 114.0° at φ = 60° and 85.1° at 300° for R = 600, r = 300, θ = 60°,
    e = 148.5) but fall in the same section.
    """
    p = np.mod(np.asarray(phi, float), 360.0)
    folded = np.where(p > 180.0, 360.0 - p, p)
    return np.minimum((folded / (180.0 / n_sections)).astype(np.int64), n_sections - 1)


@dataclass(frozen=True)
class SectionFrame:
    """Local frame of the normal section Π(φ), each array of shape (..., 3).

    ``origin`` = P(φ); ``u`` along the leg surface away from the brace (u·n_b > 0); ``n`` the leg's
    outward normal; ``t`` the saddle curve's unit tangent (u, n, t right-handed up to sign of t).
    """

    origin: np.ndarray
    u: np.ndarray
    n: np.ndarray
    t: np.ndarray

    def to_world(self, sh: np.ndarray) -> np.ndarray:
        """Map section coordinates (..., N, 2) [s, h] to world points (..., N, 3)."""
        sh = np.asarray(sh, float)
        return (
            self.origin[..., None, :]
            + sh[..., 0:1] * self.u[..., None, :]
            + sh[..., 1:2] * self.n[..., None, :]
        )


def section_frame(spec: TJointSpec, phi: np.ndarray) -> SectionFrame:
    """The normal-section frame Π(φ) at the outer saddle curve (§3)."""
    phi = np.asarray(phi, float)
    t = saddle_tangent(spec, phi)
    n = leg_normal(spec, phi)
    u = np.cross(t, n)
    sign = np.sign(np.sum(u * brace_normal(spec, phi), axis=-1, keepdims=True))
    sign = np.where(sign == 0, 1.0, sign)
    u = u * sign
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    return SectionFrame(origin=saddle_point(spec, phi), u=u, n=n, t=t)


# --- groove preparation (§5–§7) -------------------------------------------------------------------

# Groove (included) angle band per local dihedral angle: a continuous reading of the AWS D1.1
# TKY zones (toe A, side B, transition C, heel D) of tjoint_geometry.md §5. Every value there is
# unverified; between the zone centres the band is interpolated linearly so that the groove angle
# changes smoothly along the joint.
_ZONE_PSI = np.array([15.0, 40.0, 75.0, 105.0, 150.0, 180.0])
_ZONE_LO = np.array([7.5, 20.0, 37.5, 37.5, 45.0, 45.0])
_ZONE_HI = np.array([10.0, 30.0, 40.0, 55.0, 60.0, 60.0])


def _least_groove_angle(psi: np.ndarray) -> np.ndarray:
    """The smallest groove angle φ_g a section gets, degrees: half the zone band's lower end
    (and below ψ − 1°), so that the bevel always opens away from the leg."""
    return 0.5 * np.minimum(np.interp(psi, _ZONE_PSI, _ZONE_LO), psi - 1.0)


def max_wall_angle(psi: np.ndarray) -> np.ndarray:
    """The largest ``min_wall_angle`` (degrees) that :func:`groove_angle_for` can honour at the
    dihedral angle ψ (degrees): ψ minus the least groove angle, ψ − ½·min(band low end, ψ − 1°).

    It rises with ψ: 20° at ψ = 26.7°, 41.2° at ψ = 55°, 45° at ψ = 60° (the train
    distribution's smallest, at the heel of a θ = 60° joint).

    >>> [round(float(v), 2) for v in max_wall_angle([15.0, 26.6667, 60.0])]
    [11.25, 20.0, 45.0]
    """
    psi = np.asarray(psi, float)
    return psi - _least_groove_angle(psi)


def groove_angle_for(
    psi: np.ndarray, bias: float = 0.5, min_wall_angle: float = 20.0
) -> np.ndarray:
    """Groove angle φ_g (degrees) chosen from the local dihedral angle ψ (degrees).

    ``bias`` ∈ [0, 1] places φ_g inside the zone's band (0 = narrowest). φ_g is capped so that
    the bevel face makes at least ``min_wall_angle`` with the brace wall (ε = ψ − φ_g ≥
    ``min_wall_angle``, always), which keeps the bevel length L_b = (t_b − f)/sin ε bounded (a heel
    is built up rather than feathered). The cap may not take φ_g below the least groove angle
    (half the band's low end, see :func:`max_wall_angle`): where ψ is too small for that, a
    ValueError names ψ and the largest ``min_wall_angle`` that ψ allows.

    >>> [round(float(v), 2) for v in groove_angle_for([30.0, 90.0, 180.0], 0.5, 20.0)]
    [10.0, 42.5, 52.5]
    """
    psi = np.asarray(psi, float)
    lo = np.interp(psi, _ZONE_PSI, _ZONE_LO)
    hi = np.interp(psi, _ZONE_PSI, _ZONE_HI)
    g = lo + float(np.clip(bias, 0.0, 1.0)) * (hi - lo)
    least = _least_groove_angle(psi)
    bad = psi - min_wall_angle < least - 1e-9
    if np.any(bad):
        p = float(np.min(psi[bad]))
        raise ValueError(
            f"min_wall_angle {min_wall_angle:g} deg cannot be honoured at a dihedral angle psi = "
            f"{p:.2f} deg: the groove angle would be {p - min_wall_angle:.2f} deg, below the least "
            f"{float(_least_groove_angle(p)):.2f} deg; use min_wall_angle <= "
            f"{float(max_wall_angle(p)):.2f} deg there"
        )
    return np.maximum(np.minimum(g, psi - min_wall_angle), least)


@dataclass(frozen=True)
class GroovePrep:
    """Brace end preparation and root bead of one joint (constant or slowly varying along it).

    Parameters
    ----------
    root_gap : float
        g, gap between the brace root (inner-wall corner) and the leg, mm.
    root_face : float
        f, root face across the wall, mm.
    bead_width : float
        w_r, chord of the root bead between its toes, mm (3–10 in the paper's data).
    bead_width_variation : float
        Amplitude of a sinusoidal variation of w_r around the joint, mm.
    bead_width_harmonic : int
        Number of periods of that variation per turn.
    bead_width_phase : float
        Its phase, degrees.
    bead_convexity : float
        Signed sagitta e_r of the bead top, mm (positive convex, negative concave).
    toe_radius : float
        Blend radius ρ at both bead toes, mm.
    min_toe_angle : float
        Smallest toe angle of a convex bead, degrees: the sagitta is reduced, section by section,
        until the bead meets the bevel and the leg at least at this air-side angle (see
        :func:`~weldgroove.geometry.bead.clamp_sagitta`; 90° is the least ISO 5817 imperfection
        505 accepts, at its quality level D).
    bead_fill : float
        Where the bead meets the bevel, as a fraction (0–1) of the fill height the bead width allows.
    groove_bias : float
        Position of the groove angle inside its zone band (see :func:`groove_angle_for`).
    min_wall_angle : float
        Smallest angle ε between bevel face and brace wall, degrees; honoured in every section.
        It may not exceed :func:`max_wall_angle` of the joint's smallest dihedral angle (the heel
        of a Y joint): :func:`tjoint_sections` refuses such a joint and preparation.
    waviness_amplitude : float
        Bevel waviness amplitude normal to the face, mm (flame-cut / ground, 0.2–0.5).
    waviness_wavelength : float
        Its wavelength across the face (down the bevel), mm.
    waviness_seam_wavelength : float
        Its wavelength along the seam, mm (slanted drag lines).
    waviness_phase : float
        Its phase, degrees.
    """

    root_gap: float = 3.0
    root_face: float = 1.0
    bead_width: float = 6.0
    bead_width_variation: float = 0.0
    bead_width_harmonic: int = 2
    bead_width_phase: float = 0.0
    bead_convexity: float = 0.8
    toe_radius: float = 0.8
    min_toe_angle: float = 90.0
    bead_fill: float = 0.5
    groove_bias: float = 0.5
    min_wall_angle: float = 20.0
    waviness_amplitude: float = 0.15
    waviness_wavelength: float = 8.0
    waviness_seam_wavelength: float = 60.0
    waviness_phase: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "root_gap": self.root_gap >= 0,
            "root_face": self.root_face >= 0,
            "bead_width": self.bead_width > 0.5,
            "toe_radius": self.toe_radius >= 0,
            "min_toe_angle": 0 <= self.min_toe_angle < 180,
            "bead_fill": 0 <= self.bead_fill <= 1,
            "min_wall_angle": 0 <= self.min_wall_angle < 180,
            "waviness_wavelength": self.waviness_wavelength > 0,
            "waviness_seam_wavelength": self.waviness_seam_wavelength > 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(
                f"invalid GroovePrep values: {', '.join(f'{k}={getattr(self, k)}' for k in bad)}"
            )
        if self.bead_width - abs(self.bead_width_variation) < 1.0:
            raise ValueError("bead_width minus its variation must stay above 1 mm")

    def bead_width_at(self, phi: np.ndarray) -> np.ndarray:
        """Bead width w_r(φ), mm."""
        ph = np.radians(np.asarray(phi, float))
        return self.bead_width + self.bead_width_variation * np.sin(
            self.bead_width_harmonic * ph + np.radians(self.bead_width_phase)
        )


@dataclass(frozen=True)
class TJointSections:
    """Groove cross-sections of a T/Y joint at S angles φ, in their section frames.

    All 2D arrays are section coordinates [s, h] in mm.

    Attributes
    ----------
    phi : ndarray (S,)
        Angles, degrees.
    frame : SectionFrame
        Frames, arrays (S, 3).
    psi, groove_angle, bead_width : ndarray (S,)
        Dihedral angle ψ, groove angle φ_g (degrees) and bead width w_r (mm). φ_g is the bevel's
        angle from u_c, the leg's tangent at the outer saddle point P(φ); where the bevel line
        meets the leg (which curves away towards the brace) the groove's wedge is narrower (by a
        median 1.3°, up to 9° in the train distribution).
    c2 : ndarray (S,)
        Leg ellipse parameter c² = 1 − (u·x̂)².
    points : ndarray (S, 5, 2)
        The five feature points P1…P5.
    root, root_face_end : ndarray (S, 2)
        O_b (inner-wall corner of the brace end) and O_f (end of the root face).
    bevel : ndarray (S, Nb, 2)
        Bevel face from O_f to W = P1, with waviness.
    bevel_length : ndarray (S,)
        L_b, mm.
    bead : ndarray (S, Nd, 2)
        Blended bead polyline (with skirts, see :class:`~weldgroove.geometry.bead.BeadSection`).
    wall_normal_3d : ndarray (S, 3)
        Outward brace-cylinder normal at W (world).
    """

    phi: np.ndarray
    frame: SectionFrame
    psi: np.ndarray
    groove_angle: np.ndarray
    bead_width: np.ndarray
    c2: np.ndarray
    points: np.ndarray
    root: np.ndarray
    root_face_end: np.ndarray
    bevel: np.ndarray
    bevel_length: np.ndarray
    bead: np.ndarray
    wall_normal_3d: np.ndarray
    spec: TJointSpec
    prep: GroovePrep

    def leg_h(self, s: np.ndarray) -> np.ndarray:
        """Leg surface height h(s) in each section; ``s`` broadcast against (S, 1)."""
        return _leg_h(self.spec.R, self.c2[:, None], s)

    def wall_curve(self, lengths: np.ndarray) -> np.ndarray:
        """Exact brace outer wall (brace cylinder ∩ Π) from W up, at distances ``lengths`` (L,) mm
        along the wall tangent; shape (S, L, 2)."""
        return _wall_curve(self, np.asarray(lengths, float))

    def polyline(
        self,
        j: int,
        wall_length: float = 120.0,
        leg_length: float = 150.0,
        n_wall: int = 60,
        n_leg: int = 200,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The 2D section polyline of section ``j`` in profile order (brace wall → leg).

        Returns
        -------
        vertices : ndarray (V, 2)
            [s, h], mm.
        labels : ndarray (V − 1,) int
            Per edge: 0 brace_wall, 1 bevel, 2 bead, 3 leg (the tjoint segment order).
        """
        wall = self.wall_curve(np.linspace(wall_length, 0.0, n_wall))[j]
        wall[-1] = self.points[j, 0]
        bead = self.bead[j, 1:-1]
        tb = bead[0]
        bev = self.bevel[j][::-1]
        # bevel samples above the fillet's tangent point (ℓ measured from O_f)
        d = self.points[j, 0] - self.root_face_end[j]
        d = d / np.linalg.norm(d)
        keep = (bev - self.root_face_end[j]) @ d > (tb - self.root_face_end[j]) @ d + 1e-9
        bev = np.concatenate([bev[keep], tb[None]], axis=0)
        s0 = bead[-1, 0]
        s_leg = np.linspace(s0, s0 + leg_length, n_leg)[1:]
        leg = np.concatenate(
            [bead[-1:], np.stack([s_leg, _leg_h(self.spec.R, self.c2[j], s_leg)], axis=1)]
        )
        parts = [wall, bev, bead, leg]
        verts = np.concatenate([parts[0]] + [p[1:] for p in parts[1:]], axis=0)
        edges = np.concatenate(
            [np.full(len(p) - 1, k, dtype=np.int64) for k, p in enumerate(parts)]
        )
        return verts, edges


def _leg_h(R: float, c2: np.ndarray, s: np.ndarray) -> np.ndarray:
    return -R + np.sqrt(np.maximum(R**2 - c2 * s**2, 0.0))


def _leg_slope(R: float, c2: np.ndarray, s: np.ndarray) -> np.ndarray:
    return -c2 * s / np.sqrt(np.maximum(R**2 - c2 * s**2, 1e-12))


def _cyl_roots(a0: np.ndarray, d: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Roots λ of |a0 + λ·d|² = radius² (a0, d already projected ⟂ the cylinder axis), (S,)."""
    A = np.sum(d * d, axis=-1)
    B = 2 * np.sum(a0 * d, axis=-1)
    C = np.sum(a0 * a0, axis=-1) - radius**2
    disc = np.sqrt(np.maximum(B**2 - 4 * A * C, 0.0))
    q = -0.5 * (B + np.where(B >= 0, disc, -disc))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / A
        r2 = np.where(q != 0, C / q, 0.0)
    return np.minimum(r1, r2), np.maximum(r1, r2)


def _perp(spec: TJointSpec, v: np.ndarray) -> np.ndarray:
    a = spec.brace_axis
    return v - np.sum(v * a, axis=-1, keepdims=True) * a


def _to3(frame: SectionFrame, sh: np.ndarray) -> np.ndarray:
    """(S, 2) section points → (S, 3) world points."""
    return frame.origin + sh[:, 0:1] * frame.u + sh[:, 1:2] * frame.n


def _dir3(frame: SectionFrame, d: np.ndarray) -> np.ndarray:
    return d[:, 0:1] * frame.u + d[:, 1:2] * frame.n


def _wall_curve(sec: TJointSections, lengths: np.ndarray) -> np.ndarray:
    spec = sec.spec
    fr = sec.frame
    w = sec.points[:, 0]
    # wall tangent in Π at W: ⟂ to the cylinder normal
    nc = sec.wall_normal_3d
    d3 = np.cross(fr.t, nc)
    d2 = np.stack([np.sum(d3 * fr.u, -1), np.sum(d3 * fr.n, -1)], axis=-1)
    d2 = d2 / np.linalg.norm(d2, axis=-1, keepdims=True)
    d2 = np.where((d2[:, 1] < 0)[:, None], -d2, d2)
    m2 = np.stack([d2[:, 1], -d2[:, 0]], axis=-1)  # across the wall
    c0 = np.array([0.0, spec.e, 0.0])
    out = np.empty((len(w), len(lengths), 2))
    for k, lam in enumerate(lengths):
        base = w + lam * d2
        a0 = _perp(spec, _to3(fr, base) - c0)
        dd = _perp(spec, _dir3(fr, m2))
        lo, hi = _cyl_roots(a0, dd, spec.r)
        nu = np.where(np.abs(lo) < np.abs(hi), lo, hi)
        out[:, k] = base + nu[:, None] * m2
    return out


def _min_dihedral(spec: TJointSpec) -> tuple[float, float]:
    """(ψ_min, φ at it), degrees: the joint's smallest dihedral angle (θ at the heel when e = 0)."""
    ph = np.linspace(0.0, 360.0, 721)
    psi = dihedral_angle(spec, ph)
    p0 = ph[int(np.argmin(psi))]
    fine = np.linspace(p0 - 0.5, p0 + 0.5, 201)
    psi = dihedral_angle(spec, fine)
    k = int(np.argmin(psi))
    return float(psi[k]), float(np.mod(fine[k], 360.0))


def _check_wall_angle(spec: TJointSpec, min_wall_angle: float) -> None:
    psi, at = _min_dihedral(spec)
    most = float(max_wall_angle(psi))
    if min_wall_angle > most + 1e-9:
        raise ValueError(
            f"min_wall_angle {min_wall_angle:g} deg cannot be honoured on the joint R={spec.R:g}, "
            f"r={spec.r:g}, theta={spec.theta:g}, e={spec.e:g}: its smallest dihedral angle, psi "
            f"= {psi:.2f} deg at phi = {at:.1f} deg, allows at most {most:.2f} deg (a least "
            f"groove angle of {psi - most:.2f} deg)"
        )


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def tjoint_sections(
    spec: TJointSpec,
    prep: GroovePrep,
    phi: np.ndarray,
    n_bevel: int | None = None,
    bevel_step: float | None = None,
    chord_tolerance: float = 0.004,
    n_arc: int = 48,
    n_fillet: int = 10,
) -> TJointSections:
    """Build the groove cross-sections at angles ``phi`` (§7 recipe, exact outer surfaces).

    Parameters
    ----------
    spec : TJointSpec
    prep : GroovePrep
    phi : array_like (S,)
        Angles, degrees.
    n_bevel : int, optional
        Samples along each bevel face (same for every section, so sections can be swept into a
        grid mesh); default from ``bevel_step``.
    bevel_step : float, optional
        Spacing of bevel samples, mm. Default: the largest step whose chord error on the wavy
        bevel stays below ``chord_tolerance`` (from the waviness' largest curvature; 1 mm for a
        flat bevel).
    chord_tolerance : float
        Largest sag of a bevel chord below the wavy face, mm (for the default step).
    n_arc, n_fillet : int
        Samples on the bead arc and on each toe fillet.

    Returns
    -------
    TJointSections
    """
    phi = np.atleast_1d(np.asarray(phi, float))
    # the joint and its preparation must be buildable all round, not only at these angles
    _check_fold(spec, prep.root_gap)
    _check_wall_angle(spec, prep.min_wall_angle)
    R = spec.R
    fr = section_frame(spec, phi)
    psi_deg = dihedral_angle(spec, phi)
    psi = np.radians(psi_deg)
    c2 = 1.0 - fr.u[:, 0] ** 2
    g, f, t_b = prep.root_gap, prep.root_face, spec.t_b
    if f >= t_b:
        raise ValueError(f"root face {f} mm must be thinner than the brace wall {t_b} mm")
    d_w = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    n_w = np.stack([np.sin(psi), -np.cos(psi)], axis=-1)
    # O_b: on the inner wall line (outer wall offset by −t_b·n_w), a gap g above the leg.
    p0 = -t_b * n_w
    mu = (g - p0[:, 1]) / np.sin(psi)
    for _ in range(8):  # Newton on h(μ) − leg(s(μ)) − g
        s = p0[:, 0] + mu * d_w[:, 0]
        res = p0[:, 1] + mu * d_w[:, 1] - _leg_h(R, c2, s) - g
        der = d_w[:, 1] - _leg_slope(R, c2, s) * d_w[:, 0]
        mu = mu - res / der
    s = p0[:, 0] + mu * d_w[:, 0]
    res = p0[:, 1] + mu * d_w[:, 1] - _leg_h(R, c2, s) - g
    if np.any(~(np.abs(res) < 1e-6)):  # never seen for a joint that passes _check_fold
        j = int(np.argmax(np.where(np.isfinite(res), np.abs(res), np.inf)))
        raise ValueError(
            f"brace root not found at phi = {phi[j]:g} deg (R={R:g}, r={spec.r:g}, t_b={t_b:g}, "
            f"root gap {g:g} mm): the inner-wall line does not meet the leg there"
        )
    o_b = p0 + mu[:, None] * d_w
    o_f = o_b + f * n_w
    phg_deg = groove_angle_for(psi_deg, prep.groove_bias, prep.min_wall_angle)
    phg = np.radians(phg_deg)
    d_g = np.stack([np.cos(phg), np.sin(phg)], axis=-1)
    m_g = np.stack([np.sin(phg), -np.cos(phg)], axis=-1)  # bevel normal, groove side
    # W = P1: bevel line ∩ exact brace outer cylinder.
    c0 = np.array([0.0, spec.e, 0.0])
    a0 = _perp(spec, _to3(fr, o_f) - c0)
    dd = _perp(spec, _dir3(fr, d_g))
    _, lam_w = _cyl_roots(a0, dd, spec.r)
    if np.any(~np.isfinite(lam_w)) or np.any(lam_w <= 0):
        j = int(np.argmin(np.where(np.isfinite(lam_w), lam_w, -np.inf)))
        raise ValueError(
            f"bevel does not reach the brace outer wall at phi = {phi[j]:g} deg (R={R:g}, "
            f"r={spec.r:g}, theta={spec.theta:g}, t_b={t_b:g}, root face {f:g} mm)"
        )
    w_pt = o_f + lam_w[:, None] * d_g
    w3 = _to3(fr, w_pt)
    ncyl = _perp(spec, w3 - c0)
    ncyl = ncyl / np.linalg.norm(ncyl, axis=-1, keepdims=True)
    # Bead: bevel-side toe B_r, then the leg-side toe C_r at chord distance w_r.
    w_r = prep.bead_width_at(phi)
    h_of = o_f[:, 1] - _leg_h(R, c2, o_f[:, 0])
    lam_max = np.clip((0.8 * w_r - h_of) / np.maximum(np.sin(phg), 0.05), 0.3, 0.5 * lam_w)
    lam_b = 0.3 + prep.bead_fill * (lam_max - 0.3)
    b_r = o_f + lam_b[:, None] * d_g
    lo = b_r[:, 0].copy()
    hi = b_r[:, 0] + w_r
    for _ in range(50):  # bisection: |L(s) − B_r| = w_r, s > s_B
        mid = 0.5 * (lo + hi)
        dist = np.hypot(mid - b_r[:, 0], _leg_h(R, c2, mid) - b_r[:, 1])
        big = dist > w_r
        hi = np.where(big, mid, hi)
        lo = np.where(big, lo, mid)
    s_c = 0.5 * (lo + hi)
    c_r = np.stack([s_c, _leg_h(R, c2, s_c)], axis=-1)
    slope = _leg_slope(R, c2, s_c)
    leg_dir = np.stack([np.ones_like(slope), slope], axis=-1)
    leg_dir /= np.linalg.norm(leg_dir, axis=-1, keepdims=True)
    bead = bead_section(
        b_r,
        c_r,
        d_g,
        leg_dir,
        np.full(len(phi), prep.bead_convexity),
        np.full(len(phi), prep.toe_radius),
        n_arc=n_arc,
        n_fillet=n_fillet,
        min_toe_angle=prep.min_toe_angle,
    )
    # Bevel polyline with waviness (tapered to zero at the bead toe and at W so that the
    # feature points stay on the nominal bevel line).
    seam = np.radians(phi) * spec.r  # ≈ arc length along the brace, mm
    # waviness starts above the bead's toe fillet (the fillet meets the nominal bevel line)
    lam_t = lam_b + np.linalg.norm(bead.tangent_b - b_r, axis=1) + 0.2

    def wavy(ell, lb, lw, sm):
        w = prep.waviness_amplitude * np.sin(
            2 * np.pi * ell / prep.waviness_wavelength
            + 2 * np.pi * sm / prep.waviness_seam_wavelength
            + np.radians(prep.waviness_phase)
        )
        return w * _smoothstep((ell - lb) / 1.5) * _smoothstep((lw - ell) / 1.5)

    if n_bevel is None:
        if bevel_step is None:
            bevel_step = 1.0
            if prep.waviness_amplitude > 0:
                j = int(np.argmax(lam_w))
                fine = np.arange(0.0, lam_w[j], 0.02)
                y = wavy(fine, lam_t[j], lam_w[j], seam[j])
                kmax = float(np.max(np.abs(np.diff(y, 2)))) / 0.02**2 if len(y) > 2 else 0.0
                if kmax > 0:
                    bevel_step = float(np.clip(np.sqrt(8 * chord_tolerance / kmax), 0.05, 1.0))
        n_bevel = int(np.ceil(float(np.max(lam_w)) / bevel_step)) + 1
    frac = np.linspace(0.0, 1.0, n_bevel)
    ell = lam_w[:, None] * frac[None, :]
    wav = wavy(ell, lam_t[:, None], lam_w[:, None], seam[:, None])
    bevel = o_f[:, None, :] + ell[..., None] * d_g[:, None, :] + wav[..., None] * m_g[:, None, :]
    # P5: the outer wall's tangent line at W ∩ leg ellipse.
    d3 = np.cross(fr.t, ncyl)
    d5 = np.stack([np.sum(d3 * fr.u, -1), np.sum(d3 * fr.n, -1)], axis=-1)
    d5 /= np.linalg.norm(d5, axis=-1, keepdims=True)
    d5 = np.where((d5[:, 1] < 0)[:, None], -d5, d5)
    hw = w_pt[:, 1] + R
    qa = d5[:, 1] ** 2 + c2 * d5[:, 0] ** 2
    qb = 2 * (hw * d5[:, 1] + c2 * w_pt[:, 0] * d5[:, 0])
    qc = hw**2 + c2 * w_pt[:, 0] ** 2 - R**2
    disc = np.sqrt(np.maximum(qb**2 - 4 * qa * qc, 0.0))
    tau = (-qb + disc) / (2 * qa)  # the crossing nearest W on the upper branch
    p5 = w_pt + tau[:, None] * d5
    points = np.stack([w_pt, b_r, bead.apex, c_r, p5], axis=1)
    return TJointSections(
        phi=phi,
        frame=fr,
        psi=psi_deg,
        groove_angle=phg_deg,
        bead_width=w_r,
        c2=c2,
        points=points,
        root=o_b,
        root_face_end=o_f,
        bevel=bevel,
        bevel_length=lam_w,
        bead=bead.polyline,
        wall_normal_3d=ncyl,
        spec=spec,
        prep=prep,
    )
