"""Inference with onnxruntime alone: load a shipped or exported model, check it, predict points.

Never imports torch. A model is a pair ``NAME.onnx`` + ``NAME.json`` (the model card); the loader
reads and validates the card, verifies the ONNX file's sha256 against it, checks that the graph's
input and output match the card's encoding and point count, and warms the session up.

>>> from weldgroove.model.runtime import OnnxGrooveModel  # doctest: +SKIP
>>> model = OnnxGrooveModel.load("tjoint-v1")  # doctest: +SKIP
>>> model.predict(profile)  # (640, 2) mm -> (5, 2) mm  # doctest: +SKIP
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from ..grooves import get_groove
from .card import ModelCard, read_card, sha256_file
from .encoding import EncodingConfig, decode, encode


class ModelError(ValueError):
    """A model file that is missing, corrupted, or does not match its model card."""


def shipped_models() -> list[str]:
    """Names of the models shipped in ``weldgroove/models`` (ONNX files with a card beside)."""
    root = resources.files("weldgroove.models")
    names = []
    for entry in root.iterdir():
        name = entry.name
        if name.endswith(".onnx") and root.joinpath(name[:-5] + ".json").is_file():
            names.append(name[:-5])
    return sorted(names)


def resolve_model_path(name_or_path: str | Path) -> Path:
    """The ONNX file of a shipped model name (``"tjoint-v1"``) or of a path.

    A path may name the ``.onnx`` file, its ``.json`` card, or the stem without suffix.
    """
    text = str(name_or_path)
    if not text.strip() or Path(text).name in ("", ".", ".."):
        raise ModelError(f"no model named {text!r} (shipped models: {', '.join(shipped_models())})")
    p = Path(text)
    if p.suffix == ".json":
        p = p.with_suffix(".onnx")
    elif p.suffix != ".onnx":
        shipped = Path(str(resources.files("weldgroove.models").joinpath(text + ".onnx")))
        if "/" not in text and "\\" not in text and shipped.exists():
            return shipped
        p = p.with_name(p.name + ".onnx")
    if not p.exists():
        known = ", ".join(shipped_models()) or "none"
        raise ModelError(f"no model file {p} (shipped models: {known})")
    return p


class OnnxGrooveModel:
    """A checked ONNX network with its model card, ready for ``predict``.

    Use :meth:`load`; the constructor takes an already verified card and session.

    Attributes
    ----------
    card : ModelCard
        The model card.
    groove_type : str
        Groove type of the model.
    point_names : tuple of str
        The K output points.
    encoding : EncodingConfig
        The input encoding the model was trained with.
    path : Path
        The ONNX file.
    """

    def __init__(self, card: ModelCard, session: object, path: Path) -> None:
        self.card = card
        self.session = session
        self.path = path
        self.groove_type = card.groove_type
        self.point_names = tuple(card.point_names)
        self.encoding = EncodingConfig.from_dict(card.encoding)
        self._input = card.input.name
        self._outputs = [card.output.name]
        # The session's compiled run: InferenceSession.run adds per-call input-name checks and
        # provider fallbacks, which a CPU session whose graph was checked on load does not need.
        self._run = getattr(session, "_sess", session).run

    @classmethod
    def load(
        cls,
        name_or_path: str | Path,
        intra_op_threads: int = 1,
        warmup: int = 20,
    ) -> OnnxGrooveModel:
        """Load, verify and warm up a model.

        Parameters
        ----------
        name_or_path : str or Path
            A shipped model name (``"tjoint-v1"``) or a path to ``NAME.onnx`` with ``NAME.json``
            beside it.
        intra_op_threads : int
            onnxruntime intra-op threads (1: predictable latency, no thread pool hand-offs).
        warmup : int
            Batch-1 runs made before returning (the first runs of a session are slow); with any,
            the compiled encoding is loaded too.

        Raises
        ------
        ModelError
            A missing file or card, an unreadable or invalid card, a sha256 mismatch (corrupted or
            swapped file), a graph whose input or output does not match the card, or an unknown
            groove type.
        """
        import onnxruntime as ort

        path = resolve_model_path(name_or_path)
        card_path = path.with_suffix(".json")
        if not card_path.exists():
            raise ModelError(f"{path}: no model card {card_path.name} beside it")
        try:
            card = read_card(card_path)
        except (ValueError, OSError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelError(f"{card_path}: not a valid model card ({first})") from exc
        digest = sha256_file(path)
        if digest != card.onnx_sha256:
            raise ModelError(
                f"{path}: sha256 {digest[:16]}… does not match its card {card_path.name} "
                f"({card.onnx_sha256[:16]}…): the file is corrupted or belongs to another card"
            )
        try:
            groove = get_groove(card.groove_type)
        except ValueError as exc:
            raise ModelError(f"{card_path}: {exc}") from None
        if len(card.point_names) != groove.num_points:
            raise ModelError(
                f"{card_path}: {len(card.point_names)} points, groove type {groove.name!r} has "
                f"{groove.num_points}"
            )
        if tuple(card.point_names) != groove.point_names:
            raise ModelError(
                f"{card_path}: point names {tuple(card.point_names)} are not groove type "
                f"{groove.name!r}'s {groove.point_names}"
            )
        try:
            enc = EncodingConfig.from_dict(card.encoding)
        except (TypeError, ValueError) as exc:
            raise ModelError(f"{card_path}: bad encoding in the card ({exc})") from None

        if isinstance(intra_op_threads, bool) or not (
            isinstance(intra_op_threads, int) and intra_op_threads >= 0
        ):
            raise ValueError(
                f"intra_op_threads must be an integer >= 0 (0: onnxruntime's default, one a "
                f"core), got {intra_op_threads!r}"
            )
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = intra_op_threads
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.log_severity_level = 3
        try:
            session = ort.InferenceSession(
                str(path), sess_options=opts, providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own exception types
            raise ModelError(f"{path}: onnxruntime cannot load it ({exc})") from exc

        inputs, outputs = session.get_inputs(), session.get_outputs()
        want_in = [enc.in_channels, enc.length]
        if (
            len(inputs) != 1
            or inputs[0].name != card.input.name
            or list(inputs[0].shape[1:]) != want_in
        ):
            got = [(i.name, i.shape) for i in inputs]
            raise ModelError(
                f"{path}: graph input {got} does not match the card ({card.input.name!r}, "
                f"[batch, {want_in[0]}, {want_in[1]}])"
            )
        k2 = 2 * len(card.point_names)
        if card.input.shape[1:] != want_in or card.output.shape[1:] != [k2]:
            raise ModelError(
                f"{card_path}: input {card.input.shape} / output {card.output.shape} disagree "
                f"with its encoding and points ([batch, {want_in[0]}, {want_in[1]}], [batch, {k2}])"
            )
        if len(outputs) != 1 or outputs[0].name != card.output.name or outputs[0].shape[1:] != [k2]:
            got = [(o.name, o.shape) for o in outputs]
            raise ModelError(
                f"{path}: graph output {got} does not match the card ({card.output.name!r}, "
                f"[batch, {k2}])"
            )
        model = cls(card, session, path)
        x = np.zeros((1, enc.in_channels, enc.length), dtype=np.float32)
        for _ in range(warmup):
            model.run_encoded(x)
        if warmup:
            model.predict(np.zeros((enc.length, 2)))  # compile (or load) encoding and decoding
        return model

    def run_encoded(self, x: np.ndarray) -> np.ndarray:
        """Run the network on encoded inputs (N, C, L) float32; returns (N, 2K) normalised."""
        return self._run(self._outputs, {self._input: x}, None)[0]

    def predict(self, profiles: np.ndarray) -> np.ndarray:
        """Feature points of profiles.

        Parameters
        ----------
        profiles : ndarray, shape (N, M, 2) or (M, 2)
            [x, z] in mm, sensor frame, column order, NaN = invalid; any M ≥ 128.

        Returns
        -------
        ndarray of float64, shape (N, K, 2) or (K, 2)
            Points in mm in the sensor frame; NaN rows for profiles with too few valid points.
        """
        single = np.ndim(profiles) == 2
        x, frames = encode(profiles, self.encoding)
        pts = decode(self._run(self._outputs, {self._input: x}, None)[0], frames)
        return pts[0] if single else pts

    def __repr__(self) -> str:
        return f"OnnxGrooveModel({self.card.name!r}, groove_type={self.groove_type!r})"
