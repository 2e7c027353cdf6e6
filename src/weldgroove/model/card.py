"""Model cards: the JSON beside each shipped ONNX file (DESIGN.md, "Models").

A card says what the model finds (groove type, point names), how to feed it (the input encoding
and its constants), how it was made (training data, its config and size, the exact commands) and how
well it does on held-out data, and it pins the ONNX file by its sha256. Validated with pydantic on
the way in; nothing here imports torch.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

CARD_FORMAT = 1
"""Version of the card layout below."""


class TensorSpec(BaseModel):
    """Name and shape of an ONNX input or output; ``None`` marks the dynamic batch axis."""

    model_config = ConfigDict(extra="forbid")

    name: str
    shape: list[int | None]


class ModelCard(BaseModel):
    """The model card of one exported network.

    Attributes
    ----------
    name : str
        Model name, the ONNX file's stem (``"tjoint-v1"``).
    groove_type : str
        Groove type the model was trained for.
    point_names : list of str
        The K points, in output order.
    inner : list of int
        Indices of the inner corners (reported first).
    onnx_sha256 : str
        Hex sha256 of the ONNX file; the loader refuses a file that does not match.
    encoding : dict
        :class:`weldgroove.model.encoding.EncodingConfig` as a dict.
    input, output : TensorSpec
        The ONNX graph's input (N, 3, 128) and output (N, 2K).
    graph : str or None
        How the ONNX graph lays out the trained network (cards written before this field: None,
        a plain Conv1d export).
    training : dict
        Training command, arguments, data (path, size, generator config), epochs, wall time.
    metrics : dict or None
        Held-out metrics (see :func:`weldgroove.model.metrics.summarize`) and the test data.
    """

    model_config = ConfigDict(extra="allow")

    card_format: int = CARD_FORMAT
    name: str
    groove_type: str
    point_names: list[str]
    inner: list[int] = Field(default_factory=lambda: [1, 3])
    onnx_file: str
    onnx_sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    onnx_bytes: int
    opset: int | None = None
    encoding: dict[str, Any]
    input: TensorSpec
    output: TensorSpec
    output_units: str = "normalised: (p - frame centre) / encoding.scale_mm, [x1, z1, x2, z2, …]"
    graph: str | None = None
    training: dict[str, Any]
    metrics: dict[str, Any] | None = None
    export_command: str | None = None
    package_version: str
    created: str

    @property
    def num_points(self) -> int:
        return len(self.point_names)


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_card(path: str | Path) -> ModelCard:
    """Read and validate a model card; raises ``ValueError`` (pydantic's or JSON's) on bad content."""
    text = Path(path).read_text(encoding="utf-8")
    return ModelCard.model_validate(json.loads(text))


def write_card(card: ModelCard, path: str | Path) -> None:
    """Write a model card as indented JSON (keys in the model's field order)."""
    Path(path).write_text(card.model_dump_json(indent=2) + "\n", encoding="utf-8")


def _chain(training: dict[str, Any]) -> tuple[int, int]:
    """Runs and epochs behind a card's weights: this run's best epoch and, through ``parent``,
    the epoch each earlier run's checkpoint was taken at (epochs are counted from 0 there)."""
    runs, epochs = 1, int(training.get("best_epoch", training.get("epochs_run", 0) - 1)) + 1
    parent = training.get("parent")
    while isinstance(parent, dict):
        runs += 1
        epochs += int(parent.get("epoch", -1)) + 1
        parent = parent.get("parent")
    return runs, epochs


def card_summary(card: ModelCard) -> dict[str, Any]:
    """The card's key facts for a one-screen print (``weldgroove model-info``)."""
    m = card.metrics or {}
    t = card.training
    path = t.get("data", {}).get("path")
    runs, behind = _chain(t)
    epochs = t.get("epochs_run")
    if runs > 1:
        epochs = f"{epochs} in its last run; {behind} behind the weights over {runs} runs"

    def mm(v: Any) -> Any:
        return round(v, 3) if isinstance(v, float) else v

    return {
        "name": card.name,
        "groove_type": card.groove_type,
        "points": ", ".join(card.point_names),
        "onnx": f"{card.onnx_file} ({card.onnx_bytes} bytes, sha256 {card.onnx_sha256[:12]}…)",
        "training data": " + ".join(path) if isinstance(path, list) else path,
        "profiles": t.get("data", {}).get("n_profiles"),
        "epochs": epochs,
        "inner mean (mm)": mm(m.get("inner_mean_mm")),
        "all mean (mm)": mm(m.get("all_mean_mm")),
    }
