"""What a Blender worker needs to render a scene, as plain data that crosses a process boundary.

A ``SceneJob`` (mesh, appearance, camera, laser, render settings) is written once per scene as an
``.npz`` file with a JSON header; a worker loads it, builds the Blender scene once and renders the
frames (poses) it is sent. Pure numpy, no bpy.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ...sensor import ScannerSpec
from .camera import BlenderCamera, LaserFan, blender_camera, laser_fan, scanner_camera
from .looks import SceneLook

__all__ = ["RenderSettings", "SceneJob", "make_job"]


@dataclass(frozen=True)
class RenderSettings:
    """Cycles settings of the photoreal and the ideal render.

    Parameters
    ----------
    width, height : int
        Image size, px.
    samples : int
        Samples per pixel of the photoreal render (rendering.md: 16 is clean on plates; only the
        inter-reflection glow stays noisy).
    ideal_samples : int
        Samples per pixel of the ideal render (direct light on white diffuse: 4 is noise free).
    max_bounces : int
        Light bounces of the photoreal render (glossy = max, diffuse ≤ 2).
    threads : int
        Cycles threads per worker process.
    line_px : float
        Laser stripe thickness in the image at midrange, px (≥ 5, rendering.md §4).
    smooth_angle : float
        Edges sharper than this stay sharp in the shading normals, degrees.
    ideal_power : float
        Power of the white laser in the ideal render, W (white albedo 0.8 at midrange: ≈ 65 % of
        the 16-bit full scale, measured on the prism).
    """

    width: int = 640
    height: int = 480
    samples: int = 16
    ideal_samples: int = 4
    max_bounces: int = 4
    threads: int = 1
    line_px: float = 7.0
    smooth_angle: float = 30.0
    ideal_power: float = 2.0e6

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"resolution must be at least 16x16, got {self.width}x{self.height}")
        if self.samples < 1 or self.ideal_samples < 1:
            raise ValueError(f"samples must be ≥ 1, got {self.samples}, {self.ideal_samples}")
        if self.line_px < 3:
            raise ValueError(f"line_px must be ≥ 3 px, got {self.line_px}")


@dataclass(frozen=True)
class SceneJob:
    """One scene for a Blender worker.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        World-frame mesh vertices, mm.
    faces : ndarray of int, shape (F, 3)
        Triangles (counter-clockwise seen from outside the metal).
    face_surface : ndarray of int, shape (F,)
        Index into ``look.surfaces`` per face.
    lay : ndarray, shape (F, 3)
        Unit direction of the grinding / rolling lay (the seam direction) of each face.
    look : SceneLook
    camera : BlenderCamera
    laser : LaserFan
    render : RenderSettings
    """

    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    face_surface: np.ndarray = field(repr=False)
    lay: np.ndarray = field(repr=False)
    look: SceneLook
    camera: BlenderCamera
    laser: LaserFan
    render: RenderSettings

    def save(self, path: str | Path) -> Path:
        """Write the job to ``path`` (``.npz``)."""
        path = Path(path)
        header = {
            "look": json.loads(self.look.to_json()),
            "camera": {
                **{k: v for k, v in asdict(self.camera).items() if k != "T_sensor_camera"},
                "T_sensor_camera": self.camera.T_sensor_camera.tolist(),
            },
            "laser": {
                **{k: v for k, v in asdict(self.laser).items() if k != "T_sensor_light"},
                "T_sensor_light": self.laser.T_sensor_light.tolist(),
            },
            "render": asdict(self.render),
        }
        np.savez(
            path,
            vertices=self.vertices,
            faces=self.faces,
            face_surface=self.face_surface,
            lay=self.lay,
            header=np.array(json.dumps(header)),
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SceneJob:
        with np.load(path) as z:
            h = json.loads(str(z["header"]))
            cam = h["camera"]
            las = h["laser"]
            return cls(
                vertices=z["vertices"].astype(np.float64),
                faces=z["faces"].astype(np.int64),
                face_surface=z["face_surface"].astype(np.int64),
                lay=z["lay"].astype(np.float64),
                look=SceneLook.from_json(json.dumps(h["look"])),
                camera=BlenderCamera(
                    **{**cam, "T_sensor_camera": np.array(cam["T_sensor_camera"])}
                ),
                laser=LaserFan(**{**las, "T_sensor_light": np.array(las["T_sensor_light"])}),
                render=RenderSettings(**h["render"]),
            )


def make_job(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_surface: np.ndarray,
    lay: np.ndarray,
    look: SceneLook,
    spec: ScannerSpec,
    render: RenderSettings,
) -> SceneJob:
    """Assemble a ``SceneJob``: the camera and laser follow from ``spec`` and the resolution.

    Parameters
    ----------
    vertices, faces, face_surface, lay
        See ``SceneJob``.
    look : SceneLook
        One entry per surface index used in ``face_surface``.
    spec : ScannerSpec
    render : RenderSettings

    Returns
    -------
    SceneJob
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    fs = np.asarray(face_surface, np.int64)
    ly = np.asarray(lay, np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"need vertices (V, 3) and faces (F, 3), got {v.shape} and {f.shape}")
    if fs.shape != (len(f),) or ly.shape != f.shape:
        raise ValueError(
            f"face_surface must be ({len(f)},) and lay ({len(f)}, 3), got {fs.shape}, {ly.shape}"
        )
    if fs.size and (fs.min() < 0 or fs.max() >= len(look.surfaces)):
        raise ValueError(
            f"face_surface indexes {fs.max() + 1} surfaces, look has {len(look.surfaces)}"
        )
    cam = scanner_camera(spec, render.width, render.height)
    return SceneJob(
        vertices=v,
        faces=f,
        face_surface=fs,
        lay=ly / np.maximum(np.linalg.norm(ly, axis=1, keepdims=True), 1e-12),
        look=look,
        camera=blender_camera(cam),
        laser=laser_fan(spec, cam, line_px=render.line_px),
        render=render,
    )
