"""The naive baseline: the labeller's second-derivative corner detector run on raw profiles.

:func:`weldgroove.labels.derivative_corners` finds the paper's training labels as curvature peaks
of the *ideal* (noise-free) profile. Run on a measured profile it is the "derivatives by finite
differences" family of methods the paper cites: no model of the groove's sides, no noise handling
beyond a running-median spike filter, so reflections and roughness move its corners. This module
wraps it behind the common extractor interface and adds the evidence a status needs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..features import GrooveFeatures, Status, failed
from ..fit import point_segment_distance
from ..grooves import get_groove
from ._profile import (
    invalid_result,
    mirror_profile,
    reverse_noise,
    runs_falling,
    unmirror_features,
    validate_profile,
)


@dataclass(frozen=True)
class DerivativeParams:
    """Settings of the second-derivative detector (passed to
    :func:`weldgroove.labels.derivative_corners`) and of the status checks.

    Parameters
    ----------
    spacing : float
        Arc-length resampling step, mm.
    smooth : float
        Gaussian smoothing σ along the arc before differentiating, mm.
    min_points : int
        Fewer valid points give ``too_few_points``.
    min_turn_deg : float
        Smallest turning angle of a curvature peak that counts as a corner, degrees.
    wall_fit_length : float
        Length of brace wall before P1 fitted for the P5 line (T-joint), mm.
    min_bead, max_bead : float
        Arc-length range between the two T-joint bead toes, mm.
    rms_ok_max : float
        Profile points along the groove sides (the inner 80 % of P1–P2, and of P4–P5 for a
        V-groove) farther (rms) than this from the corner-to-corner line give
        ``low_confidence``, mm. Flame-cut or ground bevels are wavy by up to ±0.25 mm, which alone
        gives an rms near 0.18 mm; a corner misplaced by 1 mm tilts the line by more.
    tau_snap : float
        A point farther than this from every profile point gives ``low_confidence``, mm.
    """

    spacing: float = 0.05
    smooth: float = 0.25
    min_points: int = 30
    min_turn_deg: float = 8.0
    wall_fit_length: float = 8.0
    min_bead: float = 1.5
    max_bead: float = 25.0
    rms_ok_max: float = 0.25
    tau_snap: float = 1.0

    def __post_init__(self) -> None:
        for name in ("spacing", "smooth", "wall_fit_length", "max_bead", "rms_ok_max", "tau_snap"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"DerivativeParams.{name} must be finite and > 0, got {v!r}")
        if self.min_points < 3:
            raise ValueError(f"DerivativeParams.min_points must be ≥ 3, got {self.min_points}")


class DerivativeExtractor:
    """Feature points by second-derivative (curvature) peaks of the raw profile.

    Parameters
    ----------
    groove_type : str
        ``"tjoint"`` or ``"vgroove"``.
    params : DerivativeParams, optional
    mirror : bool
        The scanner is mounted the other way round (brace on +x); see
        :class:`~weldgroove.baselines.RansacExtractor`.

    Notes
    -----
    Deterministic (no randomness). ``noise_mask`` is all False: the detector flags no points.
    Status: ``invalid_input`` / ``too_few_points`` from the input; ``no_groove`` when no corner
    pattern is found; ``low_confidence`` when a point is missing, the corners are out of template
    order in x, a corner is farther than ``tau_snap`` from the data, or the points along the
    groove sides deviate from the corner-to-corner lines by more than ``rms_ok_max`` (rms; a
    misplaced corner tilts the line); ``ok`` otherwise. ``rms_mm`` is that rms.

    Examples
    --------
    >>> from weldgroove.baselines.synthetic import vgroove
    >>> g = vgroove()
    >>> res = DerivativeExtractor("vgroove")(g.scan())
    >>> res.status.value, bool(np.abs(res.points - g.points).max() < 0.1)
    ('ok', True)
    """

    method = "derivative"

    def __init__(
        self,
        groove_type: str = "tjoint",
        params: DerivativeParams | None = None,
        mirror: bool = False,
    ):
        self.groove = get_groove(groove_type)
        self.params = params or DerivativeParams()
        self.mirror = bool(mirror)

    def __repr__(self) -> str:
        return f"DerivativeExtractor(groove_type={self.groove.name!r})"

    def batch(self, profiles: np.ndarray) -> list[GrooveFeatures]:
        """:meth:`__call__` for each profile of an (N, M, 2) array or a sequence of (M, 2)."""
        return [self(p) for p in profiles]

    def __call__(self, profile: np.ndarray) -> GrooveFeatures:
        """Feature points of one profile (M, 2); never raises on bad profile data."""
        if runs_falling(profile):  # columns from +x to -x: read in rising x
            return reverse_noise(self._oriented(np.asarray(profile)[::-1]))
        return self._oriented(profile)

    def _oriented(self, profile: np.ndarray) -> GrooveFeatures:
        if self.mirror:
            return unmirror_features(self._detect(mirror_profile(profile)))
        return self._detect(profile)

    def _detect(self, profile: np.ndarray) -> GrooveFeatures:
        from ..labels import derivative_corners

        t0 = time.perf_counter()
        g, p = self.groove, self.params
        valid, reason = validate_profile(profile)
        if valid is None:
            return invalid_result(profile, g.name, g.num_points, self.method, reason, t0)
        if len(valid.points) < p.min_points:
            return failed(
                Status.TOO_FEW_POINTS,
                g.name,
                g.num_points,
                valid.num_samples,
                self.method,
                f"{len(valid.points)} valid points, need {p.min_points}",
                {"total": (time.perf_counter() - t0) * 1e3},
            )
        prof = np.full((valid.num_samples, 2), np.nan)
        prof[valid.index] = valid.points
        t1 = time.perf_counter()
        pts = derivative_corners(
            prof,
            g.name,
            spacing=p.spacing,
            smooth=p.smooth,
            min_points=p.min_points,
            min_turn_deg=p.min_turn_deg,
            wall_fit_length=p.wall_fit_length,
            min_bead=p.min_bead,
            max_bead=p.max_bead,
        )
        timings = {"corners": (time.perf_counter() - t1) * 1e3}
        status, msg, rms, seg_rms = self._judge(pts, valid.points)
        timings["total"] = (time.perf_counter() - t0) * 1e3
        if status is Status.NO_GROOVE:
            return failed(
                status, g.name, g.num_points, valid.num_samples, self.method, msg, timings
            )
        return GrooveFeatures(
            points=pts,
            status=status,
            groove_type=g.name,
            noise_mask=np.zeros(valid.num_samples, dtype=bool),
            segment_rms=seg_rms,
            rms_mm=rms,
            method=self.method,
            timings_ms=timings,
            message=msg,
        )

    def _judge(
        self, pts: np.ndarray, data: np.ndarray
    ) -> tuple[Status, str, float, dict[str, float]]:
        """Status, message, rms and per-segment rms of a detector output against the data."""
        names = self.groove.point_names
        finite = np.isfinite(pts).all(axis=1)
        if not finite.any():
            return Status.NO_GROOVE, "no corner pattern of the groove found", np.nan, {}
        msgs: list[str] = []
        if not finite.all():
            msgs.append(
                "no estimate for "
                + ", ".join(n for n, f in zip(names, finite, strict=True) if not f)
            )
        tjoint = self.groove.name == "tjoint"
        # The straight sides between corners (bevels; the bead may be a convex arc, so it is not
        # judged): rms distance of the profile points between the two corners that project onto
        # the inner 80 % of the side.
        order = [0, 1, 3] if tjoint else [0, 1, 3, 4]
        sides = ((0, 1, "bevel"),) if tjoint else ((0, 1, "left_bevel"), (3, 4, "right_bevel"))
        rms, seg_rms = np.nan, {}
        if finite[order].all():
            if np.any(np.diff(pts[order, 0]) < -0.3):
                msgs.append("corners not in template order along x")
            dists = []
            for i, j, name in sides:
                a, b = pts[i], pts[j]
                ab = b - a
                den = float(ab @ ab)
                if den <= 0:
                    continue
                # the side's own points: between its corners in profile order
                ka = int(np.argmin(np.linalg.norm(data - a, axis=1)))
                kb = int(np.argmin(np.linalg.norm(data - b, axis=1)))
                own = data[min(ka, kb) : max(ka, kb) + 1]
                t = (own - a) @ ab / den
                near = own[(t > 0.1) & (t < 0.9)]
                d = point_segment_distance(near, a, b) if len(near) else np.zeros(0)
                seg_rms[name] = float(np.sqrt(np.mean(d**2))) if len(d) else np.nan
                dists.append(d)
            alld = np.concatenate(dists) if dists else np.zeros(0)
            if len(alld):
                rms = float(np.sqrt(np.mean(alld**2)))
                if rms > self.params.rms_ok_max:
                    msgs.append(f"side rms {rms:.3f} mm > {self.params.rms_ok_max} mm")
        snap = np.array(
            [np.linalg.norm(data - q, axis=1).min() if np.isfinite(q).all() else 0.0 for q in pts]
        )
        far = [n for n, s in zip(names, snap, strict=True) if s > self.params.tau_snap]
        if far:
            msgs.append(f"{', '.join(far)} farther than {self.params.tau_snap} mm from the data")
        status = Status.LOW_CONFIDENCE if msgs else Status.OK
        return status, "; ".join(msgs), rms, seg_rms
