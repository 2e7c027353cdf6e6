"""Training of the Table I network (the torchvision ``references/classification/train.py`` way).

Every argument lives in :class:`TrainArgs`; :func:`train` runs the loop: a seeded 10 % validation
split, on-the-fly augmentation, Adam, the learning rate halved every ``epochs / 6`` epochs (the
paper: every 200 of 1 200), the mean Euclidean distance in mm as the loss, a rich progress bar with
the training loss and the validation error, a CSV log, a checkpoint after every epoch and the best
one on validation kept. ``--resume`` continues from the run directory's last checkpoint.

Run directory layout::

    RUN_DIR/checkpoint.pt   last epoch: {model, optimizer, scheduler, epoch, args, encoding, …}
    RUN_DIR/best.pt         the epoch with the lowest validation error, same content
    RUN_DIR/log.csv         epoch, lr, train_loss_mm, val_mean_mm, val_inner_mm, seconds, best
    RUN_DIR/args.json       the arguments of the first start

Checkpoints hold only tensors and plain Python values, so they load with ``weights_only=True``.
Augmentation is seeded per (seed, epoch, batch), so a resumed run draws the same batches as an
uninterrupted one, with any number of loader workers.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .. import __version__
from .augment import AugmentConfig
from .augment import augment as augment_batch
from .data import LABEL_FIELDS, TrainingData, load_training_data, plain, source_files, split_parts
from .encoding import EncodingConfig, encode, encode_points
from .network import GrooveCNN

CHECKPOINT = "checkpoint.pt"
BEST = "best.pt"
LOG = "log.csv"
LOG_FIELDS = ("epoch", "lr", "train_loss_mm", "val_mean_mm", "val_inner_mm", "seconds", "best")


@dataclass
class TrainArgs:
    """All arguments of a training run (stored in every checkpoint).

    Parameters
    ----------
    data : str or list of str
        HDF5 dataset file (schema version 1), or several, trained on together (stacked in order;
        the validation split is drawn per file).
    out : str
        Run directory (created).
    epochs : int
        Number of epochs.
    labels : {"geometric", "derivative"}
        Label source.
    batch_size : int
        Profiles per batch.
    lr : float
        Initial learning rate of Adam.
    lr_step : int or None
        Halve the learning rate every this many epochs (default ``max(1, round(epochs / 6))``).
    seed : int
        Seed of the initial weights and the augmentation, and of the validation split unless
        ``split_seed`` says otherwise.
    split_seed : int, list of int, or None
        Seed of the validation split, or one per data file. Default, per file: the parent's split
        seed of that file when ``init_from`` names a run that read the same file whole (so that
        the validation profiles are ones the parent never trained on either), else ``seed``.
        Resolved before the run starts and saved with it.
    workers : int
        DataLoader worker processes that augment and encode batches (0: in the main process).
    threads : int
        torch intra-op threads.
    val_fraction : float
        Fraction of profiles held out for validation.
    max_profiles : int or None
        Use only the first this many profiles of each file.
    augment : bool
        Augment training batches on the fly.
    resume : bool
        Continue from ``out/checkpoint.pt``.
    init_from : str or None
        Start from the weights of another run (its ``best.pt``) or checkpoint file, with a fresh
        optimizer and learning-rate schedule (a warm restart); the parent's encoding is kept.
    command : str
        The command line that started the run (for the model card).
    resume_commands : list of str
        The command lines that continued it (``--resume``), in order.
    encoding, augmentation : dict
        :class:`EncodingConfig` and :class:`AugmentConfig` fields (defaults if empty).
    """

    data: str | list[str]
    out: str
    epochs: int
    labels: str = "geometric"
    batch_size: int = 256
    lr: float = 1e-3
    lr_step: int | None = None
    seed: int = 0
    workers: int = 0
    threads: int = 2
    val_fraction: float = 0.1
    max_profiles: int | None = None
    augment: bool = True
    resume: bool = False
    init_from: str | None = None
    split_seed: int | list[int] | None = None
    command: str = ""
    resume_commands: list[str] = field(default_factory=list)
    encoding: dict[str, Any] = field(default_factory=dict)
    augmentation: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.data, (list, tuple)):
            if not self.data:
                raise ValueError("data: no dataset file given")
            self.data = [str(d) for d in self.data] if len(self.data) > 1 else str(self.data[0])
        if isinstance(self.split_seed, (list, tuple)):
            seeds = [int(v) for v in self.split_seed]
            n_files = len(self.data) if isinstance(self.data, list) else 1
            if len(seeds) not in (1, n_files):
                raise ValueError(
                    f"split_seed: give one seed, or one per data file ({n_files}), got {seeds}"
                )
            self.split_seed = seeds if len(seeds) > 1 else seeds[0]
        if self.epochs < 1:
            raise ValueError(f"epochs must be at least 1, got {self.epochs}")
        if self.batch_size < 2:
            raise ValueError(f"batch_size must be at least 2 (BatchNorm), got {self.batch_size}")
        if not self.lr > 0:
            raise ValueError(f"lr must be positive, got {self.lr}")
        if self.labels not in LABEL_FIELDS:
            raise ValueError(f"labels must be one of {sorted(LABEL_FIELDS)}, got {self.labels!r}")
        if self.workers < 0 or self.threads < 1:
            raise ValueError(
                f"need workers >= 0 and threads >= 1, got {self.workers}, {self.threads}"
            )

    @property
    def step_size(self) -> int:
        return self.lr_step or max(1, round(self.epochs / 6))

    def encoding_config(self) -> EncodingConfig:
        return EncodingConfig.from_dict(self.encoding) if self.encoding else EncodingConfig()

    def augment_config(self) -> AugmentConfig:
        return AugmentConfig.from_dict(self.augmentation) if self.augmentation else AugmentConfig()


def euclidean_loss(pred: torch.Tensor, target: torch.Tensor, scale_mm: float) -> torch.Tensor:
    """Mean Euclidean distance between predicted and labelled points, in mm.

    ``pred`` and ``target`` are (B, 2K) in normalised units; the small constant under the root keeps
    the gradient finite at a perfect prediction.
    """
    d = (pred - target).reshape(len(pred), -1, 2)
    return scale_mm * torch.sqrt(d.square().sum(dim=2) + 1e-16).mean()


class AugmentedBatches(torch.utils.data.Dataset):
    """One epoch of augmented, encoded training batches; item ``b`` is batch ``b``.

    The batch's profiles come from a permutation seeded by (seed, epoch) and its augmentation from
    a generator seeded by (seed, epoch, b), so the content does not depend on the number of workers
    or on resuming. Profiles that the encoding rejects (too few valid points) are left out.
    """

    def __init__(
        self,
        data: TrainingData,
        indices: np.ndarray,
        batch_size: int,
        seed: int,
        epoch: int,
        encoding: EncodingConfig,
        augment: AugmentConfig | None,
    ) -> None:
        self.data = data
        self.batch_size = batch_size
        self.seed = seed
        self.epoch = epoch
        self.encoding = encoding
        self.augment = augment
        order = np.random.default_rng([seed, epoch, 1]).permutation(indices)
        # Whole batches only (the rest of the permutation is left for this epoch): a last batch of
        # a few profiles would give BatchNorm noisy statistics.
        n_batches = max(1, len(order) // batch_size)
        if len(order) >= batch_size:
            order = order[: n_batches * batch_size]
        self.batches = np.array_split(order, n_batches)

    def __len__(self) -> int:
        return len(self.batches)

    def __getitem__(self, b: int) -> tuple[torch.Tensor, torch.Tensor]:
        idx = np.sort(self.batches[b])
        p = self.data.profiles[idx]
        lab = self.data.labels[idx]
        if self.augment is not None:
            rng = np.random.default_rng([self.seed, self.epoch, 2, b])
            p, lab = augment_batch(p, lab, rng, self.augment)
        x, frames = encode(p, self.encoding)
        y = encode_points(lab, frames)
        ok = frames.ok
        return torch.from_numpy(x[ok]), torch.from_numpy(y[ok].astype(np.float32))


def train_one_epoch(
    model: nn.Module,
    loader: torch.utils.data.DataLoader,
    optimizer: torch.optim.Optimizer,
    scale_mm: float,
    on_batch: Callable[[float], None] | None = None,
) -> float:
    """One pass over ``loader``; returns the mean training loss, mm (weighted by batch size)."""
    model.train()
    total, count = 0.0, 0
    for x, y in loader:
        if len(x) < 2:
            continue
        loss = euclidean_loss(model(x), y, scale_mm)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        value = loss.item()
        total += value * len(x)
        count += len(x)
        if on_batch is not None:
            on_batch(value)
    return total / max(count, 1)


@torch.no_grad()
def predict_normalised(model: nn.Module, x: np.ndarray, batch_size: int = 1024) -> np.ndarray:
    """Run ``model`` in eval mode on encoded inputs (N, C, L); returns (N, 2K) float64."""
    model.eval()
    out = [
        model(torch.from_numpy(x[i : i + batch_size])).double().numpy()
        for i in range(0, len(x), batch_size)
    ]
    return np.concatenate(out) if out else np.zeros((0, 0))


def evaluate(
    model: nn.Module,
    x: np.ndarray,
    y: np.ndarray,
    scale_mm: float,
    inner: tuple[int, ...] = (1, 3),
) -> dict[str, float]:
    """Validation error on pre-encoded, un-augmented profiles.

    Parameters
    ----------
    model : nn.Module
        The network.
    x : ndarray, shape (N, C, L)
        Encoded inputs.
    y : ndarray, shape (N, 2K)
        Normalised targets.
    scale_mm : float
        The encoding's scale.
    inner : tuple of int
        Indices of the inner corners.

    Returns
    -------
    dict
        ``mean_mm`` (all points) and ``inner_mm`` (inner corners): mean Euclidean errors in mm.
    """
    pred = predict_normalised(model, x)
    err = scale_mm * np.linalg.norm((pred - y).reshape(len(y), -1, 2), axis=2)
    return {"mean_mm": float(err.mean()), "inner_mm": float(err[:, list(inner)].mean())}


def _save(obj: dict[str, Any], path: Path) -> None:
    """Write a checkpoint atomically (a half-written file never replaces a good one)."""
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint with ``weights_only=True`` (tensors and plain values only).

    Raises
    ------
    ValueError
        The file is not a checkpoint of this package (another file type, a damaged file).
    """
    path = Path(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch's own types for foreign or damaged files (UnpicklingError, …)
        raise ValueError(
            f"{path}: not a weldgroove training checkpoint ({type(exc).__name__})"
        ) from None
    if not isinstance(ckpt, dict) or not {"model", "num_points", "encoding"} <= set(ckpt):
        raise ValueError(f"{path}: not a weldgroove training checkpoint (no model state)")
    return ckpt


def build_model(ckpt: dict[str, Any]) -> GrooveCNN:
    """The network of a checkpoint, weights loaded, in eval mode."""
    model = GrooveCNN(num_points=int(ckpt["num_points"]))
    model.load_state_dict(ckpt["model"])
    return model.eval()


_READ_KEYS = ("n_profiles", "n_in_file_read", "labels")


def _same_read(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Two one-file ``TrainingData.source`` records: the same file (see :func:`_same_file`), read
    whole the same way (profile counts, label source)."""
    return _same_file(a, b) and all(a.get(k) == b.get(k) for k in _READ_KEYS)


def _same_file(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two one-file sources come from the same file, whatever part of it each read: the
    same contents (creation time and generator config) wherever it lies now, or, for sources
    without a creation time, the same resolved path."""
    if a.get("created") is not None and b.get("created") is not None:
        return a.get("created") == b.get("created") and a.get("config") == b.get("config")
    pa, pb = a.get("path"), b.get("path")
    if not isinstance(pa, str) or not isinstance(pb, str):
        return False
    return Path(pa).resolve() == Path(pb).resolve()


def _split_seeds(ckpt: dict[str, Any]) -> list[int]:
    """The validation split's seed of each data file of a checkpoint (runs before
    ``split_seed``: their seed)."""
    saved = ckpt["args"].get("split_seed")
    n = len(source_files(ckpt["data"]))
    if isinstance(saved, list):
        return [int(v) for v in saved]
    return [int(ckpt["args"]["seed"] if saved is None else saved)] * n


def split_ancestry(ckpt: dict[str, Any]) -> list[dict[str, Any]]:
    """Every data file a run and the runs it was initialised from trained on, nearest first:
    the file's source record with the ``split_seed`` and ``val_fraction`` of its split and the
    ``run`` that made it. Checkpoints from before this record give their own files only."""
    saved = ckpt.get("split_ancestry")
    if saved is not None:
        return [dict(a) for a in saved]
    frac = ckpt["args"].get("val_fraction")
    return [
        {**f, "split_seed": s, "val_fraction": frac, "run": ckpt["args"].get("out")}
        for f, s in zip(source_files(ckpt["data"]), _split_seeds(ckpt), strict=True)
    ]


def _default_split_seed(
    args: TrainArgs, parent: dict[str, Any] | None, source: dict[str, Any], console: Any
) -> int | list[int]:
    """The validation split's seed of each file when none was given: for a file that a run of
    the ``--init-from`` chain (the parent, its parent, …) read whole too, that run's split seed
    (so that this run validates on profiles no run of its chain trained on), else the run's own
    ``seed``; warns where part of the validation set may still be training profiles of the
    chain."""
    from rich.markup import escape

    files = source_files(source)
    if parent is None:
        return args.seed
    chain = split_ancestry(parent)
    seeds, kept, warnings = [], [], []
    for f in files:
        name = "" if len(files) == 1 else f" {f.get('path')}"
        whole = [a for a in chain if _same_read(a, f)]
        part = [a for a in chain if _same_file(a, f) and not _same_read(a, f)]
        seed = args.seed
        if whole:
            seed = int(whole[0]["split_seed"])
            kept.append(f"{f.get('path')} (split seed {seed})")
            others = sorted({int(a["split_seed"]) for a in whole} - {seed})
            if others:
                warnings.append(
                    f"runs of {args.init_from}'s chain split this file{name} with other seeds "
                    f"too ({', '.join(map(str, others))}): part of this run's validation set "
                    "was trained on"
                )
            fracs = {a.get("val_fraction") for a in whole} - {args.val_fraction}
            if fracs:
                warnings.append(
                    f"--val-fraction {args.val_fraction} differs from the chain's "
                    f"{', '.join(map(str, sorted(fracs, key=str)))}{name}: part of this run's "
                    "validation set may be profiles the chain trained on"
                )
        elif part:
            warnings.append(
                f"{part[0].get('run') or args.init_from} was trained on another part of this "
                f"file{name} ({part[0].get('n_profiles')} profiles, this run "
                f"{f.get('n_profiles')}): part of this run's validation set may be profiles "
                "the chain trained on"
            )
        seeds.append(seed)
    if kept and not warnings:
        where = "" if len(files) == 1 else " of " + ", ".join(kept)
        console.print(
            f"validation split of {args.init_from}'s chain kept{where}"
            + (f" (split seed {seeds[0]})" if len(files) == 1 else "")
            + ": this run validates on profiles no run of its chain trained on",
            soft_wrap=True,
            markup=False,
        )
    for w in warnings:
        console.print(f"[yellow]warning:[/] {escape(w)}", soft_wrap=True)
    return seeds[0] if len(seeds) == 1 else seeds


def train(
    args: TrainArgs,
    data: TrainingData | None = None,
    console: Any | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Train the network as ``args`` say; returns the last checkpoint's summary.

    Parameters
    ----------
    args : TrainArgs
        All arguments.
    data : TrainingData, optional
        Profiles already in memory (tests); default: read ``args.data``.
    console : rich.console.Console, optional
        Where the progress bar and messages go.
    progress : bool
        Show the rich progress bar.

    Returns
    -------
    dict
        ``epoch`` (last completed), ``best_epoch``, ``best_val_mm``, ``initial_val_mm`` (before
        the first epoch), ``history`` (the log rows), ``run_dir``, ``train_seconds``.
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = console or Console(stderr=True)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file; name a run directory")
    torch.set_num_threads(args.threads)

    ckpt_path = out / CHECKPOINT
    resume_ckpt = None
    if args.resume:
        if not ckpt_path.exists():
            raise FileNotFoundError(f"--resume: no checkpoint at {ckpt_path}")
        resume_ckpt = load_checkpoint(ckpt_path)
        saved = TrainArgs(**resume_ckpt["args"])
        # The run continues with its own arguments; only the epoch count may grow.
        saved.epochs = max(saved.epochs, args.epochs)
        saved.resume, saved.workers, saved.threads = True, args.workers, args.threads
        if args.command:
            saved.resume_commands = [*saved.resume_commands, args.command]
        args = saved
    elif ckpt_path.exists():
        raise FileExistsError(
            f"{out} already holds a run ({CHECKPOINT}); pass --resume to continue it "
            "or choose another --out"
        )

    parent = None
    if args.init_from and resume_ckpt is None:
        parent_path = Path(args.init_from)
        if parent_path.is_dir():
            parent_path = parent_path / BEST
        if not parent_path.exists():
            raise FileNotFoundError(f"--init-from: no checkpoint {parent_path}")
        parent = load_checkpoint(parent_path)
        if not args.encoding:
            args.encoding = dict(parent["encoding"])
    enc = args.encoding_config()
    aug = args.augment_config() if args.augment else None
    args.encoding, args.augmentation = enc.to_dict(), (aug or AugmentConfig()).to_dict()
    if data is None:
        data = load_training_data(args.data, args.labels, args.max_profiles)  # type: ignore[arg-type]
    if args.split_seed is None:
        args.split_seed = _default_split_seed(args, parent, data.source, console)
    parts = data.part_sizes
    seeds = args.split_seed if isinstance(args.split_seed, list) else [args.split_seed] * len(parts)
    if len(seeds) != len(parts):
        raise ValueError(
            f"--split-seed: {len(seeds)} seeds for {len(parts)} data files (give one, or one "
            "per file)"
        )
    train_idx, val_idx = split_parts(parts, args.val_fraction, seeds)
    from ..grooves import get_groove

    groove = get_groove(data.groove_type)
    inner = tuple(groove.inner)
    num_points = data.labels.shape[1]

    val_x, val_frames = encode(data.profiles[val_idx], enc)
    val_y = encode_points(data.labels[val_idx], val_frames)
    keep = val_frames.ok
    val_x, val_y = val_x[keep], val_y[keep]

    torch.manual_seed(args.seed)
    model = GrooveCNN(num_points=num_points)
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=args.step_size, gamma=0.5)
    start_epoch, best_val, best_epoch, elapsed, initial_val = 0, math.inf, -1, 0.0, math.nan
    history: list[dict[str, Any]] = []
    lineage = None
    if parent is not None:
        if int(parent["num_points"]) != num_points or parent["encoding"] != enc.to_dict():
            raise ValueError(
                f"--init-from {args.init_from}: its points / encoding differ from this run's"
            )
        model.load_state_dict(parent["model"])
        lineage = {
            "checkpoint": str(args.init_from),
            "command": parent["args"].get("command", ""),
            "epoch": int(parent["epoch"]),
            "best_val_mm": float(parent["best_val_mm"]),
            "train_seconds": float(parent.get("train_seconds", 0.0)),
            "data": parent["data"].get("path"),
            "parent": parent.get("parent"),
        }
    if resume_ckpt is not None:
        model.load_state_dict(resume_ckpt["model"])
        optimizer.load_state_dict(resume_ckpt["optimizer"])
        scheduler.load_state_dict(resume_ckpt["scheduler"])
        start_epoch = int(resume_ckpt["epoch"]) + 1
        if scheduler.step_size != args.step_size:
            # Resumed to more epochs: from here on the schedule of a run that long (the rate
            # halved every E/6 of the new E, or --lr-step), not the shorter run's faster halving.
            scheduler.step_size = args.step_size
            for group in optimizer.param_groups:
                group["lr"] = args.lr * 0.5 ** (start_epoch // args.step_size)
        best_val = float(resume_ckpt["best_val_mm"])
        best_epoch = int(resume_ckpt["best_epoch"])
        elapsed = float(resume_ckpt.get("train_seconds", 0.0))
        history = list(resume_ckpt.get("history", []))
        initial_val = float(resume_ckpt.get("initial_val_mm", math.nan))
        console.print(
            f"resuming {out} after epoch {start_epoch} (best {best_val:.3f} mm at epoch "
            f"{best_epoch + 1})",
            soft_wrap=True,
            markup=False,
        )
    else:
        initial_val = evaluate(model, val_x, val_y, enc.scale_mm, inner)["mean_mm"]
        console.print(
            f"{len(train_idx)} training, {len(val_idx)} validation profiles; validation error "
            f"before training: {initial_val:.3f} mm",
            soft_wrap=True,
        )
        out.mkdir(parents=True, exist_ok=True)  # only now: a rejected run leaves no folder
        (out / "args.json").write_text(json.dumps(asdict(args), indent=2) + "\n")
        with open(out / LOG, "w", newline="") as f:
            csv.writer(f).writerow(LOG_FIELDS)

    static = {
        "num_points": num_points,
        "groove_type": data.groove_type,
        "point_names": list(data.point_names),
        "inner": list(inner),
        "encoding": enc.to_dict(),
        "augmentation": aug.to_dict() if aug else None,
        "data": {**data.source, "n_train": len(train_idx), "n_val": len(val_idx)},
        "package_version": __version__,
        "torch_version": str(torch.__version__),
        "parent": lineage if resume_ckpt is None else resume_ckpt.get("parent"),
        "split_ancestry": (
            [
                {**f, "split_seed": sd, "val_fraction": args.val_fraction, "run": str(args.out)}
                for f, sd in zip(source_files(data.source), seeds, strict=True)
            ]
            + (split_ancestry(parent) if parent is not None else [])
            if resume_ckpt is None
            else resume_ckpt.get("split_ancestry")
        ),
    }
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    show_bar = progress and console.is_terminal
    with Progress(*columns, console=console, disable=not show_bar, transient=False) as bar:
        t_epochs = bar.add_task("epochs", total=args.epochs, completed=start_epoch, info="")
        t_batches = bar.add_task("batches", total=1, info="")
        for epoch in range(start_epoch, args.epochs):
            t0 = time.perf_counter()
            batches = AugmentedBatches(data, train_idx, args.batch_size, args.seed, epoch, enc, aug)
            loader = torch.utils.data.DataLoader(
                batches, batch_size=None, shuffle=False, num_workers=args.workers
            )
            bar.reset(t_batches, total=len(batches), info="")
            running: list[float] = []

            def on_batch(loss: float, _r: list[float] = running) -> None:
                _r.append(loss)
                bar.update(t_batches, advance=1, info=f"loss {np.mean(_r[-50:]):.3f} mm")

            lr = optimizer.param_groups[0]["lr"]
            train_loss = train_one_epoch(model, loader, optimizer, enc.scale_mm, on_batch)
            scheduler.step()
            val = evaluate(model, val_x, val_y, enc.scale_mm, inner)
            seconds = time.perf_counter() - t0
            elapsed += seconds
            is_best = val["mean_mm"] < best_val
            if is_best:
                best_val, best_epoch = val["mean_mm"], epoch
            row = {
                "epoch": epoch,
                "lr": lr,
                "train_loss_mm": round(train_loss, 5),
                "val_mean_mm": round(val["mean_mm"], 5),
                "val_inner_mm": round(val["inner_mm"], 5),
                "seconds": round(seconds, 2),
                "best": int(is_best),
            }
            history.append(row)
            with open(out / LOG, "a", newline="") as f:
                csv.writer(f).writerow([row[k] for k in LOG_FIELDS])
            ckpt = {
                **static,
                "model": model.state_dict(),
                "optimizer": optimizer.state_dict(),
                "scheduler": scheduler.state_dict(),
                "epoch": epoch,
                "args": plain(asdict(args)),
                "best_val_mm": best_val,
                "best_epoch": best_epoch,
                "initial_val_mm": initial_val,
                "val": val,
                "train_seconds": elapsed,
                "history": history,
            }
            _save(ckpt, ckpt_path)
            if is_best:
                _save(ckpt, out / BEST)
            info = (
                f"train {train_loss:.3f} mm · val {val['mean_mm']:.3f} mm "
                f"(inner {val['inner_mm']:.3f}) · best {best_val:.3f} @ {best_epoch + 1}"
            )
            bar.update(t_epochs, advance=1, info=info)
            if progress and not console.is_terminal:
                # A log file (nohup) gets one plain line per epoch instead of bar redraws.
                console.print(
                    f"epoch {epoch + 1}/{args.epochs} lr {lr:.2e} {info} · {seconds:.1f} s",
                    highlight=False,
                    soft_wrap=True,
                )
    return {
        "epoch": args.epochs - 1,
        "best_epoch": best_epoch,
        "best_val_mm": best_val,
        "initial_val_mm": initial_val,
        "history": history,
        "run_dir": str(out),
        "train_seconds": elapsed,
    }
