"""The laser line scanner: its spec, its fan of columns and what it does to a measured point.

Sensor frame (DESIGN.md): x along the laser line, z the distance from the sensor along its optical
axis (growing away from it); the laser plane is the sensor's y = 0 plane. A profile is an (M, 2)
array of [x, z] in mm in column order, NaN for an invalid point.

The default is a Micro-Epsilon scanCONTROL 2610-100 (``docs/reference/scanner.md``): 640
columns, an extended z range of 125–390 mm (midrange 250 mm), a trapezoidal field 83 mm wide at
z = 190 mm and 143.5 mm wide at z = 390 mm, 0.005 mm quantisation. The two widths place the fan's
virtual origin at z ≈ −84 mm on the optical axis, so the point spacing is ≈ 0.16 mm at midrange.
The camera sits out of the laser plane, displaced along +y by a baseline that makes the given
triangulation angle at midrange.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class ScannerSpec:
    """A laser line scanner, by the numbers that shape its output.

    Parameters
    ----------
    name : str
        Model name, stored in dataset files.
    n_points : int
        Columns per profile, M.
    z_min, z_max : float
        Valid distance range, mm (points outside are invalid).
    z_mid : float
        Midrange distance, mm; scan plans put the groove here.
    z_near, width_near, z_far, width_far : float
        Two (z, field width) pairs of the trapezoidal field, mm; they fix the fan's virtual origin and
        opening angle.
    quantisation : float
        Resolution of reported x and z, mm.
    triangulation_angle : float
        Angle between laser plane and the camera's line of sight to the midrange point, degrees.
    """

    name: str = "scanCONTROL 2610-100"
    n_points: int = 640
    z_min: float = 125.0
    z_max: float = 390.0
    z_mid: float = 250.0
    z_near: float = 190.0
    width_near: float = 83.0
    z_far: float = 390.0
    width_far: float = 143.5
    quantisation: float = 0.005
    triangulation_angle: float = 20.0

    def __post_init__(self) -> None:
        if self.n_points < 16:
            raise ValueError(f"n_points must be at least 16, got {self.n_points}")
        if not (0 < self.z_min < self.z_mid < self.z_max):
            raise ValueError(
                f"need 0 < z_min < z_mid < z_max, got {self.z_min}, {self.z_mid}, {self.z_max}"
            )
        if not (self.z_far > self.z_near and self.width_far > self.width_near > 0):
            raise ValueError(
                "the field must widen with distance: z_far > z_near, width_far > width_near"
            )
        if not (0 < self.triangulation_angle < 80):
            raise ValueError(
                f"triangulation_angle must be in (0, 80) deg, got {self.triangulation_angle}"
            )

    # --- the fan -------------------------------------------------------------------------------
    @property
    def fan_origin_z(self) -> float:
        """z of the fan's virtual apex on the optical axis, mm (negative: behind the sensor face)."""
        slope = (self.width_far - self.width_near) / (self.z_far - self.z_near)
        return self.z_near - self.width_near / slope

    @property
    def fan_half_angle(self) -> float:
        """Half opening angle of the laser fan, radians."""
        return float(np.arctan(0.5 * self.width_far / (self.z_far - self.fan_origin_z)))

    @property
    def laser_origin(self) -> np.ndarray:
        """Fan apex in the sensor frame, [x, y, z] mm."""
        return np.array([0.0, 0.0, self.fan_origin_z])

    @property
    def column_angles(self) -> np.ndarray:
        """Angle of each column's ray from the optical axis, radians, shape (M,), increasing x."""
        a = self.fan_half_angle
        return np.linspace(-a, a, self.n_points)

    def ray_directions(self) -> np.ndarray:
        """Unit direction of each column's laser ray in the sensor frame, shape (M, 3)."""
        a = self.column_angles
        return np.stack([np.sin(a), np.zeros_like(a), np.cos(a)], axis=1)

    def column_of(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Fractional column index of laser-plane points [x, z] (mm); may fall outside [0, M-1]."""
        ang = np.arctan2(np.asarray(x, float), np.asarray(z, float) - self.fan_origin_z)
        a = self.fan_half_angle
        return (ang + a) / (2 * a) * (self.n_points - 1)

    @property
    def camera_center(self) -> np.ndarray:
        """Camera projection centre in the sensor frame, [x, y, z] mm.

        On the sensor face (z = 0), displaced along +y so that its line of sight to the midrange
        point on the optical axis makes ``triangulation_angle`` with the laser plane.
        """
        b = self.z_mid * np.tan(np.radians(self.triangulation_angle))
        return np.array([0.0, b, 0.0])

    def point_spacing(self, z: float | None = None) -> float:
        """Lateral distance between neighbouring columns at distance z (default midrange), mm."""
        z = self.z_mid if z is None else z
        return float(
            2 * np.tan(self.fan_half_angle) * (z - self.fan_origin_z) / (self.n_points - 1)
        )

    # --- what the sensor does to points ---------------------------------------------------------
    def in_field(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """True where laser-plane points lie inside the trapezoidal field of view."""
        x = np.asarray(x, float)
        z = np.asarray(z, float)
        half = np.tan(self.fan_half_angle) * (z - self.fan_origin_z)
        with np.errstate(invalid="ignore"):
            return (z >= self.z_min) & (z <= self.z_max) & (np.abs(x) <= half)

    def quantise(self, profile: np.ndarray) -> np.ndarray:
        """Round [x, z] to the sensor's resolution; NaN stays NaN."""
        q = self.quantisation
        return np.round(np.asarray(profile) / q) * q

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> ScannerSpec:
        return cls(**json.loads(text))


SCANCONTROL_2610_100 = ScannerSpec()
