"""The result type every extraction method returns, and the per-profile statuses."""

from __future__ import annotations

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
        """Flat mapping for the CSV / JSON-lines output of ``weldgroove extract``."""
        row: dict[str, object] = {"status": self.status.value}
        for k, (x, z) in enumerate(np.asarray(self.points, dtype=float), start=1):
            row[f"p{k}_x"] = float(x)
            row[f"p{k}_z"] = float(z)
        row["rms_mm"] = float(self.rms_mm)
        row["n_noise"] = self.n_noise
        return row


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
