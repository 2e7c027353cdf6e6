"""``weldgroove train``, ``weldgroove export`` and ``weldgroove model-info`` (the network, issue 3).

torch is imported inside the commands, so ``weldgroove --help`` stays fast and ``model-info`` runs
without it.
"""

from __future__ import annotations

import json
import shlex
from enum import Enum
from pathlib import Path

import typer

from ._common import UserError, user_errors


class Labels(str, Enum):
    geometric = "geometric"
    derivative = "derivative"


class Which(str, Enum):
    best = "best"
    last = "last"


def _command_line(ctx: typer.Context) -> str:
    """The running command with every option spelled out (defaults included), for model cards.

    Rebuilt from the parsed parameters rather than ``sys.argv``, so it is the same however the
    command was started (console script, ``python -m``, a test runner)."""
    words = ["weldgroove", ctx.info_name or ""]
    for param in ctx.command.params:
        value = ctx.params.get(param.name or "")
        if isinstance(value, Enum):
            value = value.value
        if param.param_type_name == "argument":
            words.append(str(value))
        elif value is None or param.param_type_name != "option":
            continue
        elif getattr(param, "is_flag", False):
            if param.secondary_opts:
                words.append(param.opts[0] if value else param.secondary_opts[0])
            elif value:
                words.append(param.opts[0])
        elif isinstance(value, (list, tuple)):  # a repeated option: --data A --data B
            for v in value:
                words += [param.opts[0], str(v.value if isinstance(v, Enum) else v)]
        else:
            words += [param.opts[0], str(value)]
    return shlex.join(words)


def train(
    ctx: typer.Context,
    data: list[Path] = typer.Option(
        ...,
        "--data",
        help="Training dataset (HDF5, schema v1); repeat it to train on several files together.",
    ),
    out: Path = typer.Option(..., "--out", help="Run directory (checkpoints, log.csv)."),
    epochs: int = typer.Option(..., "--epochs", min=1, help="Number of epochs."),
    labels: Labels = typer.Option(Labels.geometric, "--labels", help="Label source."),
    batch_size: int = typer.Option(256, "--batch-size", min=2),
    lr: float = typer.Option(1e-3, "--lr", help="Initial Adam learning rate."),
    lr_step: int | None = typer.Option(
        None, "--lr-step", min=1, help="Halve the LR every N epochs (default: epochs / 6)."
    ),
    seed: int = typer.Option(0, "--seed"),
    split_seed: list[int] | None = typer.Option(
        None,
        "--split-seed",
        help="Seed of the validation split, or one per --data file (default, per file: the "
        "parent's with --init-from on the same file, else --seed).",
    ),
    workers: int = typer.Option(0, "--workers", min=0, help="Loader processes for augmentation."),
    threads: int = typer.Option(2, "--threads", min=1, help="torch intra-op threads."),
    val_fraction: float = typer.Option(0.1, "--val-fraction", min=0.001, max=0.9),
    max_profiles: int | None = typer.Option(None, "--max-profiles", min=2),
    augment: bool = typer.Option(True, "--augment/--no-augment", help="On-the-fly augmentation."),
    augment_config: Path | None = typer.Option(
        None,
        "--augment-config",
        help="YAML or JSON file of AugmentConfig fields that override the default augmentation.",
    ),
    resume: bool = typer.Option(False, "--resume", help="Continue RUN_DIR/checkpoint.pt."),
    init_from: Path | None = typer.Option(
        None, "--init-from", help="Start from another run's best.pt (fresh optimizer and LR)."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
) -> None:
    """Train the Table I network on a dataset file (or several: repeat --data).

    Example: weldgroove train --data data/tjoint-train.h5 --out runs/tjoint-v1 --epochs 120
    """
    with user_errors():
        _need_train_extra("torch")
        from ..model.train import TrainArgs
        from ..model.train import train as run_training

        if not resume:
            for path in data:
                if not path.exists():
                    raise UserError(f"no dataset file {path}")
        augmentation = _augmentation(augment_config) if augment_config else {}
        try:
            args = TrainArgs(
                data=[str(p) for p in data],
                out=str(out),
                epochs=epochs,
                labels=labels.value,
                batch_size=batch_size,
                lr=lr,
                lr_step=lr_step,
                seed=seed,
                workers=workers,
                threads=threads,
                val_fraction=val_fraction,
                max_profiles=max_profiles,
                augment=augment,
                augmentation=augmentation,
                resume=resume,
                init_from=str(init_from) if init_from else None,
                split_seed=list(split_seed) if split_seed else None,
                command=_command_line(ctx),
            )
            result = run_training(args, progress=progress)
        except (ValueError, FileExistsError) as exc:
            raise UserError(str(exc)) from exc
        typer.echo(
            f"done: best validation error {result['best_val_mm']:.4f} mm at epoch "
            f"{result['best_epoch'] + 1} of {result['epoch'] + 1}; {out}/best.pt"
        )


def _augmentation(path: Path) -> dict:
    """The full augmentation dict: the defaults overridden by the fields in ``path``."""
    import dataclasses

    import yaml

    from ..model.augment import AugmentConfig
    from ..simulate.config import yaml_error

    try:
        over = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise UserError(f"--augment-config {yaml_error(str(path), exc)}") from None
    except OSError as exc:
        raise UserError(f"--augment-config {path}: {exc.strerror or exc}") from None
    if not isinstance(over, dict):
        raise UserError(f"--augment-config {path}: expected a mapping of AugmentConfig fields")
    known = {f.name for f in dataclasses.fields(AugmentConfig)}
    unknown = sorted(set(over) - known)
    if unknown:
        raise UserError(
            f"--augment-config {path}: unknown field(s) {', '.join(unknown)}; "
            f"known: {', '.join(sorted(known))}"
        )
    try:
        return AugmentConfig.from_dict({**AugmentConfig().to_dict(), **over}).to_dict()
    except (TypeError, ValueError) as exc:
        raise UserError(f"--augment-config {path}: {exc}") from exc


def export(
    ctx: typer.Context,
    run: Path = typer.Argument(..., help="Training run directory (or a checkpoint file)."),
    out: Path = typer.Option(..., "--out", help="ONNX file to write; the card goes beside it."),
    test_data: Path | None = typer.Option(
        None, "--test-data", help="Held-out dataset for the card's metrics."
    ),
    test_labels: Labels = typer.Option(Labels.geometric, "--test-labels"),
    checkpoint: Which = typer.Option(Which.best, "--checkpoint", help="Which checkpoint."),
    max_test_profiles: int | None = typer.Option(None, "--max-test-profiles", min=1),
) -> None:
    """Export a trained run to ONNX and write its model card (with held-out metrics).

    Example: weldgroove export runs/tjoint-v1 --out src/weldgroove/models/tjoint-v1.onnx
    --test-data data/tjoint-test.h5
    """
    with user_errors():
        _need_train_extra("torch", "onnx", "onnxscript")
        from ..model.export import export_run

        if not run.exists():
            raise UserError(f"no run directory or checkpoint {run}")
        if out.suffix != ".onnx":
            raise UserError(f"--out must name a .onnx file, got {out}")
        try:
            card = export_run(
                run,
                out,
                test_data=test_data,
                test_labels=test_labels.value,
                which=checkpoint.value,
                command=_command_line(ctx),
                max_test_profiles=max_test_profiles,
            )
        except ValueError as exc:
            raise UserError(str(exc)) from exc
        typer.echo(f"wrote {out} ({card.onnx_bytes} bytes) and {out.with_suffix('.json')}")
        if card.metrics:
            _print_metrics(card.metrics)


def model_info(
    name: str = typer.Argument(..., help="Shipped model name (tjoint-v1) or path to NAME.onnx."),
    as_json: bool = typer.Option(False, "--json", help="Print the whole model card."),
) -> None:
    """Verify a model (hash, graph vs card) and print its card's key facts.

    Example: weldgroove model-info tjoint-v1
    """
    with user_errors():
        from ..model.card import card_summary
        from ..model.runtime import ModelError, OnnxGrooveModel

        try:
            model = OnnxGrooveModel.load(name, warmup=1)
        except ModelError as exc:
            raise UserError(str(exc)) from exc
        if as_json:
            typer.echo(json.dumps(model.card.model_dump(mode="json"), indent=2))
            return
        for key, value in card_summary(model.card).items():
            typer.echo(f"{key:>18}: {value}")
        if model.card.metrics:
            _print_metrics(model.card.metrics)


def _print_metrics(metrics: dict) -> None:
    from ..model.metrics import format_table

    typer.echo(f"held-out: {metrics.get('test_data', {}).get('path')} ({metrics.get('method')})")
    typer.echo(format_table(metrics))
    for name, sub in (metrics.get("subsets") or {}).items():
        if not sub.get("n"):
            continue  # the test set has no such profiles
        typer.echo(f"-- {name}")
        typer.echo(format_table(sub))


def _need_train_extra(*modules: str) -> None:
    """Training and export need the ``train`` extra; say how to install it, not a traceback."""
    import importlib

    missing = []
    for m in modules:
        try:
            importlib.import_module(m)
        except ImportError:
            missing.append(m)
    if missing:
        raise UserError(
            f"{', '.join(missing)} not installed: training and export need the train extra "
            "(pip install torch==2.13.0 first, then pip install 'weldgroove[train]'; in a "
            "checkout, pip install -e '.[train]')"
        )


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""
    app.command("train")(train)
    app.command("export")(export)
    app.command("model-info")(model_info)
