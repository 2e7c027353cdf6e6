"""Embree ray casting of the scanner's laser fan: first hits, camera visibility, ideal profiles.

Embree (through ``trimesh.ray.ray_pyembree``) finds the first triangle along each ray in single
precision; the hit distance is then recomputed in double precision from that triangle's plane, so
hits lie on the mesh to ~1e-9 mm and the mesh's own chord error (< 0.01 mm) dominates. All columns
of all poses of a scene go to Embree in one call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sensor import ScannerSpec
from .scene import Scene

__all__ = ["FanHits", "SceneCaster", "cast_fan", "ideal_profiles", "to_sensor", "to_world"]


def _require_embree():
    try:
        import trimesh
        from trimesh.ray.ray_pyembree import RayMeshIntersector
    except ImportError as exc:  # pragma: no cover - core dependency
        raise ImportError(
            "the ray-cast simulator needs trimesh and embreex: pip install trimesh embreex"
        ) from exc
    return trimesh, RayMeshIntersector


class SceneCaster:
    """Ray queries against one scene's mesh.

    Parameters
    ----------
    scene : Scene
    """

    def __init__(self, scene: Scene) -> None:
        trimesh, RayMeshIntersector = _require_embree()
        self.scene = scene
        mesh = trimesh.Trimesh(scene.vertices, scene.faces, process=False, validate=False)
        self._intersector = RayMeshIntersector(mesh, scale_to_box=True)
        v = scene.vertices[scene.faces]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        self.normals = n / np.linalg.norm(n, axis=1, keepdims=True)
        self._v0 = v[:, 0]
        # warm the BVH now so that timings of the first query are not the build
        self._intersector.intersects_first(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]))

    def first_hit(self, origins: np.ndarray, directions: np.ndarray):
        """First hit of each ray.

        Parameters
        ----------
        origins, directions : ndarray (N, 3)
            Ray origins (mm) and unit directions, world frame.

        Returns
        -------
        tri : ndarray (N,) int
            Hit triangle, −1 for a miss.
        dist : ndarray (N,)
            Distance along the ray, mm (inf for a miss), recomputed in float64 from the plane.
        """
        o = np.asarray(origins, float)
        d = np.asarray(directions, float)
        if len(o) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        tri = np.asarray(self._intersector.intersects_first(o, d), dtype=np.int64)
        dist = np.full(len(o), np.inf)
        hit = tri >= 0
        if np.any(hit):
            n = self.normals[tri[hit]]
            den = np.sum(d[hit] * n, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.sum((self._v0[tri[hit]] - o[hit]) * n, axis=1) / den
            t = np.where(np.isfinite(t) & (t >= 0), t, np.inf)
            dist[hit] = t
            tri[hit & ~np.isfinite(dist)] = -1
        return tri, dist

    def blocked(self, starts: np.ndarray, ends: np.ndarray, eps: float = 1e-3) -> np.ndarray:
        """True where the open segment start → end meets the mesh (eps mm clear at both ends)."""
        s = np.asarray(starts, float)
        e = np.asarray(ends, float)
        d = e - s
        length = np.linalg.norm(d, axis=1)
        d = d / np.maximum(length, 1e-12)[:, None]
        _, dist = self.first_hit(s + eps * d, d)
        return dist < length - 2 * eps


def to_world(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Sensor-frame points (P, N, 3) → world (P, N, 3) for poses T (P, 4, 4)."""
    return np.einsum("pij,pnj->pni", T[:, :3, :3], p) + T[:, None, :3, 3]


def to_sensor(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """World points (P, N, 3) → sensor frame (P, N, 3) for poses T (P, 4, 4)."""
    return np.einsum("pji,pnj->pni", T[:, :3, :3], p - T[:, None, :3, 3])


@dataclass(frozen=True)
class FanHits:
    """First hits of the laser fan for P poses of one scene (M columns each).

    Attributes
    ----------
    tri : ndarray (P, M) int
        Hit triangle, −1 for a miss.
    world : ndarray (P, M, 3)
        Hit points, world mm (NaN for a miss).
    sensor : ndarray (P, M, 3)
        Hit points in the sensor frame (y ≈ 0).
    laser_dir : ndarray (P, M, 3)
        World direction of each column's laser ray.
    in_field : ndarray (P, M) bool
        Hit inside the scanner's trapezoidal field.
    visible : ndarray (P, M) bool
        Hit, in the field, and the camera sees it (segment hit → camera centre is clear).
    surface : ndarray (P, M) int
        Surface id of the hit, −1 for a miss.
    camera : ndarray (P, 3)
        World camera centres.
    laser : ndarray (P, 3)
        World laser fan origins.
    """

    tri: np.ndarray
    world: np.ndarray
    sensor: np.ndarray
    laser_dir: np.ndarray
    in_field: np.ndarray
    visible: np.ndarray
    surface: np.ndarray
    camera: np.ndarray
    laser: np.ndarray


def cast_fan(caster: SceneCaster, spec: ScannerSpec, T_world_sensor: np.ndarray) -> FanHits:
    """Cast every column of every pose, then check camera visibility of the hits.

    Parameters
    ----------
    caster : SceneCaster
    spec : ScannerSpec
    T_world_sensor : ndarray (P, 4, 4) or (4, 4)

    Returns
    -------
    FanHits
    """
    T = np.asarray(T_world_sensor, float)
    T = T[None] if T.ndim == 2 else T
    P, M = len(T), spec.n_points
    dirs_s = spec.ray_directions()
    dirs_w = np.einsum("pij,mj->pmi", T[:, :3, :3], dirs_s)
    laser = to_world(T, spec.laser_origin[None, None].repeat(P, 0))[:, 0]
    camera = to_world(T, spec.camera_center[None, None].repeat(P, 0))[:, 0]
    origins = np.repeat(laser, M, axis=0)
    tri, dist = caster.first_hit(origins, dirs_w.reshape(-1, 3))
    hit = tri >= 0
    with np.errstate(invalid="ignore"):  # a miss (inf) times a zero direction component
        world = origins + dist[:, None] * dirs_w.reshape(-1, 3)
    world[~hit] = np.nan
    world = world.reshape(P, M, 3)
    sensor = to_sensor(T, world)
    with np.errstate(invalid="ignore"):
        inside = spec.in_field(sensor[..., 0], sensor[..., 2]) & hit.reshape(P, M)
    flat_in = inside.ravel()
    vis = np.zeros(P * M, dtype=bool)
    if np.any(flat_in):
        cam = np.repeat(camera, M, axis=0)[flat_in]
        p = world.reshape(-1, 3)[flat_in]
        # start a hair off the surface, towards the camera, so the hit face itself never blocks
        vis[flat_in] = ~caster.blocked(p, cam, eps=2e-3)
    tri = tri.reshape(P, M)
    surface = np.where(tri >= 0, caster.scene.face_surface[np.maximum(tri, 0)], -1)
    return FanHits(
        tri=tri,
        world=world,
        sensor=sensor,
        laser_dir=dirs_w,
        in_field=inside,
        visible=vis.reshape(P, M),
        surface=surface,
        camera=camera,
        laser=laser,
    )


def ideal_profiles(hits: FanHits) -> np.ndarray:
    """Ideal profiles (P, M, 2): [x, z] of the first visible hits, NaN elsewhere, no noise."""
    out = hits.sensor[..., [0, 2]].copy()
    out[~hits.visible] = np.nan
    return out
