"""``weldgroove render``: photoreal datasets from the Blender backend (issue 6).

bpy is never imported here: the renders run in worker processes (``weldgroove.simulate.blender``).
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from ._common import UserError, check_output_file, user_errors


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--resolution must look like 640x480, got {text!r}") from None
    if w < 64 or h < 48:  # narrower images leave no column for the 640-point profile
        raise UserError(f"--resolution must be at least 64x48, got {text!r}")
    return w, h


def render(
    n: int = typer.Option(..., "--n", min=1, help="Number of scanner poses (frames)."),
    out: Path = typer.Option(..., "--out", help="Dataset file to write (HDF5, schema v1)."),
    samples: int = typer.Option(16, "--samples", min=1, help="Cycles samples per pixel."),
    workers: int = typer.Option(1, "--workers", min=1, help="Blender worker processes."),
    seed: int = typer.Option(
        0, "--seed", min=0, max=2**32 - 1, help="Seeds scenes, poses, looks and Cycles."
    ),
    resolution: str = typer.Option("640x480", "--resolution", help="Camera image size WxH."),
    keep_images: Path | None = typer.Option(
        None, "--keep-images", help="Keep every frame's render, ideal image and EXR here."
    ),
    points: str = typer.Option(
        "exr",
        "--points",
        help="Raw profile route: exr (the paper's Position-pass lookup) or triangulate "
        "(camera ray ∩ laser plane, as a real sensor).",
    ),
    distribution: str = typer.Option(
        "test", "--distribution", help="Simulator distribution (as weldgroove simulate)."
    ),
    config_file: Path | None = typer.Option(
        None, "--config", help="YAML merged over the distribution (as weldgroove simulate)."
    ),
    scan: str | None = typer.Option(
        None, "--scan", help="full|sector: scan one whole joint (as weldgroove simulate)."
    ),
    phi_start: float | None = typer.Option(None, "--phi-start", help="Sector start, degrees."),
    phi_end: float | None = typer.Option(None, "--phi-end", help="Sector end, degrees."),
    poses_per_scene: int | None = typer.Option(
        None, "--poses-per-scene", min=1, help="Override the config's poses per scene."
    ),
    threads: int = typer.Option(
        0, "--threads", min=0, help="Cycles threads per worker (0: cores / workers)."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file."),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
) -> None:
    """Render T-joint scans in Blender (Cycles) and write them as a dataset (backend 'blender').

    Per pose: a photoreal image, an ideal image and a position EXR, turned into a 640-point
    profile by the OpenCV stripe extraction. Scenes and poses are those of 'weldgroove simulate'
    with the same distribution, config and seed. Finished frames wait in OUT.parts/ until the
    file is written: after an interrupt, the same command resumes. Needs the 'blender' extra
    (docs/blender.md).

    Example: weldgroove render --n 200 --out data/blender-test.h5 --samples 16 --workers 2 --seed 1
    """
    with user_errors():
        from ..simulate.blender.job import RenderSettings
        from ..simulate.blender.pool import BlenderUnavailableError
        from ..simulate.blender.render import write_dataset

        w, h = _resolution(resolution)
        if scan not in (None, "full", "sector"):
            raise UserError(f"--scan must be full or sector, got {scan!r}")
        if points not in ("exr", "triangulate"):
            raise UserError(f"--points must be exr or triangulate, got {points!r}")
        if out.suffix not in (".h5", ".hdf5"):
            raise UserError(f"--out must be an .h5 file, got {out}")
        check_output_file(out, None, "dataset")  # before any frame is rendered, not after
        if out.exists() and not overwrite:
            raise UserError(f"{out} exists; pass --overwrite to replace it")
        out.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(out.parent, os.W_OK):
            raise UserError(f"--out {out}: cannot write into {out.parent}")
        from ..simulate.config import ConfigError, load_config

        over: dict = {"poses_per_scene": poses_per_scene} if poses_per_scene else {}
        if scan == "sector":
            if phi_start is None or phi_end is None:
                raise UserError("--scan sector needs --phi-start and --phi-end")
            over["scan"] = {"phi_start": phi_start, "phi_end": phi_end}
        elif phi_start is not None or phi_end is not None:
            raise UserError("--phi-start/--phi-end only apply with --scan sector")
        try:
            config = load_config(distribution, config_file, overrides=over)
        except ConfigError as exc:
            raise UserError(str(exc)) from None
        if config.groove != "tjoint":
            raise UserError(f"the Blender backend renders T-joints, the config has {config.groove}")
        n_threads = threads or max(1, (os.cpu_count() or 1) // workers)
        settings = RenderSettings(width=w, height=h, samples=samples, threads=n_threads)
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(
            TextColumn("rendering"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TextColumn("{task.fields[failed]} failed"),
            TimeRemainingColumn(),
            disable=not progress,
        )
        failed = 0

        def tick(fr) -> None:
            nonlocal failed
            if fr.profiles is None:
                failed += 1
                name = f"scene {fr.plan.index} pose {fr.pose_index}"
                typer.echo(f"warning: {name} failed and is left out: {fr.error}", err=True)
            bar.update(task, advance=1, failed=failed)

        parts = out.with_name(out.name + ".parts")
        try:
            with bar:
                task = bar.add_task("render", total=n, failed=0)
                res = write_dataset(
                    out,
                    n,
                    config,
                    settings,
                    workers,
                    seed,
                    points=points,
                    keep_images=keep_images,
                    on_frame=tick,
                    scan=scan,
                    overwrite_parts=overwrite,
                    on_resume=lambda k: bar.update(task, advance=k),
                )
        except KeyboardInterrupt:
            kept = len(list(parts.glob("s*_p*.npz"))) if parts.exists() else 0
            typer.echo(
                f"interrupted: nothing written to {out}; {kept} finished frames are kept in "
                f"{parts}, and the same command resumes from them",
                err=True,
            )
            raise SystemExit(130) from None
        except BlenderUnavailableError as exc:
            raise UserError(str(exc)) from None
        except ValueError as exc:  # a scan plan that cannot be made (a sector of no width)
            raise UserError(str(exc)) from None
        except RuntimeError as exc:  # every frame failed: nothing to write
            raise UserError(f"{exc}; nothing written (each frame's reason is above)") from None
        again = f", {res['resumed']} of them from an earlier run" if res["resumed"] else ""
        typer.echo(
            f"wrote {res['written']} profiles to {out} ({res['failed']} frames failed{again})"
        )


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""
    app.command()(render)
