"""Read the multilayer EXR files Blender writes (Combined, Depth, Position passes)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["BACKGROUND_DEPTH", "PositionPass", "read_position_exr"]

BACKGROUND_DEPTH = 1.0e9
"""Depth (Blender units, mm) at or above which a pixel sees the background (Blender writes 1e10)."""


@dataclass(frozen=True)
class PositionPass:
    """World positions seen by each pixel.

    Attributes
    ----------
    position : ndarray of float32, shape (H, W, 3)
        World position, mm; NaN where the pixel sees the background.
    depth : ndarray of float32, shape (H, W)
        Distance along the camera axis, mm (≥ ``BACKGROUND_DEPTH`` for background).
    valid : ndarray of bool, shape (H, W)
        Pixels that see a surface.
    combined : ndarray of float32, shape (H, W, 4) or None
        Linear RGBA of the render, if present.
    """

    position: np.ndarray
    depth: np.ndarray
    valid: np.ndarray
    combined: np.ndarray | None


def _find(channels: dict[str, np.ndarray], suffix: str, path: Path) -> np.ndarray:
    hits = [k for k in channels if k == suffix or k.endswith("." + suffix)]
    if not hits:
        raise ValueError(f"{path}: no channel ending in {suffix!r} (have {sorted(channels)})")
    return channels[sorted(hits, key=len)[0]]


def read_position_exr(path: str | Path) -> PositionPass:
    """Read a Blender multilayer EXR with a Position pass.

    Parameters
    ----------
    path : str or Path
        File written with ``use_pass_position`` and ``use_pass_z`` (channels
        ``ViewLayer.Position.X/Y/Z``, ``ViewLayer.Depth.Z``, ``ViewLayer.Combined.R/G/B/A``).

    Returns
    -------
    PositionPass
        Arrays top-down (row 0 at the top of the image), as EXR stores them.
    """
    import OpenEXR  # the blender extra

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such EXR file")
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = {name: np.asarray(c.pixels) for name, c in f.channels().items()}
    pos = np.stack([_find(ch, f"Position.{a}", path) for a in "XYZ"], axis=-1).astype(np.float32)
    depth = _find(ch, "Depth.Z", path).astype(np.float32)
    valid = depth < BACKGROUND_DEPTH
    pos[~valid] = np.nan
    try:
        combined = np.stack([_find(ch, f"Combined.{a}", path) for a in "RGBA"], axis=-1)
    except ValueError:
        combined = None
    return PositionPass(position=pos, depth=depth, valid=valid, combined=combined)
