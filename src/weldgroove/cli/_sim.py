"""Simulator commands: ``simulate``, ``show``, ``info`` (heavy imports inside the functions)."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from ._common import UserError, check_output_file, user_errors


class _Groove(str, Enum):
    tjoint = "tjoint"
    vgroove = "vgroove"


class _Scan(str, Enum):
    full = "full"
    sector = "sector"


def simulate(
    out: Path = typer.Option(..., "--out", "-o", help="Output dataset file (.h5)."),
    n: int = typer.Option(1000, "--n", min=1, max=10_000_000, help="Number of profiles."),
    groove: _Groove = typer.Option(_Groove.tjoint, "--groove", help="Groove type."),
    workers: int = typer.Option(1, "--workers", "-w", min=1, help="Worker processes."),
    seed: int = typer.Option(
        0, "--seed", min=0, max=2**32 - 1, help="Random seed (same seed, same data)."
    ),
    distribution: str = typer.Option(
        "train", "--distribution", help="train | test (configs/*.yaml)."
    ),
    config: str | None = typer.Option(
        None,
        "--config",
        help="YAML merged over the distribution: a file, or a shipped one by name (matte, robust, wide).",
    ),
    preset: str | None = typer.Option(
        None, "--preset", help="Noise preset, e.g. heavy-reflection."
    ),
    scan: _Scan | None = typer.Option(
        None,
        "--scan",
        help="Scan one whole joint (full) or a sector of it instead of random scenes.",
    ),
    phi_start: float | None = typer.Option(None, "--phi-start", help="Sector start, degrees."),
    phi_end: float | None = typer.Option(None, "--phi-end", help="Sector end, degrees."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file."),
    keep_parts: bool = typer.Option(False, "--keep-parts", help="Keep the shard folder."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
) -> None:
    """Simulate laser line scans of weld grooves into an HDF5 dataset.

    Example: weldgroove simulate --groove tjoint --n 2000 --out data/train.h5 --workers 2 --seed 1

    A whole joint as the demo scans it: weldgroove simulate --scan full --n 650 --distribution test
    --out out/joint.h5
    """
    with user_errors():
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        from ..simulate.config import ConfigError, load_config
        from ..simulate.generate import GenerationError, generate_dataset

        overrides: dict = {"groove": groove.value}
        if scan is _Scan.sector:
            if phi_start is None or phi_end is None:
                raise UserError("--scan sector needs --phi-start and --phi-end")
            overrides["scan"] = {"phi_start": phi_start, "phi_end": phi_end}
        elif phi_start is not None or phi_end is not None:
            raise UserError("--phi-start/--phi-end only apply with --scan sector")
        if scan is not None and groove is not _Groove.tjoint:
            raise UserError("--scan plans are defined for --groove tjoint")
        try:
            cfg = load_config(distribution, config, preset, overrides)
        except ConfigError as exc:
            raise UserError(str(exc)) from None
        if out.suffix.lower() not in (".h5", ".hdf5"):
            raise UserError(f"--out {out}: a dataset is an HDF5 file; name a .h5 file")
        check_output_file(out, None, "dataset")
        before = out.stat().st_mtime_ns if out.exists() else None
        with Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            disable=not progress,
        ) as bar:
            task = bar.add_task(f"simulate {out.name}", total=n)

            def cb(done: int, total: int) -> None:
                bar.update(task, completed=done)

            try:
                path = generate_dataset(
                    cfg,
                    out,
                    n,
                    seed=seed,
                    workers=workers,
                    scan=scan.value if scan else None,
                    progress=cb,
                    keep_parts=keep_parts,
                    overwrite=overwrite,
                )
            except (GenerationError, ValueError) as exc:
                raise UserError(str(exc)) from None
        if before is not None and path.stat().st_mtime_ns == before:
            typer.echo(f"{path} is up to date (same arguments); --overwrite regenerates it")
        else:
            typer.echo(f"wrote {n} profiles to {path}")


def _load(path: Path, indices=None):
    from ..io.dataset import DatasetError, load_dataset

    try:
        return load_dataset(path, indices)
    except DatasetError as exc:
        raise UserError(str(exc)) from None


def show(
    file: Path = typer.Argument(..., help="Dataset file (.h5)."),
    index: int = typer.Option(0, "--index", "-i", help="Row to plot."),
    out: Path = typer.Option(..., "--out", "-o", help="Figure file (.png, .pdf, .svg)."),
) -> None:
    """Plot one profile: raw points, ideal profile and feature points, equal axes.

    Example: weldgroove show data/train.h5 --index 3 --out fig.png
    """
    with user_errors():
        import matplotlib

        matplotlib.use("Agg")
        from ..io.dataset import read_attrs
        from ..simulate.figures import plot_profile

        try:
            n = read_attrs(file)["n"]
        except ValueError as exc:
            raise UserError(str(exc)) from None
        if not -n <= index < n:
            raise UserError(f"--index {index} out of range: {file} has {n} rows")
        ds = _load(file, [index])
        fig = plot_profile(ds, 0)
        if out.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise UserError(f"--out {out}: name a .png, .pdf or .svg file")
        check_output_file(out, file, "image")
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=150, bbox_inches="tight")
        typer.echo(f"wrote {out}")


def info(file: Path = typer.Argument(..., help="Dataset file (.h5).")) -> None:
    """Summarise a dataset file: schema, groove, scanner, size, metadata ranges, label agreement."""
    with user_errors():
        import numpy as np

        ds = _load(file)
        a = ds.attrs
        cfg = a.get("config", {})
        gen = cfg.get("generator", {})
        typer.echo(
            f"{file}: schema v{a['schema_version']}, {len(ds)} profiles x {ds.profiles.shape[1]} points"
        )
        typer.echo(f"groove {ds.groove_type} ({', '.join(ds.point_names)}); scanner {ds.spec.name}")
        if len(ds) == 0:
            typer.echo("no profiles: nothing else to summarise")
            return
        if cfg.get("source") == "weldgroove import":
            typer.echo(
                f"created {a.get('created')} by weldgroove {a.get('version')}; imported from "
                f"{cfg.get('profiles')} ({cfg.get('profile_units')}) with the labels of "
                f"{cfg.get('labels')} ({cfg.get('label_units')})"
                + ("; poses given" if cfg.get("poses") else "; no poses (identity)")
                + ("; mirrored" if cfg.get("mirror") else "")
            )
        else:
            typer.echo(
                f"created {a.get('created')} by weldgroove {a.get('version')}; distribution "
                f"{gen.get('distribution', '?')}, seed {cfg.get('seed', '?')}, mode "
                f"{cfg.get('mode', '?')}, backend {cfg.get('backend', gen.get('backend', '?'))}"
            )
        valid = np.isfinite(ds.profiles[..., 0]).mean()
        typer.echo(f"valid points {100 * valid:.1f} %")
        for k in (
            "phi_deg",
            "psi_deg",
            "root_width",
            "groove_angle",
            "n_ghost",
            "n_spike",
            "saturated",
        ):
            if k in ds.meta:
                v = ds.meta[k].astype(float)
                typer.echo(
                    f"  {k:13s} min {np.nanmin(v):9.2f}  mean {np.nanmean(v):9.2f}  max {np.nanmax(v):9.2f}"
                )
        if "section" in ds.meta:
            counts = np.bincount(ds.meta["section"].astype(int), minlength=6)
            typer.echo(f"  sections     {counts.tolist()}")
        if "joint_id" in ds.meta:
            typer.echo(f"  joints       {len(np.unique(ds.meta['joint_id']))}")
        if ds.features_derivative is not None:
            d = np.linalg.norm(ds.features_derivative - ds.features, axis=2)
            typer.echo(
                "  derivative labels vs geometric truth, mean / p95 mm: "
                + ", ".join(
                    f"{p} {np.nanmean(d[:, k]):.3f}/{np.nanpercentile(d[:, k], 95) if np.isfinite(d[:, k]).any() else float('nan'):.3f}"
                    for k, p in enumerate(ds.point_names)
                )
            )


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""
    app.command("simulate")(simulate)
    app.command("show")(show)
    app.command("info")(info)
