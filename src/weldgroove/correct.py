"""Iterative least-squares corner correction of feature-point estimates, with noise flagging.

The paper's III-B-2, after the procedure of its reference [7] (``docs/reference/ransac_baseline.md``
§3.6–3.7). Starting from any estimate of the K feature points (the CNN's output, a RANSAC template)
and the measured profile:

1. **Assign.** The valid points are split into the groove's segments in profile order: a segment is
   the run of points between the profile points nearest to its two bounding corners. Points within a
   guard band of a corner (rounded toes, chamfers) and, for the two outer segments, points farther
   than a window from their corner are not fitted.
2. **Fit.** Each segment is fitted robustly by total least squares (trimmed at ``trim_k`` robust
   sigmas). The curved segments (the T-joint's leg, which is a cylinder, and the root bead) are also
   fitted with a circle, which is kept when it explains the points clearly better than a line.
3. **Corners.** Corners are the intersections of neighbouring fits; P3 is the point of the bead fit
   half way (by arc length) from P2 to P4; for the T-joint P5 is the brace-wall line ∩ the leg fit.
   A bead with too few points (an open V root, a very narrow root) collapses P2 = P3 = P4 onto the
   intersection of the two sides.
4. **Iterate.** Reassign and refit until no corner moves more than ``tol_mm`` or ``max_iter``.
5. **Guard.** The result is rejected (and the estimate kept) when a corner moved more than
   ``max_shift_mm``, the corners leave profile order, a corner lies farther than ``snap_mm`` from every
   valid point, nothing could be fitted, or a value is not finite.
6. **Noise.** Points farther than ``max(noise_mm, noise_k · σ)`` from the fits of their segment and
   its neighbours are flagged as reflection noise (ghosts, spikes); σ is the robust residual scale.

The hot loop is one numba kernel (compiled once, cached on disk); :func:`warmup` compiles it ahead of
the first profile. :mod:`weldgroove.fit` holds the numpy reference fits that the kernel's copies are
tested against.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ._jit import njit
from ._validate import check_number, store_int
from .grooves import GrooveType, get_groove

__all__ = [
    "REASONS",
    "CorrectionParams",
    "CorrectionResult",
    "correct_corners",
    "smooth_share",
    "warmup",
]

# Segment model kinds in the kernel's model table.
_NONE = -1
_LINE = 0
_CIRCLE = 1
_KIND_NAMES = {_NONE: "none", _LINE: "line", _CIRCLE: "circle"}

# Rejection reasons (CorrectionResult.reason).
REASONS: dict[int, str] = {
    0: "",
    1: "a corner moved farther than max_shift_mm from its initial estimate",
    2: "the corrected corners are out of profile order",
    3: "a corrected corner lies farther than snap_mm from every valid point",
    4: "no segment could be fitted (too few points per segment)",
    5: "the correction produced a non-finite corner",
    6: "the initial estimate is not finite",
    7: "too few valid points to correct",
}


@dataclass(frozen=True)
class CorrectionParams:
    """Settings of :func:`correct_corners`. Lengths in mm.

    Parameters
    ----------
    max_iter : int
        Iteration cap of the assign–fit–intersect loop.
    tol_mm : float
        Convergence: stop when no corner moves more than this between iterations (1 µm).
    guard_mm : float
        Initial guard band: points closer than this to a corner are not fitted (rounded toes,
        chamfers). For three rounds each guard band is then re-measured as the distance from the
        corner at which the profile joins the segment's fit (see ``guard_k``), so that a 1.5 mm
        toe fillet is left out while a sharp corner keeps its points.
    step_mm : float
        Damping: no corner moves more than this in one round.
    outer_max_points : int
        An outer segment with more candidate points is fitted on every k-th of them (k the
        smallest stride that leaves at most this many): speed, at no cost to the corners.
    open_root_mm : float
        V-groove: with the initial P2 and P4 between ``apex_mm`` and this apart, the correction
        runs twice — as given and as an open root (P2 = P3 = P4 at their mean) — and keeps the
        open root only if the bead hypothesis failed or the open root's residual is below 70 %
        of it.
    behind_mm : float
        Ghost test: a point between P1 and PK lying more than this behind the corner polyline
        (farther from the sensor, where the metal hides it) is not fitted and is flagged as noise.
    outer_slope, outer_reach_mm : float
        The ghost test beyond the outer corners (x outside P1…PK): within ``outer_reach_mm`` of
        P1 / PK the plate surface is taken to fall away from the corner at most at this slope
        (0.3: 17°, more than the pose's tilt and roll), and a point more than ``behind_mm`` below
        that is a ghost. Mirror images of the bead run on there beneath the plate edge; without
        this test they joined the bevel and bead fits (tuning sets: inner-corner mean 0.54 → 0.47 mm
        V-groove, 0.27 → 0.25 mm T-joint).
    apex_mm : float
        The bead may collapse onto the intersection of the sides (open V root: P2 = P3 = P4) only
        when the initial P2 and P4 are closer than this.
    guard_min_mm, guard_max_mm : float
        Limits of the measured guard bands.
    guard_k, guard_floor_mm : float
        The profile has joined a fit where three consecutive points lie within
        max(guard_k · segment rms, guard_floor_mm) of it.
    guard_frac : float
        The guard band of an inner segment is at most this fraction of its corner-to-corner length,
        so that a narrow root bead keeps points; the first round starts with this fraction (the
        middle of the bead, away from both toe fillets). 0.15: the first round then also fits the
        bevel's lower half, next to P2, where 0.3 left it a few points between mirror ghosts
        (tuning sets: inner-corner mean 0.34 → 0.28 mm T-joint, 0.64 → 0.59 mm V-groove).
    outer_window_mm : float
        Outer segments (brace wall / plate surfaces, leg) are fitted within this distance of their
        corner only (the T-joint leg: of the stretch P4–P5), which keeps the fit local on long or
        curved surfaces.
    outer_span_mm : float
        Length of an outer segment that counts as fully covered (coverage 1.0).
    min_segment_points : int
        A segment with fewer fitted points is degenerate: the corners that need it are returned
        as the initial estimate, with ``corrected`` False (for the bead: P2 = P3 = P4 at the
        intersection of the sides instead, an open root).
    trim_k, trim_floor_mm : float
        Robust fitting: points with residual > max(trim_floor_mm, trim_k · 1.4826 · median residual)
        are dropped and the fit repeated (three rounds).
    curve : {"auto", "line"}
        ``"auto"`` fits circles to the curved segments (T-joint leg, bead) when they fit better;
        ``"line"`` fits lines only.
    curve_f : float
        A circle replaces the line when the F statistic of its extra parameter,
        (SSR_line − SSR_circle)·(n − 3)/SSR_circle, exceeds this ... (2: Akaike's criterion,
        the extra parameter must lower the SSR by more than twice the noise variance; a convex
        root bead fitted as a line puts P2 up the bevel, and 10 lost 0.02–0.05 mm of inner-corner
        accuracy on the tuning sets) ...
    curve_min_rms_mm : float
        ... and the line's RMS exceeds this (a straight segment stays a line).
    min_radius_mm, max_radius_mm : float
        Admissible circle radii.
    min_sin : float
        Neighbouring fits whose directions make |sin(angle)| below this do not define a corner.
    noise_mm, noise_k : float
        Noise flag threshold: max(noise_mm, noise_k · robust residual sigma of the whole profile).
    max_shift_mm : float
        Guard: largest accepted movement of any corner from its initial estimate.
    snap_mm : float
        Guard: largest accepted distance of a corrected corner from the nearest valid point.
    coverage_gap_mm : float
        Coverage counts the steps between consecutive fitted points up to
        max(3 × median point spacing, this): a dropout leaves a gap, a surface seen at a grazing
        angle (sparser points) does not.
    """

    max_iter: int = 10
    tol_mm: float = 1e-3
    guard_mm: float = 1.0
    guard_frac: float = 0.15
    outer_window_mm: float = 20.0
    outer_span_mm: float = 5.0
    min_segment_points: int = 5
    trim_k: float = 3.0
    trim_floor_mm: float = 0.06
    curve: str = "auto"
    curve_f: float = 2.0
    curve_min_rms_mm: float = 0.012
    min_radius_mm: float = 1.0
    max_radius_mm: float = 1.0e4
    min_sin: float = 0.0872  # sin 5°
    noise_mm: float = 0.3
    noise_k: float = 5.0
    max_shift_mm: float = 3.0
    snap_mm: float = 3.0
    coverage_gap_mm: float = 1.0
    guard_min_mm: float = 0.4
    guard_max_mm: float = 3.0
    guard_k: float = 4.0
    guard_floor_mm: float = 0.03
    step_mm: float = 1.0
    apex_mm: float = 1.5
    open_root_mm: float = 3.5
    outer_max_points: int = 80
    behind_mm: float = 1.0
    outer_slope: float = 0.3
    outer_reach_mm: float = 15.0

    def __post_init__(self) -> None:
        own = "CorrectionParams"
        check_number(own, "max_iter", self.max_iter, ge=1, integer=True)
        check_number(own, "min_segment_points", self.min_segment_points, ge=3, integer=True)
        check_number(
            own,
            "outer_max_points",
            self.outer_max_points,
            ge=self.min_segment_points,
            integer=True,
            ref="min_segment_points",
        )
        for name in ("max_iter", "min_segment_points", "outer_max_points"):
            store_int(self, name)
        if self.curve not in ("auto", "line"):
            raise ValueError(f"CorrectionParams.curve must be 'auto' or 'line', got {self.curve!r}")
        for name in (
            "tol_mm",
            "guard_mm",
            "outer_window_mm",
            "outer_span_mm",
            "trim_k",
            "noise_mm",
            "noise_k",
            "max_shift_mm",
            "snap_mm",
            "min_radius_mm",
            "guard_k",
        ):
            check_number(own, name, getattr(self, name), gt=0)
        for name in (
            "trim_floor_mm",
            "curve_f",
            "curve_min_rms_mm",
            "coverage_gap_mm",
            "guard_min_mm",
            "guard_floor_mm",
            "apex_mm",
            "open_root_mm",
            "outer_slope",
            "outer_reach_mm",
        ):
            check_number(own, name, getattr(self, name), ge=0)
        check_number(
            own, "max_radius_mm", self.max_radius_mm, gt=self.min_radius_mm, ref="min_radius_mm"
        )
        check_number(
            own, "guard_max_mm", self.guard_max_mm, ge=self.guard_min_mm, ref="guard_min_mm"
        )
        check_number(own, "guard_frac", self.guard_frac, gt=0, lt=0.5)
        check_number(own, "min_sin", self.min_sin, ge=0, lt=1)
        # A step no larger than the convergence tolerance "converges" where it started.
        check_number(own, "step_mm", self.step_mm, gt=self.tol_mm, ref="tol_mm")
        check_number(own, "behind_mm", self.behind_mm, gt=0, inf_ok=True)
        # The kernel's parameter vector, built once per (frozen) instance: not a field, so
        # equality, hashing and dataclasses.replace() are unaffected.
        arr = self._build_array()
        arr.flags.writeable = False
        object.__setattr__(self, "_arr", arr)

    def __setstate__(self, state: dict) -> None:
        # pickle and copy.deepcopy restore ``_arr`` writeable, which numba types as another
        # array: the kernel would compile a second signature (20-45 s) on the first profile
        self.__dict__.update(state)
        self._arr.flags.writeable = False

    def _array(self) -> np.ndarray:
        return self._arr

    def _build_array(self) -> np.ndarray:
        return np.array(
            [
                self.max_iter,
                self.tol_mm,
                self.guard_mm,
                self.guard_frac,
                self.outer_window_mm,
                self.outer_span_mm,
                self.min_segment_points,
                self.trim_k,
                self.trim_floor_mm,
                1.0 if self.curve == "auto" else 0.0,
                self.curve_f,
                self.curve_min_rms_mm,
                self.min_radius_mm,
                self.max_radius_mm,
                self.min_sin,
                self.noise_mm,
                self.noise_k,
                self.max_shift_mm,
                self.snap_mm,
                self.coverage_gap_mm,
                self.guard_min_mm,
                self.guard_max_mm,
                self.guard_k,
                self.guard_floor_mm,
                self.step_mm,
                self.apex_mm,
                self.behind_mm,
                self.open_root_mm,
                self.outer_max_points,
                self.outer_slope,
                self.outer_reach_mm,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True, eq=False)
class CorrectionResult:
    """What :func:`correct_corners` found. Lengths in mm, arrays in the input profile's order.

    Attributes
    ----------
    points : ndarray, shape (K, 2)
        Corrected feature points; the initial estimate when ``rejected``.
    noise_mask : ndarray of bool, shape (M,)
        Valid points judged reflection noise (far from every nearby fit).
    segment_rms : dict of str to float
        RMS residual of each segment's final fit; NaN for a segment that could not be fitted.
    rms_mm : float
        RMS residual of all fitted points to their segment fits.
    iterations : int
        Assign–fit–intersect rounds run.
    converged : bool
        The last round moved no corner more than ``tol_mm``.
    rejected : bool
        The guard tripped; ``points`` is the initial estimate.
    reason : str
        Why the guard tripped (empty when not rejected).
    coverage : dict of str to float
        Share of each segment that has fitted points, in [0, 1]: gap-free length of the fitted
        points over the segment's length between its corners less the guard bands (outer segments:
        over ``outer_span_mm``); gaps longer than max(3 × point spacing, ``coverage_gap_mm``) do
        not count.
    initial : ndarray, shape (K, 2)
        The estimate the correction started from.
    extent : dict of str to float
        Inner segments: the stretch of the corner-to-corner chord that the fitted points span, as
        a fraction of its length (NaN for outer segments). A side fitted on a short stretch only
        has a poorly determined direction, and its corners are extrapolated along it.
    corrected : ndarray of bool, shape (K,)
        Points that were placed from fits (False: kept from the estimate, their fits degenerate).
    corner_sin : ndarray, shape (K,)
        |sin| of the angle between the two fits meeting at each corner (NaN for P3 and uncorrected
        points): small values mean an ill-conditioned corner.
    segment_kind : dict of str to str
        ``"line"``, ``"circle"`` or ``"none"`` per segment.
    segment_points : dict of str to int
        Points used in each segment's final fit.
    labels : ndarray of int, shape (M,)
        Segment index of each point (by profile order), −1 for invalid points.
    fitted : ndarray of int, shape (M,)
        Segment whose final fit used each point, −1 for points not fitted (invalid, guard band,
        outside the window, trimmed as outliers).
    models : ndarray, shape (S, 5)
        Final fit per segment: ``[kind, a, b, c, d]`` with kind 0 = line (centroid a, b; direction
        c, d), 1 = circle (centre a, b; radius c), −1 = none.
    apex : bool
        The bead had too few points and P2 = P3 = P4 were put at the intersection of the sides.
    last_move_mm : float
        Largest corner movement in the last round (below ``tol_mm`` when converged).
    guard_mm : dict of str to (float, float)
        Final guard bands of each segment at its first and last corner, mm (an inner segment's
        capped at ``guard_frac`` of its length).
    join_mm : dict of str to (float, float)
        Where the profile joins each segment's final fit, measured from its first and last
        corner, mm: the first of three consecutive points within max(``guard_k`` · rms,
        ``guard_floor_mm``) of the fit. ``guard_max_mm`` means it does not join within that
        distance (the status then asks whether the corner is extrapolated); NaN where the segment
        has no such corner, no fit, or no points near it.
    corner_gap_mm : ndarray, shape (K,)
        Distance of each corrected point from the nearest valid profile point, mm: how far it was
        extrapolated (under a toe fillet, across a dropout).
    span_mm : dict of str to float
        Distance between the first and the last point fitted to each segment (profile order), mm;
        0 for a segment without fitted points. With the fit's RMS and point count it bounds how
        well the segment's direction is known (an outer segment's corner carried far along it).
    apex_gap_mm : float
        For an ``apex`` result: distance from the intersection of the two sides' fits to the
        nearest valid profile point, mm — about 0 for a closed V, the half-opening of a root gap
        (the correction then takes the midpoint of the sides' ends when it exceeds ``guard_mm``).
        NaN otherwise.
    """

    points: np.ndarray
    noise_mask: np.ndarray
    segment_rms: dict[str, float]
    rms_mm: float
    iterations: int
    converged: bool
    rejected: bool
    reason: str
    coverage: dict[str, float]
    initial: np.ndarray
    corrected: np.ndarray
    corner_sin: np.ndarray
    segment_kind: dict[str, str] = field(default_factory=dict)
    segment_points: dict[str, int] = field(default_factory=dict)
    labels: np.ndarray | None = None
    fitted: np.ndarray | None = None
    models: np.ndarray | None = None
    apex: bool = False
    last_move_mm: float = float("nan")
    guard_mm: dict[str, tuple[float, float]] = field(default_factory=dict)
    join_mm: dict[str, tuple[float, float]] = field(default_factory=dict)
    corner_gap_mm: np.ndarray | None = None
    extent: dict[str, float] = field(default_factory=dict)
    span_mm: dict[str, float] = field(default_factory=dict)
    apex_gap_mm: float = float("nan")

    @property
    def shift_mm(self) -> np.ndarray:
        """Distance (K,) of each output point from the initial estimate, mm."""
        return _row_dist(
            np.ascontiguousarray(self.points, dtype=np.float64),
            np.ascontiguousarray(self.initial, dtype=np.float64),
        )


# --------------------------------------------------------------------------------------------
# Groove tables for the kernel: segment bounds (corner indices, −1 = profile end), which segments
# may curve, and which two segments meet at each corner (−1: P3, placed on the bead).
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Tables:
    seg_lo: np.ndarray
    seg_hi: np.ndarray
    seg_curve: np.ndarray
    seg_anchor: np.ndarray
    corner_a: np.ndarray
    corner_b: np.ndarray
    tangent_at: np.ndarray
    bead: int


@functools.cache
def _tables(groove: GrooveType) -> _Tables:
    i = np.int64
    if groove.name == "tjoint":
        # brace_wall | P1 | bevel | P2 | bead | P4 | leg ; P5 = wall ∩ leg
        return _Tables(
            seg_lo=np.array([-1, 0, 1, 3], i),
            seg_hi=np.array([0, 1, 3, -1], i),
            seg_curve=np.array([0, 0, 1, 1], i),
            seg_anchor=np.array([-1, -1, -1, 4], i),  # the leg's window reaches P5
            corner_a=np.array([0, 1, -1, 2, 0], i),
            corner_b=np.array([1, 2, -1, 3, 3], i),
            tangent_at=np.array([-1, -1, -1, -1, 0], i),  # P5: the wall's tangent at P1
            bead=2,
        )
    if groove.name == "vgroove":
        return _Tables(
            seg_lo=np.array([-1, 0, 1, 3, 4], i),
            seg_hi=np.array([0, 1, 3, 4, -1], i),
            seg_curve=np.array([0, 0, 1, 0, 0], i),
            seg_anchor=np.array([-1, -1, -1, -1, -1], i),
            corner_a=np.array([0, 1, -1, 2, 3], i),
            corner_b=np.array([1, 2, -1, 3, 4], i),
            tangent_at=np.array([-1, -1, -1, -1, -1], i),
            bead=2,
        )
    raise ValueError(f"corner correction has no segment template for groove type {groove.name!r}")


# --------------------------------------------------------------------------------------------
# numba kernels
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _hyp(a, b):
    """sqrt(a² + b²) without math.hypot's overflow care (coordinates are bounded mm values)."""
    return math.sqrt(a * a + b * b)


@njit(cache=True)
def _tls(x, z, keep, n):
    """TLS line of the kept points: (ok, mx, mz, ux, uz, rms, count); u has ux >= 0."""
    cnt = 0
    sx = 0.0
    sz = 0.0
    for i in range(n):
        if keep[i]:
            cnt += 1
            sx += x[i]
            sz += z[i]
    if cnt < 2:
        return False, 0.0, 0.0, 1.0, 0.0, np.nan, cnt
    mx = sx / cnt
    mz = sz / cnt
    sxx = 0.0
    szz = 0.0
    sxz = 0.0
    for i in range(n):
        if keep[i]:
            dx = x[i] - mx
            dz = z[i] - mz
            sxx += dx * dx
            szz += dz * dz
            sxz += dx * dz
    if sxx + szz <= 0.0:
        return False, mx, mz, 1.0, 0.0, np.nan, cnt
    th = 0.5 * math.atan2(2.0 * sxz, sxx - szz)
    ux = math.cos(th)
    uz = math.sin(th)
    if ux < 0.0:
        ux = -ux
        uz = -uz
    lam = 0.5 * (sxx + szz) - _hyp(0.5 * (sxx - szz), sxz)
    if lam < 0.0:
        lam = 0.0
    return True, mx, mz, ux, uz, math.sqrt(lam / cnt), cnt


@njit(cache=True, inline="always")
def _det3(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """Determinant of the 3x3 matrix [[m00, m01, m02], [m10, m11, m12], [m20, m21, m22]]."""
    return (
        m00 * (m11 * m22 - m12 * m21)
        - m01 * (m10 * m22 - m12 * m20)
        + m02 * (m10 * m21 - m11 * m20)
    )


@njit(cache=True)
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric 3x3 system [[a00, a01, a02], [a01, a11, a12], [a02, a12, a22]]·s = b
    by Cramer's rule, on scalars (no arrays to allocate); (ok, s0, s1, s2)."""
    det = _det3(a00, a01, a02, a01, a11, a12, a02, a12, a22)
    scale = abs(a00) + abs(a11) + abs(a22)
    if not (abs(det) > 1e-14 * scale * scale * scale) or not math.isfinite(det):
        return False, 0.0, 0.0, 0.0
    s0 = _det3(b0, a01, a02, b1, a11, a12, b2, a12, a22) / det
    s1 = _det3(a00, b0, a02, a01, b1, a12, a02, b2, a22) / det
    s2 = _det3(a00, a01, b0, a01, a11, b1, a02, a12, b2) / det
    return True, s0, s1, s2


@njit(cache=True)
def _kasa(x, z, keep, n):
    """Algebraic (Kåsa) circle of the kept points: (ok, cx, cz, r, count)."""
    cnt = 0
    sx = 0.0
    sz = 0.0
    for i in range(n):
        if keep[i]:
            cnt += 1
            sx += x[i]
            sz += z[i]
    if cnt < 3:
        return False, 0.0, 0.0, np.nan, cnt
    mx = sx / cnt
    mz = sz / cnt
    a00 = a01 = a02 = a11 = a12 = 0.0
    b0 = b1 = b2 = 0.0
    ext = 0.0
    for i in range(n):
        if keep[i]:
            qx = x[i] - mx
            qz = z[i] - mz
            ext = max(ext, abs(qx), abs(qz))
            q2 = qx * qx + qz * qz
            a00 += qx * qx
            a01 += qx * qz
            a02 += qx
            a11 += qz * qz
            a12 += qz
            b0 += qx * q2
            b1 += qz * q2
            b2 += q2
    if ext <= 0.0:
        return False, 0.0, 0.0, np.nan, cnt
    ok, s0, s1, s2 = _solve3(a00, a01, a02, a11, a12, float(cnt), b0, b1, b2)
    if not ok:
        return False, 0.0, 0.0, np.nan, cnt
    cx = 0.5 * s0
    cz = 0.5 * s1
    r2 = s2 + cx * cx + cz * cz
    if not (r2 > 0.0) or not math.isfinite(r2):
        return False, 0.0, 0.0, np.nan, cnt
    return True, cx + mx, cz + mz, math.sqrt(r2), cnt


@njit(cache=True)
def _gauss_newton(x, z, keep, n, cx, cz, r):
    """Geometric circle fit of the kept points from a start (cx, cz, r): (ok, cx, cz, r, rms, n)."""
    # Work relative to the start centre for conditioning.
    ox = cx
    oz = cz
    cx = 0.0
    cz = 0.0
    cnt = 0
    for _ in range(8):
        a00 = a01 = a02 = a11 = a12 = 0.0
        b0 = b1 = b2 = 0.0
        cnt = 0
        for i in range(n):
            if keep[i]:
                dx = x[i] - ox - cx
                dz = z[i] - oz - cz
                d = _hyp(dx, dz)
                if d == 0.0:
                    continue
                cnt += 1
                j0 = -dx / d
                j1 = -dz / d
                res = d - r
                a00 += j0 * j0
                a01 += j0 * j1
                a02 -= j0
                a11 += j1 * j1
                a12 -= j1
                b0 -= j0 * res
                b1 -= j1 * res
                b2 += res
        if cnt < 3:
            return False, 0.0, 0.0, np.nan, np.nan, cnt
        ok, s0, s1, s2 = _solve3(a00, a01, a02, a11, a12, float(cnt), b0, b1, b2)
        if not ok:
            break
        cx += s0
        cz += s1
        r += s2
        if max(abs(s0), abs(s1), abs(s2)) < 1e-7:
            break
    r = abs(r)
    if not (math.isfinite(r) and math.isfinite(cx) and math.isfinite(cz)):
        return False, 0.0, 0.0, np.nan, np.nan, cnt
    ss = 0.0
    cnt = 0
    for i in range(n):
        if keep[i]:
            res = _hyp(x[i] - ox - cx, z[i] - oz - cz) - r
            ss += res * res
            cnt += 1
    return True, cx + ox, cz + oz, r, math.sqrt(ss / cnt), cnt


@njit(cache=True)
def _circle(x, z, keep, n):
    """Least-squares circle of the kept points: Kåsa, then Gauss–Newton on the geometric distance.

    Returns (ok, cx, cz, r, rms, count)."""
    ok, cx, cz, r, cnt = _kasa(x, z, keep, n)
    if not ok:
        return False, 0.0, 0.0, np.nan, np.nan, cnt
    return _gauss_newton(x, z, keep, n, cx, cz, r)


@njit(cache=True)
def _select(a, k, n):
    """The k-th smallest of ``a[:n]`` (no NaN), reordering ``a`` in place: quickselect with
    Hoare's partition around a median of three."""
    lo = 0
    hi = n - 1
    while hi > lo:
        mid = (lo + hi) >> 1
        if a[mid] < a[lo]:
            a[lo], a[mid] = a[mid], a[lo]
        if a[hi] < a[mid]:
            a[hi], a[mid] = a[mid], a[hi]
            if a[mid] < a[lo]:
                a[lo], a[mid] = a[mid], a[lo]
        pivot = a[mid]
        i = lo
        j = hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while pivot < a[j]:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return a[k]


@njit(cache=True)
def _has_nan(r, n):
    for i in range(n):
        if math.isnan(r[i]):
            return True
    return False


@njit(cache=True)
def _kth_smallest(r, n, k):
    """``np.partition(r[:n], k)[k]`` without its copies; ``r`` is left as it is."""
    if _has_nan(r, n):
        return np.partition(r[:n].copy(), k)[k]
    return _select(r[:n].copy(), k, n)


@njit(cache=True)
def _median(r, n):
    """``np.median(r[:n])``: an order statistic, or the mean of the middle two; ``r`` is left as
    it is."""
    if n == 0 or _has_nan(r, n):
        return np.median(r[:n])
    a = r[:n].copy()
    half = n >> 1
    if n & 1:
        return _select(a, half, n)
    lo = _select(a, half - 1, n)
    hi = a[half]
    for i in range(half + 1, n):
        hi = min(hi, a[i])
    return (lo + hi) / 2


@njit(cache=True)
def _trim_keep(r, keep, n, frac):
    """Keep the ``frac`` share of points with the smallest residuals (a least-trimmed C-step)."""
    h = max(int(frac * n), 2)
    if h >= n:
        for i in range(n):
            keep[i] = True
        return
    cut = _kth_smallest(r, n, h - 1)
    for i in range(n):
        keep[i] = r[i] <= cut


@njit(cache=True)
def _threshold_keep(r, keep, n, trim_k, floor):
    """Keep residuals within max(floor, trim_k · robust sigma); True when the set changed."""
    thr = max(floor, trim_k * 1.4826 * _median(r, n))
    changed = False
    for i in range(n):
        k = r[i] <= thr
        if k != keep[i]:
            changed = True
            keep[i] = k
    return changed


@njit(cache=True)
def _robust_line(x, z, n, keep, trim_k, floor):
    """Robust TLS line over x[:n], z[:n]; ``keep`` returns the inliers.

    A least-trimmed C-step on the best 60 % of the points (so that a ghost run of up to ~40 %
    cannot hold the fit), then rejection beyond ``trim_k`` robust sigmas (MAD of all residuals).
    """
    for i in range(n):
        keep[i] = True
    r = np.empty(n)
    ok, mx, mz, ux, uz, rms, cnt = _tls(x, z, keep, n)
    for rnd in range(4):
        if not ok:
            break
        for i in range(n):
            r[i] = abs(-(x[i] - mx) * uz + (z[i] - mz) * ux)
        if rnd < 1:
            _trim_keep(r, keep, n, 0.6)
        elif not _threshold_keep(r, keep, n, trim_k, floor):
            break
        ok, mx, mz, ux, uz, rms, cnt = _tls(x, z, keep, n)
    return ok, mx, mz, ux, uz, rms, cnt


@njit(cache=True)
def _robust_circle(x, z, n, keep, trim_k, floor):
    """Robust circle over x[:n], z[:n], started from the inliers marked in ``keep`` (those of the
    robust line, which has already shed ghost runs); then rejection beyond ``trim_k`` robust sigmas
    over all points. ``keep`` returns the inliers."""
    r = np.empty(n)
    ok, cx, cz, rad, rms, cnt = _circle(x, z, keep, n)
    for _ in range(3):
        if not ok:
            break
        for i in range(n):
            r[i] = abs(_hyp(x[i] - cx, z[i] - cz) - rad)
        if not _threshold_keep(r, keep, n, trim_k, floor):
            break
        ok, cx, cz, rad, rms, cnt = _gauss_newton(x, z, keep, n, cx, cz, rad)
    return ok, cx, cz, rad, rms, cnt


@njit(cache=True)
def _model_dist(mod, px, pz):
    """Distance of a point to a segment model row [kind, a, b, c, d]."""
    k = mod[0]
    if k == 0:
        return abs(-(px - mod[1]) * mod[4] + (pz - mod[2]) * mod[3])
    if k == 1:
        return abs(_hyp(px - mod[1], pz - mod[2]) - mod[3])
    return np.inf


@njit(cache=True)
def _line_circle(mx, mz, ux, uz, cx, cz, r, refx, refz):
    """Intersection of a line and a circle nearest to the reference; (ok, x, z, |sin|)."""
    fx = mx - cx
    fz = mz - cz
    bq = fx * ux + fz * uz
    cq = fx * fx + fz * fz - r * r
    disc = bq * bq - cq
    if disc < 0.0:
        return False, 0.0, 0.0, 0.0
    sq = math.sqrt(disc)
    x1 = mx + (-bq - sq) * ux
    z1 = mz + (-bq - sq) * uz
    x2 = mx + (-bq + sq) * ux
    z2 = mz + (-bq + sq) * uz
    if (x1 - refx) ** 2 + (z1 - refz) ** 2 <= (x2 - refx) ** 2 + (z2 - refz) ** 2:
        px, pz = x1, z1
    else:
        px, pz = x2, z2
    # Angle between the line and the circle's tangent = angle between the radius and the normal.
    s = abs((px - cx) * ux + (pz - cz) * uz) / r
    return True, px, pz, s


@njit(cache=True)
def _intersect(ma, mb, refx, refz):
    """Intersection of two segment models nearest to the reference; (ok, x, z, |sin|)."""
    ka = ma[0]
    kb = mb[0]
    if ka == 0 and kb == 0:
        cross = ma[3] * mb[4] - ma[4] * mb[3]
        if abs(cross) < 1e-12:
            return False, 0.0, 0.0, 0.0
        dx = mb[1] - ma[1]
        dz = mb[2] - ma[2]
        s = (dx * mb[4] - dz * mb[3]) / cross
        return True, ma[1] + s * ma[3], ma[2] + s * ma[4], abs(cross)
    if ka == 0 and kb == 1:
        return _line_circle(ma[1], ma[2], ma[3], ma[4], mb[1], mb[2], mb[3], refx, refz)
    if ka == 1 and kb == 0:
        return _line_circle(mb[1], mb[2], mb[3], mb[4], ma[1], ma[2], ma[3], refx, refz)
    if ka == 1 and kb == 1:
        dx = mb[1] - ma[1]
        dz = mb[2] - ma[2]
        d = _hyp(dx, dz)
        if d == 0.0 or d > ma[3] + mb[3] or d < abs(ma[3] - mb[3]):
            return False, 0.0, 0.0, 0.0
        a = (ma[3] * ma[3] - mb[3] * mb[3] + d * d) / (2.0 * d)
        h = math.sqrt(max(ma[3] * ma[3] - a * a, 0.0))
        bx = ma[1] + a * dx / d
        bz = ma[2] + a * dz / d
        x1 = bx + h * dz / d
        z1 = bz - h * dx / d
        x2 = bx - h * dz / d
        z2 = bz + h * dx / d
        if (x1 - refx) ** 2 + (z1 - refz) ** 2 <= (x2 - refx) ** 2 + (z2 - refz) ** 2:
            px, pz = x1, z1
        else:
            px, pz = x2, z2
        # Angle between the two radii at the intersection = angle between the tangents.
        r1x = (px - ma[1]) / ma[3]
        r1z = (pz - ma[2]) / ma[3]
        r2x = (px - mb[1]) / mb[3]
        r2z = (pz - mb[2]) / mb[3]
        return True, px, pz, abs(r1x * r2z - r1z * r2x)
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _nearest_sq(x, z, n, px, pz):
    """Index of the first of the points nearest to (px, pz), and its squared distance (−1, inf
    when none is finite). Four interleaved running minima, merged by (distance, index): the same
    answer as one pass, without one long chain of dependent compares."""
    b0 = b1 = b2 = b3 = np.inf
    i0 = i1 = i2 = i3 = -1
    i = 0
    while i + 4 <= n:
        d0 = (x[i] - px) ** 2 + (z[i] - pz) ** 2
        d1 = (x[i + 1] - px) ** 2 + (z[i + 1] - pz) ** 2
        d2 = (x[i + 2] - px) ** 2 + (z[i + 2] - pz) ** 2
        d3 = (x[i + 3] - px) ** 2 + (z[i + 3] - pz) ** 2
        if d0 < b0:
            b0 = d0
            i0 = i
        if d1 < b1:
            b1 = d1
            i1 = i + 1
        if d2 < b2:
            b2 = d2
            i2 = i + 2
        if d3 < b3:
            b3 = d3
            i3 = i + 3
        i += 4
    while i < n:
        d0 = (x[i] - px) ** 2 + (z[i] - pz) ** 2
        if d0 < b0:
            b0 = d0
            i0 = i
        i += 1
    best = i0
    bd = b0
    if b1 < bd or (b1 == bd and 0 <= i1 < best):
        bd = b1
        best = i1
    if b2 < bd or (b2 == bd and 0 <= i2 < best):
        bd = b2
        best = i2
    if b3 < bd or (b3 == bd and 0 <= i3 < best):
        bd = b3
        best = i3
    return best, bd


@njit(cache=True)
def _nearest(x, z, n, px, pz):
    best, bd = _nearest_sq(x, z, n, px, pz)
    return best, math.sqrt(bd)


@njit(cache=True)
def _nearest_all(x, z, n, cur, idx, dmin):
    """Index of (and distance to) the valid point nearest to each corner (the first of equals)."""
    for k in range(cur.shape[0]):
        best, bd = _nearest_sq(x, z, n, cur[k, 0], cur[k, 1])
        idx[k] = best
        dmin[k] = math.sqrt(bd)


@njit(cache=True)
def _segment_bounds(n, cur, idx, seg_lo, seg_hi, s, prm, gsl, gsh):
    """Index range [i0, i1) of segment s and its guard bands, from the corners' nearest points."""
    gfrac = prm[3]
    lo = seg_lo[s]
    hi = seg_hi[s]
    i0 = 0 if lo < 0 else idx[lo] + 1
    i1 = n if hi < 0 else idx[hi]
    g_lo = gsl[s]
    g_hi = gsh[s]
    if lo >= 0 and hi >= 0:
        length = _hyp(cur[hi, 0] - cur[lo, 0], cur[hi, 1] - cur[lo, 1])
        g_lo = min(g_lo, gfrac * length)
        g_hi = min(g_hi, gfrac * length)
    return i0, i1, g_lo, g_hi


@njit(cache=True)
def _seg_point_dist(px, pz, ax, az, bx, bz):
    """Distance of a point to the segment a–b."""
    ex = bx - ax
    ez = bz - az
    den = ex * ex + ez * ez
    t = 0.0
    if den > 0.0:
        t = ((px - ax) * ex + (pz - az) * ez) / den
        t = min(1.0, max(0.0, t))
    return _hyp(px - ax - t * ex, pz - az - t * ez)


@njit(cache=True)
def _join_distance(x, z, n, start, step, cx, cz, model, thr, g_max):
    """Walking from index ``start`` by ``step``, the distance from the corner (cx, cz) of the
    first of three consecutive points within ``thr`` of ``model``; ``g_max`` if none; −1 (no
    measurement) if fewer than three points lie within ``g_max`` of the corner at all."""
    i = start
    run = 0
    first = -1
    visited = 0
    while 0 <= i < n:
        d = _hyp(x[i] - cx, z[i] - cz)
        if d > g_max:
            break
        visited += 1
        if _model_dist(model, x[i], z[i]) <= thr:
            if run == 0:
                first = i
            run += 1
            if run == 3:
                return _hyp(x[first] - cx, z[first] - cz)
        else:
            run = 0
        i += step
    if visited < 3:
        # No points near the corner on this side (a dropout, removed ghosts): no measurement.
        return -1.0
    return g_max


@njit(cache=True)
def _adapt_guards(x, z, n, cur, near, seg_lo, seg_hi, models, rms, bead, prm, gsl, gsh):
    """Set each corner's guard band to the extent of its toe fillet or chamfer.

    Walking away from a corner along each neighbouring segment, the profile joins that segment's
    fit at the first of three consecutive points within max(guard_k · rms, guard_floor_mm). A
    fillet between two surfaces has both tangent points at (nearly) the same distance from the
    corner, so the guard on both sides is the larger join distance, or the join distance on the
    long side when the other side is the short bead (whose own fit is the uncertain one). Clamped
    to [guard_min_mm, guard_max_mm], with a 15 % margin. ``near`` holds the index of the point
    nearest to each corner (:func:`_nearest_all`)."""
    g_min = prm[20]
    g_max = prm[21]
    g_k = prm[22]
    g_floor = prm[23]
    S = seg_lo.shape[0]
    for a in range(S - 1):
        b = a + 1
        k = seg_hi[a]
        if k < 0 or seg_lo[b] != k:
            continue
        ok_a = models[a, 0] >= 0.0
        ok_b = models[b, 0] >= 0.0
        da = 0.0
        db = 0.0
        if ok_a:
            thr = max(g_k * rms[a], g_floor)
            da = _join_distance(
                x, z, n, near[k] - 1, -1, cur[k, 0], cur[k, 1], models[a], thr, g_max
            )
        if ok_b:
            thr = max(g_k * rms[b], g_floor)
            db = _join_distance(
                x, z, n, near[k] + 1, 1, cur[k, 0], cur[k, 1], models[b], thr, g_max
            )
        ok_a = ok_a and da >= 0.0
        ok_b = ok_b and db >= 0.0
        if ok_a and ok_b:
            if a == bead:
                g = db
            elif b == bead:
                g = da
            else:
                g = max(da, db)
        elif ok_a:
            g = da
        elif ok_b:
            g = db
        else:
            continue  # no measurement on either side: keep the guard
        g = min(max(1.15 * g, g_min), g_max)
        gsh[a] = g
        gsl[b] = g


@njit(cache=True)
def _behind(x, z, n, cur, tol, slope, reach, out):
    """Mark points hidden behind the corner polyline P1 → … → PK (ghosts of inter-reflection).

    A point between P1 and PK in x that lies more than ``tol`` farther from the sensor (larger z)
    than the polyline at its x, and more than ``tol`` from it, cannot be a direct view of the
    surface: the metal is in front of it. Beyond P1 and PK (within ``reach``) the surface is taken
    to run on from the outer corner, falling away at most at ``slope``: mirror ghosts of the bead
    run on beneath the plate edge there. Nothing is marked when the corners are out of x order by
    more than ``tol`` (a collapsed open V-root puts P2, P3 and P4 on one spot, in any order).
    """
    K = cur.shape[0]
    for i in range(n):
        out[i] = False
    for k in range(1, K):
        if not (cur[k, 0] >= cur[k - 1, 0] - tol):
            return
    for i in range(n):
        xi = x[i]
        if not (cur[0, 0] < xi < cur[K - 1, 0]):
            # Just beyond an outer corner the surface runs on: a point deeper than a surface
            # falling away from that corner at ``slope`` (within ``reach`` of it) is inside the
            # metal too.
            if xi <= cur[0, 0]:
                dx = cur[0, 0] - xi
                zp = cur[0, 1] + slope * dx
            else:
                dx = xi - cur[K - 1, 0]
                zp = cur[K - 1, 1] + slope * dx
            if dx < reach and z[i] - zp > tol:
                out[i] = True
            continue
        k = 1
        while k < K - 1 and cur[k, 0] < xi:
            k += 1
        x0 = cur[k - 1, 0]
        x1 = cur[k, 0]
        t = 0.0 if x1 <= x0 else (xi - x0) / (x1 - x0)
        zp = cur[k - 1, 1] + t * (cur[k, 1] - cur[k - 1, 1])
        if z[i] - zp <= tol:
            continue
        dmin = np.inf
        for j in range(1, K):
            d = _seg_point_dist(xi, z[i], cur[j - 1, 0], cur[j - 1, 1], cur[j, 0], cur[j, 1])
            dmin = min(dmin, d)
        if dmin > tol:
            out[i] = True


@njit(cache=True)
def _fit_segments(
    x,
    z,
    n,
    cur,
    near,
    seg_lo,
    seg_hi,
    seg_curve,
    seg_anchor,
    prm,
    models,
    line_models,
    rms,
    cnts,
    used,
    lock,
    gsl,
    gsh,
    cand,
):
    """Assign points to segments by the current corners (``near``: each corner's nearest point)
    and fit each one robustly.

    ``cand`` holds each point's candidate segment from the previous round (−1: none); when the
    new assignment is the same, the fits would be too, and the function returns True without
    fitting (converged). ``lock[s]`` = 0 / 1 forces a line / circle on a curved segment (−1:
    choose by the residuals), which stops limit cycles where a segment flips between the two."""
    window = prm[4]
    min_pts = int(prm[6])
    trim_k = prm[7]
    floor = prm[8]
    auto_curve = prm[9] > 0.5
    gain = prm[10]
    min_curve_rms = prm[11]
    rmin = prm[12]
    rmax = prm[13]
    max_outer = int(prm[28])
    S = seg_lo.shape[0]
    nc = np.full(n, -1, np.int64)
    counts = np.zeros(S, np.int64)
    hidden = np.empty(n, np.bool_)
    _behind(x, z, n, cur, prm[26], prm[29], prm[30], hidden)
    for s in range(S):
        lo = seg_lo[s]
        hi = seg_hi[s]
        i0, i1, g_lo, g_hi = _segment_bounds(n, cur, near, seg_lo, seg_hi, s, prm, gsl, gsh)
        anc = seg_anchor[s]
        c = 0
        for i in range(i0, i1):
            if hidden[i]:
                continue
            if lo >= 0:
                d = _hyp(x[i] - cur[lo, 0], z[i] - cur[lo, 1])
                if d < g_lo:
                    continue
                if hi < 0:
                    if anc >= 0:
                        d = _seg_point_dist(
                            x[i], z[i], cur[lo, 0], cur[lo, 1], cur[anc, 0], cur[anc, 1]
                        )
                    if d > window:
                        continue
            if hi >= 0:
                d = _hyp(x[i] - cur[hi, 0], z[i] - cur[hi, 1])
                if d < g_hi:
                    continue
                if lo < 0:
                    if anc >= 0:
                        d = _seg_point_dist(
                            x[i], z[i], cur[hi, 0], cur[hi, 1], cur[anc, 0], cur[anc, 1]
                        )
                    if d > window:
                        continue
            nc[i] = s
            c += 1
        if c < min_pts and lo >= 0 and hi >= 0:
            # A short inner segment (narrow bead) starved by its guard bands: take its points
            # closer to the corners too, rather than lose it.
            c = 0
            for i in range(i0, i1):
                if hidden[i]:
                    continue
                if _hyp(x[i] - cur[lo, 0], z[i] - cur[lo, 1]) < prm[20]:
                    continue
                if _hyp(x[i] - cur[hi, 0], z[i] - cur[hi, 1]) < prm[20]:
                    continue
                nc[i] = s
                c += 1
        counts[s] = c
    # Refit only the segments whose points changed (the outer ones rarely do after round one).
    changed = np.zeros(S, np.bool_)
    for i in range(n):
        if nc[i] != cand[i]:
            if nc[i] >= 0:
                changed[nc[i]] = True
            if cand[i] >= 0:
                changed[cand[i]] = True
    same = True
    for s in range(S):
        if changed[s]:
            same = False
    if same:
        return True
    for i in range(n):
        if cand[i] == -2:  # first round: nothing fitted yet
            changed[:] = True
            break
    for i in range(n):
        cand[i] = nc[i]
        if used[i] >= 0 and changed[used[i]]:
            used[i] = -1
    bx = np.empty(n)
    bz = np.empty(n)
    bi = np.empty(n, np.int64)
    keep = np.empty(n, np.bool_)
    keep2 = np.empty(n, np.bool_)
    for s in range(S):
        if not changed[s]:
            continue
        # Long outer surfaces are fitted on every stride-th point: their fits are far better
        # determined than the corners need, and they dominate the cost.
        stride = 1
        if (seg_lo[s] < 0 or seg_hi[s] < 0) and counts[s] > max_outer:
            stride = (counts[s] + max_outer - 1) // max_outer
        c = 0
        j = 0
        for i in range(n):
            if nc[i] == s:
                if j % stride == 0:
                    bx[c] = x[i]
                    bz[c] = z[i]
                    bi[c] = i
                    c += 1
                j += 1
        models[s, 0] = -1.0
        line_models[s, 0] = -1.0
        rms[s] = np.nan
        cnts[s] = 0
        if c < min_pts:
            continue
        ok, mx, mz, ux, uz, lrms, lcnt = _robust_line(bx, bz, c, keep, trim_k, floor)
        if not ok or lcnt < min_pts:
            continue
        line_models[s, 0] = 0.0
        line_models[s, 1] = mx
        line_models[s, 2] = mz
        line_models[s, 3] = ux
        line_models[s, 4] = uz
        models[s, :] = line_models[s, :]
        rms[s] = lrms
        cnts[s] = lcnt
        chosen_circle = False
        want = auto_curve and seg_curve[s] == 1 and c >= max(min_pts, 6)
        if want and lock[s] == -1:
            want = lrms > min_curve_rms
        elif lock[s] == 0:
            want = False
        if want:
            keep2[:c] = keep[:c]
            okc, cx, cz, rad, crms, ccnt = _robust_circle(bx, bz, c, keep2, trim_k, floor)
            # F-test of the extra parameter: the circle must explain clearly more than noise.
            f_stat = (lrms * lrms * lcnt - crms * crms * ccnt) * max(ccnt - 3, 1)
            f_stat /= max(crms * crms * ccnt, 1e-30)
            better = f_stat > gain or lock[s] == 1
            if okc and ccnt >= min_pts and rmin <= rad <= rmax and better:
                models[s, 0] = 1.0
                models[s, 1] = cx
                models[s, 2] = cz
                models[s, 3] = rad
                models[s, 4] = 0.0
                rms[s] = crms
                cnts[s] = ccnt
                chosen_circle = True
        for k in range(c):
            if keep2[k] if chosen_circle else keep[k]:
                used[bi[k]] = s
    return False


@njit(cache=True)
def _bead_mid(model, p2x, p2z, p4x, p4z, cenx, cenz):
    """P3: half way by arc length from P2 to P4 on the bead model."""
    mx = 0.5 * (p2x + p4x)
    mz = 0.5 * (p2z + p4z)
    if model[0] != 1.0:
        return mx, mz
    cx = model[1]
    cz = model[2]
    r = model[3]
    dx = mx - cx
    dz = mz - cz
    d = _hyp(dx, dz)
    if d < 1e-9 * r:
        # P2, P4 diametrically opposite: take the perpendicular, towards the bead's points.
        dx = -(p4z - p2z)
        dz = p4x - p2x
        d = _hyp(dx, dz)
        if d == 0.0:
            return mx, mz
    ux = dx / d
    uz = dz / d
    ax, az = cx + r * ux, cz + r * uz
    bx, bz = cx - r * ux, cz - r * uz
    if (ax - cenx) ** 2 + (az - cenz) ** 2 <= (bx - cenx) ** 2 + (bz - cenz) ** 2:
        return ax, az
    return bx, bz


@njit(cache=True)
def _side_end(x, z, n, model, rms, ax, az, step, hidden):
    """Lower end of a groove side at an open root: walking from the point nearest to the sides'
    intersection (ax, az) in direction ``step``, the first of three consecutive points within
    max(4·rms, 0.05 mm) of the side's line, projected onto it. (ok, x, z). Points ``hidden``
    behind the corner polyline (mirror ghosts, often in every other column of a glossy bevel) are
    skipped: they neither start the walk nor break a run."""
    if model[0] != 0.0:
        return False, 0.0, 0.0
    j = -1
    best = np.inf
    for i in range(n):
        if not hidden[i]:
            d = (x[i] - ax) ** 2 + (z[i] - az) ** 2
            if d < best:
                best = d
                j = i
    if j < 0:
        return False, 0.0, 0.0
    thr = max(4.0 * rms, 0.05)
    i = j
    run = 0
    first = -1
    while 0 <= i < n:
        if hidden[i]:
            i += step
            continue
        if _model_dist(model, x[i], z[i]) <= thr:
            if run == 0:
                first = i
            run += 1
            if run == 3:
                t = (x[first] - model[1]) * model[3] + (z[first] - model[2]) * model[4]
                return True, model[1] + t * model[3], model[2] + t * model[4]
        else:
            run = 0
        if _hyp(x[i] - ax, z[i] - az) > 15.0:
            break
        i += step
    return False, 0.0, 0.0


@njit(cache=True)
def _corners(
    x,
    z,
    n,
    cur,
    models,
    line_models,
    corner_a,
    corner_b,
    bead,
    seg_lo,
    seg_hi,
    used,
    prm,
    new,
    corrected,
    csin,
    allow_apex,
    tangent_at,
    rms,
):
    """New corners from the fits; returns True when the bead collapsed (apex).

    The bead collapses (P2 = P3 = P4 at the intersection of the sides) only when the initial
    estimate already put P2 and P4 together (``allow_apex``): a bead that loses its points on the
    way is a failed fit, and its corners stay uncorrected."""
    K = corner_a.shape[0]
    min_sin = prm[14]
    p2 = seg_lo[bead]
    p4 = seg_hi[bead]
    apex = models[bead, 0] < 0.0 and allow_apex
    for k in range(K):
        new[k, 0] = cur[k, 0]
        new[k, 1] = cur[k, 1]
        corrected[k] = False
        csin[k] = np.nan
    for k in range(K):
        a = corner_a[k]
        b = corner_b[k]
        if a < 0:
            continue
        if apex and (k == p2 or k == p4):
            a = bead - 1
            b = bead + 1
        if models[a, 0] < 0.0 or models[b, 0] < 0.0:
            continue
        ma = models[a]
        j = tangent_at[k]
        if j >= 0 and ma[0] == 1.0:
            # P5 uses the brace wall's tangent line at P1, not the curved wall itself.
            if not corrected[j]:
                continue
            rx = new[j, 0] - ma[1]
            rz = new[j, 1] - ma[2]
            rr = _hyp(rx, rz)
            if rr == 0.0:
                continue
            tx = -rz / rr
            tz = rx / rr
            if tx < 0.0:
                tx = -tx
                tz = -tz
            ma = np.array([0.0, ma[1] + ma[3] * rx / rr, ma[2] + ma[3] * rz / rr, tx, tz])
        ok, px, pz, s = _intersect(ma, models[b], cur[k, 0], cur[k, 1])
        if not ok or s < min_sin:
            # A circle that misses (or grazes) its neighbour: fall back to both lines.
            if line_models[a, 0] < 0.0 or line_models[b, 0] < 0.0:
                continue
            ok, px, pz, s = _intersect(line_models[a], line_models[b], cur[k, 0], cur[k, 1])
            if not ok or s < min_sin:
                continue
        new[k, 0] = px
        new[k, 1] = pz
        corrected[k] = True
        csin[k] = s
    if apex and corrected[p2] and corrected[p4]:
        # Open root: the groove bottom is the midpoint of the sides' lower ends (the top corners
        # of the root faces); without a gap those ends meet at the sides' intersection.
        ax = new[p2, 0]
        az = new[p2, 1]
        _, gap = _nearest(x, z, n, ax, az)
        if gap > prm[2]:
            hidden = np.empty(n, np.bool_)
            _behind(x, z, n, new, prm[26], prm[29], prm[30], hidden)
            ok_l, lx, lz = _side_end(x, z, n, models[bead - 1], rms[bead - 1], ax, az, -1, hidden)
            ok_r, rx, rz = _side_end(x, z, n, models[bead + 1], rms[bead + 1], ax, az, 1, hidden)
            if ok_l and ok_r:
                for k in (p2, p4):
                    new[k, 0] = 0.5 * (lx + rx)
                    new[k, 1] = 0.5 * (lz + rz)
    # P3 on the bead.
    for k in range(K):
        if corner_a[k] >= 0:
            continue
        if apex:
            if corrected[p2]:
                new[k, 0] = new[p2, 0]
                new[k, 1] = new[p2, 1]
                corrected[k] = True
            continue
        if not (corrected[p2] and corrected[p4]):
            continue
        cx = 0.0
        cz = 0.0
        c = 0
        for i in range(n):
            if used[i] == bead:
                cx += x[i]
                cz += z[i]
                c += 1
        if c == 0:
            continue
        px, pz = _bead_mid(
            models[bead], new[p2, 0], new[p2, 1], new[p4, 0], new[p4, 1], cx / c, cz / c
        )
        new[k, 0] = px
        new[k, 1] = pz
        corrected[k] = True
    return apex


@njit(cache=True)
def _assign_hash(cand, n):
    """A fingerprint of a point-to-segment assignment (for limit-cycle detection)."""
    h = np.int64(1469598103934665603)
    for i in range(n):
        h = (h ^ np.int64(cand[i] + 3 + 8 * i)) * np.int64(1099511628211)
    return h


@njit(cache=True)
def _fit_cost(x, z, n, models, used):
    """Mean squared residual of the fitted points to their segment fits, mm²."""
    ss = 0.0
    c = 0
    for i in range(n):
        s = used[i]
        if s >= 0:
            d = _model_dist(models[s], x[i], z[i])
            ss += d * d
            c += 1
    return ss / c if c > 0 else np.inf


@njit(cache=True)
def _correct_kernel(
    x, z, init, seg_lo, seg_hi, seg_curve, seg_anchor, corner_a, corner_b, tangent_at, bead, prm
):
    n = x.shape[0]
    K = init.shape[0]
    S = seg_lo.shape[0]
    max_iter = int(prm[0])
    tol = prm[1]
    guard = prm[2]
    window = prm[4]
    span_outer = prm[5]
    noise_mm = prm[15]
    noise_k = prm[16]
    max_shift = prm[17]
    snap = prm[18]

    cur = init.copy()
    new = np.empty_like(init)
    models = np.full((S, 5), -1.0)
    line_models = np.full((S, 5), -1.0)
    rms = np.full(S, np.nan)
    cnts = np.zeros(S, np.int64)
    used = np.full(n, -1, np.int64)
    corrected = np.zeros(K, np.bool_)
    csin = np.full(K, np.nan)
    converged = False
    apex = False
    it = 0
    delta = np.inf
    far = False
    lock = np.full(S, -1, np.int64)
    cand = np.full(n, -2, np.int64)
    hist_hash = np.zeros(max_iter + 1, np.int64)
    hist_cost = np.full(max_iter + 1, np.inf)
    hist_cur = np.zeros((max_iter + 1, K, 2))
    damped = False
    step_mm = prm[24]
    p2 = seg_lo[bead]
    p4 = seg_hi[bead]
    allow_apex = _hyp(init[p4, 0] - init[p2, 0], init[p4, 1] - init[p2, 1]) < prm[25]
    gsl = np.full(S, prm[2])
    gsh = np.full(S, prm[2])
    near = np.empty(K, np.int64)  # the point nearest to each corner of cur, per round
    near_d = np.empty(K)
    # First round: inner segments start with guard_frac of their length (capped), so that a
    # short bead is first fitted on its middle, away from both toe fillets.
    for s in range(S):
        lo = seg_lo[s]
        hi = seg_hi[s]
        if lo >= 0 and hi >= 0:
            length = _hyp(cur[hi, 0] - cur[lo, 0], cur[hi, 1] - cur[lo, 1])
            g0 = min(max(prm[2], prm[3] * length), prm[21])
            gsl[s] = g0
            gsh[s] = g0
    for it in range(1, max_iter + 1):
        _nearest_all(x, z, n, cur, near, near_d)
        if 2 <= it <= 3:
            # Guard bands follow the toe fillets (measured on the previous round's fits) for two
            # rounds, then stay, so that the final fit and the reported guards agree.
            _adapt_guards(x, z, n, cur, near, seg_lo, seg_hi, models, rms, bead, prm, gsl, gsh)
        same = _fit_segments(
            x,
            z,
            n,
            cur,
            near,
            seg_lo,
            seg_hi,
            seg_curve,
            seg_anchor,
            prm,
            models,
            line_models,
            rms,
            cnts,
            used,
            lock,
            gsl,
            gsh,
            cand,
        )
        if same and not damped:
            # The same points as last round: the same fits, the same corners.
            delta = 0.0
            converged = True
            break
        if same:
            # Damped last round: the same assignment (and fits) as then, the corners moved on.
            # Recorded, so that a cycle spanning this round measures its size from real corners.
            hist_hash[it] = hist_hash[it - 1]
            hist_cost[it] = hist_cost[it - 1]
            hist_cur[it, :, :] = cur
        else:
            # Limit cycles: the assignment returns to that of an earlier round (a point that
            # enters the bead moves P2, which pushes it out again). Keep the state of the cycle
            # whose fits explain their points best, and stop.
            h = _assign_hash(cand, n)
            hist_hash[it] = h
            hist_cost[it] = _fit_cost(x, z, n, models, used)
            hist_cur[it, :, :] = cur
            m = -1
            amp = 0.0
            for j in range(1, it - 1):
                if hist_hash[j] == h:
                    m = j
                    for q in range(j, it):
                        if hist_cost[q] < hist_cost[m]:
                            m = q
                    for q in range(j, it + 1):
                        for k in range(K):
                            amp = max(
                                amp,
                                _hyp(
                                    hist_cur[q, k, 0] - hist_cur[j, k, 0],
                                    hist_cur[q, k, 1] - hist_cur[j, k, 1],
                                ),
                            )
                    break
            if m >= 0:
                cur[:, :] = hist_cur[m]
                for i in range(n):
                    cand[i] = -2
                _nearest_all(x, z, n, cur, near, near_d)
                _fit_segments(
                    x,
                    z,
                    n,
                    cur,
                    near,
                    seg_lo,
                    seg_hi,
                    seg_curve,
                    seg_anchor,
                    prm,
                    models,
                    line_models,
                    rms,
                    cnts,
                    used,
                    lock,
                    gsl,
                    gsh,
                    cand,
                )
                apex = _corners(
                    x,
                    z,
                    n,
                    cur,
                    models,
                    line_models,
                    corner_a,
                    corner_b,
                    bead,
                    seg_lo,
                    seg_hi,
                    used,
                    prm,
                    new,
                    corrected,
                    csin,
                    allow_apex,
                    tangent_at,
                    rms,
                )
                for k in range(K):
                    if math.isfinite(new[k, 0]) and math.isfinite(new[k, 1]):
                        cur[k, 0] = new[k, 0]
                        cur[k, 1] = new[k, 1]
                # Not converged: the cycle's size is reported as the last move.
                delta = amp
                converged = amp < tol
                break
        if it == 3:
            # From here on each curved segment keeps the model it has now (no line/circle flips).
            for s in range(S):
                if seg_curve[s] == 1 and models[s, 0] >= 0.0:
                    lock[s] = int(models[s, 0])
        apex = _corners(
            x,
            z,
            n,
            cur,
            models,
            line_models,
            corner_a,
            corner_b,
            bead,
            seg_lo,
            seg_hi,
            used,
            prm,
            new,
            corrected,
            csin,
            allow_apex,
            tangent_at,
            rms,
        )
        delta = 0.0
        finite = True
        damped = False
        for k in range(K):
            if not (math.isfinite(new[k, 0]) and math.isfinite(new[k, 1])):
                finite = False
                continue
            # Damping: a corner moves at most step_mm per round, so one bad intermediate fit
            # cannot throw the assignment off.
            d = _hyp(new[k, 0] - cur[k, 0], new[k, 1] - cur[k, 1])
            if d > step_mm:
                new[k, 0] = cur[k, 0] + (new[k, 0] - cur[k, 0]) * step_mm / d
                new[k, 1] = cur[k, 1] + (new[k, 1] - cur[k, 1]) * step_mm / d
                d = step_mm
                damped = True
            delta = max(delta, d)
        if not finite:
            break
        cur[:, :] = new
        if delta < tol:
            converged = True
            break
        # A corner that has run off is not coming back: stop early, the guard rejects it.
        for k in range(K):
            if _hyp(cur[k, 0] - init[k, 0], cur[k, 1] - init[k, 1]) > 3.0 * max_shift:
                far = True
        if far:
            break

    # ---- guard ----
    # ``rest``: the verdict without the max_shift_mm check, which is applied last from the
    # largest shift ``moved``; so a wider max_shift_mm can be judged without a rerun (the
    # trajectory does not depend on it unless a corner ran off: ``far``).
    rest = 0
    n_corr = 0
    for k in range(K):
        if corrected[k]:
            n_corr += 1
        if not (math.isfinite(cur[k, 0]) and math.isfinite(cur[k, 1])):
            rest = 5
    if rest == 0 and n_corr == 0:
        rest = 4
    moved = 0.0
    if rest == 0:
        for k in range(K):
            moved = max(moved, _hyp(cur[k, 0] - init[k, 0], cur[k, 1] - init[k, 1]))
    idx = np.empty(K, np.int64)
    dmin = np.empty(K)
    _nearest_all(x, z, n, cur, idx, dmin)
    # Where each segment's final fit joins the profile, walking from each of its corners (the
    # status asks whether a side reaches its corner at all): the first of three consecutive
    # points within max(guard_k · rms, guard_floor_mm) of the fit; guard_max_mm if none within
    # it; −1 without a fit or points there.
    joins = np.full((S, 2), -1.0)
    for s in range(S):
        if models[s, 0] < 0.0:
            continue
        thr = max(prm[22] * rms[s], prm[23])
        for end in range(2):
            k = seg_lo[s] if end == 0 else seg_hi[s]
            if k < 0:
                continue
            step = 1 if end == 0 else -1
            joins[s, end] = _join_distance(
                x, z, n, idx[k] + step, step, cur[k, 0], cur[k, 1], models[s], thr, prm[21]
            )
    if rest == 0:
        for k in range(K):
            if dmin[k] > snap:
                rest = 3
        for k in range(1, K):
            if rest == 0 and idx[k] < idx[k - 1]:
                rest = 2
    reason = 1 if rest < 4 and moved > max_shift else rest

    # ---- segment labels, residual scale, noise flags, coverage ----
    labels = np.zeros(n, np.int64)
    gl = np.zeros(S)
    gh = np.zeros(S)
    for s in range(S):
        i0, i1, g_lo, g_hi = _segment_bounds(n, cur, idx, seg_lo, seg_hi, s, prm, gsl, gsh)
        gl[s] = g_lo
        gh[s] = g_hi
        if s == 0:
            i0 = 0
        if s == S - 1:
            i1 = n
        for i in range(max(i0 - 1, 0), min(i1 + 1, n)):
            labels[i] = s
    # A corner's nearest point falls in both neighbours' ranges; the later segment, written last,
    # labels it (the noise test below measures it against both neighbours' fits anyway).
    dist = np.empty(n)
    ss = 0.0
    cnt = 0
    for i in range(n):
        s = labels[i]
        d = _model_dist(models[s], x[i], z[i])
        if s > 0:
            d = min(d, _model_dist(models[s - 1], x[i], z[i]))
        if s < S - 1:
            d = min(d, _model_dist(models[s + 1], x[i], z[i]))
        dist[i] = d
        if used[i] >= 0:
            dd = _model_dist(models[used[i]], x[i], z[i])
            ss += dd * dd
            cnt += 1
    rms_all = math.sqrt(ss / cnt) if cnt > 0 else np.nan
    # The fitted points are trimmed inliers already, so their RMS is a robust residual scale.
    sigma = rms_all if cnt > 0 else 0.0
    thr = max(noise_mm, noise_k * sigma)
    noise = np.zeros(n, np.bool_)
    gk = np.full(K, guard)
    for s in range(S):
        if seg_lo[s] >= 0:
            gk[seg_lo[s]] = max(gk[seg_lo[s]], gl[s])
        if seg_hi[s] >= 0:
            gk[seg_hi[s]] = max(gk[seg_hi[s]], gh[s])
    for i in range(n):
        if not (dist[i] > thr):
            continue
        t = thr
        s = labels[i]
        # Points on a rounded toe (inside a guard band) sit off both fits by up to about the
        # rounding radius: only flag them when they are farther than the guard band itself.
        for k in range(K):
            if _hyp(x[i] - cur[k, 0], z[i] - cur[k, 1]) < 1.5 * gk[k]:
                t = max(thr, gk[k])
                break
        # Beyond an outer segment's window the surface may bend away from the local fit (a
        # cylinder): allow 10 % of the distance past the window.
        lo = seg_lo[s]
        hi = seg_hi[s]
        if lo < 0:
            d = _hyp(x[i] - cur[hi, 0], z[i] - cur[hi, 1])
            if d > window:
                t = thr + 0.1 * (d - window)
        if hi < 0:
            d = _hyp(x[i] - cur[lo, 0], z[i] - cur[lo, 1])
            if seg_anchor[s] >= 0:
                a = seg_anchor[s]
                d = _seg_point_dist(x[i], z[i], cur[lo, 0], cur[lo, 1], cur[a, 0], cur[a, 1])
            if d > window:
                t = thr + 0.1 * (d - window)
        if dist[i] > t:
            noise[i] = True
    hidden = np.empty(n, np.bool_)
    _behind(x, z, n, cur, prm[26], prm[29], prm[30], hidden)
    for i in range(n):
        if hidden[i]:
            noise[i] = True

    # Coverage: gap-free length of fitted points over the segment's expected length.
    nst = 0
    steps = np.empty(n // 4 + 1)
    for i in range(0, n - 1, 4):
        steps[nst] = _hyp(x[i + 1] - x[i], z[i + 1] - z[i])
        nst += 1
    spacing = _median(steps, nst) if nst > 0 else 0.0
    max_gap = max(3.0 * spacing, prm[19])
    covered = np.zeros(S)
    prev = np.full(S, -1, np.int64)
    for i in range(n):
        s = used[i]
        if s < 0:
            continue
        j = prev[s]
        if j >= 0:
            st = _hyp(x[i] - x[j], z[i] - z[j])
            if st <= max_gap:
                covered[s] += st
        prev[s] = i
    cov = np.zeros(S)
    for s in range(S):
        lo = seg_lo[s]
        hi = seg_hi[s]
        if lo >= 0 and hi >= 0:
            span = _hyp(cur[hi, 0] - cur[lo, 0], cur[hi, 1] - cur[lo, 1]) - gl[s] - gh[s]
        else:
            span = span_outer
        if span <= spacing:
            cov[s] = 1.0 if cnts[s] > 0 else 0.0
        else:
            cov[s] = min(1.0, covered[s] / span)
    # Extent: how much of an inner segment's corner-to-corner chord its fitted points span.
    extent = np.full(S, np.nan)
    for s in range(S):
        lo = seg_lo[s]
        hi = seg_hi[s]
        if lo < 0 or hi < 0:
            continue
        ex = cur[hi, 0] - cur[lo, 0]
        ez = cur[hi, 1] - cur[lo, 1]
        length = _hyp(ex, ez)
        if not (length > 0.0):
            continue
        tmin = np.inf
        tmax = -np.inf
        for i in range(n):
            if used[i] == s:
                t = ((x[i] - cur[lo, 0]) * ex + (z[i] - cur[lo, 1]) * ez) / length
                tmin = min(tmin, t)
                tmax = max(tmax, t)
        extent[s] = (tmax - tmin) / length if tmax >= tmin else 0.0
    return (
        delta,
        cur,
        corrected,
        csin,
        models,
        rms,
        cnts,
        used,
        labels,
        noise,
        cov,
        rms_all,
        it,
        converged,
        reason,
        apex,
        np.stack((gl, gh), axis=1),
        dmin,
        far,
        moved,
        rest,
        extent,
        joins,
    )


@njit(cache=True, nogil=True)
def _row_dist(a, b):
    """``np.hypot(*(a - b).T)`` for (K, 2) arrays."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = np.hypot(a[i, 0] - b[i, 0], a[i, 1] - b[i, 1])
    return out


@njit(cache=True, nogil=True)
def _fitted_spans(p, used, n_seg):
    """Distance (S,) between the first and the last point of ``p`` (M, 2) fitted to each segment
    (``used``: segment per point, −1 none); 0 for a segment without points."""
    first = np.full(n_seg, -1, np.int64)
    last = np.full(n_seg, -1, np.int64)
    for i in range(used.shape[0]):
        s = used[i]
        if s >= 0:
            if first[s] < 0:
                first[s] = i
            last[s] = i
    out = np.zeros(n_seg)
    for s in range(n_seg):
        a = first[s]
        if a >= 0:
            b = last[s]
            out[s] = np.hypot(p[b, 0] - p[a, 0], p[b, 1] - p[a, 1])
    return out


@njit(cache=True, nogil=True)
def _all_finite(a):
    """``np.isfinite(a).all()`` for a (K, 2) array."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@njit(cache=True, nogil=True)
def _smooth_share(x, z, tol):
    """Largest share of the points within ``tol`` of one robust line or one robust circle."""
    n = x.shape[0]
    if n < 3:
        return 1.0
    # Points that all lie within tol of their centroid (a constant profile, all zeros) are on any
    # line through it; the line fit has no direction there.
    cx = 0.0
    cz = 0.0
    for i in range(n):
        cx += x[i]
        cz += z[i]
    cx /= n
    cz /= n
    spread = 0.0
    for i in range(n):
        spread = max(spread, _hyp(x[i] - cx, z[i] - cz))
    if spread <= tol:
        return 1.0
    keep = np.empty(n, np.bool_)
    ok, mx, mz, ux, uz, _rms, _n = _robust_line(x, z, n, keep, 3.0, tol)
    best = 0.0
    if ok:
        c = 0
        for i in range(n):
            if abs(-(x[i] - mx) * uz + (z[i] - mz) * ux) <= tol:
                c += 1
        best = c / n
    if best >= 0.999:
        return best
    # Trimmed algebraic circle: cheap, and close enough to decide "one smooth arc or not".
    for i in range(n):
        keep[i] = True
    for _ in range(4):
        okc, cx, cz, r, _cnt = _kasa(x, z, keep, n)
        if not okc:
            break
        c = 0
        for i in range(n):
            d = abs(_hyp(x[i] - cx, z[i] - cz) - r)
            keep[i] = d <= 3.0 * tol
            if d <= tol:
                c += 1
        best = max(best, c / n)
    return best


def smooth_share(profile: np.ndarray, tol_mm: float = 0.3) -> float:
    """Share of a profile's valid points within ``tol_mm`` of a single robust line or circle.

    Close to 1 for a flat plate or a lone curved surface (no groove in view); a groove's corners
    leave a large share of its points off any one line or circle.

    Parameters
    ----------
    profile : ndarray, shape (M, 2)
        [x, z] mm, NaN = invalid.
    tol_mm : float
        Distance counted as "on the model", mm.

    Returns
    -------
    float
        In [0, 1]; 1.0 for fewer than three valid points.
    """
    p = np.asarray(profile, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"profile must have shape (M, 2), got {p.shape}")
    if not (p.flags.c_contiguous and p.flags.writeable):
        p = np.array(p, order="C")  # one compiled signature
    return float(_smooth_share_rows(p, float(tol_mm)))


@njit(cache=True, nogil=True)
def _smooth_share_rows(p, tol):
    """:func:`_smooth_share` of the rows of ``p`` (M, C) that are finite in every column.

    Every 4th of them decides "one line or circle?" as well as all of them, at a quarter the cost
    (when there are at least 160).
    """
    m, ncol = p.shape
    finite = np.empty(m, np.bool_)
    n = 0
    for i in range(m):
        f = True
        for c in range(ncol):
            if not math.isfinite(p[i, c]):
                f = False
        finite[i] = f
        n += f
    step = 4 if n >= 160 else 1
    x = np.empty((n + step - 1) // step)
    z = np.empty_like(x)
    j = 0
    k = 0
    for i in range(m):
        if finite[i]:
            if j % step == 0:
                x[k] = p[i, 0]
                z[k] = p[i, 1]
                k += 1
            j += 1
    return _smooth_share(x, z, tol)


@njit(cache=True, nogil=True)
def _correct_profile(
    p,
    init,
    seg_lo,
    seg_hi,
    seg_curve,
    seg_anchor,
    corner_a,
    corner_b,
    tangent_at,
    bead,
    prm,
    min_valid,
):
    """Compact the valid rows of ``p`` (M, 2), run the kernel, expand the per-point outputs."""
    m = p.shape[0]
    x = np.empty(m)
    z = np.empty(m)
    where = np.empty(m, np.int64)
    n = 0
    for i in range(m):
        if math.isfinite(p[i, 0]) and math.isfinite(p[i, 1]):
            x[n] = p[i, 0]
            z[n] = p[i, 1]
            where[n] = i
            n += 1
    if n < min_valid:
        return (
            False,
            n,
            (
                np.inf,
                init.copy(),
                np.zeros(init.shape[0], np.bool_),
                np.full(init.shape[0], np.nan),
                np.full((seg_lo.shape[0], 5), -1.0),
                np.full(seg_lo.shape[0], np.nan),
                np.zeros(seg_lo.shape[0], np.int64),
                np.full(m, -1, np.int64),
                np.full(m, -1, np.int64),
                np.zeros(m, np.bool_),
                np.zeros(seg_lo.shape[0]),
                np.nan,
                0,
                False,
                7,
                False,
                np.zeros((seg_lo.shape[0], 2)),
                np.full(init.shape[0], np.nan),
                False,
                0.0,
                7,
                np.full(seg_lo.shape[0], np.nan),
                np.zeros((seg_lo.shape[0], 2)),
            ),
        )
    out = _correct_kernel(
        x[:n],
        z[:n],
        init,
        seg_lo,
        seg_hi,
        seg_curve,
        seg_anchor,
        corner_a,
        corner_b,
        tangent_at,
        bead,
        prm,
    )
    labels = np.full(m, -1, np.int64)
    noise = np.zeros(m, np.bool_)
    used = np.full(m, -1, np.int64)
    lab_v = out[8]
    noi_v = out[9]
    use_v = out[7]
    for j in range(n):
        labels[where[j]] = lab_v[j]
        noise[where[j]] = noi_v[j]
        used[where[j]] = use_v[j]
    return (
        True,
        n,
        (
            out[0],
            out[1],
            out[2],
            out[3],
            out[4],
            out[5],
            out[6],
            used,
            labels,
            noise,
            out[10],
            out[11],
            out[12],
            out[13],
            out[14],
            out[15],
            out[16],
            out[17],
            out[18],
            out[19],
            out[20],
            out[21],
            out[22],
        ),
    )


# --------------------------------------------------------------------------------------------
# Python API
# --------------------------------------------------------------------------------------------
_DEFAULT = CorrectionParams()

# Fields of the kernel's output tuple (the order :func:`_result` unpacks) read by index in Python
# (inside the compiled code, numba needs literal indices).
_OUT_MODELS = 4
_OUT_RMS = 5
_OUT_USED = 7
_OUT_RMS_ALL = 11
_OUT_REASON = 14
_OUT_RAN_OFF = 18  # a corner ran beyond 3 · max_shift_mm (the run stopped early)
_OUT_MAX_SHIFT = 19  # the largest move of a corner from its initial estimate, mm
_OUT_REASON_NO_SHIFT = 20  # the guard's verdict without the max_shift_mm check


def _groove(groove_type: str | GrooveType) -> GrooveType:
    return groove_type if isinstance(groove_type, GrooveType) else get_groove(groove_type)


def _empty_result(
    profile: np.ndarray, init: np.ndarray, groove: GrooveType, reason: int
) -> CorrectionResult:
    segs = groove.segment_names
    return CorrectionResult(
        points=init.copy(),
        noise_mask=np.zeros(len(profile), bool),
        segment_rms={s: float("nan") for s in segs},
        rms_mm=float("nan"),
        iterations=0,
        converged=False,
        rejected=True,
        reason=REASONS[reason],
        coverage={s: 0.0 for s in segs},
        initial=init.copy(),
        corrected=np.zeros(len(init), bool),
        corner_sin=np.full(len(init), np.nan),
        segment_kind={s: "none" for s in segs},
        segment_points={s: 0 for s in segs},
        labels=np.full(len(profile), -1, np.int64),
        fitted=np.full(len(profile), -1, np.int64),
        models=np.full((len(segs), 5), -1.0),
    )


def correct_corners(
    profile: np.ndarray,
    initial: np.ndarray,
    groove_type: str | GrooveType,
    params: CorrectionParams | None = None,
) -> CorrectionResult:
    """Refine feature-point estimates by iterative least-squares fits of the groove's segments.

    Parameters
    ----------
    profile : ndarray, shape (M, 2)
        Measured profile [x, z] in the sensor frame, mm, in scanner column order; rows with a
        non-finite value are invalid and ignored.
    initial : ndarray, shape (K, 2)
        Initial feature points (mm), ordered as ``groove_type.point_names``; the CNN's output.
    groove_type : str or GrooveType
        ``"tjoint"`` or ``"vgroove"``.
    params : CorrectionParams, optional
        Settings; the defaults suit a scanCONTROL 26xx-100 (point spacing ≈ 0.16 mm).

    Returns
    -------
    CorrectionResult
        Corrected points (the initial ones when ``rejected``), noise mask, per-segment residuals and
        coverage, and the guard's verdict.

    Raises
    ------
    ValueError
        For a profile that is not (M, 2), an estimate that is not (K, 2) for the groove type, or an
        unknown groove type. A non-finite estimate or too few points is not an error: the result is
        ``rejected`` with the reason.

    Examples
    --------
    >>> import numpy as np
    >>> from weldgroove.simulate.profile2d import scan_polyline
    >>> v = np.array([[-60, 200], [-5, 240], [-2, 252], [2, 252], [5, 240], [60, 200.0]])
    >>> profile, _ = scan_polyline(v)
    >>> truth = v[1:5].tolist()
    >>> truth.insert(2, [0.0, 252.0])
    >>> truth = np.array(truth)
    >>> res = correct_corners(profile, truth + 0.8, "vgroove")
    >>> bool(np.abs(res.points - truth).max() < 0.01)
    True
    """
    return _correct(profile, initial, groove_type, params)[0]


def correct_corners_retry(
    profile: np.ndarray,
    initial: np.ndarray,
    groove_type: str | GrooveType,
    params: CorrectionParams,
    retry_shift_mm: float,
) -> tuple[CorrectionResult, CorrectionResult | None]:
    """:func:`correct_corners`, and when the guard rejects it for ``max_shift_mm``, again with
    ``max_shift_mm = retry_shift_mm`` (> ``params.max_shift_mm``).

    Returns
    -------
    tuple of CorrectionResult and (CorrectionResult or None)
        The result under ``params``, and the wider one (None when the first was not rejected for
        its shift). The wider correction follows the same path as the first unless a corner ran
        off (beyond 3 · ``max_shift_mm``) or a V groove tried the open-root start too, so only then
        is it rerun; otherwise only the guard is judged again: the same result as
        ``correct_corners(profile, initial, groove_type, wide)``, where ``wide`` is ``params`` with
        ``max_shift_mm=retry_shift_mm``.
    """
    corr, out = _correct(profile, initial, groove_type, params)
    if not (corr.rejected and corr.reason == REASONS[1]):
        return corr, None
    wide = replace(params, max_shift_mm=retry_shift_mm)
    if out is None or out[_OUT_RAN_OFF]:
        return corr, correct_corners(profile, initial, groove_type, wide)
    reason = 1 if out[_OUT_MAX_SHIFT] > retry_shift_mm else out[_OUT_REASON_NO_SHIFT]
    groove = _groove(groove_type)
    return corr, _result(
        corr.initial.copy(),
        groove,
        (*out[:_OUT_REASON], reason, *out[_OUT_REASON + 1 :]),
        np.asarray(profile, dtype=np.float64),
    )


def _correct(
    profile: np.ndarray,
    initial: np.ndarray,
    groove_type: str | GrooveType,
    params: CorrectionParams | None,
) -> tuple[CorrectionResult, tuple | None]:
    """:func:`correct_corners`, and the kernel's output behind it (None when no single run gave
    the result: no run, or the open-root start was tried too)."""
    groove = _groove(groove_type)
    params = params or _DEFAULT
    p = np.asarray(profile, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"profile must have shape (M, 2), got {p.shape}")
    # One compiled signature only: C-contiguous, writeable float64 (a read-only or strided input
    # would otherwise trigger a fresh compilation of the kernel).
    init = np.array(initial, dtype=np.float64, order="C")
    if init.shape != (groove.num_points, 2):
        raise ValueError(
            f"initial estimate must have shape ({groove.num_points}, 2) for groove type "
            f"{groove.name!r}, got {init.shape}"
        )
    if not _all_finite(init):
        return _empty_result(p, init, groove, 6), None
    t = _tables(groove)
    pc = p if (p.flags.c_contiguous and p.flags.writeable) else np.array(p, order="C")
    out = _run(pc, init, t, params, groove)
    if out is None:
        return _empty_result(p, init, groove, 7), None
    p2, p4 = t.seg_lo[t.bead], t.seg_hi[t.bead]
    if groove.name == "vgroove" and (
        params.apex_mm <= float(np.hypot(*(init[p4] - init[p2]))) < params.open_root_mm
    ):
        # An open V root (P2 = P3 = P4) or a narrow bead? Try both, keep the better fit.
        alt = init.copy()
        alt[[p2, 2, p4]] = init[[p2, 2, p4]].mean(axis=0)
        out2 = _run(pc, alt, t, params, groove)
        if out2 is not None:
            # its guard measured the moves from ``alt``; the caller's bound is from ``init``
            out2 = _guard_from(out2, init, params.max_shift_mm)
        if out2 is not None and _open_root_wins(out2, out, t.bead, pc):
            return _result(init, groove, out2, pc), None
        return _result(init, groove, out, pc), None
    return _result(init, groove, out, pc), out


def _guard_from(out: tuple, init: np.ndarray, max_shift: float) -> tuple:
    """The kernel's output of a run started elsewhere, with its ``max_shift_mm`` verdict (and
    largest move) measured from ``init``, the caller's estimate."""
    rest = int(out[_OUT_REASON_NO_SHIFT])
    moved = float(_row_dist(np.ascontiguousarray(out[1], dtype=np.float64), init).max())
    res = list(out)
    res[_OUT_MAX_SHIFT] = moved
    res[_OUT_REASON] = 1 if rest < 4 and moved > max_shift else rest
    return tuple(res)


def _run(p, init, t, params, groove):
    enough, _n_valid, out = _correct_profile(
        p,
        init,
        t.seg_lo,
        t.seg_hi,
        t.seg_curve,
        t.seg_anchor,
        t.corner_a,
        t.corner_b,
        t.tangent_at,
        t.bead,
        params._array(),
        params.min_segment_points * len(groove.segment_names),
    )
    return out if enough else None


def _open_root_wins(apex, bead_out, bead: int, p: np.ndarray) -> bool:
    """Take the open-root hypothesis over the bead one only when the bead hypothesis failed (was
    rejected, or found no bead to fit), or when the open root explains the points clearly better
    (RMS below 70 %) *and* also explains the points the bead hypothesis fitted to its bead: a
    narrow bead is not to be mistaken for an open V.

    The second condition matters on clean profiles: there the open root's side lines fit their own
    points to a few µm, so its RMS beats any bead's, while the bead's points — which the open root
    simply leaves unfitted — lie 0.3 mm and more off those lines. They count against the open root
    when their RMS distance to its nearer side line exceeds max(4 × the bead fit's RMS, 0.05 mm).
    """
    rej_a, rej_b = apex[_OUT_REASON] != 0, bead_out[_OUT_REASON] != 0
    if rej_a != rej_b:
        return bool(rej_b)
    if rej_a:
        return False
    if bead_out[_OUT_MODELS][bead, 0] < 0.0:
        return True
    if not apex[_OUT_RMS_ALL] < 0.7 * bead_out[_OUT_RMS_ALL]:
        return False
    on_bead = np.flatnonzero(bead_out[_OUT_USED] == bead)
    side_models = apex[_OUT_MODELS]
    ss = 0.0
    for i in on_bead:
        d = min(
            _model_dist(side_models[bead - 1], p[i, 0], p[i, 1]),
            _model_dist(side_models[bead + 1], p[i, 0], p[i, 1]),
        )
        ss += d * d
    unexplained = math.sqrt(ss / len(on_bead)) if len(on_bead) else 0.0
    bead_rms = float(bead_out[_OUT_RMS][bead])
    if not math.isfinite(bead_rms):
        bead_rms = 0.0
    return bool(unexplained <= max(4.0 * bead_rms, 0.05))


def _apex_gap(p: np.ndarray, models: np.ndarray, bead: int, ref: np.ndarray) -> float:
    """Distance from the intersection of the fits beside the bead to the nearest valid point."""
    ok, ax, az, _s = _intersect(models[bead - 1], models[bead + 1], ref[0], ref[1])
    if not ok:
        return float("nan")
    d = np.hypot(p[:, 0] - ax, p[:, 1] - az)
    return float(np.nanmin(d)) if np.isfinite(d).any() else float("nan")


def _result(init, groove, out, p: np.ndarray | None = None) -> CorrectionResult:
    (
        last_move,
        pts,
        corrected,
        csin,
        models,
        rms,
        cnts,
        used,
        labels,
        noise,
        cov,
        rms_all,
        it,
        converged,
        reason,
        apex,
        guards,
        gaps,
        _far,
        _moved,
        _rest,
        extent,
        joins,
    ) = out
    segs = groove.segment_names
    rejected = reason != 0
    apex_gap = float("nan")
    if apex and p is not None:  # only open V roots pay for it
        t = _tables(groove)
        apex_gap = _apex_gap(p, models, t.bead, pts[t.seg_lo[t.bead]])
    # .tolist() gives the Python floats / ints the dicts hold, at a fraction of per-item indexing.
    guard_rows = guards.tolist()
    if not rejected and not corrected.all():
        # A corner no fit placed is the caller's estimate (the kernel leaves such a corner where
        # an earlier round put it, or at the open-root start's mean of P2–P4).
        pts = pts.copy()
        pts[~corrected] = init[~corrected]
    return CorrectionResult(
        points=init.copy() if rejected else pts,
        noise_mask=noise,
        segment_rms=dict(zip(segs, rms.tolist(), strict=True)),
        rms_mm=float(rms_all),
        iterations=int(it),
        converged=bool(converged),
        rejected=rejected,
        reason=REASONS[int(reason)],
        coverage=dict(zip(segs, cov.tolist(), strict=True)),
        initial=init,
        corrected=np.zeros(len(init), bool) if rejected else corrected,
        corner_sin=csin,
        segment_kind={
            s: _KIND_NAMES[int(k)] for s, k in zip(segs, models[:, 0].tolist(), strict=True)
        },
        segment_points=dict(zip(segs, cnts.tolist(), strict=True)),
        labels=labels,
        fitted=used,
        models=models,
        apex=bool(apex),
        last_move_mm=float(last_move),
        guard_mm={s: (g[0], g[1]) for s, g in zip(segs, guard_rows, strict=True)},
        join_mm={
            s: (g[0] if g[0] >= 0.0 else math.nan, g[1] if g[1] >= 0.0 else math.nan)
            for s, g in zip(segs, joins.tolist(), strict=True)
        },
        corner_gap_mm=gaps,
        extent=dict(zip(segs, extent.tolist(), strict=True)),
        span_mm=(
            {}
            if p is None
            else dict(zip(segs, _fitted_spans(p, used, len(segs)).tolist(), strict=True))
        ),
        apex_gap_mm=apex_gap,
    )


_WARM = False


def warmup() -> None:
    """Compile (or load from the on-disk cache) the numba kernels, so the first profile is fast.

    Idempotent; takes a few seconds on a cold cache, well under one when cached.
    """
    global _WARM
    if _WARM:
        return
    v = np.array([[-60, 200], [-5, 240], [-2, 252], [2, 252], [5, 240], [60, 200.0]])
    s = np.linspace(-40.0, 40.0, 640)
    zz = np.interp(s, v[:, 0], v[:, 1])
    profile = np.c_[s, zz]
    truth = np.array([[-5, 240], [-2, 252], [0, 252], [2, 252], [5, 240.0]])
    correct_corners(profile, truth + 0.3, "vgroove")
    # The T-joint template uses the circle branches too.
    ang = np.linspace(0.0, 0.6, 200)
    leg = np.c_[10 + 100 * np.sin(ang), 252 - 100 * (1 - np.cos(ang)) - 12 * 0]
    prof = np.r_[
        np.c_[np.linspace(-40, -6, 200), np.linspace(230, 240, 200)],
        np.c_[np.linspace(-6, -2, 40), np.linspace(240, 250, 40)],
        np.c_[np.linspace(-2, 9.9, 200), 250 + 0.5 * np.sin(np.linspace(0, np.pi, 200))],
        leg,
    ]
    res = correct_corners(
        prof, np.array([[-6, 240], [-2, 250], [4, 250.5], [10, 252], [20, 250.0]]), "tjoint"
    )
    res.shift_mm  # noqa: B018 (compiles _row_dist)
    smooth_share(prof)
    # The V-groove's open-root test calls these from Python (else loaded on first use, ~5 ms).
    lines = np.array([[0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0]])
    _model_dist(lines[0], np.float64(1.0), np.float64(1.0))
    _intersect(lines[0], lines[1], np.float64(0.0), np.float64(0.0))
    _WARM = True
