"""The photoreal backend: the paper's Blender pipeline (Cycles, in worker processes).

Per scanner step it renders the paper's three outputs: a photoreal image (physically based
materials, ambient light, a red laser fan), an ideal image (white diffuse materials, no ambient
light, direct light only: noise free) and a multilayer EXR with the world Position pass; the stripe
extraction (``weldgroove.stripe``) turns them into profiles.

Nothing here imports bpy: Blender runs in ``worker.py`` processes started by ``pool.WorkerPool``
(``_bpy.py`` is the only module that imports it). Install with ``pip install -e '.[blender]'``
(bpy 4.2.0, Python 3.11).

Modules: ``camera`` (the virtual scanner's camera and laser fan), ``looks`` (sampled material,
environment and laser parameters), ``job`` (a scene as plain data for a worker), ``pool``
(worker processes), ``exr`` (Position pass reader), ``frames`` (files → profiles), ``prism``
(a straight V-groove of known geometry), ``render`` (datasets from the simulator's scenes).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "BlenderUnavailableError": "pool",
    "Frame": "pool",
    "FrameResult": "pool",
    "WorkerPool": "pool",
    "bpy_available": "pool",
    "RenderSettings": "job",
    "SceneJob": "job",
    "make_job": "job",
    "SceneLook": "looks",
    "sample_scene_look": "looks",
    "scanner_camera": "camera",
    "laser_fan": "camera",
    "read_position_exr": "exr",
    "FrameProfiles": "frames",
    "profiles_from_files": "frames",
    "vgroove_prism": "prism",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
