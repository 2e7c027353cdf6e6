"""FeatureExtractor: the public entry point for inference — CNN, then corner correction.

>>> from weldgroove import FeatureExtractor  # doctest: +SKIP
>>> fx = FeatureExtractor.pretrained("tjoint-v1")  # doctest: +SKIP
>>> res = fx(profile)  # (640, 2) mm -> GrooveFeatures  # doctest: +SKIP
>>> res.status, res.points  # doctest: +SKIP

Per profile: validate and sanitise the input (:func:`prepare_profile`), run the initial estimator
(the CNN; batched in :meth:`FeatureExtractor.batch`), correct the corners
(:func:`weldgroove.correct.correct_corners`) and decide the status from the evidence
(:func:`decide_status`). The extractor holds no per-profile state, so one instance may serve several
threads (onnxruntime sessions are thread-safe for ``run``).

Statuses (DESIGN.md):

``invalid_input``
    Not an (M, 2) array of real numbers (wrong shape, non-numeric dtype, not array-like).
``too_few_points``
    Fewer than ``min_valid_points`` valid points (all NaN, one point, a dropout).
``no_groove``
    (Replaces any other non-``ok`` verdict.) The valid points lie on one line or one circle (flat plate, a lone leg surface), the segments
    inside the groove (bevels, bead) have no points (the profile misses the groove), or the corrected
    groove is shallower than ``min_depth_mm``.
``correction_rejected``
    The correction's guard tripped (a corner ran off, order broken, corner far from the data); the
    CNN's estimate is returned.
``low_confidence``
    Points were placed, but some evidence is weak: a segment poorly covered or badly fitted, a
    corner ill-conditioned, a large share of noise points, a point kept uncorrected, a large
    correction, no convergence, a bead-less T-joint root, or no estimate from the model.
``ok``
    None of the above.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ._jit import njit
from ._validate import check_number, store_int
from .correct import (
    CorrectionParams,
    CorrectionResult,
    _all_finite,
    correct_corners,
    correct_corners_retry,
    smooth_share,
    warmup,
)
from .features import GrooveFeatures, Status, failed
from .grooves import GrooveType, get_groove

__all__ = [
    "METHODS",
    "ExtractorParams",
    "FeatureExtractor",
    "InitialEstimator",
    "decide_status",
    "load_params",
    "make_extractor",
    "prepare_profile",
]

METHODS = ("cnn", "cnn-only", "ransac", "ransac-conventional", "derivative")


@runtime_checkable
class InitialEstimator(Protocol):
    """Anything that maps profiles (N, M, 2) mm to points (N, K, 2) mm, NaN rows for none.

    :class:`weldgroove.model.runtime.OnnxGrooveModel` is one; tests use perturbed ground truth.
    Optional attributes ``groove_type`` and ``point_names`` are checked against the extractor's.
    """

    def predict(self, profiles: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ExtractorParams:
    """Evidence thresholds behind the statuses. Lengths in mm.

    Parameters
    ----------
    correction : CorrectionParams
        Settings of the corner correction.
    min_valid_points : int
        Fewer valid points give ``too_few_points``.
    max_abs_mm : float
        Coordinates beyond ±this are treated as invalid points (corrupt values, wrong units).
    flat_tol_mm, flat_share : float
        ``no_groove`` when at least ``flat_share`` of the valid points lie within ``flat_tol_mm`` of
        one line or one circle.
    min_side_coverage : float
        ``no_groove`` when every segment inside the groove (T-joint: bevel, bead; V-groove: both
        bevels and the bead) has less coverage than this.
    min_depth_mm : float
        ``no_groove`` when P3 lies closer than this to the line P1–P5.
    min_coverage : float
        Every segment needs at least this coverage for ``ok`` (the bead of an open V root excepted).
        A glossy bevel shows mostly the mirror image of the bead and leg (the Blender calibration:
        30–57 % of its points are ghosts), so its coverage is often low while its fit is good;
        below 30 % the inner-corner error of the corrected points rises (0.33 mm mean against
        0.16 mm on ``ok`` profiles, simulated tuning set).
    min_side_extent : float
        A groove side (T-joint bevel, V-groove bevels) must be fitted on points spanning at least
        this share of its corner-to-corner distance for ``ok``: a short stretch (next to a rounded
        edge, the rest hidden by ghosts or fillets) fixes the side's direction poorly. 0.4: on the
        Blender-calibration poses every ``ok`` more than 1 mm off had less than 0.5, and on the
        T-joint tuning set 10 of 529 ``ok`` (none off by 1 mm) have less than 0.4.
    max_segment_rms_mm : float
        Every fitted segment's RMS residual must stay below this for ``ok`` (ground bevels are
        wavy by up to a few tenths of a mm).
    max_bead_rms_mm : float
        The bead's fit must stay below this for ``ok``: the bead is a smooth arc, and a larger
        residual means toe fillets or reflections in its fit, which misplace P2 and P4 (on the
        simulated test set the bead RMS is the evidence most correlated with the P2 error).
    max_corner_gap_mm : float
        The inner corners (P2, P4) must lie within this of a valid point for ``ok``: a corner
        extrapolated farther under a toe fillet or across a dropout is poorly determined.
    min_apex_gap_mm : float
        An open root (``apex``) whose sides' intersection lies between this and the correction's
        ``guard_mm`` (1 mm) from the nearest valid point is not ``ok``: neither a closed V (the
        points reach the apex) nor a clear root gap (the bottom is then the midpoint of the sides'
        ends), its bottom is ambiguous. On the V-groove tuning set (seed 78, 1,000 profiles) the
        open roots in that band were 0.43–0.79 mm off on average whichever of the two the
        correction took, against 0.23 mm below it.
    max_apex_gap_mm : float
        An open root whose sides' intersection lies farther than this from every valid point is
        not ``ok``: its bottom (the midpoint of the sides' lower ends) was not seen, and a root gap
        looks the same as a dropout over a closed V's bottom, where the midpoint lies up to
        several mm too shallow (a 2 mm dropout there: ``ok`` and more than 2 mm off for 61 % of
        the ``ok`` V-groove test profiles before this rule). 2.0 mm keeps root gaps up to about
        2 mm at 30° bevels ``ok`` (the gap's half width over the sine of the bevel angle).
    max_extrapolated_shift_mm : float
        When a fit meeting at P2 / P4 (the bevel, the bead, or the leg / other bevel) does not
        join the profile within ``correction.guard_max_mm`` of the corner, or has no points
        there at all (the corner is extrapolated: ghosts, a fillet or a dropout), the result is
        ``ok`` only if the correction moved that corner at
        most this far from the network's estimate: two independent estimates must agree. 1.0 mm;
        rejecting every such profile (the former rule) cost a third of the ``ok`` results, mostly
        accurate ones (tuning sets: ok 35 → 48 % T-joint, 25 → 39 % V-groove, no new wrong ``ok``
        on six tuning and calibration sets).
    max_bead_sagitta_mm, max_bead_concavity_mm : float
        A bead arc bulging more than this (convex) or sagging more than this (concave) over the
        chord P2–P4 is not ``ok``: root beads are convex by 0.3–2 mm or ground to concave by at most
        0.5 mm (``docs/reference/tjoint_geometry.md`` §7); a tighter arc is a toe fillet or reflections.
    max_edge_lever_mm : float
        T-joint: P5 is the brace wall's fitted line carried to the leg, so its error is about the
        wall fit's direction error times |P1–P5| / sin(angle at P5). Above this lever the result
        is not ``ok``. 100 mm: 1 mm of P5 error at a direction error of 0.01 rad (the wall fit's
        p95 on the T-joint tuning set is 0.009 rad). On eight simulated full-joint scans no ``ok``
        profile came near it (largest lever 59 mm); on the demo joint, whose leg edge lies up to
        70 mm from P1, it stops an ``ok`` with P5 3.2 mm off.
    max_edge_sigma_mm : float
        T-joint: the expected error of P5 from the brace wall's fit, lever · rms · √(12 / n) /
        span (the direction error of a line fitted to n points over a span, carried along the
        lever above), must stay below this for ``ok``: a wall seen over 2 mm only (a cut field of
        view) sends P5 mm off well inside the lever limit.
    min_bead_extent, max_bead_extent : float
        The bead's fitted points must span at least ``min_bead_extent`` and at most
        ``max_bead_extent`` of the chord P2–P4 for ``ok``. Less (0.5): a dropout over one of its
        toes, and that corner is extrapolated along the bead (a 2 mm dropout at P4: 93 ``ok`` on
        the T-joint tuning sets, 78 of them more than 1 mm off, before the rule; no untransformed
        tuning profile is ``ok`` below 0.5). More (1.3): points beyond its corners (the bevel's
        or the leg's) were fitted to it.
    min_corner_sin : float
        |sin| of the angle between the fits meeting at a corner must exceed this for ``ok``.
    min_heel_sin : float
        T-joint: |sin| of the angle between brace wall and bevel at P1 must exceed this (0.4:
        24°) for ``ok``. Smaller angles are the deep heel zone, where the root is built up like a
        fillet and the bead blends into a long steep bevel. With 0.6 (37°), the first setting,
        every ``ok`` more than 2 mm off on the simulated test set of the time was there (P2 off by
        1.2–2.4 mm, under overlapping bead toes). Since the simulator keeps convex beads at toe
        angles of 90° or more, the profiles between 24° and 37° are as accurate as the rest: on
        the tuning sets (seeds 77 and 91, 2,500 profiles) the 140 they add to ``ok`` are at most
        0.74 mm off (inner mean 0.17 mm), and the ``ok`` share rises from 63 to 68 %.
    max_noise_share : float
        At most this share of the valid points may be flagged as noise for ``ok``.
    max_ok_shift_mm : float
        A correction that moved a point farther than this from the CNN's estimate is not ``ok``
        (one of the two is off); farther than ``correction.max_shift_mm`` is rejected.
    agree_mm : float
        ``cnn-only``: the CNN's points must lie within this of the corrected ones for ``ok``.
    retry_shift_mm : float
        ``cnn``: when the guard rejected a correction for moving too far, it is run again allowed
        to move this far; a converged result with acceptable evidence is returned as
        ``low_confidence`` (never ``ok``), otherwise the network's estimate as
        ``correction_rejected``. 0 (the default) disables the retry: on the calibrated
        simulator the retried corners were worse than the network's own estimate (a tuning set of
        1,000 profiles: inner-corner mean 0.454 mm with an 8 mm retry, 0.423 mm without; the
        retried profiles themselves 0.53 mm before, 2.1 mm after), because a correction that has
        to travel that far has mostly followed a ghost run.
    max_last_move_mm : float
        A correction that hit its iteration cap is still ``ok`` if its last round moved no corner
        more than this (a limit cycle between two point assignments, well inside the accuracy).
    spike_mm : float
        A valid point farther than this in z from all of its three valid neighbours on either side
        is noise before anything else sees it: left out of the network's input and of the fits,
        and set in ``noise_mask``. The network's encoding averages columns into bins, so one such
        point threw its estimate off (one +1000 mm point per profile: 13 % ``ok`` instead of 67 %
        on the T-joint selection set of seed 5151; ten at +200 mm: 2.5 %; with the filter 67 % and
        59 %). 150 mm is above every isolated ghost the calibrated simulator makes (at most
        135 mm from its neighbours over the default, heavy-reflection, robust, wide and training
        sets), which the networks were trained with and which are left to the correction, and
        about half the default scanner's 265 mm measuring range; ``math.inf`` turns it off.
    """

    correction: CorrectionParams = field(default_factory=CorrectionParams)
    min_valid_points: int = 40
    max_abs_mm: float = 1.0e4
    flat_tol_mm: float = 0.3
    flat_share: float = 0.95
    min_side_coverage: float = 0.2
    min_depth_mm: float = 1.0
    min_coverage: float = 0.3
    min_side_extent: float = 0.4
    max_segment_rms_mm: float = 0.25
    max_bead_rms_mm: float = 0.05
    max_corner_gap_mm: float = 1.2
    min_apex_gap_mm: float = 0.3
    max_apex_gap_mm: float = 2.0
    max_bead_sagitta_mm: float = 2.5
    max_bead_concavity_mm: float = 0.8
    min_corner_sin: float = 0.17
    min_heel_sin: float = 0.4
    max_noise_share: float = 0.3
    max_ok_shift_mm: float = 2.0
    max_extrapolated_shift_mm: float = 1.0
    max_edge_lever_mm: float = 100.0
    max_edge_sigma_mm: float = 0.15
    min_bead_extent: float = 0.5
    max_bead_extent: float = 1.3
    agree_mm: float = 0.75
    max_last_move_mm: float = 0.1
    retry_shift_mm: float = 0.0
    spike_mm: float = 150.0

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ExtractorParams:
        """Settings from a mapping of field names (``correction``: a mapping of
        :class:`~weldgroove.correct.CorrectionParams` fields); fields not given keep their
        defaults. Raises ValueError naming an unknown field and the known ones."""
        if not isinstance(d, Mapping):
            raise ValueError(f"extractor settings must be a mapping, got {type(d).__name__}")
        d = dict(d)
        corr = d.pop("correction", None) or {}
        if not isinstance(corr, Mapping):
            raise ValueError(f"'correction' must be a mapping, got {type(corr).__name__}")
        for owner, given in ((cls, d), (CorrectionParams, corr)):
            known = {f.name for f in fields(owner)} - {"correction"}
            unknown = sorted(set(given) - known)
            if unknown:
                where = "correction." if owner is CorrectionParams else ""
                extra = " (and correction: a mapping of CorrectionParams fields)"
                raise ValueError(
                    f"unknown setting {where + unknown[0]!r}; {owner.__name__} has "
                    + ", ".join(sorted(known))
                    + (extra if owner is cls else "")
                )
        return cls(correction=CorrectionParams(**corr), **d)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain values (``correction`` a nested mapping): what
        :meth:`from_dict` and ``--params FILE.yaml`` read."""
        return asdict(self)

    def __post_init__(self) -> None:
        own = "ExtractorParams"
        if not isinstance(self.correction, CorrectionParams):
            raise ValueError(
                f"ExtractorParams.correction must be a CorrectionParams, got "
                f"{type(self.correction).__name__}"
            )
        check_number(own, "min_valid_points", self.min_valid_points, ge=3, integer=True)
        store_int(self, "min_valid_points")
        for name in (
            "max_abs_mm",
            "flat_tol_mm",
            "max_segment_rms_mm",
            "max_bead_rms_mm",
            "max_corner_gap_mm",
            "min_apex_gap_mm",
            "max_apex_gap_mm",
            "max_edge_lever_mm",
            "max_edge_sigma_mm",
            "min_bead_extent",
            "max_bead_extent",
            "max_ok_shift_mm",
            "agree_mm",
            "max_extrapolated_shift_mm",
            "max_last_move_mm",
            "max_bead_sagitta_mm",
            "max_bead_concavity_mm",
        ):
            check_number(own, name, getattr(self, name), gt=0)
        check_number(own, "min_depth_mm", self.min_depth_mm, ge=0)
        check_number(own, "retry_shift_mm", self.retry_shift_mm, ge=0)
        check_number(own, "spike_mm", self.spike_mm, gt=0, inf_ok=True)
        # a float for the numba kernel (an int or float32 would compile another signature)
        object.__setattr__(self, "spike_mm", float(self.spike_mm))
        for lo, hi in (
            ("min_bead_extent", "max_bead_extent"),
            ("min_apex_gap_mm", "max_apex_gap_mm"),
            ("max_extrapolated_shift_mm", "max_ok_shift_mm"),
        ):
            if not getattr(self, lo) < getattr(self, hi):
                raise ValueError(
                    f"ExtractorParams.{lo} ({getattr(self, lo)}) must be below {hi} "
                    f"({getattr(self, hi)}): no profile could pass both"
                )
        for name in ("min_corner_sin", "min_heel_sin"):
            check_number(own, name, getattr(self, name), ge=0, lt=1)
        for name in (
            "flat_share",
            "min_side_coverage",
            "min_coverage",
            "min_side_extent",
            "max_noise_share",
        ):
            check_number(own, name, getattr(self, name), ge=0, le=1)


def prepare_profile(
    profile: Any, mirror: bool = False, max_abs_mm: float = 1.0e4
) -> tuple[np.ndarray | None, int, int, str]:
    """Validate and sanitise one profile for the extractor; never raises.

    Parameters
    ----------
    profile : array_like, shape (M, 2)
        [x, z] mm in column order. Anything else is reported, not raised.
    mirror : bool
        Mirror x → −x for a scanner mounted the other way round.
    max_abs_mm : float
        Coordinates beyond ±this count as invalid points.

    Returns
    -------
    profile : ndarray, shape (M, 2), or None
        float64 copy with every invalid row (NaN, ±Inf, out of range) set to NaN in both columns,
        its rows in increasing x (a profile whose x falls along the columns, or a mirrored one,
        is reversed); None when the input is not a profile at all.
    n_rows : int
        M (0 when the input has no usable first dimension).
    n_valid : int
        Valid points.
    message : str
        Why the input is invalid (empty otherwise), naming the shape or dtype received.
    """
    p, n_rows, n_valid, _flipped, msg = _prepare(profile, mirror, max_abs_mm)
    return p, n_rows, n_valid, msg


def _prepare(
    profile: Any, mirror: bool, max_abs_mm: float
) -> tuple[np.ndarray | None, int, int, bool, str]:
    """:func:`prepare_profile`, and whether the sanitised rows run opposite to the input's."""
    if isinstance(profile, np.ma.MaskedArray):
        # masked points are invalid points ("no reflection" pixels of some drivers)
        if profile.dtype.kind not in "iuf":
            return None, 0, 0, False, f"profile dtype must be integer or float, got {profile.dtype}"
        arr = np.ma.filled(profile.astype(np.float64), np.nan)
    elif isinstance(profile, np.ndarray):
        arr = profile
    else:
        try:
            arr = np.asarray(profile)
        except (TypeError, ValueError, OverflowError) as exc:
            return None, 0, 0, False, f"not an array of numbers ({type(profile).__name__}: {exc})"
    n_rows = int(arr.shape[0]) if arr.ndim >= 1 else 0
    if arr.dtype.kind not in "iuf":
        return None, n_rows, 0, False, f"profile dtype must be integer or float, got {arr.dtype}"
    if arr.ndim != 2 or arr.shape[1] != 2:
        return None, n_rows, 0, False, f"profile must have shape (M, 2), got {arr.shape}"
    src = arr if arr.dtype == np.float64 else arr.astype(np.float64)
    if not (src.flags.c_contiguous and src.flags.writeable):
        src = np.array(src, order="C")  # one compiled signature for the kernel
    p, n_valid, flipped = _sanitise(src, float(max_abs_mm), bool(mirror))
    return p, n_rows, int(n_valid), bool(flipped), ""


_PREPARE_WARM = False


def _units_hint(p: np.ndarray) -> str:
    """A note for a profile too small to be a scan in mm (a profile in metres), or ''."""
    v = p[np.isfinite(p[:, 0])]
    if len(v) < 2:
        return ""
    span = float(max(np.ptp(v[:, 0]), np.ptp(v[:, 1])))
    if span >= 2.0:
        return ""
    return f" (the points span only {span:.3g} mm: coordinates in metres? the extractor takes mm)"


def _warm_prepare() -> None:
    """Compile (or load) the preparation kernels now, not on the first profile (7 ms warm)."""
    global _PREPARE_WARM
    if _PREPARE_WARM:
        return
    x = np.linspace(-40.0, 40.0, 64)
    p, _, _, _, _ = _prepare(np.c_[x, 250.0 + np.abs(x)], False, 1.0e4)
    if p is not None:
        _despike(p, 150.0, 3, np.zeros(len(p), np.bool_))
    _PREPARE_WARM = True


@njit(cache=True, nogil=True)
def _sanitise(src, max_abs, mirror):
    """Copy (M, 2) to float64 with invalid rows NaN (non-finite or beyond ±max_abs), x negated
    when ``mirror``, rows in increasing x (x falls from one valid point to the next more often
    than it rises: one stray point at either end cannot turn the profile round); returns the
    copy, its valid points and whether its rows run opposite to the input's."""
    m = src.shape[0]
    p = np.empty((m, 2))
    n_valid = 0
    prev = np.nan
    rises = 0
    falls = 0
    for i in range(m):
        a = src[i, 0]
        b = src[i, 1]
        if abs(a) <= max_abs and abs(b) <= max_abs:  # False for NaN and ±Inf
            xa = -a if mirror else a
            p[i, 0] = xa
            p[i, 1] = b
            n_valid += 1
            if xa > prev:
                rises += 1
            elif xa < prev:
                falls += 1
            prev = xa
        else:
            p[i, 0] = np.nan
            p[i, 1] = np.nan
    flipped = falls > rises
    if flipped:
        for i in range(m // 2):
            for c in range(2):
                t = p[i, c]
                p[i, c] = p[m - 1 - i, c]
                p[m - 1 - i, c] = t
    return p, n_valid, flipped


@njit(cache=True, nogil=True)
def _despike(p, tau, half, mask):
    """Set to NaN (in place) each valid point of ``p`` farther than ``tau`` in z from every one of
    its ``half`` nearest valid neighbours on either side (an isolated far point); mark it in
    ``mask``. Returns the number of points removed.

    The largest z step between consecutive valid points comes first: a point can only be that
    isolated when some step exceeds ``tau``."""
    m = p.shape[0]
    idx = np.empty(m, np.int64)
    n = 0
    jump = 0.0
    for i in range(m):
        if p[i, 1] == p[i, 1]:
            if n > 0:
                jump = max(jump, abs(p[i, 1] - p[idx[n - 1], 1]))
            idx[n] = i
            n += 1
    if jump <= tau or n < 2:
        return 0
    hits = 0
    for a in range(n):
        za = p[idx[a], 1]
        alone = True
        for b in range(max(a - half, 0), min(a + half + 1, n)):
            if b != a and abs(za - p[idx[b], 1]) <= tau:
                alone = False
                break
        if alone:
            mask[idx[a]] = True
            hits += 1
    for i in range(m):
        if mask[i]:
            p[i, 0] = np.nan
            p[i, 1] = np.nan
    return hits


def _inner_segments(groove: GrooveType) -> tuple[str, ...]:
    """The segments inside the groove: without points on any of them, no groove is in view."""
    if groove.name == "tjoint":
        return ("bevel", "bead")
    return ("left_bevel", "bead", "right_bevel")


def _bead_sagitta(corr: CorrectionResult, groove: GrooveType) -> float | None:
    """Signed sagitta (mm) of the bead fit over the chord P2–P4: positive convex (bulging towards
    the sensor), negative concave; None for a straight or absent bead."""
    if corr.models is None or corr.apex:
        return None
    b = groove.segment_names.index("bead")
    kind, _, _, radius, _ = corr.models[b].tolist()
    if kind != 1.0:
        return None
    rows = corr.points.tolist()  # Python floats: the same arithmetic as on numpy scalars
    (p2x, p2z), (p3x, p3z), (p4x, p4z) = rows[groove.inner[0]], rows[2], rows[groove.inner[1]]
    cx, cz = p4x - p2x, p4z - p2z
    w = math.hypot(cx, cz)
    r = radius
    if w == 0.0:
        return None
    e = r if r <= w / 2 else r - math.sqrt(r * r - w * w / 4)
    nx, nz = -cz / w, cx / w
    if nz < 0:
        nx, nz = -nx, -nz  # pointing away from the sensor (+z)
    dx, dz = p3x - 0.5 * (p2x + p4x), p3z - 0.5 * (p2z + p4z)
    dot = dx * nx + dz * nz
    if not abs(dot) > 1e-12 * (abs(dx * nx) + abs(dz * nz)):
        # Within rounding of zero (or not finite): take the sign numpy's dot product gives (BLAS
        # may fuse the multiply-add), as the numpy form of this test always did.
        dot = float(np.array([dx, dz]) @ np.array([nx, nz]))
    if abs(dot) > e + 1e-6:
        e = abs(dot)  # P3 on the major arc (the bead's points lie there): its bulge, r + …
    return -e if dot > 0 else e


def _short(value: float, limit: float, scale: float, digits: int = 0) -> str:
    """``value · scale`` with ``digits`` decimals, more where it would print as ``limit``."""
    for d in range(digits, digits + 4):
        text = f"{value * scale:.{d}f}"
        if text != f"{limit * scale:.{d}f}":
            return text
    return text


def _argmax(values: list[float]) -> int:
    """``numpy.argmax`` of a short list of floats: the first largest, or the first NaN."""
    k = 0
    for j, v in enumerate(values):
        if v > values[k] or (v != v and values[k] == values[k]):
            k = j
    return k


def decide_status(
    corr: CorrectionResult,
    groove: GrooveType,
    n_valid: int,
    params: ExtractorParams,
    method: str = "cnn",
) -> tuple[Status, str]:
    """Status and message of a profile from the correction's evidence.

    Parameters
    ----------
    corr : CorrectionResult
        The correction of the initial estimate.
    groove : GrooveType
        The groove type.
    n_valid : int
        Valid points of the profile.
    params : ExtractorParams
        Thresholds.
    method : {"cnn", "cnn-only"}
        ``"cnn-only"`` judges the initial (CNN) points: they must agree with the corrected ones.

    Returns
    -------
    status : Status
    message : str
        The first reason for a non-``ok`` status, naming the value and its threshold.
    """
    sides = _inner_segments(groove)
    if corr.rejected:
        if method == "cnn-only":
            return Status.LOW_CONFIDENCE, f"corner fits do not confirm the CNN ({corr.reason})"
        return Status.CORRECTION_REJECTED, corr.reason
    if all(corr.coverage[s] < params.min_side_coverage for s in sides):
        names = " and ".join(sides)
        if corr.labels is not None:
            # Points lie between the corners, but too few for a fit outside the guard bands (a
            # coarse profile: 128 columns put 0.8 mm between points): not a missed groove.
            seg = groove.segment_names
            counts = np.bincount(corr.labels[corr.labels >= 0], minlength=len(seg))
            held = [int(counts[seg.index(s)]) for s in sides]
            if min(held) >= 2:
                return Status.LOW_CONFIDENCE, (
                    f"the groove's {names} hold {', '.join(map(str, held))} points, too few to fit "
                    f"outside the corners' guard bands ({params.correction.min_segment_points} "
                    "each): a profile this coarse does not fix the inner corners"
                )
        return Status.NO_GROOVE, f"no points on the groove's {names}: the profile misses the groove"
    rows = corr.points.tolist()  # Python floats: the same arithmetic, without numpy scalars
    (ax, az), (bx, bz), (cx, cz) = rows[0], rows[-1], rows[2]
    abx, abz = bx - ax, bz - az
    L = math.hypot(abx, abz)
    depth = abs(abx * (cz - az) - abz * (cx - ax)) / L if L > 0 else 0.0
    if depth < params.min_depth_mm:
        return Status.NO_GROOVE, (
            f"groove depth {depth:.2f} mm (P3 to the line P1–P5) is below {params.min_depth_mm} mm"
        )
    names = groove.point_names
    corrected = corr.corrected.tolist()
    if not all(corrected):
        kept = ", ".join(n for n, ok in zip(names, corrected, strict=True) if not ok)
        return Status.LOW_CONFIDENCE, f"{kept} kept from the CNN: too few points to fit"
    if groove.name == "tjoint" and corr.apex:
        return Status.LOW_CONFIDENCE, "no root bead found between the bevel and the leg"
    gap = corr.apex_gap_mm
    if corr.apex and params.min_apex_gap_mm <= gap < params.correction.guard_mm:
        return Status.LOW_CONFIDENCE, (
            f"open root: the sides' intersection lies {gap:.2f} mm from the nearest point, "
            f"neither a closed V (< {params.min_apex_gap_mm} mm) nor a root gap (>= "
            f"{params.correction.guard_mm} mm): its bottom is ambiguous"
        )
    if corr.apex and gap > params.max_apex_gap_mm:
        return Status.LOW_CONFIDENCE, (
            f"open root: the sides' intersection lies {gap:.2f} mm from the nearest point (> "
            f"{params.max_apex_gap_mm} mm): the bottom was not seen, a root gap that wide or "
            "a dropout over a closed V"
        )
    for s in groove.segment_names:
        if s == "bead" and corr.apex:
            continue
        cov = corr.coverage[s]
        if cov < params.min_coverage:
            return Status.LOW_CONFIDENCE, (
                f"segment {s} covered {_short(cov, params.min_coverage, 100)}%, below "
                f"{params.min_coverage:.0%}"
            )
        r = corr.segment_rms[s]
        lim = params.max_bead_rms_mm if s == "bead" else params.max_segment_rms_mm
        if not (r <= lim):
            return Status.LOW_CONFIDENCE, (
                f"segment {s} fit rms {_short(r, lim, 1, 3)} mm above {lim} mm"
            )
    for s in groove.segment_names:
        ext = corr.extent.get(s, math.nan)
        if s != "bead" and math.isfinite(ext) and ext < params.min_side_extent:
            return Status.LOW_CONFIDENCE, (
                f"segment {s} fitted over {ext:.0%} of its corners' distance only (below "
                f"{params.min_side_extent:.0%}): its direction, and the corners on it, are "
                "extrapolated"
            )
    g_max = params.correction.guard_max_mm
    seg = groove.segment_names
    b = seg.index("bead")
    shift = corr.shift_mm.tolist()
    p2, p4 = groove.inner
    # Each fit meeting at an inner corner: the sides beside the bead, and the bead itself (an
    # open root has none; its sides meet at the bottom).
    joined = [(seg[b - 1], 1, p2), (seg[b + 1], 0, p4)]
    if not corr.apex:
        joined += [("bead", 0, p2), ("bead", 1, p4)]
    for s, end, k in joined:
        # Where the fit joins the profile (not its guard band, capped on short sides); NaN: no
        # points near the corner on that side at all (a dropout), the most extrapolated case.
        g = corr.join_mm.get(s, (0.0, 0.0))[end]
        moved = shift[k]
        if not g < g_max and moved > params.max_extrapolated_shift_mm:
            where = (
                f"has no points within {g_max} mm of {names[k]}"
                if math.isnan(g)
                else f"does not join its fit within {g_max} mm of {names[k]}"
            )
            return Status.LOW_CONFIDENCE, (
                f"segment {s} {where}, and the correction moved {names[k]} {moved:.2f} mm from "
                f"the network's estimate (> {params.max_extrapolated_shift_mm} mm): the corner is "
                "extrapolated and not confirmed"
            )
    if not corr.apex:
        ext = corr.extent.get("bead", math.nan)
        if ext > params.max_bead_extent:
            return Status.LOW_CONFIDENCE, (
                f"the bead's fitted points span {ext:.0%} of P2–P4 (> "
                f"{params.max_bead_extent:.0%}): points beyond its corners were fitted to it"
            )
        if ext < params.min_bead_extent:
            return Status.LOW_CONFIDENCE, (
                f"the bead's fitted points span {ext:.0%} of P2–P4 only (below "
                f"{params.min_bead_extent:.0%}): P2 or P4 is extrapolated along it"
            )
    if corr.corner_gap_mm is not None:
        gaps = corr.corner_gap_mm.tolist()
        for k in groove.inner:
            gap = gaps[k]
            if gap > params.max_corner_gap_mm:
                return Status.LOW_CONFIDENCE, (
                    f"{names[k]} lies {gap:.2f} mm from the nearest point (> "
                    f"{params.max_corner_gap_mm} mm): extrapolated under a fillet or a gap"
                )
    sag = _bead_sagitta(corr, groove)
    if sag is not None:
        lim = params.max_bead_sagitta_mm if sag >= 0 else params.max_bead_concavity_mm
        if abs(sag) > lim:
            kind = "convex" if sag >= 0 else "concave"
            return Status.LOW_CONFIDENCE, (
                f"bead fit is {kind} by {abs(sag):.2f} mm over P2–P4 (> {lim} mm): not a root "
                "bead (a toe fillet or reflections fitted)"
            )
    csin = corr.corner_sin.tolist()
    if groove.name == "tjoint":
        s1 = csin[0]
        if math.isfinite(s1) and s1 < params.min_heel_sin:
            return Status.LOW_CONFIDENCE, (
                f"brace wall and bevel meet at {math.degrees(math.asin(s1)):.0f}° at P1 (heel "
                f"zone, below {math.degrees(math.asin(params.min_heel_sin)):.0f}°): the root toe "
                "P2 is poorly determined there"
            )
    if groove.name == "tjoint":
        # P5 is the brace wall's line carried to the leg: its error is about the wall fit's
        # direction error times this lever.
        (p1x, p1z), (p5x, p5z) = rows[0], rows[-1]
        s5 = csin[-1]
        reach = math.hypot(p5x - p1x, p5z - p1z)
        lever = reach / s5 if s5 > 0 else math.inf
        if lever > params.max_edge_lever_mm:
            return Status.LOW_CONFIDENCE, (
                f"P5 is extrapolated {reach:.0f} mm along the brace "
                f"wall and meets the leg at {math.degrees(math.asin(min(s5, 1.0))):.0f}° "
                f"(lever {lever:.0f} mm > {params.max_edge_lever_mm:.0f} mm)"
            )
        # The wall line's direction error: rms · √(12 / n) / span for n points over a span.
        wall = seg[0]
        n_w = corr.segment_points.get(wall, 0)
        span = corr.span_mm.get(wall, math.nan)
        if n_w >= 2 and span > 0:
            sigma = lever * corr.segment_rms[wall] * math.sqrt(12.0 / n_w) / span
            if sigma > params.max_edge_sigma_mm:
                return Status.LOW_CONFIDENCE, (
                    f"P5 is carried {reach:.0f} mm along a brace wall fitted over {span:.1f} mm "
                    f"({n_w} points, rms {corr.segment_rms[wall]:.3f} mm): its expected error "
                    f"{sigma:.2f} mm is above {params.max_edge_sigma_mm} mm"
                )
    for k, s in enumerate(csin):
        if math.isfinite(s) and s < params.min_corner_sin:
            return Status.LOW_CONFIDENCE, (
                f"{names[k]} ill-conditioned: its fits meet at {math.degrees(math.asin(s)):.1f}°"
            )
    share = np.count_nonzero(corr.noise_mask) / max(n_valid, 1)
    if share > params.max_noise_share:
        return Status.LOW_CONFIDENCE, (
            f"{share:.0%} of the points are noise, above {params.max_noise_share:.0%}"
        )
    k = _argmax(shift)
    if method == "cnn-only":
        if shift[k] > params.agree_mm:
            return Status.LOW_CONFIDENCE, (
                f"{names[k]} is {shift[k]:.2f} mm from the corner fits (> {params.agree_mm} mm)"
            )
    elif shift[k] > params.max_ok_shift_mm:
        return Status.LOW_CONFIDENCE, (
            f"correction moved {names[k]} by {shift[k]:.2f} mm (> {params.max_ok_shift_mm} mm)"
        )
    if not corr.converged and not (corr.last_move_mm <= params.max_last_move_mm):
        return Status.LOW_CONFIDENCE, (
            f"correction did not settle in {corr.iterations} rounds (last move "
            f"{corr.last_move_mm:.3f} mm)"
        )
    return Status.OK, ""


class FeatureExtractor:
    """Feature points of weld-groove profiles: an initial estimator (the CNN), then correction.

    Parameters
    ----------
    model : InitialEstimator, optional
        Maps profiles (N, M, 2) to points (N, K, 2), e.g.
        :class:`weldgroove.model.runtime.OnnxGrooveModel`; default the shipped ``"tjoint-v1"``.
    method : {"cnn", "cnn-only"}
        ``"cnn"``: network + corner correction. ``"cnn-only"``: the network's points, with the
        correction run only as evidence for the status.
    mirror : bool
        The scanner is mounted the other way round (brace on +x): x → −x on the way in and out.
    params : ExtractorParams, optional
        Status thresholds and correction settings.
    groove_type : str, optional
        Needed only when ``model`` has no ``groove_type`` attribute; default ``"tjoint"``.

    Examples
    --------
    >>> fx = FeatureExtractor.pretrained("tjoint-v1")  # doctest: +SKIP
    >>> res = fx(profile)  # doctest: +SKIP
    >>> [r.status.value for r in fx.batch(profiles)]  # doctest: +SKIP
    """

    def __init__(
        self,
        model: InitialEstimator | None = None,
        method: str = "cnn",
        mirror: bool = False,
        params: ExtractorParams | None = None,
        groove_type: str | None = None,
    ) -> None:
        if method not in ("cnn", "cnn-only"):
            raise ValueError(
                f"FeatureExtractor method must be 'cnn' or 'cnn-only', got {method!r} "
                "(make_extractor() builds the baselines)"
            )
        if model is None:
            from .model.runtime import OnnxGrooveModel

            model = OnnxGrooveModel.load("tjoint-v1")
        if not callable(getattr(model, "predict", None)):
            raise TypeError(
                f"model must have a predict(profiles) method, got {type(model).__name__}"
            )
        model_groove = getattr(model, "groove_type", None)
        if groove_type is not None and model_groove is not None and groove_type != model_groove:
            raise ValueError(
                f"groove_type {groove_type!r} does not match the model's {model_groove!r}"
            )
        self.groove = get_groove(groove_type or model_groove or "tjoint")
        names = getattr(model, "point_names", None)
        if names is not None and tuple(names) != self.groove.point_names:
            raise ValueError(
                f"model point names {tuple(names)} do not match groove type "
                f"{self.groove.name!r} {self.groove.point_names}"
            )
        self.model = model
        self.method = method
        self.mirror = bool(mirror)
        self.params = params or ExtractorParams()
        # The network's input has this many bins; a profile with fewer points cannot be encoded.
        self._min_columns = int(getattr(getattr(model, "encoding", None), "length", 0) or 0)
        warmup()
        _warm_prepare()

    @classmethod
    def pretrained(
        cls, name: str = "tjoint-v1", threads: int = 1, **kwargs: Any
    ) -> FeatureExtractor:
        """An extractor around a shipped model (or a path to ``NAME.onnx``), checked on load.

        ``threads``: onnxruntime's intra-op threads (1, the fastest at batch 1; more help large
        batches). ``kwargs`` go to the constructor (``method``, ``mirror``, ``params``). Raises
        :class:`weldgroove.model.runtime.ModelError` for a missing or corrupted model, or one
        whose card does not fit its groove type (``groove_type``, point names).
        """
        from .model.runtime import OnnxGrooveModel

        # the loader checks the card's groove type and point names (ModelError)
        return cls(model=OnnxGrooveModel.load(name, intra_op_threads=threads), **kwargs)

    def __repr__(self) -> str:
        return (
            f"FeatureExtractor(model={self.model!r}, method={self.method!r}, "
            f"mirror={self.mirror}, groove_type={self.groove.name!r})"
        )

    # ------------------------------------------------------------------------------------------
    def __call__(self, profile: np.ndarray) -> GrooveFeatures:
        """Feature points of one profile (M, 2) mm. Never raises on bad profile data."""
        t0 = time.perf_counter()
        prm = self.params
        k = self.groove.num_points
        p, m, n_valid, flipped, msg = _prepare(profile, self.mirror, prm.max_abs_mm)
        if p is None:
            return self._fail(Status.INVALID_INPUT, k, m, msg, t0)
        if m < self._min_columns:
            return self._fail(Status.INVALID_INPUT, k, m, self._short_message(m), t0)
        spikes = np.zeros(m, np.bool_)
        n_valid -= _despike(p, prm.spike_mm, 3, spikes)
        if n_valid < prm.min_valid_points:
            return self._fail(Status.TOO_FEW_POINTS, k, m, self._few_message(profile, n_valid), t0)
        t1 = time.perf_counter()
        initial = np.asarray(self.model.predict(p[None]), dtype=np.float64)
        t2 = time.perf_counter()
        if initial.shape != (1, k, 2):
            raise ValueError(
                f"{type(self.model).__name__}.predict returned shape {initial.shape}, "
                f"expected {(1, k, 2)}"
            )
        res = self._finish(
            p, initial[0], n_valid, (t1 - t0) * 1e3, (t2 - t1) * 1e3, spikes, flipped
        )
        res.timings_ms["total"] = (time.perf_counter() - t0) * 1e3
        return res

    def batch(self, profiles: np.ndarray | Sequence[np.ndarray]) -> list[GrooveFeatures]:
        """Feature points of many profiles: one batched network call, then per-profile correction.

        Parameters
        ----------
        profiles : ndarray (N, M, 2) or sequence of (M, 2) array_like
            A bad profile gets its status; it never stops the batch.

        Returns
        -------
        list of GrooveFeatures
            One per profile, in order. ``timings_ms`` holds ``prepare``, ``cnn`` (the batch's
            network time divided by the batch size), ``correct`` and ``total`` per profile.
        """
        t_start = time.perf_counter()
        if isinstance(profiles, np.ndarray) and profiles.ndim == 2:
            raise ValueError(
                f"batch() takes (N, M, 2) profiles; got one profile {profiles.shape}: call fx(profile)"
            )
        if isinstance(profiles, (str, bytes)) or not hasattr(profiles, "__iter__"):
            raise TypeError(
                "batch() takes (N, M, 2) profiles or a sequence of (M, 2) profiles, got "
                f"{type(profiles).__name__}"
            )
        items = list(profiles)
        prm = self.params
        groove = self.groove
        k = groove.num_points
        out: list[GrooveFeatures | None] = [None] * len(items)
        # by profile length: (index, profile, valid points, prepare ms, spike mask, flipped)
        ready: dict[int, list[tuple[int, np.ndarray, int, float, np.ndarray, bool]]] = {}
        for i, raw in enumerate(items):
            t0 = time.perf_counter()
            p, m, n_valid, flipped, msg = _prepare(raw, self.mirror, prm.max_abs_mm)
            if p is None:
                out[i] = self._fail(Status.INVALID_INPUT, k, m, msg, t0)
                continue
            if m < self._min_columns:
                out[i] = self._fail(Status.INVALID_INPUT, k, m, self._short_message(m), t0)
                continue
            spikes = np.zeros(m, np.bool_)
            n_valid -= _despike(p, prm.spike_mm, 3, spikes)
            if n_valid < prm.min_valid_points:
                out[i] = self._fail(
                    Status.TOO_FEW_POINTS, k, m, self._few_message(raw, n_valid), t0
                )
                continue
            ready.setdefault(len(p), []).append(
                (i, p, n_valid, (time.perf_counter() - t0) * 1e3, spikes, flipped)
            )
        for group in ready.values():
            stack = np.stack([g[1] for g in group])
            t0 = time.perf_counter()
            initial = np.asarray(self.model.predict(stack), dtype=np.float64)
            cnn_ms = (time.perf_counter() - t0) * 1e3 / len(group)
            if initial.shape != (len(group), k, 2):
                raise ValueError(
                    f"{type(self.model).__name__}.predict returned shape {initial.shape}, "
                    f"expected {(len(group), k, 2)}"
                )
            for (i, p, n_valid, prep_ms, spikes, flipped), init in zip(group, initial, strict=True):
                out[i] = self._finish(p, init, n_valid, prep_ms, cnn_ms, spikes, flipped)
        if len(items) == 1 and out[0] is not None:
            out[0].timings_ms["total"] = (time.perf_counter() - t_start) * 1e3
        return [r for r in out if r is not None]

    # ------------------------------------------------------------------------------------------
    def _short_message(self, m: int) -> str:
        return (
            f"profile has {m} points; the network's input encoding needs at least "
            f"{self._min_columns} (a scanner with fewer points per profile needs its own model)"
        )

    def _fail(self, status: Status, k: int, m: int, msg: str, t0: float) -> GrooveFeatures:
        ms = (time.perf_counter() - t0) * 1e3
        return failed(
            status,
            self.groove.name,
            k,
            m,
            self.method,
            msg,
            {"prepare": ms, "cnn": 0.0, "correct": 0.0, "total": ms},
        )

    def _flat(self, p: np.ndarray) -> str:
        """Why the profile is a lone line or circle (flat plate, only the leg), or ''."""
        prm = self.params
        share = smooth_share(p, prm.flat_tol_mm)
        if share >= prm.flat_share:
            return (
                f"{share:.0%} of the points lie within {prm.flat_tol_mm} mm of one line or "
                "circle: no groove in view" + _units_hint(p)
            )
        return ""

    def _few_message(self, raw: Any, n_valid: int) -> str:
        msg = f"{n_valid} valid points, need {self.params.min_valid_points}"
        lim = self.params.max_abs_mm
        with np.errstate(invalid="ignore"):
            a = np.abs(np.asarray(raw, dtype=np.float64))
            far = int(np.count_nonzero(np.isfinite(a).all(axis=1) & (a > lim).any(axis=1)))
        if far > n_valid:
            msg += (
                f"; {far} points lie beyond ±{lim:g} mm (coordinates in µm? the extractor takes mm)"
            )
        return msg

    def _finish(
        self,
        p: np.ndarray,
        init: np.ndarray,
        n_valid: int,
        prep_ms: float,
        cnn_ms: float,
        spikes: np.ndarray | None = None,
        flipped: bool = False,
    ) -> GrooveFeatures:
        t0 = time.perf_counter()
        groove = self.groove
        timings = {"prepare": prep_ms, "cnn": cnn_ms}
        if not _all_finite(init):
            timings["correct"] = 0.0
            timings["total"] = prep_ms + cnn_ms
            flat = self._flat(p)
            res = failed(
                Status.NO_GROOVE if flat else Status.LOW_CONFIDENCE,
                groove.name,
                groove.num_points,
                len(p),
                self.method,
                flat or "the network gave no estimate for this profile",
                timings,
            )
            return res
        prm = self.params
        corr2 = None
        if self.method == "cnn" and prm.retry_shift_mm > prm.correction.max_shift_mm:
            # When the guard rejects the correction for max_shift_mm, the network was far off
            # for some corner. A correction allowed to travel farther (retry_shift_mm) often
            # finds the groove (measured: most of these converge to within 0.4 mm), but that is
            # exactly the divergence the guard is for: such a result is never ok.
            corr, corr2 = correct_corners_retry(p, init, groove, prm.correction, prm.retry_shift_mm)
        else:
            corr = correct_corners(p, init, groove, prm.correction)
        status, msg = decide_status(corr, groove, n_valid, prm, self.method)
        if corr2 is not None:
            status2, msg2 = decide_status(corr2, groove, n_valid, prm, self.method)
            if corr2.converged and status2 in (Status.OK, Status.LOW_CONFIDENCE):
                k = int(np.argmax(corr2.shift_mm))
                corr = corr2
                status = Status.LOW_CONFIDENCE
                msg = (
                    f"correction moved {groove.point_names[k]} {corr2.shift_mm[k]:.2f} mm from "
                    f"the network's estimate (more than max_shift_mm "
                    f"{prm.correction.max_shift_mm} mm)" + (f"; {msg2}" if msg2 else "")
                )
        if status is not Status.OK:
            # Checked only here: an ok groove (depth, corner angles) cannot be a lone line.
            flat = self._flat(p)
            if flat:
                status, msg = Status.NO_GROOVE, flat
        points = corr.points if self.method == "cnn" else init.copy()
        noise = corr.noise_mask
        if spikes is not None and spikes.any():
            noise = noise | spikes
        initial = init.copy()
        if self.mirror:
            points = points.copy()
            points[:, 0] = -points[:, 0]
            initial[:, 0] = -initial[:, 0]
        if flipped:  # the noise mask in the caller's column order
            noise = noise[::-1].copy()
        timings["correct"] = (time.perf_counter() - t0) * 1e3
        timings["total"] = prep_ms + cnn_ms + timings["correct"]
        return GrooveFeatures(
            points=points,
            status=status,
            groove_type=groove.name,
            noise_mask=noise,
            segment_rms=dict(corr.segment_rms),
            rms_mm=corr.rms_mm,
            method=self.method,
            initial=initial,
            timings_ms=timings,
            message=msg,
        )


def _yaml_numbers(d: dict, defaults: Any) -> dict:
    """``d`` with strings that spell a number turned into floats where the field is numeric."""
    out = dict(d)
    for k, v in d.items():
        default = getattr(defaults, k, None)
        if (
            isinstance(v, str)
            and isinstance(default, (int, float))
            and not isinstance(default, bool)
        ):
            try:
                out[k] = float(v)
            except ValueError:
                pass
    return out


def load_params(path: str | Path) -> ExtractorParams:
    """:class:`ExtractorParams` from a YAML file of the fields to change, e.g.::

        max_apex_gap_mm: 4.0      # open roots with gaps up to ~4 mm at 30° bevels stay ok
        max_bead_rms_mm: 0.07
        correction:
          max_shift_mm: 4.0

    Raises ValueError with the file's name for a missing or unreadable file, an unknown field or
    an out-of-range value.
    """
    import yaml

    from ._yaml import safe_load

    path = Path(path)
    try:
        data = safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ValueError(f"{at}: not a readable YAML file ({problem})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable YAML file ({str(exc).splitlines()[0]})") from None
    if isinstance(data, dict):
        # PyYAML reads YAML 1.1, where 1e6 (no decimal point or no exponent sign) is a string
        data = _yaml_numbers(data, ExtractorParams())
        if isinstance(data.get("correction"), dict):
            data["correction"] = _yaml_numbers(data["correction"], CorrectionParams())
    try:
        return ExtractorParams.from_dict(data or {})
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {str(exc).splitlines()[0]}") from None


def make_extractor(
    method: str,
    model: InitialEstimator | str | None = None,
    groove_type: str = "tjoint",
    mirror: bool = False,
    seed: int = 0,
    params: ExtractorParams | None = None,
) -> Any:
    """An extractor for a method name, all with ``__call__(profile)`` and ``.batch(profiles)``.

    Parameters
    ----------
    method : {"cnn", "cnn-only", "ransac", "ransac-conventional", "derivative"}
        The network with or without correction, or a baseline (:mod:`weldgroove.baselines`).
    model : InitialEstimator or str, optional
        For the CNN methods: an estimator, or a shipped model name / ONNX path
        (default ``"tjoint-v1"``).
    groove_type : str
        For the baselines (the CNN methods take it from the model).
    mirror : bool
        Scanner mounted the other way round (every method).
    seed : int
        RANSAC hypothesis seed.
    params : ExtractorParams, optional
        Status thresholds and correction settings of the CNN methods (the baselines keep their
        own).

    Raises
    ------
    ValueError
        An unknown method, naming the known ones.
    """
    if method in ("cnn", "cnn-only"):
        if model is None or isinstance(model, str):
            from .model.runtime import OnnxGrooveModel

            model = OnnxGrooveModel.load("tjoint-v1" if model is None else model)
        return FeatureExtractor(model=model, method=method, mirror=mirror, params=params)
    if method in ("ransac", "ransac-conventional"):
        from .baselines import RansacExtractor

        return RansacExtractor(
            groove_type=groove_type,
            seed=seed,
            conventional=method == "ransac-conventional",
            mirror=mirror,
        )
    if method == "derivative":
        from .baselines import DerivativeExtractor

        return DerivativeExtractor(groove_type=groove_type, mirror=mirror)
    raise ValueError(f"unknown method {method!r}; known methods: {', '.join(METHODS)}")
