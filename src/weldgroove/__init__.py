"""weldgroove: feature points of weld grooves in laser line scanner profiles.

The public entry points are imported lazily so that ``import weldgroove`` stays cheap and never
pulls in torch, bpy or trimesh:

>>> from weldgroove import FeatureExtractor  # doctest: +SKIP
>>> fx = FeatureExtractor.pretrained("tjoint-v1")  # doctest: +SKIP
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "FeatureExtractor": "weldgroove.extract",
    "GrooveFeatures": "weldgroove.features",
    "Status": "weldgroove.features",
    "ScannerSpec": "weldgroove.sensor",
    "GROOVES": "weldgroove.grooves",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'weldgroove' has no attribute {name!r}")
