"""Scan plans: scanner poses T_world_sensor along a seam, with per-pose metadata.

The nominal pose at angle φ puts the laser plane on the normal section Π(φ) and the optical axis
along the bisector of the groove wedge (between the leg surface and the bevel face, at φ_g/2 from
the leg), aimed at the centroid of the five feature points at midrange standoff ``spec.z_mid``.
The brace is on the sensor's −x side, the leg towards +x (DESIGN.md).

Jitter (all zero-mean uniform, half-widths in :class:`PoseJitter`), applied about the aim point:

- ``standoff``: distance change along the optical axis, mm;
- ``tilt``: rotation about the sensor x axis (the laser plane pitches out of Π, along the seam), deg;
- ``roll``: rotation about the sensor y axis (the view swings inside the laser plane, towards the
  brace or the leg), deg;
- ``yaw``: rotation about the optical axis (the laser line turns on the surface), deg;
- ``lateral``: shift of the aim point along the sensor x axis, mm.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..geometry.tjoint import GroovePrep, TJointSpec, section_index, tjoint_sections
from ..geometry.vgroove import VGrooveSpec, vgroove_section
from ..sensor import ScannerSpec

__all__ = ["PoseJitter", "look_pose", "tjoint_poses", "vgroove_poses"]


@dataclass(frozen=True)
class PoseJitter:
    """Half-widths of the uniform pose jitter (see module docstring)."""

    standoff: float = 20.0
    tilt: float = 5.0
    roll: float = 8.0
    yaw: float = 3.0
    lateral: float = 5.0

    def as_dict(self) -> dict:
        return asdict(self)


NO_JITTER = PoseJitter(0.0, 0.0, 0.0, 0.0, 0.0)


def _rot(axis: np.ndarray, angle_deg: np.ndarray) -> np.ndarray:
    """Rotation matrices (P, 3, 3) about unit axes (P, 3) by angles (P,) (Rodrigues)."""
    a = np.radians(angle_deg)[:, None, None]
    k = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    K = np.zeros((len(k), 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -k[:, 2], k[:, 1]
    K[:, 1, 0], K[:, 1, 2] = k[:, 2], -k[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -k[:, 1], k[:, 0]
    eye = np.eye(3)[None]
    return eye + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def look_pose(
    aim: np.ndarray,
    view_dir: np.ndarray,
    x_dir: np.ndarray,
    standoff: np.ndarray,
    tilt: np.ndarray | None = None,
    roll: np.ndarray | None = None,
    yaw: np.ndarray | None = None,
    lateral: np.ndarray | None = None,
) -> np.ndarray:
    """Poses T_world_sensor (P, 4, 4) whose optical axis points along ``view_dir`` at ``aim``.

    Parameters
    ----------
    aim : ndarray (P, 3)
        World point that lies at sensor (lateral, 0, standoff).
    view_dir : ndarray (P, 3)
        Sensor z axis (from the sensor towards the scene), world.
    x_dir : ndarray (P, 3)
        Approximate sensor x axis (made orthogonal to ``view_dir``).
    standoff : ndarray (P,)
        Distance from the sensor face to the aim point along z, mm.
    tilt, roll, yaw : ndarray (P,), optional
        Rotations about the sensor x, y and z axes, degrees, applied about the aim point.
    lateral : ndarray (P,), optional
        Aim point offset along the sensor x axis, mm.
    """
    P = len(aim)
    z = view_dir / np.linalg.norm(view_dir, axis=1, keepdims=True)
    x = x_dir - np.sum(x_dir * z, axis=1, keepdims=True) * z
    x = x / np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    Rm = np.stack([x, y, z], axis=2)  # columns = sensor axes in world
    zero = np.zeros(P)
    for ang, col in ((yaw, 2), (tilt, 0), (roll, 1)):
        ang = zero if ang is None else np.asarray(ang, float)
        Rm = _rot(Rm[:, :, col], ang) @ Rm
    lat = zero if lateral is None else np.asarray(lateral, float)
    local = np.stack([lat, zero, np.asarray(standoff, float)], axis=1)
    t = aim - np.einsum("pij,pj->pi", Rm, local)
    T = np.zeros((P, 4, 4))
    T[:, :3, :3] = Rm
    T[:, :3, 3] = t
    T[:, 3, 3] = 1.0
    return T


def _jitter(rng: np.random.Generator | None, jitter: PoseJitter, P: int) -> dict[str, np.ndarray]:
    names = ("standoff", "tilt", "roll", "yaw", "lateral")
    if rng is None:
        return {k: np.zeros(P) for k in names}
    return {k: rng.uniform(-1, 1, P) * getattr(jitter, k) for k in names}


def tjoint_poses(
    spec: TJointSpec,
    prep: GroovePrep,
    phi: np.ndarray,
    scanner: ScannerSpec,
    jitter: PoseJitter = NO_JITTER,
    rng: np.random.Generator | None = None,
    view_fraction: float = 0.5,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Scanner poses at angles ``phi`` around a T/Y joint.

    Parameters
    ----------
    spec, prep : TJointSpec, GroovePrep
    phi : array_like (P,)
        Angles, degrees.
    scanner : ScannerSpec
    jitter : PoseJitter
    rng : numpy.random.Generator, optional
        Source of the jitter; ``None`` gives the nominal poses.
    view_fraction : float
        Optical axis at ``view_fraction`` × φ_g from the leg (0.5 = the wedge bisector).

    Returns
    -------
    T : ndarray (P, 4, 4)
    meta : dict of str to ndarray (P,)
        ``phi_deg``, ``psi_deg``, ``section``, ``root_width``, ``groove_angle`` and the jitter values
        ``standoff``, ``tilt``, ``roll``, ``yaw``, ``lateral``. ``groove_angle`` is φ_g, the bevel's
        angle from the leg's tangent at the outer saddle point P(φ), not the (narrower) bevel-to-leg
        angle where the bevel line meets the curved leg (see
        :class:`~weldgroove.geometry.tjoint.TJointSections`).
    """
    phi = np.atleast_1d(np.asarray(phi, float))
    sec = tjoint_sections(spec, prep, phi, n_bevel=8)
    fr = sec.frame
    a = np.radians(view_fraction * sec.groove_angle)[:, None]
    view = -(np.cos(a) * fr.u + np.sin(a) * fr.n)
    x_dir = np.sin(a) * fr.u - np.cos(a) * fr.n
    c2 = sec.points.mean(axis=1)
    aim = fr.origin + c2[:, 0:1] * fr.u + c2[:, 1:2] * fr.n
    j = _jitter(rng, jitter, len(phi))
    T = look_pose(
        aim,
        view,
        x_dir,
        scanner.z_mid + j["standoff"],
        j["tilt"],
        j["roll"],
        j["yaw"],
        j["lateral"],
    )
    meta = {
        "phi_deg": np.mod(phi, 360.0),
        "psi_deg": sec.psi,
        "section": section_index(phi),
        "root_width": sec.bead_width,
        "groove_angle": sec.groove_angle,
        **j,
    }
    return T, meta


def vgroove_poses(
    spec: VGrooveSpec,
    y: np.ndarray,
    scanner: ScannerSpec,
    jitter: PoseJitter = NO_JITTER,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Scanner poses over a V-groove prism at seam positions ``y`` (mm), looking straight down.

    The aim point is the centroid of the five feature points; the sensor x axis is world +x.
    """
    y = np.atleast_1d(np.asarray(y, float))
    P = len(y)
    sec = vgroove_section(spec)
    c = sec.points.mean(axis=0)
    aim = np.stack([np.full(P, c[0]), y, np.full(P, c[1])], axis=1)
    view = np.tile([0.0, 0.0, -1.0], (P, 1))
    x_dir = np.tile([1.0, 0.0, 0.0], (P, 1))
    j = _jitter(rng, jitter, P)
    T = look_pose(
        aim,
        view,
        x_dir,
        scanner.z_mid + j["standoff"],
        j["tilt"],
        j["roll"],
        j["yaw"],
        j["lateral"],
    )
    meta = {
        "phi_deg": np.zeros(P),
        "psi_deg": np.full(P, 180.0),
        "section": np.zeros(P, dtype=np.int64),
        "root_width": np.full(P, sec.root_width),
        "groove_angle": np.full(P, spec.groove_angle),
        **j,
    }
    return T, meta
