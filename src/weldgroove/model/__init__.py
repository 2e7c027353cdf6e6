"""The Table I network: input encoding, augmentation, training, ONNX export and inference.

``import weldgroove.model`` is cheap and never imports torch: the torch parts (``GrooveCNN``,
``TrainArgs``, ``export_run``) load on first use, and inference (``OnnxGrooveModel``) runs on
onnxruntime alone.

>>> from weldgroove.model import OnnxGrooveModel  # doctest: +SKIP
>>> OnnxGrooveModel.load("tjoint-v1").predict(profile)  # doctest: +SKIP
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "GrooveCNN": "weldgroove.model.network",
    "TrainArgs": "weldgroove.model.train",
    "export_run": "weldgroove.model.export",
    "OnnxGrooveModel": "weldgroove.model.runtime",
    "ModelError": "weldgroove.model.runtime",
    "shipped_models": "weldgroove.model.runtime",
    "EncodingConfig": "weldgroove.model.encoding",
    "encode": "weldgroove.model.encoding",
    "decode": "weldgroove.model.encoding",
    "AugmentConfig": "weldgroove.model.augment",
    "ModelCard": "weldgroove.model.card",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'weldgroove.model' has no attribute {name!r}")
