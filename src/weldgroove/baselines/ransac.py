"""RANSAC groove parametrisation: the baseline the CNN is compared against.

A reconstruction of Cibicik, Tingelstad, Egeland, "Laser Scanning and Parametrization of Weld
Grooves with Reflective Surfaces" (Sensors 21(14):4791, 2021) after
``docs/reference/ransac_baseline.md`` (section numbers below refer to it), and the "conventional
RANSAC" comparator of its §3.9. ``docs/baselines.md`` lists what differs from the reference.

Pipeline of :class:`RansacExtractor` for one profile (M, 2):

1. drop invalid points, keep their column indices (§3.2);
2. reflection pre-filter: remove small runs detached from their neighbours (§3.3);
3. sequential RANSAC line segments with contiguity and an adaptive hypothesis count (§3.4);
4. merge collinear neighbours; drop ghost segments (behind the surface, or crossing) (§3.4, §3.7);
5. chain curved pieces and match the groove template (§3.4, §3.5);
6. narrow-root cases A and B (§3.6);
7. iterative error elimination with corner correction in every pass (§3.6, §3.7);
8. checks and an honest status.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ..features import GrooveFeatures, Status, failed
from ..fit import (
    Circle,
    Line,
    fit_circle,
    fit_line,
    intersect_line_circle,
    intersect_lines,
)
from ..grooves import GrooveType, get_groove
from ..sensor import ScannerSpec
from ._profile import (
    ValidPoints,
    contiguous_groups,
    invalid_result,
    mirror_profile,
    reverse_noise,
    runs_falling,
    stage,
    unmirror_features,
    validate_profile,
)
from .segments import Segment, make_segment, merge_segments, ransac_segments

REFERENCE_SPACING = ScannerSpec().point_spacing()
"""Point spacing (mm) of the default scanner at midrange, ≈ 0.158 mm: the Δ at which the length
defaults of :class:`RansacParams` hold. :meth:`RansacParams.for_spacing` rescales them."""

_SPACING_SCALED = ("g_gap", "d_sample", "w_c", "g_c")


@dataclass(frozen=True)
class RansacParams:
    """Every threshold of the RANSAC parametrisation (reference §4 defaults; lengths in mm, angles in
    degrees). The length defaults hold at the default scanner's point spacing Δ ≈ 0.16 mm; use
    :meth:`for_spacing` or :meth:`for_spec` for another sensor.

    Parameters
    ----------
    g_gap : float
        Contiguity gap between consecutive points, mm (≈ 6Δ).
    index_gap : int
        Consecutive RANSAC inliers at most this many columns apart are contiguous whatever their
        distance ("index neighbours" across a few dropped or rejected columns; steep sides have
        point steps near g_gap).
    n_cluster_min : int
        Runs with fewer points are candidates for the isolated-cluster filter.
    tau_detach : float
        A small run whose mean distance to its neighbours' TLS line exceeds this is removed, mm.
    tau_in : float
        RANSAC inlier distance τ_in, mm.
    n_iter : int
        Hypotheses drawn per segment before the adaptive count takes over.
    n_iter_max : int
        Cap of the adaptive hypothesis count.
    confidence : float
        P in N = log(1 − P) / log(1 − w²).
    d_sample : float
        Minimum distance between the two sampled points of a hypothesis, mm.
    n_min : int
        Minimum segment size, points.
    n_min_root : int
        Minimum size of a short root segment (narrow-root case A), points.
    k_max : int
        Maximum number of RANSAC segments.
    theta_merge : float
        Maximum direction difference for merging two segments, degrees.
    tau_merge : float
        Maximum distance of each centroid to the other's line for merging, mm.
    theta_curve : float
        Maximum direction difference for chaining pieces of a curved side, degrees.
    theta_side_min, theta_side_max : float
        Slope gate of the groove sides (bevels, leg) against the sensor x axis, degrees.
    theta_surf : float
        Slope gate of the V-groove plate surfaces, degrees.
    w_c : float
        Corner-fit window W_c, mm (≈ 20Δ).
    g_c : float
        Guard band g_c around a corner, mm (≈ 2Δ).
    n_cc : int
        Maximum corner-correction iterations.
    eps_cc : float
        Corner-correction convergence step, mm.
    theta_min : float
        Two lines closer than this in direction do not make a corner, degrees. Also the minimum
        direction change at every template corner.
    cc_k : float
        Corner correction drops window points farther than ``cc_k`` × rms from the first fit.
    cc_floor : float
        Lower bound of that drop distance, mm (so that exact data keeps its points).
    w_narrow : float
        Root width below which the root counts as narrow, mm (reported in the message; the root
        windows are bounded by 0.45 × the root width whatever the width).
    tau_snap : float
        A corner farther than this from every profile point makes the result ``low_confidence``,
        mm.
    n_ee : int
        Maximum error-elimination iterations.
    kappa : float
        Outlier factor κ: points farther than max(τ_out, κ·E_rms) from the template are noise.
    tau_out : float
        Outlier distance floor τ_out, mm.
    eps_ee : float
        Error-elimination convergence on E_rms, mm.
    tau_ghost : float
        A point hidden behind the surface model by more than this is a ghost, mm.
    ghost_fraction : float
        A segment is a ghost when more than this fraction of its points is hidden.
    w_join : float
        In the ghost test's surface model, a segment is extended by at most this much to meet its
        neighbour at a corner that the neighbour reaches, mm.
    curve_rms : float
        The leg is modelled as a circle when its line fit's rms exceeds this (mm) and the circle
        fit is clearly better (rms below ``curve_gain`` × the line's).
    curve_gain : float
        See ``curve_rms``.
    leg_radius_min, bead_radius_min : float
        Smallest radius a circle model of the leg (a chord cylinder) or of a convex root bead may
        have, mm; a tighter circle is a fit to a corner, not to the surface.
    n_profile_min : int
        Fewer valid points than this gives ``too_few_points``.
    rms_ok_max : float
        Final data-fit E_rms above this gives ``low_confidence``, mm.
    noise_frac_max : float
        More than this fraction of the valid points flagged as noise gives ``low_confidence``.
    """

    g_gap: float = 1.0
    index_gap: int = 6
    n_cluster_min: int = 8
    tau_detach: float = 0.5
    tau_in: float = 0.15
    n_iter: int = 200
    n_iter_max: int = 500
    confidence: float = 0.99
    d_sample: float = 1.0
    n_min: int = 15
    n_min_root: int = 4
    k_max: int = 10
    theta_merge: float = 3.0
    tau_merge: float = 0.3
    theta_curve: float = 10.0
    theta_side_min: float = 10.0
    theta_side_max: float = 80.0
    theta_surf: float = 20.0
    w_c: float = 3.0
    g_c: float = 0.3
    n_cc: int = 20
    eps_cc: float = 0.005
    theta_min: float = 5.0
    cc_k: float = 3.0
    cc_floor: float = 0.02
    w_narrow: float = 3.0
    tau_snap: float = 1.0
    n_ee: int = 10
    kappa: float = 3.0
    tau_out: float = 0.3
    eps_ee: float = 0.001
    tau_ghost: float = 0.5
    ghost_fraction: float = 0.5
    w_join: float = 15.0
    curve_rms: float = 0.03
    curve_gain: float = 0.7
    leg_radius_min: float = 50.0
    bead_radius_min: float = 1.0
    n_profile_min: int = 30
    rms_ok_max: float = 0.1
    noise_frac_max: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"RansacParams.{f.name} must be finite and ≥ 0, got {v!r}")
        if not 0 < self.confidence < 1:
            raise ValueError(f"RansacParams.confidence must be in (0, 1), got {self.confidence}")
        if self.n_iter < 1 or self.n_iter_max < self.n_iter:
            raise ValueError(
                f"need 1 ≤ n_iter ≤ n_iter_max, got n_iter={self.n_iter}, "
                f"n_iter_max={self.n_iter_max}"
            )
        if self.n_min < 2 or self.n_min_root < 2:
            raise ValueError(
                f"n_min and n_min_root must be ≥ 2, got {self.n_min}, {self.n_min_root}"
            )
        if not self.theta_side_min < self.theta_side_max <= 90:
            raise ValueError(
                f"need theta_side_min < theta_side_max ≤ 90, got {self.theta_side_min}, "
                f"{self.theta_side_max}"
            )

    @classmethod
    def for_spacing(cls, spacing: float, **overrides: float) -> RansacParams:
        """Defaults with the spacing-bound lengths (g_gap, d_sample, w_c, g_c) scaled by
        ``spacing`` / :data:`REFERENCE_SPACING`; ``overrides`` are applied afterwards."""
        if not spacing > 0:
            raise ValueError(f"point spacing must be > 0 mm, got {spacing}")
        k = spacing / REFERENCE_SPACING
        base = cls()
        scaled = {name: getattr(base, name) * k for name in _SPACING_SCALED}
        return replace(base, **{**scaled, **overrides})

    @classmethod
    def for_spec(cls, spec: ScannerSpec, **overrides: float) -> RansacParams:
        """:meth:`for_spacing` at the scanner's midrange point spacing."""
        return cls.for_spacing(spec.point_spacing(), **overrides)


@dataclass(frozen=True)
class RansacResult:
    """Everything the RANSAC parametrisation found for one profile.

    Attributes
    ----------
    features : GrooveFeatures
        The result in the common type (what ``__call__`` returns).
    segments : tuple of Segment
        RANSAC segments after merging and the ghost test; ``members`` index the valid points.
    valid_index : ndarray of int, shape (n,)
        Column index of each valid point (maps ``members`` back to the profile).
    slots : dict of str to tuple of int
        Template segment name → indices into ``segments`` (a curved side may hold several).
    noise : dict of str to ndarray of int
        Column indices removed as noise, per type: ``"spike"`` (pre-filter), ``"ghost"`` (ghost
        segments), ``"outlier"`` (error elimination).
    root_case : str
        ``"segment"`` (root found by RANSAC), ``"A"`` (short root), ``"B"`` (fewer than
        ``n_min_root`` points between the sides: a root line through those off both sides, or
        with a single such point the walk's uncorrected corners), ``"absent"`` (V apex), or ``""``
        when no template matched.
    iterations : int
        Error-elimination iterations run.
    fit_max_mm : float
        The largest d_j (distance to the final template polyline; the comparator: to its line)
        over the points not removed as noise, mm; the reference's §5 data-fit maximum beside
        ``features.rms_mm``. NaN without a template fit.
    """

    features: GrooveFeatures
    segments: tuple[Segment, ...] = ()
    valid_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    slots: dict[str, tuple[int, ...]] = field(default_factory=dict)
    noise: dict[str, np.ndarray] = field(default_factory=dict)
    root_case: str = ""
    iterations: int = 0
    fit_max_mm: float = float("nan")


# --------------------------------------------------------------------------------------------
# Pre-filter and ghost test
# --------------------------------------------------------------------------------------------


def detached_clusters(points: np.ndarray, params: RansacParams) -> np.ndarray:
    """Positions of points in small groups detached from their neighbours (reference §3.3).

    Groups are :func:`~weldgroove.baselines._profile.contiguous_groups` (points at most ``g_gap``
    apart and at most ``index_gap`` positions apart). A group with fewer than ``n_cluster_min``
    points is removed when its mean distance to the TLS line through the nearest
    ``n_cluster_min`` points of the large groups just before and just after it in profile order
    exceeds ``tau_detach``, unless it is a straight run of at least ``n_min_root`` points (all
    within ``tau_in`` of their TLS line): a root pass isolated by dropouts on both toes, which a
    line through the two bevels' ends would call detached.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Valid points in profile order, mm.
    params : RansacParams

    Returns
    -------
    ndarray of int
        Positions (into ``points``) of the removed points, increasing.
    """
    groups = contiguous_groups(points, params.g_gap, params.index_gap)
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    if n_groups < 2:
        return np.zeros(0, dtype=int)
    size = np.bincount(groups, minlength=n_groups)
    in_large = size[groups] >= params.n_cluster_min
    large_pos = np.flatnonzero(in_large)
    k = params.n_cluster_min
    removed: list[np.ndarray] = []
    for g in np.flatnonzero(size < params.n_cluster_min):
        own_pos = np.flatnonzero(groups == g)
        if _straight_run(points[own_pos], params):
            continue
        ref = []
        before = large_pos[large_pos < own_pos[0]]
        if len(before):
            lg = groups[before[-1]]
            cand = before[groups[before] == lg]
            ref.append(points[cand[-k:]])
        after = large_pos[large_pos > own_pos[-1]]
        if len(after):
            rg = groups[after[0]]
            cand = after[groups[after] == rg]
            ref.append(points[cand[:k]])
        if not ref:
            continue
        ref_pts = np.vstack(ref)
        if len(ref_pts) < 3:
            continue
        line = fit_line(ref_pts)
        if float(line.distance(points[own_pos]).mean()) > params.tau_detach:
            removed.append(own_pos)
    return np.sort(np.concatenate(removed)) if removed else np.zeros(0, dtype=int)


def _straight_run(p: np.ndarray, params: RansacParams) -> bool:
    """Whether a small group is a short straight run that could be a root segment: at least
    ``n_min_root`` points, all within ``tau_in`` of their TLS line. Such a run is surface seen
    through dropouts (the bright root pass between two dark bevel toes), not a glint; it is left to
    RANSAC, the ghost test and error elimination."""
    if len(p) < params.n_min_root:
        return False
    return bool(fit_line(p).distance(p).max() < params.tau_in)


def hidden_depth(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, origin: np.ndarray
) -> np.ndarray:
    """How far each point lies behind each segment along its line of sight, mm.

    The line of sight of a point p is the laser ray from the fan origin through p. Where that ray
    crosses segment a_k–b_k at range t_k, the depth is |p − origin| − t_k (> 0: p would be hidden
    by the segment); −inf where the ray misses the segment.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
    a, b : ndarray, shape (E, 2)
        Segment end points.
    origin : ndarray, shape (2,)
        Fan origin [x, z] of the scanner, mm.

    Returns
    -------
    ndarray, shape (n, E)
    """
    v = points - origin
    rng_p = np.linalg.norm(v, axis=1)
    d = v / np.maximum(rng_p, 1e-12)[:, None]
    e = b - a
    w = a - origin
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        s = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    hit = (np.abs(den) > 1e-12) & (s >= 0) & (s <= 1) & (t > 0)
    return np.where(hit, rng_p[:, None] - t, -np.inf)


def surface_edges(segments: list[Segment], params: RansacParams) -> tuple[np.ndarray, np.ndarray]:
    """Surface model of x-ordered segments for the ghost test, as edges (a_k, b_k).

    Every segment's extent is an edge. Consecutive segments are also joined: collinear ones (the
    merge test) by a straight bridge; others at their lines' intersection when one of them reaches
    it (its facing end within ``g_gap``) and the other needs an extension of at most ``w_join``
    (a corner whose one side lost its end to a ghost). A gap that neither rule closes stays open:
    an unobserved stretch hides nothing, and two lines extended towards each other across the
    groove would make a lid over it.

    Returns
    -------
    a, b : ndarray, shape (E, 2)
        Edge end points, mm.
    """
    segs = sorted(segments, key=lambda s: s.line.m[0])
    a = [s.a for s in segs]
    b = [s.b for s in segs]
    cos_merge = np.cos(np.radians(params.theta_merge))
    for s0, s1 in itertools.pairwise(segs):
        if (
            abs(float(s0.line.u @ s1.line.u)) > cos_merge
            and float(s0.line.distance(s1.line.m)) < params.tau_merge
            and float(s1.line.distance(s0.line.m)) < params.tau_merge
        ):
            a.append(s0.b)
            b.append(s1.a)
            continue
        c = intersect_lines(s0.line, s1.line, np.sin(np.radians(params.theta_min)))
        if c is None:
            continue
        d0, d1 = float(np.linalg.norm(c - s0.b)), float(np.linalg.norm(c - s1.a))
        if min(d0, d1) <= params.g_gap and max(d0, d1) <= params.w_join:
            a.extend([s0.b, c])
            b.extend([c, s1.a])
    return np.stack(a), np.stack(b)


def ghost_segments(
    points: np.ndarray, segments: list[Segment], origin: np.ndarray, params: RansacParams
) -> list[int]:
    """Indices of segments that fail the physical-consistency test (reference §3.7).

    A segment is a ghost when (i) more than ``ghost_fraction`` of its points lie behind the surface
    model of the other segments (:func:`surface_edges`) along their
    line of sight by more than ``tau_ghost`` (such a spot would be hidden) and it does not meet
    another segment at a corner (:func:`_meets_a_neighbour`: a groove side meeting a plate at its
    edge is observed surface, even where the model bridges over it); or (ii) its extent
    crosses a larger segment's extent away from both ends (by more than ``g_gap``).
    """
    if len(segments) < 2:
        return []
    ghosts: set[int] = set()
    ends = np.stack([points[[s.members[0], s.members[-1]]] for s in segments])  # (S, 2, 2)
    for i, seg in enumerate(segments):
        others = [s for j, s in enumerate(segments) if j != i]
        ea, eb = surface_edges(others, params)
        depth = hidden_depth(points[seg.members], ea, eb, origin)
        if (depth.max(axis=1) > params.tau_ghost).mean() <= params.ghost_fraction:
            continue
        # A segment whose end touches another segment's end is part of the observed surface (a
        # groove side meeting a plate at its edge), however the surface model passes over it.
        if not _meets_a_neighbour(i, segments, ends, params):
            ghosts.add(i)
    for i in range(len(segments)):
        for j in range(i + 1, len(segments)):
            if i in ghosts or j in ghosts:
                continue
            if _extents_cross(segments[i], segments[j], params.g_gap):
                ghosts.add(i if segments[i].size < segments[j].size else j)
    return sorted(ghosts)


def _meets_a_neighbour(
    i: int, segments: list[Segment], ends: np.ndarray, params: RansacParams
) -> bool:
    """Whether segment ``i`` meets another segment at a corner: an end point of each within
    ``g_gap`` of the other's, and the two lines intersecting within ``g_gap`` of both."""
    sin_min = np.sin(np.radians(params.theta_min))
    for j, other in enumerate(segments):
        if j == i:
            continue
        gap = np.linalg.norm(ends[i][:, None, :] - ends[j][None, :, :], axis=-1)
        if gap.min() > params.g_gap:
            continue
        ki, kj = np.unravel_index(np.argmin(gap), gap.shape)
        c = intersect_lines(segments[i].line, other.line, sin_min)
        if (
            c is not None
            and np.linalg.norm(c - ends[i][ki]) <= params.g_gap
            and np.linalg.norm(c - ends[j][kj]) <= params.g_gap
        ):
            return True
    return False


def _extents_cross(s1: Segment, s2: Segment, margin: float) -> bool:
    """True when the two extents intersect at least ``margin`` mm inside both."""
    e1, e2 = s1.b - s1.a, s2.b - s2.a
    den = e1[0] * e2[1] - e1[1] * e2[0]
    l1, l2 = np.linalg.norm(e1), np.linalg.norm(e2)
    if abs(den) < 1e-12 or l1 <= 2 * margin or l2 <= 2 * margin:
        return False
    w = s2.a - s1.a
    t = (w[0] * e2[1] - w[1] * e2[0]) / den
    u = (w[0] * e1[1] - w[1] * e1[0]) / den
    return bool(margin / l1 < t < 1 - margin / l1 and margin / l2 < u < 1 - margin / l2)


# --------------------------------------------------------------------------------------------
# Template matching
# --------------------------------------------------------------------------------------------


@dataclass
class _Match:
    """Template slots → chains of segment indices (in x order); ``None`` for a missing slot."""

    slots: dict[str, list[int] | None]
    root_absent: bool


def chain_segments(
    segments: list[Segment], points: np.ndarray, params: RansacParams
) -> list[list[int]]:
    """Group x-ordered segments into chains: consecutive pieces less than ``g_gap`` apart whose
    directions differ by less than ``theta_curve`` (a curved side split into lines, §3.5), and that
    continue each other (:func:`_continues`)."""
    if not segments:
        return []
    chains = [[0]]
    for k in range(1, len(segments)):
        prev, cur = segments[chains[-1][-1]], segments[k]
        gap = float(np.linalg.norm(points[cur.members[0]] - points[prev.members[-1]]))
        if gap <= params.g_gap and _continues(prev, cur, points, params):
            chains[-1].append(k)
        else:
            chains.append([k])
    return chains


def _continues(s0: Segment, s1: Segment, points: np.ndarray, params: RansacParams) -> bool:
    """Whether ``s1`` continues ``s0`` (the next piece in profile order) as a smooth curve does:
    directions within ``theta_curve``, and the facing ends off each other's line by at most
    ``tau_merge`` plus what the bend over the gap explains (an offset ghost run fails this)."""
    cos_t = abs(float(s0.line.u @ s1.line.u))
    if cos_t <= np.cos(np.radians(params.theta_curve)):
        return False
    e0, e1 = points[s0.members[-1]], points[s1.members[0]]
    gap = float(np.linalg.norm(e1 - e0))
    tol = params.tau_merge + gap * np.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    return float(s0.line.distance(e1)) <= tol and float(s1.line.distance(e0)) <= tol


def match_template(
    segments: list[Segment], points: np.ndarray, groove: GrooveType, params: RansacParams
) -> tuple[_Match | None, str]:
    """Assign segments (sorted by centroid x) to the groove template (reference §3.4).

    The root is the deepest element (largest mean z) that has a descending side on its left and an
    ascending side on its right (|angle| within the side gate, concave at both toes); the sides are
    the nearest such elements. Without a root element the sides are the gated pair with the deepest
    intersection (root absent, §3.6 cases A/B). The outer slots (tjoint brace wall; V-groove plate
    surfaces, within the surface gate) are the nearest large elements beyond each side that turn by
    at least ``theta_min`` (a convex corner). Outer slots and the leg absorb further elements that
    continue them (direction within ``theta_curve``, facing end within ``tau_merge`` of the line),
    so a curved side interrupted by a gap stays one slot while an offset ghost run does not join.

    Returns
    -------
    match : _Match or None
    reason : str
        Why there is no match.
    """
    chains = chain_segments(segments, points, params)
    if len(chains) < 2:
        return None, f"{len(chains)} straight element(s) only: no groove"

    def ang(c: int, end: str) -> float:
        seg = segments[chains[c][-1] if end == "last" else chains[c][0]]
        return seg.angle

    def size(c: int) -> int:
        return sum(segments[k].size for k in chains[c])

    def depth(c: int) -> float:
        return float(np.mean(np.concatenate([points[segments[k].members, 1] for k in chains[c]])))

    lo, hi, tmin = params.theta_side_min, params.theta_side_max, params.theta_min
    q = len(chains)
    left_ok = [lo <= ang(c, "last") <= hi and size(c) >= params.n_min for c in range(q)]
    right_ok = [-hi <= ang(c, "first") <= -lo and size(c) >= params.n_min for c in range(q)]

    best = None
    for r in range(1, q - 1):
        a_r = ang(r, "first"), ang(r, "last")
        left = [i for i in range(r) if left_ok[i] and ang(i, "last") - a_r[0] >= tmin]
        right = [j for j in range(r + 1, q) if right_ok[j] and a_r[1] - ang(j, "first") >= tmin]
        if left and right and (best is None or depth(r) > best[0]):
            best = (depth(r), left[-1], r, right[0])
    root_absent = best is None
    if root_absent:
        for i in range(q - 1):
            for j in range(i + 1, q):
                if not (left_ok[i] and right_ok[j]):
                    continue
                li, lj = segments[chains[i][-1]].line, segments[chains[j][0]].line
                apex = intersect_lines(li, lj, np.sin(np.radians(tmin)))
                if apex is not None and (best is None or apex[1] > best[0]):
                    best = (float(apex[1]), i, None, j)
    if best is None:
        return None, "no pair of groove sides (descending, then ascending) found"
    _, left, root, right = best

    def outer(side: int, step: int, gate_surf: bool) -> list[int] | None:
        a_side = ang(side, "first" if step < 0 else "last")
        k = side + step
        while 0 <= k < q:
            a_k = ang(k, "last" if step < 0 else "first")
            turn = (a_side - a_k) if step < 0 else (a_k - a_side)
            if (
                size(k) >= params.n_min
                and turn >= tmin
                and (not gate_surf or abs(a_k) <= params.theta_surf)
            ):
                return extend(k, step)
            k += step
        return None

    def extend(c: int, step: int) -> list[int]:
        """Chain ``c`` plus further elements outward in about the same direction."""
        out = list(chains[c])
        k = c + step
        while 0 <= k < q:
            end = segments[out[0] if step < 0 else out[-1]]
            nxt = segments[chains[k][-1] if step < 0 else chains[k][0]]
            if step < 0:
                cont = _continues(nxt, end, points, params)
            else:
                cont = _continues(end, nxt, points, params)
            if not cont:
                break
            out = chains[k] + out if step < 0 else out + chains[k]
            k += step
        return out

    slots: dict[str, list[int] | None]
    if groove.name == "tjoint":
        slots = {
            "brace_wall": outer(left, -1, False),
            "bevel": list(chains[left]),
            "bead": None if root is None else list(chains[root]),
            "leg": extend(right, +1),
        }
    else:
        slots = {
            "left_surface": outer(left, -1, True),
            "left_bevel": list(chains[left]),
            "bead": None if root is None else list(chains[root]),
            "right_bevel": list(chains[right]),
            "right_surface": outer(right, +1, True),
        }
    return _Match(slots=slots, root_absent=root_absent), ""


# --------------------------------------------------------------------------------------------
# Corner correction (reference §3.6)
# --------------------------------------------------------------------------------------------


def _robust_line(p: np.ndarray, params: RansacParams) -> Line | None:
    """TLS fit, drop points beyond max(cc_k·rms, cc_floor), refit; None with fewer than 2 points."""
    if len(p) < 2:
        return None
    line = fit_line(p)
    keep = line.distance(p) <= max(params.cc_k * line.rms, params.cc_floor)
    if keep.sum() >= 2 and not keep.all():
        line = fit_line(p[keep])
    return line


def correct_corner(
    points: np.ndarray,
    c0: np.ndarray,
    line_a: Line | Circle,
    line_b: Line | Circle,
    window_a: float,
    window_b: float,
    params: RansacParams,
    max_offset: float | None = None,
) -> tuple[np.ndarray, Line | Circle, Line | Circle, int, bool]:
    """Iterative least-squares refinement of one corner between sides A and B (reference §3.6).

    Side A holds the points before the corner in profile order, side B those after it; the point
    nearest the corner goes to the side whose line is closer. Each side is refitted by TLS on its
    points at a distance from the corner in [g_c, window] (the guard band excludes rounded edges,
    the window keeps the fit local, so a curved side contributes its tangent), with one robust
    refit; the corner moves to the intersection (or, for nearly collinear sides, the projection
    onto A) until it moves less than ``eps_cc``. A side given as a :class:`~weldgroove.fit.Circle`
    (a curved root bead fitted as a whole) is held fixed and only the other side is refitted.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Usable profile points in profile order, mm.
    c0 : ndarray, shape (2,)
        Initial corner, mm.
    line_a, line_b : Line or Circle
        Current side models (decide the side of the nearest point); a circle is held fixed.
    window_a, window_b : float
        Fit windows W_c of the two sides, mm.
    params : RansacParams
    max_offset : float, optional
        Also ignore window points farther than this from the current side line (mm), so that a
        ghost run inside the window cannot capture the fit. None: no such gate (the reference).

    Returns
    -------
    corner : ndarray, shape (2,)
    line_a, line_b : Line or Circle
        The local side fits.
    iterations : int
    ok : bool
        False when a side had fewer than 2 points in its window (the corner is then ``c0``).
    """
    c = np.asarray(c0, float)
    sin_min = np.sin(np.radians(params.theta_min))
    for it in range(1, params.n_cc + 1):
        dist = np.linalg.norm(points - c, axis=1)
        k = int(np.argmin(dist))
        in_a = line_a.distance(points[k]) <= line_b.distance(points[k])
        split = k + 1 if in_a else k
        da, db = dist[:split], dist[split:]
        sel_a = (da >= params.g_c) & (da <= window_a)
        sel_b = (db >= params.g_c) & (db <= window_b)
        if max_offset is not None:
            sel_a &= line_a.distance(points[:split]) <= max_offset
            sel_b &= line_b.distance(points[split:]) <= max_offset
        pa, pb = points[:split][sel_a], points[split:][sel_b]
        la = line_a if isinstance(line_a, Circle) else _robust_line(pa, params)
        lb = line_b if isinstance(line_b, Circle) else _robust_line(pb, params)
        if la is None or lb is None:
            return np.asarray(c0, float), line_a, line_b, it, False
        c_new = _intersect(la, lb, c, sin_min)
        if c_new is None:
            if not isinstance(la, Line):
                return np.asarray(c0, float), line_a, line_b, it, False
            c_new = la.project(c)
        line_a, line_b = la, lb
        moved = float(np.linalg.norm(c_new - c))
        c = c_new
        if moved < params.eps_cc:
            return c, line_a, line_b, it, True
    return c, line_a, line_b, params.n_cc, True


def _line_through(p: np.ndarray, u: np.ndarray) -> Line:
    u = np.asarray(u, float) / np.linalg.norm(u)
    if u[0] < 0:
        u = -u
    n = np.array([-u[1], u[0]])
    if n[1] < 0:
        n = -n
    return Line(m=np.asarray(p, float), u=u, n=n, rms=0.0, n_pts=0)


def _meet_curve(
    points: np.ndarray, line: Line, c0: np.ndarray, params: RansacParams
) -> tuple[np.ndarray, bool]:
    """Where ``line`` meets the (possibly curved) surface sampled by ``points``: intersect with
    the local TLS tangent of the points within W_c of the current estimate, until it settles."""
    c = np.asarray(c0, float)
    sin_min = np.sin(np.radians(params.theta_min))
    for _ in range(params.n_cc):
        near = points[np.linalg.norm(points - c, axis=1) <= params.w_c]
        tangent = _robust_line(near, params) if len(near) >= 3 else None
        if tangent is None:
            return c, False
        c_new = intersect_lines(line, tangent, sin_min)
        if c_new is None:
            return c, False
        moved = float(np.linalg.norm(c_new - c))
        c = c_new
        if moved < params.eps_cc:
            break
    return c, True


# --------------------------------------------------------------------------------------------
# The extractor
# --------------------------------------------------------------------------------------------


Model = Line | Circle


def _intersect(a: Model, b: Model, near: np.ndarray, sin_min: float) -> np.ndarray | None:
    """Corner of two side models nearest to ``near``.

    Line ∩ line; line ∩ circle (the root nearest ``near``; where the line misses the circle, the
    circle's tangent at the point nearest ``near`` stands in for it); of two circles the one with
    the larger radius is replaced by its tangent there.
    """
    if isinstance(a, Circle) and isinstance(b, Circle):
        if a.r >= b.r:
            a = _tangent(a, near)
        else:
            b = _tangent(b, near)
    if isinstance(a, Line) and isinstance(b, Line):
        return intersect_lines(a, b, sin_min)
    line, circ = (a, b) if isinstance(a, Line) else (b, a)
    c = intersect_line_circle(line, circ, near)
    if c is None:
        c = intersect_lines(line, _tangent(circ, near), sin_min)
    return c


def _fit_side(p: np.ndarray, min_radius: float | None, params: RansacParams) -> Model | None:
    """Trimmed TLS line, or a trimmed circle of radius ≥ ``min_radius`` (mm; None: lines only)
    when the points bend clearly (§3.5, option 3; the T-joint leg and a convex root bead).
    Trimming drops points beyond max(cc_k·rms, cc_floor) of the first fit (toe roundings,
    leftover noise) and refits."""
    if len(p) < 2:
        return None
    line = _robust_line(p, params)
    if min_radius is not None and len(p) >= 10 and line.rms > params.curve_rms:
        try:
            circ = fit_circle(p)
            keep = circ.distance(p) <= max(params.cc_k * circ.rms, params.cc_floor)
            if 10 <= keep.sum() < len(p):
                circ = fit_circle(p[keep])
        except ValueError:
            return line
        if circ.r >= min_radius and circ.rms < params.curve_gain * line.rms:
            return circ
    return line


def _model_polyline(model: Model, start: np.ndarray, end_point: np.ndarray) -> np.ndarray:
    """Vertices of a model from ``start`` to the projection of ``end_point``; a circle is sampled."""
    if isinstance(model, Line):
        return np.stack([start, model.project(end_point)])
    a0 = np.arctan2(*(start - model.c)[::-1])
    a1 = np.arctan2(*(end_point - model.c)[::-1])
    da = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    t = a0 + np.linspace(0.0, da, 17)
    return model.c + model.r * np.stack([np.cos(t), np.sin(t)], axis=1)


def _half_arc_point(p2: np.ndarray, p4: np.ndarray, between: np.ndarray) -> np.ndarray:
    """The point half way along the polyline P2 → profile points between → P4 (P3)."""
    path = np.vstack([p2, between, p4]) if len(between) else np.stack([p2, p4])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    total = seg.sum()
    if total <= 0:
        return np.asarray(p2, float).copy()
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.clip(np.searchsorted(cum, 0.5 * total) - 1, 0, len(seg) - 1))
    f = (0.5 * total - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    return path[k] + f * (path[k + 1] - path[k])


def _columns_reversed(res: RansacResult, features: GrooveFeatures) -> RansacResult:
    """A result found on the profile's columns in reverse order, with ``features`` mapped back
    and its column indices (valid points, noise per type) in the input's order."""
    m = features.noise_mask.shape[0]
    return replace(
        res,
        features=features,
        valid_index=(m - 1 - res.valid_index)[::-1].copy(),
        noise={k: np.sort(m - 1 - v) for k, v in res.noise.items()},
    )


class RansacExtractor:
    """Feature points of weld-groove profiles by RANSAC groove parametrisation.

    Parameters
    ----------
    groove_type : str
        ``"tjoint"`` or ``"vgroove"`` (:mod:`weldgroove.grooves`).
    params : RansacParams, optional
        Thresholds; default :meth:`RansacParams.for_spec` of ``spec``.
    seed : int
        Seed of the hypothesis sampler. Each profile gets a fresh
        ``numpy.random.default_rng(seed)``, so a result depends only on the profile and the seed.
    conventional : bool
        Run the §3.9 comparator instead: plain sequential RANSAC without contiguity, merging, ghost
        test, corner correction or error elimination, exactly as many lines as the template has
        segments, corners from consecutive intersections.
    spec : ScannerSpec, optional
        The scanner (its fan origin defines the line of sight of the ghost test); default
        scanCONTROL 2610-100.
    mirror : bool
        The scanner is mounted the other way round (brace on +x): profiles are mirrored (x → −x,
        columns reversed) on the way in and the points, noise mask and noise indices mapped back
        on the way out (DESIGN.md). ``RansacResult.segments`` stay in the mirrored frame.

    Examples
    --------
    >>> from weldgroove.baselines.synthetic import vgroove
    >>> g = vgroove(root_width=4.0)
    >>> res = RansacExtractor("vgroove")(g.scan())
    >>> res.status.value, bool(np.abs(res.points - g.points).max() < 0.05)
    ('ok', True)
    """

    def __init__(
        self,
        groove_type: str = "tjoint",
        params: RansacParams | None = None,
        seed: int = 0,
        conventional: bool = False,
        spec: ScannerSpec | None = None,
        mirror: bool = False,
    ) -> None:
        self.groove = get_groove(groove_type)
        self.mirror = bool(mirror)
        self.spec = spec or ScannerSpec()
        self.params = params if params is not None else RansacParams.for_spec(self.spec)
        self.seed = int(seed)
        self.conventional = bool(conventional)
        self.method = "ransac-conventional" if conventional else "ransac"
        self._origin = np.array([0.0, self.spec.fan_origin_z])

    def __repr__(self) -> str:
        return (
            f"RansacExtractor(groove_type={self.groove.name!r}, seed={self.seed}, "
            f"conventional={self.conventional}, mirror={self.mirror})"
        )

    def __call__(self, profile: np.ndarray) -> GrooveFeatures:
        """Feature points of one profile (M, 2); never raises on bad profile data."""
        return self.fit(profile).features

    def batch(self, profiles: np.ndarray) -> list[GrooveFeatures]:
        """:meth:`__call__` for each profile of an (N, M, 2) array or a sequence of (M, 2)."""
        return [self(p) for p in profiles]

    # ---------------------------------------------------------------------------------------
    def fit(self, profile: np.ndarray) -> RansacResult:
        """Run the parametrisation on one profile (M, 2) and return all its evidence. A profile
        whose x falls along its columns is read reversed, in rising x (as the CNN extractor reads
        it; the sampler's draws follow the point order), and its result mapped back."""
        if runs_falling(profile):
            res = self._fit_oriented(np.asarray(profile)[::-1])
            return _columns_reversed(res, reverse_noise(res.features))
        return self._fit_oriented(profile)

    def _fit_oriented(self, profile: np.ndarray) -> RansacResult:
        if not self.mirror:
            return self._fit(profile)
        res = self._fit(mirror_profile(profile))
        return _columns_reversed(res, unmirror_features(res.features))

    def _fit(self, profile: np.ndarray) -> RansacResult:
        t0 = time.perf_counter()
        valid, reason = validate_profile(profile)
        k = self.groove.num_points
        if valid is None:
            return RansacResult(
                invalid_result(profile, self.groove.name, k, self.method, reason, t0)
            )
        if len(valid.points) < self.params.n_profile_min:
            return RansacResult(
                self._failed(
                    Status.TOO_FEW_POINTS,
                    valid,
                    f"{len(valid.points)} valid points, need {self.params.n_profile_min}",
                    t0,
                    {},
                ),
                valid_index=valid.index,
            )
        rng = np.random.default_rng(self.seed)
        if self.conventional:
            return self._fit_conventional(valid, rng, t0)
        return self._fit_full(valid, rng, t0)

    def _failed(
        self, status: Status, valid: ValidPoints, msg: str, t0: float, timings: dict[str, float]
    ) -> GrooveFeatures:
        timings = dict(timings)
        timings["total"] = (time.perf_counter() - t0) * 1e3
        return failed(
            status,
            self.groove.name,
            self.groove.num_points,
            valid.num_samples,
            self.method,
            msg,
            timings,
        )

    def _ransac(self, points: np.ndarray, index: np.ndarray, rng: np.random.Generator, **kw):
        p = self.params
        opts = dict(
            tau_in=p.tau_in,
            gap=p.g_gap,
            index_gap=p.index_gap,
            n_iter=p.n_iter,
            n_iter_max=p.n_iter_max,
            confidence=p.confidence,
            d_sample=p.d_sample,
            n_min=p.n_min,
            k_max=p.k_max,
        )
        opts.update(kw)
        return ransac_segments(points, index, rng, **opts)

    # ---------------------------------------------------------------------------------------
    def _fit_full(self, valid: ValidPoints, rng: np.random.Generator, t0: float) -> RansacResult:
        p = self.params
        pts, idx = valid.points, valid.index
        n = len(pts)
        timings: dict[str, float] = {}
        with stage(timings, "prefilter"):
            spikes = detached_clusters(pts, p)
        keep = np.ones(n, dtype=bool)
        keep[spikes] = False
        pool = np.flatnonzero(keep)
        with stage(timings, "ransac"):
            raw = self._ransac(pts[pool], idx[pool], rng)
            segs = [make_segment(pts, pool[s.members]) for s in raw]
        with stage(timings, "merge"):
            segs = merge_segments(pts, segs, p.theta_merge, p.tau_merge)
        with stage(timings, "ghost"):
            gidx = ghost_segments(pts, segs, self._origin, p)
            ghost_pos = (
                np.concatenate([segs[g].members for g in gidx]) if gidx else np.zeros(0, dtype=int)
            )
            segs = [s for k, s in enumerate(segs) if k not in set(gidx)]
            if gidx:  # pieces of a wall split by a ghost are neighbours now
                segs = merge_segments(pts, segs, p.theta_merge, p.tau_merge)
        keep[ghost_pos] = False
        noise = {"spike": idx[spikes], "ghost": idx[np.sort(ghost_pos)]}

        with stage(timings, "template"):
            match, why = match_template(segs, pts, self.groove, p)
        if match is None:
            feats = self._failed(Status.NO_GROOVE, valid, why, t0, timings)
            mask = np.zeros(valid.num_samples, dtype=bool)
            mask[noise["spike"]] = True
            mask[noise["ghost"]] = True
            feats = replace(feats, noise_mask=mask)
            return RansacResult(feats, tuple(segs), idx, {}, noise)

        with stage(timings, "refine"):
            out = _Refiner(self, pts, keep, segs, match).run()
        timings["total"] = (time.perf_counter() - t0) * 1e3
        outlier_pos = np.flatnonzero(out["outlier"] & keep)
        noise["outlier"] = idx[outlier_pos]
        mask = np.zeros(valid.num_samples, dtype=bool)
        for v in noise.values():
            mask[v] = True
        n_noise = int(mask.sum())
        status, msgs = out["status"], list(out["messages"])
        if status is Status.OK and out["rms"] > p.rms_ok_max:
            status = Status.LOW_CONFIDENCE
            msgs.append(f"data-fit rms {out['rms']:.3f} mm > {p.rms_ok_max} mm")
        if status is Status.OK and n_noise > p.noise_frac_max * n:
            status = Status.LOW_CONFIDENCE
            msgs.append(f"{n_noise} of {n} valid points flagged as noise")
        feats = GrooveFeatures(
            points=out["points"],
            status=status,
            groove_type=self.groove.name,
            noise_mask=mask,
            segment_rms=out["segment_rms"],
            rms_mm=float(out["rms"]),
            method=self.method,
            initial=out["initial"],
            timings_ms=timings,
            message="; ".join(msgs),
        )
        slots = {name: tuple(v) for name, v in match.slots.items() if v is not None}
        return RansacResult(
            feats,
            tuple(segs),
            idx,
            slots,
            noise,
            out["root_case"],
            out["iterations"],
            out["fit_max"],
        )

    # ---------------------------------------------------------------------------------------
    def _fit_conventional(
        self, valid: ValidPoints, rng: np.random.Generator, t0: float
    ) -> RansacResult:
        p = self.params
        pts, idx = valid.points, valid.index
        names = self.groove.segment_names
        timings: dict[str, float] = {}
        with stage(timings, "ransac"):
            segs = self._ransac(pts, idx, rng, contiguous=False, k_max=len(names))
        segs = sorted(segs, key=lambda s: s.line.m[0])
        assigned = np.zeros(len(pts), dtype=bool)
        for s in segs:
            assigned[s.members] = True
        mask = np.zeros(valid.num_samples, dtype=bool)
        mask[idx[~assigned]] = True
        if len(segs) < len(names):
            feats = self._failed(
                Status.NO_GROOVE if len(segs) < 3 else Status.LOW_CONFIDENCE,
                valid,
                f"{len(segs)} lines found, the template needs {len(names)}",
                t0,
                timings,
            )
            return RansacResult(replace(feats, noise_mask=mask), tuple(segs), idx)
        lines = [s.line for s in segs]
        sin_min = np.sin(np.radians(p.theta_min))
        with stage(timings, "corners"):
            if self.groove.name == "tjoint":
                pairs = [(0, 1), (1, 2), (2, 3), (0, 3)]
            else:
                pairs = [(0, 1), (1, 2), (2, 3), (3, 4)]
            c = [intersect_lines(lines[i], lines[j], sin_min) for i, j in pairs]
            nan2 = np.full(2, np.nan)
            p1, p2, p4, p5 = (nan2 if x is None else x for x in c)
            between = (
                pts[segs[2].members] if np.isfinite(p2).all() and np.isfinite(p4).all() else []
            )
            p3 = _half_arc_point(p2, p4, np.asarray(between)) if len(between) else 0.5 * (p2 + p4)
            points = np.stack([p1, p2, p3, p4, p5])
        timings["total"] = (time.perf_counter() - t0) * 1e3
        seg_rms = {name: float(s.line.rms) for name, s in zip(names, segs, strict=False)}
        inl = np.concatenate([s.line.distance(pts[s.members]) for s in segs])
        rms = float(np.sqrt(np.mean(inl**2)))
        ok = np.isfinite(points).all()
        feats = GrooveFeatures(
            points=points,
            status=Status.OK if ok else Status.LOW_CONFIDENCE,
            groove_type=self.groove.name,
            noise_mask=mask,
            segment_rms=seg_rms,
            rms_mm=rms,
            method=self.method,
            timings_ms=timings,
            message="" if ok else "consecutive lines nearly parallel: corner undefined",
        )
        return RansacResult(
            feats,
            tuple(segs),
            idx,
            {n: (k,) for k, n in enumerate(names)},
            fit_max_mm=float(inl.max()) if len(inl) else float("nan"),
        )


class _Refiner:
    """Narrow-root cases, error elimination and corner correction on a matched template."""

    def __init__(
        self,
        ex: RansacExtractor,
        pts: np.ndarray,
        usable: np.ndarray,
        segs: list[Segment],
        match: _Match,
    ) -> None:
        self.p = ex.params
        self.tjoint = ex.groove.name == "tjoint"
        self.names = ex.groove.segment_names
        self.pts = pts
        self.usable = usable
        self.segs = segs
        self.match = match
        self.sin_min = np.sin(np.radians(self.p.theta_min))
        self.messages: list[str] = []

    # slot geometry -------------------------------------------------------------------------
    def _members(self, slot: str) -> np.ndarray:
        chain = self.match.slots.get(slot)
        if not chain:
            return np.zeros(0, dtype=int)
        return np.sort(np.concatenate([self.segs[k].members for k in chain]))

    def _initial_models(self) -> dict[str, Model | None]:
        models: dict[str, Model | None] = {}
        for slot in self.names:
            mem = self._members(slot)
            models[slot] = (
                _fit_side(self.pts[mem], self._min_radius(slot), self.p) if len(mem) >= 2 else None
            )
        return models

    def _min_radius(self, slot: str) -> float | None:
        """Smallest admissible circle radius of a slot's model (mm), None for straight slots."""
        return {"leg": self.p.leg_radius_min, "bead": self.p.bead_radius_min}.get(slot)

    # corners ------------------------------------------------------------------------------
    def _x(self, a: Model | None, b: Model | None, near: np.ndarray) -> np.ndarray:
        if a is None or b is None:
            return np.full(2, np.nan)
        c = _intersect(a, b, near, self.sin_min)
        return np.full(2, np.nan) if c is None else c

    def _correct(
        self, c0: np.ndarray, a: Model | None, b: Model | None, wa: float, wb: float
    ) -> tuple[np.ndarray, bool]:
        if not np.isfinite(c0).all() or a is None or b is None:
            return c0, False
        # A curved leg contributes its local tangent; a curved bead stays a circle.
        la = _tangent(a, c0) if isinstance(a, Circle) and a is not self._bead_model else a
        lb = _tangent(b, c0) if isinstance(b, Circle) and b is not self._bead_model else b
        c, _, _, _, ok = correct_corner(
            self.pts[self.usable_now], c0, la, lb, wa, wb, self.p, max_offset=self.p.tau_out
        )
        return c, ok

    def _window(self, c_other: np.ndarray, c: np.ndarray) -> float:
        if not (np.isfinite(c_other).all() and np.isfinite(c).all()):
            return self.p.w_c
        return min(self.p.w_c, 0.45 * float(np.linalg.norm(c_other - c)))

    def _walk(
        self, models: dict[str, Model | None], left: str, right: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Case B's walk (§3.6): from each side inward over the points between the sides' inner
        ends while δ < τ_in. Returns P2, P4 (the last points still on a side, projected onto it)
        and the positions of the points between the walks (off both sides), or None when fewer
        than 2 points lie between the sides, a side is not a line, or the walks cross."""
        la, lb = models[left], models[right]
        pos = self._between
        if len(pos) < 2 or not (isinstance(la, Line) and isinstance(lb, Line)):
            return None
        q = self.pts[pos]
        da, db = la.distance(q), lb.distance(q)
        ia = 0
        while ia < len(q) and da[ia] < self.p.tau_in:
            ia += 1
        ib = len(q) - 1
        while ib >= 0 and db[ib] < self.p.tau_in:
            ib -= 1
        # P2: the last point still on side A (or A's own inner end); P4 likewise from B.
        p2 = la.project(q[ia - 1]) if ia > 0 else la.project(self.pts[self._inner_a])
        p4 = lb.project(q[ib + 1]) if ib < len(q) - 1 else lb.project(self.pts[self._inner_b])
        if ia <= ib and (p4 - p2) @ (lb.m - la.m) > 0:
            return p2, p4, pos[ia : ib + 1]
        return None

    def _case_b_root(self, models: dict[str, Model | None], left: str, right: str) -> Line | None:
        """TLS root line through the points the case-B walk leaves between the sides (≥ 2 of
        them), None otherwise."""
        walk = self._walk(models, left, right)
        if walk is None or len(walk[2]) < 2:
            return None
        return fit_line(self.pts[walk[2]])

    def _root_corners(
        self, models: dict[str, Model | None], left: str, right: str, near: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """P2, P4 when there is no root model: the case-B walk with a single point off both
        sides (corners not corrected: ``low_confidence``), else the V apex (root absent)."""
        walk = self._walk(models, left, right)
        if walk is not None:
            self.root_case = "B"
            self._walk_only = True
            return walk[0], walk[1]
        self._walk_only = False
        self.root_case = "absent"
        apex = self._x(models[left], models[right], near)
        return apex, apex

    def _corners(self, models: dict[str, Model | None]) -> tuple[np.ndarray, bool]:
        """All five points from the slot models, each corner refined by corner correction."""
        p = self.p
        nan2 = np.full(2, np.nan)
        centre = self.pts[self.usable_now].mean(axis=0)
        ok = True
        if self.tjoint:
            outer_l, side_l, side_r, outer_r = "brace_wall", "bevel", "leg", None
        else:
            outer_l, side_l, side_r, outer_r = (
                "left_surface",
                "left_bevel",
                "right_bevel",
                "right_surface",
            )
        mods = models
        bead = mods.get("bead")
        self._bead_model = bead
        # initial corners
        if bead is not None:
            # near the inner ends of the sides: picks the right root of a line ∩ circle
            p2 = self._x(mods[side_l], bead, self.pts[self._inner_a])
            p4 = self._x(bead, mods[side_r], self.pts[self._inner_b])
        else:
            p2, p4 = self._root_corners(mods, side_l, side_r, centre)
        p1 = self._x(mods[outer_l], mods[side_l], p2 if np.isfinite(p2).all() else centre)
        if self.tjoint:
            p5 = nan2
        else:
            p5 = self._x(mods[side_r], mods[outer_r], p4 if np.isfinite(p4).all() else centre)
        init = (p1.copy(), p2.copy(), p4.copy(), p5.copy())
        # corner correction, each window bounded by the neighbouring corner
        w_bead = self._window(p2, p4)
        w_l = self._window(p1, p2)
        w_r = self._window(p4, p5)
        if bead is not None:
            p2, ok2 = self._correct(p2, mods[side_l], bead, w_l, w_bead)
            p4, ok4 = self._correct(p4, bead, mods[side_r], w_bead, w_r)
            ok &= ok2 and ok4
        elif self.root_case == "absent":
            apex, oka = self._correct(p2, mods[side_l], mods[side_r], w_l, w_r)
            p2 = p4 = apex
            ok &= oka
        p1, ok1 = self._correct(p1, mods[outer_l], mods[side_l], p.w_c, w_l)
        if not self.tjoint:
            p5, ok5 = self._correct(p5, mods[side_r], mods[outer_r], w_r, p.w_c)
        else:
            p5, ok5 = self._leg_edge(mods, p1, p4)
        ok &= ok1 and ok5
        self.initial_corners = init
        return np.stack([p1, p2, nan2, p4, p5]), ok

    def _leg_edge(
        self, mods: dict[str, Model | None], p1: np.ndarray, p4: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """P5 of a T-joint: the brace-wall line through P1 meets the (curved) leg surface."""
        wall, leg = mods["brace_wall"], mods["leg"]
        if wall is None or leg is None or not np.isfinite(p1).all():
            return np.full(2, np.nan), False
        wl = _line_through(p1, wall.u)
        c0 = self._x(wl, leg, p4 if np.isfinite(p4).all() else p1)
        if not np.isfinite(c0).all():
            return c0, False
        leg_pts = self.pts[self._slot_usable("leg")]
        if np.isfinite(p4).all():
            leg_pts = leg_pts[np.linalg.norm(leg_pts - p4, axis=1) >= self.p.g_c]
        return _meet_curve(leg_pts, wl, c0, self.p)

    def _slot_usable(self, slot: str) -> np.ndarray:
        """Usable positions assigned to ``slot`` in the current pass (RANSAC members at first)."""
        if self.assign is None:
            mem = self._members(slot)
            return mem[self.usable_now[mem]]
        k = self.names.index(slot)
        return np.flatnonzero(self.usable_now & (self.assign == k))

    # template polyline ----------------------------------------------------------------------
    def _polyline(
        self, models: dict[str, Model | None], c: np.ndarray
    ) -> tuple[list[np.ndarray], list[int]]:
        """Edges (a, b) of the template polyline and their slot numbers."""
        upts = self.pts[self.usable_now]
        first, last = upts[0], upts[-1]
        verts: list[np.ndarray] = []
        labels: list[int] = []
        names = self.names

        def add(poly: np.ndarray, slot: str) -> None:
            for a, b in itertools.pairwise(poly):
                if np.isfinite(a).all() and np.isfinite(b).all():
                    verts.append(np.stack([a, b]))
                    labels.append(names.index(slot))

        p1, p2, _, p4, p5 = c
        if self.tjoint:
            if models["brace_wall"] is not None and np.isfinite(p1).all():
                add(_model_polyline(models["brace_wall"], p1, first)[::-1], "brace_wall")
            add(np.stack([p1, p2]), "bevel")
            add(self._bead_path(models, p2, p4), "bead")
            if models["leg"] is not None and np.isfinite(p4).all():
                add(_model_polyline(models["leg"], p4, last), "leg")
        else:
            if models["left_surface"] is not None and np.isfinite(p1).all():
                add(_model_polyline(models["left_surface"], p1, first)[::-1], "left_surface")
            add(np.stack([p1, p2]), "left_bevel")
            add(self._bead_path(models, p2, p4), "bead")
            add(np.stack([p4, p5]), "right_bevel")
            if models["right_surface"] is not None and np.isfinite(p5).all():
                add(_model_polyline(models["right_surface"], p5, last), "right_surface")
        return verts, labels

    @staticmethod
    def _bead_path(models: dict[str, Model | None], p2: np.ndarray, p4: np.ndarray) -> np.ndarray:
        """The bead in the template polyline: its arc for a circle model, else the chord."""
        bead = models.get("bead")
        if isinstance(bead, Circle) and np.isfinite(p2).all() and np.isfinite(p4).all():
            return _model_polyline(bead, p2, p4)
        return np.stack([p2, p4])

    def _distances(
        self, models: dict[str, Model | None], c: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """d_j = min_i d_ji to the template polyline (three-case distance) and its slot a_j."""
        edges, labels = self._polyline(models, c)
        n = len(self.pts)
        if not edges:
            return np.full(n, np.inf), np.full(n, -1)
        d = _edge_distances(
            self.pts, np.stack([e[0] for e in edges]), np.stack([e[1] for e in edges])
        )
        k = np.argmin(d, axis=1)
        return d[np.arange(n), k], np.asarray(labels)[k]

    # the loop -------------------------------------------------------------------------------
    def run(self) -> dict[str, object]:
        p = self.p
        self.usable_now = self.usable.copy()
        self.assign = None
        self.root_case = "segment"
        left = "bevel" if self.tjoint else "left_bevel"
        right = "leg" if self.tjoint else "right_bevel"
        mem_l, mem_r = self._members(left), self._members(right)
        self._inner_a, self._inner_b = int(mem_l.max()), int(mem_r.min())
        self._between = np.flatnonzero(self.usable)
        self._between = self._between[
            (self._between > self._inner_a) & (self._between < self._inner_b)
        ]
        models = self._initial_models()
        self._walk_only = False
        if models["bead"] is None and len(self._between) >= p.n_min_root:
            # Case A: a short root segment that RANSAC could not accept (fewer than n_min points).
            models["bead"] = fit_line(self.pts[self._between])
            self.root_case = "A"
        elif models["bead"] is None:
            root = self._case_b_root(models, left, right)
            if root is not None:
                # Case B with ≥ 2 points off both sides: their TLS line is the root, so that P2 and
                # P4 are intersections refined by corner correction like case A. The walk's own
                # corners are where the profile leaves a side by τ_in; where the root runs at a
                # small angle θ to a side (a bead along the leg) that is τ_in / tan θ too far in.
                models["bead"] = root
                self.root_case = "B"
        corners, ok = self._corners(models)
        corners[2] = self._p3(corners)
        initial = corners.copy()
        e_prev = np.inf
        seg_pts = np.concatenate(
            [
                self.segs[k].line.distance(self.pts[self.segs[k].members])
                for k in self._all_slot_segs()
            ]
        )
        e_ref = float(np.sqrt(np.mean(seg_pts**2))) if len(seg_pts) else p.tau_out
        outlier_prev: np.ndarray | None = None
        it = 0
        d, a = self._distances(models, corners)
        outlier = np.zeros(len(self.pts), dtype=bool)
        e_rms = e_ref
        for n_pass in range(1, p.n_ee + 1):
            it = n_pass
            # The §3.7 ghost test is not repeated here on the template polyline: per point or per
            # run it made the T-joint results worse (docs/baselines.md, "What differs").
            outlier = d > max(p.tau_out, p.kappa * e_ref)
            self.assign = a
            self.usable_now = self.usable & ~outlier
            if self.usable_now.sum() < p.n_min:
                break
            models = self._refit(models, a, corners)
            corners, ok = self._corners(models)
            corners[2] = self._p3(corners)
            d, a = self._distances(models, corners)
            inl = self.usable & ~outlier
            e_rms = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else np.inf
            if (e_prev - e_rms < p.eps_ee) or (
                outlier_prev is not None and np.array_equal(outlier, outlier_prev)
            ):
                break
            e_prev, e_ref, outlier_prev = e_rms, e_rms, outlier
        status, msgs = self._check(corners, ok)
        inl = self.usable & ~outlier
        seg_rms = {}
        for k, name in enumerate(self.names):
            sel = inl & (a == k)
            seg_rms[name] = float(np.sqrt(np.mean(d[sel] ** 2))) if sel.any() else float("nan")
        return {
            "points": corners,
            "initial": initial,
            "status": status,
            "messages": msgs,
            "outlier": outlier,
            "rms": e_rms,
            "fit_max": float(d[inl].max()) if inl.any() else float("nan"),
            "segment_rms": seg_rms,
            "root_case": self.root_case,
            "iterations": it,
        }

    def _all_slot_segs(self) -> list[int]:
        return [k for v in self.match.slots.values() if v for k in v]

    def _refit(
        self, models: dict[str, Model | None], a: np.ndarray, c: np.ndarray
    ) -> dict[str, Model | None]:
        """TLS refit of every slot on its assigned inliers, away from the corners by g_c."""
        corner_pts = c[np.isfinite(c).all(axis=1)]
        corner_pts = corner_pts[[0, 1, 3, 4]] if len(corner_pts) == 5 else corner_pts
        far = np.ones(len(self.pts), dtype=bool)
        for q in corner_pts:
            far &= np.linalg.norm(self.pts - q, axis=1) >= self.p.g_c
        new = dict(models)
        for k, slot in enumerate(self.names):
            if models[slot] is None:
                continue
            sel = self.usable_now & (a == k) & far
            if sel.sum() >= (self.p.n_min_root if slot == "bead" else 3):
                m = _fit_side(self.pts[sel], self._min_radius(slot), self.p)
                if m is not None:
                    new[slot] = m
        return new

    def _p3(self, c: np.ndarray) -> np.ndarray:
        p2, p4 = c[1], c[3]
        if not (np.isfinite(p2).all() and np.isfinite(p4).all()):
            return np.full(2, np.nan)
        if np.allclose(p2, p4):
            return p2.copy()
        bead = getattr(self, "_bead_model", None)
        if isinstance(bead, Circle):  # half way along the fitted bead arc
            a2 = np.arctan2(*(p2 - bead.c)[::-1])
            a4 = np.arctan2(*(p4 - bead.c)[::-1])
            am = a2 + 0.5 * ((a4 - a2 + np.pi) % (2 * np.pi) - np.pi)
            return bead.c + bead.r * np.array([np.cos(am), np.sin(am)])
        q = self.pts[self.usable_now]
        k2 = int(np.argmin(np.linalg.norm(q - p2, axis=1)))
        k4 = int(np.argmin(np.linalg.norm(q - p4, axis=1)))
        q = q[min(k2, k4) : max(k2, k4) + 1]
        u = p4 - p2
        t = (q - p2) @ u / (u @ u)
        between = q[(t > 0) & (t < 1)]
        return _half_arc_point(p2, p4, between)

    def _check(self, c: np.ndarray, ok: bool) -> tuple[Status, list[str]]:
        """Checks after correction (§3.6): finite, monotonic in x, near the data."""
        msgs: list[str] = []
        status = Status.OK
        names = ("P1", "P2", "P3", "P4", "P5")
        missing = [names[k] for k in range(5) if not np.isfinite(c[k]).all()]
        if missing:
            return Status.LOW_CONFIDENCE, [f"no estimate for {', '.join(missing)}"]
        if not ok:
            status = Status.LOW_CONFIDENCE
            msgs.append("corner correction lacked points on a side")
        order = [0, 1, 3] if self.tjoint else [0, 1, 3, 4]
        xs = c[order, 0]
        if np.any(np.diff(xs) < -self.p.g_c):
            status = Status.LOW_CONFIDENCE
            msgs.append("corners not in template order along x")
        upts = self.pts[self.usable_now]
        snap = np.array([np.linalg.norm(upts - q, axis=1).min() for q in c])
        far = [names[k] for k in range(5) if snap[k] > self.p.tau_snap]
        if far:
            status = Status.LOW_CONFIDENCE
            msgs.append(f"{', '.join(far)} farther than {self.p.tau_snap} mm from the data")
        if self.tjoint and self.root_case == "absent":
            status = Status.LOW_CONFIDENCE
            msgs.append("root pass not found: P2 = P3 = P4 at the bevel ∩ leg apex")
        if not self.tjoint and self.root_case == "absent":
            msgs.append("open root: P2 = P3 = P4 at the groove bottom")
        if self.root_case == "B" and self._walk_only:
            # One point between the sides: no root line, so the walk's corners (where the profile
            # leaves a side by τ_in) get no correction and nothing confirms them.
            status = Status.LOW_CONFIDENCE
            msgs.append("narrow root (case B): one point off the sides, corners not corrected")
        elif self.root_case in ("A", "B"):
            msgs.append(f"narrow root (case {self.root_case})")
        elif self.root_case == "segment":
            w_r = float(np.linalg.norm(c[3] - c[1]))
            if w_r < self.p.w_narrow:
                msgs.append(f"narrow root: width {w_r:.2f} mm < w_narrow {self.p.w_narrow} mm")
        return status, msgs


def _edge_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Three-case point–segment distance (:func:`weldgroove.fit.point_segment_distance`) of points
    ``p`` (n, 2) to every edge ``a``–``b`` (E, 2) at once, shape (n, E), mm."""
    ab = b - a
    den = np.einsum("ij,ij->i", ab, ab)
    rel = p[:, None, :] - a[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.einsum("nej,ej->ne", rel, ab) / den
    t = np.clip(np.where(den > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * ab[None, :, :], axis=-1)


def _tangent(circle: Circle, near: np.ndarray) -> Line:
    """Tangent line of ``circle`` at the point nearest to ``near``."""
    r = np.asarray(near, float) - circle.c
    foot = circle.c + circle.r * r / np.linalg.norm(r)
    return _line_through(foot, np.array([-r[1], r[0]]))
