"""Export a trained network to ONNX with its model card, and measure it on held-out data.

The ONNX graph maps the encoded input ``x`` (N, 3, 128) float32 to ``y`` (N, 2K) in normalised
units, with a dynamic batch axis; the input encoding and its inverse stay in numpy
(``encoding.py``) and their constants go into the card. Held-out metrics are measured through
:class:`weldgroove.model.runtime.OnnxGrooveModel`, i.e. along exactly the path inference takes.
"""

from __future__ import annotations

import datetime as _dt
import logging
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .. import __version__
from .card import ModelCard, TensorSpec, sha256_file, write_card
from .data import load_training_data, plain
from .encoding import EncodingConfig, encode
from .metrics import point_errors, summarize
from .network import GrooveCNN
from .train import BEST, CHECKPOINT, build_model, load_checkpoint, predict_normalised

INPUT_NAME = "x"
OUTPUT_NAME = "y"
GRAPH = (
    "GrooveCNN (Table I) in eval mode as exported by InferenceGraph: each Conv1d with its "
    "BatchNorm1d folded in as a Conv2d of height 1 (input unsqueezed to (N, C, 1, L)), "
    "max-pooling as MaxPool2d (1, 2); the same function to float32 rounding"
)


class InferenceGraph(torch.nn.Module):
    """The graph that export writes: ``model`` (eval mode) with each Conv1d + BatchNorm1d folded
    into one Conv2d of height 1, and max-pooling as a (1, 2) MaxPool2d.

    The same function as :class:`GrooveCNN` in eval mode, to float32 rounding (tested); only the
    layout changes. onnxruntime's CPU provider rewrites these 2-D convolutions and poolings into
    its blocked NCHWc kernels, while it runs the 1-D ones as plain ``FusedConv`` nodes (seen in
    the sessions' optimised graphs): on the project's 2-core x86_64 VM the 2-D graph runs a batch
    of 256 about twice as fast on one thread, and batch 1 in 0.040 instead of 0.071 ms
    (docs/model.md).
    """

    def __init__(self, model: GrooveCNN) -> None:
        super().__init__()
        model = model.eval()
        self.pad = model.pad1.padding
        convs = []
        for i in range(1, 7):
            conv: torch.nn.Conv1d = getattr(model, f"conv{i}")
            bn: torch.nn.BatchNorm1d = getattr(model, f"bn{i}")
            c2 = torch.nn.Conv2d(
                conv.in_channels,
                conv.out_channels,
                (1, conv.kernel_size[0]),
                padding=(0, conv.padding[0]),  # type: ignore[index]
            )
            with torch.no_grad():
                gain = bn.weight / torch.sqrt(bn.running_var + bn.eps)  # type: ignore[operator]
                bias = conv.bias if conv.bias is not None else torch.zeros_like(gain)
                c2.weight.copy_((conv.weight * gain[:, None, None]).unsqueeze(2))
                c2.bias.copy_((bias - bn.running_mean) * gain + bn.bias)  # type: ignore[operator]
            convs.append(c2)
        self.convs = torch.nn.ModuleList(convs)
        self.fc1 = model.fc1
        self.fc2 = model.fc2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Encoded batch (B, C, L) to normalised points (B, 2K), as :meth:`GrooveCNN.forward`."""
        x = torch.nn.functional.pad(x, self.pad).unsqueeze(2)
        for i, conv in enumerate(self.convs):
            x = torch.relu(conv(x))
            if i > 0:
                x = torch.nn.functional.max_pool2d(x, (1, 2))
        x = torch.relu(self.fc1(torch.flatten(x, 1)))
        return self.fc2(x)


def export_onnx(model: GrooveCNN, path: str | Path, length: int = 128) -> int:
    """Write ``model`` (eval mode) as ONNX with a dynamic batch axis; returns the opset.

    The graph is :class:`InferenceGraph` (the same function, laid out for onnxruntime's fast 2-D
    convolutions). Uses the dynamo exporter (``torch.onnx.export(..., dynamo=True)``, needs
    onnxscript); the weights are stored inside the file (no external data).
    """
    model = model.eval()
    graph = InferenceGraph(model).eval()
    x = torch.zeros(2, model.in_channels, length)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The exporter logs and warns at length about its passes; keep the command's output readable.
    logging.getLogger("torch.onnx").setLevel(logging.ERROR)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = torch.onnx.export(
            graph,
            (x,),
            str(path),
            dynamo=True,
            dynamic_shapes={"x": {0: torch.export.Dim("batch")}},
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            external_data=False,
            verbose=False,
        )
    opset = None
    if program is not None and getattr(program, "model", None) is not None:
        opset = program.model.opset_imports.get("", None)
    return int(opset) if opset is not None else 0


def resolve_checkpoint(run: str | Path, which: str = "best") -> Path:
    """The checkpoint file of a run directory (``best.pt`` or ``checkpoint.pt``), or ``run`` itself
    if it is a file."""
    run = Path(run)
    if run.is_file():
        return run
    name = {"best": BEST, "last": CHECKPOINT}.get(which)
    if name is None:
        raise ValueError(f"checkpoint must be 'best' or 'last', got {which!r}")
    path = run / name
    if not path.exists():
        raise FileNotFoundError(f"{run}: no {name} (is this a training run directory?)")
    return path


def export_run(
    run: str | Path,
    out: str | Path,
    test_data: str | Path | None = None,
    test_labels: str = "geometric",
    which: str = "best",
    command: str = "",
    max_test_profiles: int | None = None,
) -> ModelCard:
    """Export a training run to ``out`` (``NAME.onnx``) and write ``NAME.json`` beside it.

    Parameters
    ----------
    run : str or Path
        Run directory (or a checkpoint file).
    out : str or Path
        The ONNX file to write; its stem is the model's name.
    test_data : str or Path, optional
        Held-out dataset file; its metrics go into the card.
    test_labels : {"geometric", "derivative"}
        Labels of the test data to measure against.
    which : {"best", "last"}
        Which checkpoint of the run.
    command : str
        The export command line, recorded in the card.
    max_test_profiles : int, optional
        Use only the first this many test profiles.

    Returns
    -------
    ModelCard
        The card written beside the ONNX file.
    """
    ckpt_path = resolve_checkpoint(run, which)
    ckpt = load_checkpoint(ckpt_path)
    out = Path(out)
    data = None
    if test_data is not None:  # read (and check) before anything is written
        data = load_training_data(test_data, test_labels, max_test_profiles)  # type: ignore[arg-type]
        if data.groove_type != ckpt["groove_type"]:
            raise ValueError(
                f"{test_data}: groove type {data.groove_type!r}, the model is for "
                f"{ckpt['groove_type']!r}"
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    # Both files are made in a scratch folder beside ``out`` and moved into place only when the
    # export (and the held-out evaluation) succeeded: a failed export leaves a model there as it was.
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.stem}.export-") as scratch:
        tmp = Path(scratch) / out.name
        card = _export_to(ckpt, run, which, tmp, data, test_data, test_labels, command)
        os.replace(tmp, out)
        os.replace(tmp.with_suffix(".json"), out.with_suffix(".json"))
    return card


def _export_to(ckpt, run, which, out: Path, data, test_data, test_labels, command) -> ModelCard:
    """:func:`export_run`'s work, writing ``out`` and its card; ``data`` the loaded test set."""
    from .runtime import OnnxGrooveModel

    model = build_model(ckpt)
    enc = EncodingConfig.from_dict(ckpt["encoding"])
    opset = export_onnx(model, out, enc.length)

    k = int(ckpt["num_points"])
    last = _last_checkpoint(run, ckpt)  # the whole run: its epochs, wall time, log, commands
    history = last.get("history", [])
    last_args = last["args"]
    card = ModelCard(
        name=out.stem,
        groove_type=ckpt["groove_type"],
        point_names=list(ckpt["point_names"]),
        inner=list(ckpt["inner"]),
        onnx_file=out.name,
        onnx_sha256=sha256_file(out),
        onnx_bytes=out.stat().st_size,
        opset=opset or None,
        encoding=enc.to_dict(),
        input=TensorSpec(name=INPUT_NAME, shape=[None, enc.in_channels, enc.length]),
        output=TensorSpec(name=OUTPUT_NAME, shape=[None, 2 * k]),
        graph=GRAPH,
        training={
            # the command that started the run, then any that resumed it
            "command": " && ".join(
                [last_args.get("command", ""), *last_args.get("resume_commands", [])]
            ),
            "args": last_args,  # the run's (a resumed run's grown epochs), not best.pt's copy
            "data": ckpt["data"],
            "augmentation": ckpt.get("augmentation"),
            "checkpoint": which,
            "epochs_run": int(last["epoch"]) + 1,
            "parent": ckpt.get("parent"),
            "data_command": _data_command(ckpt["data"]),
            "best_epoch": int(ckpt["best_epoch"]),
            "best_val_mean_mm": float(ckpt["best_val_mm"]),
            "val_at_checkpoint": ckpt.get("val"),
            "train_seconds": float(last.get("train_seconds", 0.0)),
            "last_log_row": history[-1] if history else None,
            "torch_version": ckpt.get("torch_version"),
            "parameters": sum(p.numel() for p in model.parameters()),
        },
        metrics=None,
        export_command=command or None,
        package_version=__version__,
        created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    )
    card_path = out.with_suffix(".json")
    write_card(card, card_path)

    onnx_model = OnnxGrooveModel.load(out)
    if data is not None:
        pred = onnx_model.predict(data.profiles)
        errors = point_errors(pred, data.labels)
        summary = summarize(errors, card.point_names, card.inner)
        subsets = {
            name: summarize(errors[mask], card.point_names, card.inner)
            for name, mask in label_subsets(card.groove_type, data.labels).items()
        }
        # Parity of the shipped ONNX graph with the torch weights it came from, in mm.
        x, frames = encode(data.profiles[:512], enc)
        torch_y = predict_normalised(model, x)
        onnx_y = onnx_model.run_encoded(x)
        parity = float(np.nanmax(np.abs(torch_y - onnx_y)[frames.ok])) * enc.scale_mm
        card.metrics = plain(
            {
                "test_data": {
                    "path": str(test_data),
                    "labels": test_labels,
                    "n_profiles": len(data),
                    "groove_type": data.groove_type,
                    "config": data.source.get("config"),
                    "dataset_version": data.source.get("dataset_version"),
                    "command": simulate_command(data.source),
                },
                "method": "cnn-only (encoding + ONNX network + decoding, no corner correction)",
                **summary,
                "subsets": subsets,
                "onnx_vs_torch_max_abs_mm": parity,
            }
        )
        write_card(card, card_path)
    return card


def simulate_command(source: dict[str, Any]) -> str | None:
    """The ``weldgroove simulate`` command that remakes a dataset, from the generator config the
    file stores (worker count left out: it does not change the data).

    The command names the distribution and, where the stored config is not the distribution's
    own, the shipped ``--config`` (:func:`weldgroove.simulate.config.builtin_configs`) or noise
    ``--preset`` that gives it, checked against today's files. None when no such command gives
    the stored config (a dataset made with a user's YAML, or with an older version of the
    distribution; the card's ``config`` holds it whole) or the record lacks the keys.
    """
    from ..simulate.config import ConfigError, builtin_configs, load_config
    from ..simulate.noise import PRESETS

    cfg = source.get("config") or {}
    gen = cfg.get("generator") or {}
    try:
        words = [
            "weldgroove simulate",
            f"--groove {gen['groove']}",
            f"--n {int(cfg['n'])}",
            f"--distribution {gen['distribution']}",
            f"--seed {int(cfg['seed'])}",
        ]
        if cfg.get("mode", "random") != "random":
            return None  # whole-joint scans: --scan and its sector are not in the record
        overrides = {"groove": gen["groove"]}
        for extra, kwargs in [
            ([], {}),
            *[([f"--config {c}"], {"config_file": c}) for c in builtin_configs()],
            *[([f"--preset {p}"], {"preset": p}) for p in PRESETS if p != "default"],
        ]:
            made = load_config(gen["distribution"], overrides=overrides, **kwargs)
            if made.to_json_dict() == gen:
                return " ".join([*words, *extra, f"--out {source['path']}"])
    except (KeyError, TypeError, ValueError, ConfigError):
        return None
    return None


def _data_command(source: dict[str, Any]) -> str | list[str | None] | None:
    """:func:`simulate_command` of the training data: one command, or one per file."""
    if "files" not in source:
        return simulate_command(source)
    return [simulate_command(f) for f in source["files"]]


def _last_checkpoint(run: str | Path, ckpt: dict[str, Any]) -> dict[str, Any]:
    """The run's last checkpoint (its epochs, wall time and log cover the whole run, not only up
    to the exported one); ``ckpt`` itself when the run is a checkpoint file."""
    last = Path(run) / CHECKPOINT
    if Path(run).is_dir() and last.exists():
        return load_checkpoint(last)
    return ckpt


def label_subsets(groove_type: str, labels: np.ndarray) -> dict[str, np.ndarray]:
    """Named subsets of a test set that the card reports separately, as boolean masks (N,).

    V-grooves: ``open_root`` (no root pass: P2, P3 and P4 all at the groove bottom, i.e. P2 and P4
    closer than 0.01 mm) and ``root_pass``. Other groove types: none.
    """
    if groove_type != "vgroove":
        return {}
    open_root = np.linalg.norm(labels[:, 1] - labels[:, 3], axis=1) < 0.01
    return {"open_root": open_root, "root_pass": ~open_root}
