"""The virtual scanner's optics: the camera and the laser fan, from a ``ScannerSpec``.

Pure numpy (no bpy): the worker turns these numbers into Blender objects, and ``stripe.triangulate``
uses the same ``PinholeCamera``.

Geometry (``scanner.md`` §5, ``ScannerSpec``): the laser fan's apex is ``spec.laser_origin`` on the
optical axis; the fan lies in the sensor's y = 0 plane and spans ``±spec.fan_half_angle`` about +z.
The camera sits at ``spec.camera_center`` (displaced along +y by the triangulation baseline) and
looks at the midrange point (0, 0, z_mid). Its image x axis is the sensor's +x, so the laser line
runs along the image rows and depth moves it down the image. Focal length and principal point are
chosen so that the whole trapezoidal field (z_min … z_max) fits in the image with a margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...sensor import ScannerSpec
from ...stripe import PinholeCamera

__all__ = ["BlenderCamera", "LaserFan", "blender_camera", "laser_fan", "scanner_camera"]


def _field_corners(spec: ScannerSpec, z_range: tuple[float, float]) -> np.ndarray:
    zs = np.array(z_range, float)
    half = np.tan(spec.fan_half_angle) * (zs - spec.fan_origin_z)
    return np.array([[s * h, 0.0, z] for z, h in zip(zs, half, strict=True) for s in (-1, 1)])


def scanner_camera(
    spec: ScannerSpec,
    width: int = 640,
    height: int = 480,
    margin: float = 0.04,
    z_range: tuple[float, float] | None = None,
) -> PinholeCamera:
    """The scanner's camera: square pixels, field of view fitted to the laser plane's trapezoid.

    Parameters
    ----------
    spec : ScannerSpec
    width, height : int
        Image size, px.
    margin : float
        Fraction of the image left free on each side of the projected field.
    z_range : (float, float), optional
        Distances (mm) the image must cover. Default: 110 mm nearer and 70 mm farther than
        midrange, clipped to [z_min, z_max] — (140, 320) mm for the 2610-100. A pinhole camera
        cannot map the whole extended trapezoid (125–390 mm) onto 640 columns as the sensor's
        Scheimpflug optics do; this range holds 99.5 % of the ray-cast points of the T-joint scan
        plans (the brace wall rises towards the sensor) and keeps the image's lateral pitch
        (0.19 mm/px at midrange at 640 px) close to the scanner's column spacing (0.16 mm).

    Returns
    -------
    PinholeCamera
        In the sensor frame.
    """
    c = np.asarray(spec.camera_center, float)
    target = np.array([0.0, 0.0, spec.z_mid])
    zc = target - c
    zc /= np.linalg.norm(zc)
    xc = np.array([1.0, 0.0, 0.0])
    yc = np.cross(zc, xc)
    R = np.stack([xc, yc, zc], axis=1)
    zr = z_range or (max(spec.z_min, spec.z_mid - 110.0), min(spec.z_max, spec.z_mid + 70.0))
    corners = _field_corners(spec, zr)
    pc = (corners - c) @ R
    xn, yn = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    f = min(
        width * (1 - 2 * margin) / np.ptp(xn),
        height * (1 - 2 * margin) / np.ptp(yn),
    )
    # continuous image coordinates have pixel j's centre at j + 0.5; pixel-index units subtract it
    cx = width / 2 - f * (xn.min() + xn.max()) / 2 - 0.5
    cy = height / 2 - f * (yn.min() + yn.max()) / 2 - 0.5
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    return PinholeCamera(K=K, R=R, center=c, width=width, height=height)


@dataclass(frozen=True)
class BlenderCamera:
    """A ``PinholeCamera`` in Blender's terms.

    Attributes
    ----------
    lens : float
        Focal length, mm, for ``sensor_width`` with ``sensor_fit = 'HORIZONTAL'``.
    sensor_width : float
        mm.
    shift_x, shift_y : float
        Lens shift in units of the larger image side.
    T_sensor_camera : ndarray, shape (4, 4)
        Pose of the Blender camera object in the sensor frame (Blender cameras look down their
        local −Z with +Y up).
    """

    lens: float
    sensor_width: float
    shift_x: float
    shift_y: float
    T_sensor_camera: np.ndarray


def blender_camera(cam: PinholeCamera, sensor_width: float = 36.0) -> BlenderCamera:
    """Convert a ``PinholeCamera`` (square pixels, no skew) to Blender camera settings.

    Parameters
    ----------
    cam : PinholeCamera
    sensor_width : float
        Blender sensor width, mm (any value: only lens / sensor_width matters).

    Returns
    -------
    BlenderCamera
    """
    f = cam.K[0, 0]
    if not np.isclose(cam.K[1, 1], f) or cam.K[0, 1] != 0:
        raise ValueError("blender_camera needs square pixels and no skew")
    w, h = cam.width, cam.height
    s = max(w, h)
    # Blender: principal point at (w/2 - shift_x*s, h/2 + shift_y*s) in continuous coordinates,
    # with v counted downwards from the top.
    shift_x = (w / 2 - (cam.K[0, 2] + 0.5)) / s
    shift_y = ((cam.K[1, 2] + 0.5) - h / 2) / s
    T = np.eye(4)
    T[:3, 0] = cam.R[:, 0]
    T[:3, 1] = -cam.R[:, 1]
    T[:3, 2] = -cam.R[:, 2]
    T[:3, 3] = cam.center
    return BlenderCamera(
        lens=float(f * sensor_width / w),
        sensor_width=float(sensor_width),
        shift_x=float(shift_x),
        shift_y=float(shift_y),
        T_sensor_camera=T,
    )


@dataclass(frozen=True)
class LaserFan:
    """The laser as a Blender spot light scaled into a thin fan (rendering.md §1).

    Attributes
    ----------
    T_sensor_light : ndarray, shape (4, 4)
        Pose of the light object in the sensor frame, scale included: local −Z along the optical
        axis, local X along the line, local Y squeezed by ``scale_y``.
    spot_size : float
        Full cone angle along the line, radians.
    spot_blend : float
        Blender's soft-edge fraction.
    scale_y : float
        Squeeze of the cone across the line.
    thickness_mid : float
        Full thickness of the fan at midrange, mm.
    """

    T_sensor_light: np.ndarray
    spot_size: float
    spot_blend: float
    scale_y: float
    thickness_mid: float


def laser_fan(
    spec: ScannerSpec,
    cam: PinholeCamera,
    line_px: float = 7.0,
    spot_blend: float = 0.15,
    overshoot: float = 1.08,
) -> LaserFan:
    """The spot light that draws the scanner's laser line.

    Parameters
    ----------
    spec : ScannerSpec
    cam : PinholeCamera
        The scanner camera; sets the fan thickness so that the line is ``line_px`` rows tall in the
        image at midrange.
    line_px : float
        Full stripe thickness in the image at midrange, px. rendering.md §4: keep it ≥ 5 px, or the
        median filter and the opening erase it.
    spot_blend : float
        Soft edge of the cone (Blender ``spot_blend``).
    overshoot : float
        Cone half angle / fan half angle: the cone reaches a little beyond the outer columns.

    Returns
    -------
    LaserFan
    """
    o = np.asarray(spec.laser_origin, float)
    p = np.array([0.0, 0.0, spec.z_mid])
    # rows per mm of laser-plane-normal offset at midrange
    dy = np.array([0.0, 0.05, 0.0])
    dv = np.diff(cam.project(np.stack([p - dy, p + dy]))[:, 1])[0] / 0.1
    thickness = line_px / abs(dv)
    half = spec.fan_half_angle * overshoot
    dist = spec.z_mid - o[2]
    scale_y = (thickness / 2 / dist) / np.tan(half)
    T = np.eye(4)
    T[:3, 0] = [1.0, 0.0, 0.0]
    T[:3, 1] = [0.0, -scale_y, 0.0]
    T[:3, 2] = [0.0, 0.0, -1.0]
    T[:3, 3] = o
    return LaserFan(
        T_sensor_light=T,
        spot_size=float(2 * half),
        spot_blend=float(spot_blend),
        scale_y=float(scale_y),
        thickness_mid=float(thickness),
    )
