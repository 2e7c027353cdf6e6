"""A straight V-groove with a root bead, extruded along world y: a scene of known geometry.

Used by the Blender tests and the render benchmark, where the exact section (and so the exact
profile, ``weldgroove.simulate.profile2d.scan_polyline``) must be known without the simulator's
joint geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Prism", "looking_down", "vgroove_prism"]


@dataclass(frozen=True)
class Prism:
    """A prismatic groove mesh.

    Attributes
    ----------
    vertices : ndarray, shape (V, 3)
        World frame, mm; the groove runs along world y, the plates lie at world z = 0.
    faces : ndarray of int, shape (F, 3)
    face_surface : ndarray of int, shape (F,)
        Index into ``surface_names``.
    lay : ndarray, shape (F, 3)
        Lay (seam) direction of each face (world +y).
    surface_names : tuple of str
    surface_kinds : dict of str to str
        Surface name → appearance kind (``looks.KINDS``).
    section : ndarray, shape (P, 2)
        The section polyline [x, z] in the world x–z plane, mm, from −x to +x.
    section_surface : ndarray of int, shape (P - 1,)
        Surface index of each section edge.
    """

    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    face_surface: np.ndarray = field(repr=False)
    lay: np.ndarray = field(repr=False)
    surface_names: tuple[str, ...]
    surface_kinds: dict[str, str]
    section: np.ndarray = field(repr=False)
    section_surface: np.ndarray = field(repr=False)


def vgroove_prism(
    half_width: float = 45.0,
    top_gap: float = 10.0,
    depth: float = 10.0,
    root_gap: float = 3.0,
    bead_radius: float = 3.0,
    bead_segments: int = 24,
    length: float = 60.0,
) -> Prism:
    """A symmetric V-groove: plates at z = 0, walls down to z = −depth, a round bead between them.

    Parameters
    ----------
    half_width : float
        Plates reach |x| = half_width, mm.
    top_gap : float
        The walls start at |x| = top_gap, mm.
    depth : float
        Depth of the V below the plates, mm.
    root_gap : float
        The walls end at |x| = root_gap, mm.
    bead_radius : float
        Radius of the half-cylinder bead centred at (0, −depth), mm (≥ root_gap).
    bead_segments : int
        Edges along the bead arc.
    length : float
        Extrusion along y, centred on y = 0, mm.

    Returns
    -------
    Prism
    """
    if bead_radius < root_gap:
        raise ValueError(f"bead_radius ({bead_radius}) must reach the walls' root ({root_gap})")
    # the bead arc meets the walls' ends (±root_gap, −depth) from above
    a0 = np.arccos(np.clip(root_gap / bead_radius, -1, 1))
    ang = np.linspace(np.pi - a0, a0, bead_segments + 1)
    arc = np.stack([bead_radius * np.cos(ang), -depth + bead_radius * np.sin(ang)], axis=1)
    arc[0] = [-root_gap, -depth + bead_radius * np.sin(a0)]
    arc[-1] = [root_gap, -depth + bead_radius * np.sin(a0)]
    wall_l = np.array([[-top_gap, 0.0], arc[0]])
    wall_r = np.array([arc[-1], [top_gap, 0.0]])
    sec = np.vstack([[[-half_width, 0.0]], wall_l, arc[1:-1], wall_r, [[half_width, 0.0]]])
    n_edges = len(sec) - 1
    surf = np.empty(n_edges, np.int64)
    surf[0] = 0  # left plate
    surf[1] = 1  # left wall
    surf[2 : 2 + bead_segments] = 2  # bead
    surf[2 + bead_segments] = 3  # right wall
    surf[3 + bead_segments] = 4  # right plate
    y0, y1 = -length / 2, length / 2
    p = len(sec)
    verts = np.vstack(
        [
            np.stack([sec[:, 0], np.full(p, y0), sec[:, 1]], axis=1),
            np.stack([sec[:, 0], np.full(p, y1), sec[:, 1]], axis=1),
        ]
    )
    i = np.arange(n_edges)
    a0i, b0i, a1i, b1i = i, i + 1, i + p, i + 1 + p
    faces = np.concatenate([np.stack([a0i, b0i, b1i], axis=1), np.stack([a0i, b1i, a1i], axis=1)])
    face_surface = np.concatenate([surf, surf])
    names = ("left_plate", "left_bevel", "bead", "right_bevel", "right_plate")
    kinds = {
        "left_plate": "mill_scale",
        "left_bevel": "ground",
        "bead": "bead",
        "right_bevel": "ground",
        "right_plate": "mill_scale",
    }
    lay = np.tile([0.0, 1.0, 0.0], (len(faces), 1))
    return Prism(verts, faces, face_surface, lay, names, kinds, sec, surf)


def looking_down(
    y: float = 0.0, standoff: float = 250.0, x: float = 0.0, tilt_deg: float = 0.0
) -> np.ndarray:
    """A scanner pose above the prism: T_world_sensor, shape (4, 4).

    The sensor's z points down (world −z), its x along world +x (across the groove), its laser
    plane is the world plane y = ``y``; ``tilt_deg`` rolls it about the seam (world y).
    """
    t = np.radians(tilt_deg)
    xs = np.array([np.cos(t), 0.0, np.sin(t)])
    zs = np.array([np.sin(t), 0.0, -np.cos(t)])
    ys = np.cross(zs, xs)
    T = np.eye(4)
    T[:3, :3] = np.stack([xs, ys, zs], axis=1)
    T[:3, 3] = [x, y, 0.0]
    T[:3, 3] -= standoff * zs
    return T
