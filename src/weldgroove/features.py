"""The result type every extraction method returns, and the per-profile statuses."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class Status(str, Enum):
    """How far a profile's result can be trusted (DESIGN.md, "Profile files for extract").

    ``OK`` is the only status under which a robot should use the points without further checks.
    """

    OK = "ok"
    LOW_CONFIDENCE = "low_confidence"
    CORRECTION_REJECTED = (
        "correction_rejected"  # corner correction's guard tripped; CNN result kept
    )
    TOO_FEW_POINTS = "too_few_points"
    NO_GROOVE = "no_groove"
    INVALID_INPUT = "invalid_input"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields, not results (== is identity)
class GrooveFeatures:
    """Feature points of one profile, with the evidence behind them.

    Attributes
    ----------
    points : ndarray, shape (K, 2)
        Feature points [x, z] in the sensor frame, mm; NaN where a method could not place a point.
    status : Status
        Per-profile verdict.
    groove_type : str
        Groove type name (see :mod:`weldgroove.grooves`).
    noise_mask : ndarray of bool, shape (M,)
        True for profile points judged reflection noise (ghosts, spikes); same length as the input.
    segment_rms : dict of str to float
        Residual RMS (mm) of each segment fit, keyed by segment name; NaN for an unfitted segment.
    rms_mm : float
        RMS residual (mm) of all inlier points to their segment fits; NaN if nothing was fitted.
    method : str
        ``"cnn"``, ``"cnn-only"``, ``"ransac"``, ``"ransac-conventional"``, ``"derivative"``.
    initial : ndarray, shape (K, 2), optional
        The estimate before correction (the CNN's output), for plots and diagnostics.
    timings_ms : dict of str to float
        Wall time per stage, milliseconds.
    message : str
        A short human-readable reason for a non-``ok`` status.
    """

    points: np.ndarray
    status: Status
    groove_type: str
    noise_mask: np.ndarray
    segment_rms: dict[str, float] = field(default_factory=dict)
    rms_mm: float = float("nan")
    method: str = ""
    initial: np.ndarray | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def n_noise(self) -> int:
        return int(np.count_nonzero(self.noise_mask))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def as_row(self) -> dict[str, object]:
        """Flat mapping for the CSV / JSON output of ``weldgroove extract`` (floats may be NaN:
        the writers turn them into empty cells or ``null``; :meth:`to_dict` for JSON)."""
        row: dict[str, object] = {"status": self.status.value}
        for k, (x, z) in enumerate(np.asarray(self.points, dtype=float), start=1):
            row[f"p{k}_x"] = float(x)
            row[f"p{k}_z"] = float(z)
        row["rms_mm"] = float(self.rms_mm)
        row["n_noise"] = self.n_noise
        row["message"] = self.message
        return row

    def to_dict(self) -> dict[str, object]:
        """Everything in plain Python values, ready for ``json.dumps`` (strict JSON: NaN → None).

        ``points`` and ``initial`` as lists of [x, z] (mm), ``noise`` as the indices of the
        noise points (``noise_mask`` is True there), ``n_points`` the profile's length.
        """

        def num(v: float) -> float | None:
            v = float(v)
            return v if math.isfinite(v) else None

        def pts(a: np.ndarray | None) -> list[list[float | None]] | None:
            if a is None:
                return None
            return [[num(x), num(z)] for x, z in np.asarray(a, dtype=float)]

        return {
            "status": self.status.value,
            "message": self.message,
            "groove_type": self.groove_type,
            "method": self.method,
            "points": pts(self.points),
            "initial": pts(self.initial),
            "rms_mm": num(self.rms_mm),
            "segment_rms": {k: num(v) for k, v in self.segment_rms.items()},
            "n_points": int(np.asarray(self.noise_mask).shape[0]),
            "noise": np.flatnonzero(self.noise_mask).tolist(),
            "timings_ms": {k: num(v) for k, v in self.timings_ms.items()},
        }


def failed(
    status: Status,
    groove_type: str,
    num_points: int,
    num_samples: int,
    method: str,
    message: str,
    timings_ms: dict[str, float] | None = None,
) -> GrooveFeatures:
    """A result that carries no points (all NaN), for the statuses that have none."""
    return GrooveFeatures(
        points=np.full((num_points, 2), np.nan),
        status=status,
        groove_type=groove_type,
        noise_mask=np.zeros(num_samples, dtype=bool),
        method=method,
        timings_ms=dict(timings_ms or {}),
        message=message,
    )
