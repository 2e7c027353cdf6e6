"""``weldgroove bench``, ``demo`` and ``seam``: the paper's Section IV as commands, and the robot's seam path."""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from ..io.paths import output_target
from ._common import UserError, check_output_file, compile_note, user_errors
from ._extract import (
    _PARAMS_HELP,
    InputFormat,
    InputFormatOpt,
    InvalidValueOpt,
    ProfileUnits,
    SkipColumnsOpt,
    UnitsOpt,
    XPitchOpt,
    ZeroInvalidOpt,
    _read,
    load_params_option,
)


def _progress(disable: bool = False):  # -> rich.progress.Progress
    """The progress bar of the commands here: description, bar, done/total, elapsed time."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    return Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        disable=disable,
    )


def _simulate(
    out: Path,
    n: int,
    seed: int,
    workers: int,
    scan: str | None,
    label: str,
    distribution: str = "test",
    groove: str = "tjoint",
) -> Path:

    from ..simulate.config import load_config
    from ..simulate.generate import generate_dataset

    cfg = load_config(distribution, overrides={"groove": groove})
    with _progress() as bar:
        task = bar.add_task(label, total=n)
        return generate_dataset(
            cfg,
            out,
            n,
            seed=seed,
            workers=workers,
            scan=scan,
            overwrite=True,
            progress=lambda done, total: bar.update(task, completed=done),
        )


def _run_methods(profiles, methods, model, groove_type, seed):

    from ..evaluate.report import run_methods

    with _progress() as bar:
        tasks = {m: bar.add_task(f"extract ({m})", total=len(profiles)) for m in methods}
        return run_methods(
            profiles,
            methods,
            model=model,
            groove_type=groove_type,
            seed=seed,
            progress=lambda m, done, total: bar.update(tasks[m], completed=done),
        )


def bench(
    data: Path | None = typer.Option(
        None, "--data", help="Dataset to time on (default: simulate a test set)."
    ),
    n: int = typer.Option(300, "--n", min=1, help="Profiles (and CNN forward passes) to time."),
    model: str = typer.Option("tjoint-v1", "--model", help="Shipped model name or ONNX path."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated set and of RANSAC."),
    no_ransac: bool = typer.Option(False, "--no-ransac", help="Skip the (slow) RANSAC timing."),
    json_out: Path | None = typer.Option(None, "--json", help="Also write the results as JSON."),
) -> None:
    """Time CNN inference (batch 1, as the paper: 300 passes), correction, the whole extractor and
    RANSAC on the same profiles in one run, on one thread; print medians, p99 and ratios.

    Example: weldgroove bench --json bench.json
    """
    with user_errors():
        from ..evaluate.bench import format_bench, run_bench
        from ..io.dataset import DatasetError, load_dataset
        from ..model.runtime import ModelError

        if json_out is not None:  # before minutes of timing, not after
            check_output_file(json_out, data, "JSON", "--json")
            json_out.parent.mkdir(parents=True, exist_ok=True)
            if not os.access(json_out.parent, os.W_OK):
                raise UserError(f"--json {json_out}: cannot write into {json_out.parent}")
        with tempfile.TemporaryDirectory() as tmp:
            if data is None:  # profiles of the model's own groove type
                from ..model.runtime import OnnxGrooveModel

                try:
                    groove = OnnxGrooveModel.load(model, warmup=0).groove_type
                except ModelError as exc:
                    raise UserError(str(exc)) from None
                label = f"simulate {groove} test profiles"
                path = _simulate(Path(tmp) / "bench.h5", n, seed, 1, None, label, groove=groove)
            else:
                path = data
            try:
                ds = load_dataset(path)
            except DatasetError as exc:
                raise UserError(str(exc)) from None
        if len(ds.profiles) < n:
            typer.echo(
                f"note: {data} holds {len(ds.profiles)} profiles: the correction and the whole "
                f"extraction are timed on those, the network on {n} passes",
                err=True,
            )
        try:
            result = run_bench(
                ds.profiles[:n],
                model_name=model,
                n_cnn=n,
                n_profiles=min(n, len(ds.profiles)),
                ransac=not no_ransac,
                seed=seed,
                groove_type=ds.groove_type,
            )
        except ModelError as exc:
            raise UserError(str(exc)) from None
        typer.echo(format_bench(result))
        if json_out is not None:
            json_out.write_text(json.dumps(result, indent=2))
            typer.echo(f"wrote {json_out}")


def demo(
    out: Path = typer.Option(Path("weldgroove-demo"), "--out", "-o", help="Output folder."),
    n: int = typer.Option(
        650, "--n", min=12, help="Profiles around the joint (the paper's real set: ~650)."
    ),
    seed: int = typer.Option(2024, "--seed", help="Seed of the simulated joint and its noise."),
    workers: int = typer.Option(2, "--workers", "-w", min=1, help="Simulation worker processes."),
    model: str = typer.Option("tjoint-v1", "--model", help="Shipped model name or ONNX path."),
    no_ransac: bool = typer.Option(False, "--no-ransac", help="Skip the RANSAC comparison."),
) -> None:
    """The main job, no files needed: simulate a full scan around one T-joint, extract its feature
    points with the shipped model, print accuracy per section and timing against RANSAC, fit the
    seam path through them (seam.csv, as `weldgroove seam` makes it), and write the figures and a
    report.

    Example: weldgroove demo --out weldgroove-demo
    """
    with user_errors():
        from rich.console import Console
        from rich.table import Table

        from ..evaluate.bench import format_bench, run_bench
        from ..evaluate.report import write_report
        from ..io.dataset import load_dataset
        from ..model.runtime import ModelError, OnnxGrooveModel

        console = Console()
        t0 = time.perf_counter()
        out.mkdir(parents=True, exist_ok=True)
        try:
            net = OnnxGrooveModel.load(model)
        except ModelError as exc:
            raise UserError(str(exc)) from None
        if net.groove_type != "tjoint":
            raise UserError(f"the demo scans a T-joint; model {model!r} is for {net.groove_type!r}")
        path = _simulate(
            out / "joint_scan.h5", n, seed, workers, "full", "simulate joint scan (360°)"
        )
        ds = load_dataset(path)
        methods = ["cnn", "cnn-only"] + ([] if no_ransac else ["ransac"])
        compile_note()
        results = _run_methods(ds.profiles, methods, net, "tjoint", seed)
        typer.echo("timing the stages on 300 profiles …")
        b = run_bench(
            ds.profiles,
            model_name=model,
            n_cnn=300,
            n_profiles=min(300, len(ds.profiles)),
            ransac=not no_ransac,
            seed=seed,
        )
        metrics = write_report(
            out,
            ds,
            results,
            bench=b,
            title="weldgroove demo: one simulated T-joint",
            source=f"weldgroove demo --n {n} --seed {seed}",
        )

        m = metrics["methods"]
        table = Table(
            title="Inner-corner error per section (mean ± std, mm) against the simulated truth"
        )
        table.add_column("section")
        for k in m:
            table.add_column(k, justify="right")
        for j, sec in enumerate(m["cnn"]["sections"]):
            cells = []
            for k in m:
                s = m[k]["sections"][j]["inner"]
                cells.append(
                    "–" if s["mean_mm"] is None else f"{s['mean_mm']:.3f} ± {s['std_mm']:.3f}"
                )
            table.add_row(f"{sec['name']} ({sec['n_profiles']})", *cells)
        overall = []
        for k in m:
            v = m[k]
            overall.append(f"{v['inner']['mean_mm']:.3f} (all {v['all']['mean_mm']:.3f})")
        table.add_row("all sections (inner, all points)", *overall)
        console.print(table)
        counts = {k: {s: c for s, c in m[k]["status_counts"].items() if c} for k in m}
        typer.echo(f"statuses: {counts}")
        typer.echo(_demo_seam(ds, results["cnn"], out / "seam.csv"))
        typer.echo(format_bench(b))
        typer.echo(
            f"report: {out / 'report.md'}\nmetrics: {out / 'metrics.json'}\n"
            f"figures: {', '.join(sorted(p.name for p in out.glob('*.png')))}\n"
            f"data: {path}\ndone in {time.perf_counter() - t0:.0f} s"
        )


def _demo_seam(ds, results, out: Path) -> str:
    """The robot's seam path from the demo's CNN + correction results (as ``weldgroove seam``
    makes it), written to ``out``; one line on how far it is from the simulated truth."""
    import numpy as np

    from ..features import Status
    from ..seam import fit_seam, path_deviation, to_world

    use = np.array([r.status in (Status.OK, Status.LOW_CONFIDENCE) for r in results])
    pts = np.stack([r.points for r in results])
    try:
        path = fit_seam(to_world(pts, ds.pose), valid=use, closed=True)
    except ValueError as exc:
        return f"seam path: none ({exc})"
    _write_seam(path, out)
    dev = path_deviation(path, to_world(ds.features, ds.pose)[:, 2])
    return (
        f"seam path ({out}): {len(path.s)} stations over {path.s[-1]:.0f} mm from "
        f"{path.used.sum()} profiles; root centre against the simulated truth rms "
        f"{dev['rms_mm']:.3f} mm, max {dev['max_mm']:.3f} mm; longest stretch without a fitted "
        f"profile {path.max_gap_mm:.0f} mm"
    )


@dataclass(frozen=True, eq=False)
class _Scan:
    """One joint's scan as ``seam`` fits it.

    ``profiles`` (N, M, 2) float64 mm, NaN = invalid (the vendor conventions applied); ``pose``
    (N, 4, 4) T_world_sensor; ``meta`` the dataset's columns (none for a profile file); ``truth``
    (N, K, 2) true feature points, sensor frame, mm, or None; ``groove_type`` the dataset's, or
    None; ``fmt`` and ``units`` as read; ``poses_from`` where the poses came from."""

    profiles: Any
    pose: Any
    meta: dict
    truth: Any
    groove_type: str | None
    fmt: str
    units: str
    poses_from: str


def _read_scan(
    data: Path,
    poses: Path | None,
    fmt: str,
    x_pitch: float | None,
    zero_invalid: bool,
    units: str,
    invalid_values: tuple[float, ...] = (),
    skip_columns: int = 0,
) -> _Scan:
    """The scan of ``seam``: a dataset file (profiles with their poses), or a profile file that
    ``read_profiles`` reads with its poses from ``--poses``; ``--poses`` replaces a dataset's."""
    import numpy as np

    from ..io.importing import check_scan_order, read_poses
    from ..io.profiles import ProfileFileError

    if not data.exists():
        raise UserError(f"{data}: no such file")
    if data.is_dir():
        raise UserError(f"{data}: is a directory, not a scan file")
    is_h5 = fmt == "h5" or (fmt == "auto" and data.suffix.lower() in (".h5", ".hdf5"))
    if not is_h5 and poses is None:
        raise UserError(
            f"{data}: a profile file holds no scanner poses, and a seam path needs each "
            "profile's pose: give them with --poses POSES.npy (an (N, 4, 4) array of "
            "T_world_sensor, one per profile, in scan order), or pass a dataset file (.h5 with "
            'profiles and pose, DESIGN.md "Dataset files")'
        )
    try:
        if is_h5:
            from ..io.dataset import DatasetError, load_dataset

            try:
                ds = load_dataset(data)
            except DatasetError as exc:
                raise UserError(str(exc)) from None
            if len(ds) == 0:
                raise UserError(f"{data}: the dataset holds no profiles")
            # A dataset is mm with NaN for invalid points by its schema, as for extract.
            if skip_columns or x_pitch is not None:
                raise UserError(f"{data}: --x-pitch and --skip-columns are for a wide CSV")
            given = [
                name
                for name, on in (
                    ("--zero-invalid", zero_invalid),
                    ("--invalid-value", bool(invalid_values)),
                    (f"--units {units}", units not in ("auto", "mm")),
                )
                if on
            ]
            if given:
                raise UserError(
                    f"{data}: {given[0]} does not apply to an HDF5 dataset (always mm, NaN = "
                    "invalid); a scan in other conventions comes as a profile file with --poses"
                )
            profiles = np.asarray(ds.profiles, np.float64)
            truth = np.asarray(ds.features, np.float64)
            got = "mm"
            pose, poses_from = ds.pose, "the dataset"
            if poses is not None:
                pose, poses_from = read_poses(poses, len(ds)), f"{poses} (not the dataset's)"
            return _Scan(profiles, pose, ds.meta, truth, ds.groove_type, "h5", got, poses_from)
        ps = _read(data, fmt, x_pitch, skip_columns, zero_invalid, invalid_values, units)
        check_scan_order(ps.names, str(data))
        pose = read_poses(poses, len(ps))  # type: ignore[arg-type]
    except ProfileFileError as exc:
        raise UserError(str(exc)) from None
    return _Scan(ps.profiles, pose, {}, None, None, ps.fmt, ps.units, str(poses))


def _extract_scan(
    profiles, method: str, net, groove_type: str, mirror: bool, params=None, progress=True
) -> list:
    """Every profile's result (``make_extractor``), with a progress bar."""

    from ..extract import make_extractor

    if method.startswith("cnn"):
        compile_note()
    try:
        fx = make_extractor(
            method, model=net, groove_type=groove_type, mirror=mirror, seed=0, params=params
        )
    except ValueError as exc:
        raise UserError(str(exc).splitlines()[0]) from None
    results: list = []
    with _progress(disable=not progress) as bar:
        task = bar.add_task(f"extract ({method})", total=len(profiles))
        for lo in range(0, len(profiles), 64):
            results.extend(fx.batch(profiles[lo : lo + 64]))
            bar.update(task, completed=len(results))
    return results


def _status_reasons(results, unused) -> str:
    """Why profiles were not fitted: the count of each status, and the most common message of
    the unused profiles (messages told apart by their words, not their numbers), with one
    example."""
    import re
    from collections import Counter

    counts = Counter(r.status.value for r in results)
    text = "statuses " + ", ".join(f"{c} {s}" for s, c in counts.most_common())
    msgs = [r.message for r, u in zip(results, unused, strict=True) if u and r.message]
    if msgs:
        number = re.compile(r"(?<![A-Za-z])[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
        keys = [number.sub("#", m) for m in msgs]
        key, c = Counter(keys).most_common(1)[0]
        text += f"; most common message ({c} of {len(results)} profiles): {msgs[keys.index(key)]}"
    return text


def _closure(closed: bool | None, phi) -> tuple[bool, bool, str]:
    """Whether the path is a closed loop, whether that was the default, and why (for the
    summary line)."""
    import numpy as np

    if closed is not None:
        return closed, False, "--closed" if closed else "--open"
    if phi.size > 1:
        # The span of the scan's φ plus one step (a full scan of n profiles covers
        # 360° · (n − 1) / n of φ) reaches 350°.
        span = float(np.degrees(np.ptp(phi) + np.median(np.abs(np.diff(phi)))))
        if span >= 350:
            return True, True, f"φ in meta/phi_deg covers {span:.0f}°"
        return False, True, f"φ in meta/phi_deg covers {span:.0f}°, less than 350°"
    return False, True, "no φ (meta/phi_deg) tells whether the scan goes round the joint"


def seam(
    data: Path = typer.Argument(
        ...,
        help="The scan, in scan order: a dataset (.h5) with one pose per profile, or a profile "
        "file (CSV long or wide, .npy) with --poses.",
    ),
    out: Path = typer.Option(..., "--out", "-o", help="Seam path CSV."),
    poses: Path | None = typer.Option(
        None,
        "--poses",
        help="Scanner poses T_world_sensor, mm: an (N, 4, 4) .npy, one per profile in the file's "
        "order (needed for a profile file; replaces a dataset's).",
    ),
    method: str = typer.Option("cnn", "--method", help="cnn | cnn-only | ransac | derivative."),
    model: str = typer.Option("tjoint-v1", "--model", help="Shipped model name or ONNX path."),
    spacing: float = typer.Option(2.0, "--spacing", min=0.01, help="Path step along the seam, mm."),
    closed: bool | None = typer.Option(
        None,
        "--closed/--open",
        help="Closed loop (default: when the scan's φ, meta/phi_deg, covers ≥ 350°; a scan "
        "without φ, such as a profile file, is open unless --closed).",
    ),
    plot: Path | None = typer.Option(None, "--plot", help="Also draw the path (PNG)."),
    only_ok: bool = typer.Option(
        False,
        "--only-ok",
        help="Fit only profiles with status ok. Default: also low_confidence ones, whose points "
        "the robust fit keeps only where they agree with their neighbours.",
    ),
    max_gap: float | None = typer.Option(
        None,
        "--max-gap",
        min=0.0,
        help="Refuse (exit 2, nothing written) when the profiles it uses leave a longer stretch of "
        "the seam unmeasured, mm. Default: write the path; its column support_mm says how far "
        "each station is from a measured profile.",
    ),
    input_format: InputFormatOpt = InputFormat.auto,
    x_pitch: XPitchOpt = None,
    skip_columns: SkipColumnsOpt = 0,
    zero_invalid: ZeroInvalidOpt = False,
    invalid_value: InvalidValueOpt = None,
    units: UnitsOpt = ProfileUnits.auto,
    mirror: bool = typer.Option(
        False, "--mirror", help="Scanner mounted the other way round (brace on +x)."
    ),
    params: Path | None = typer.Option(None, "--params", help=_PARAMS_HELP),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
    groove_type: str | None = typer.Option(
        None,
        "--groove-type",
        help="Groove type of a profile file for ransac / derivative (default: the dataset's, "
        "else the model's, else tjoint).",
    ),
) -> None:
    """Turn a scan of a joint into the robot's seam path: extract every profile's feature points,
    map them to world coordinates through the poses, fit smooth curves, and write the root-centre
    path with its tangent, approach direction, groove width and depth, and per station the
    distance to the nearest profile the fit used, where the path is measured rather than bridged.

    The scan is a dataset file (.h5: profiles, pose, and meta/phi_deg to tell a closed loop), or
    a profile file as `weldgroove extract` reads it with --poses POSES.npy; --zero-invalid,
    --units and --mirror are extract's.

    Profiles with status ok and low_confidence are fitted (--only-ok: ok alone); the fit drops
    any profile whose points lie far from its neighbours' curve. On the demo joint the
    low_confidence ones (mostly an extrapolated P5 at the heel) cut the root-centre path's error
    from 1.5 to 0.05 mm RMS.

    Example: weldgroove seam out/joint.h5 --out seam.csv --plot seam.png
    """
    with user_errors():
        import numpy as np

        from ..features import Status
        from ..seam import fit_seam, path_deviation, to_world

        if not math.isfinite(spacing):
            raise UserError(f"--spacing must be a finite step in mm, got {spacing}")
        check_output_file(out, data, "seam path")
        if out.suffix.lower() != ".csv":
            raise UserError(f"--out {out}: the seam path is written as CSV; name a .csv file")
        check_output_file(out, poses, "seam path")
        settings = load_params_option(params)
        if settings is not None and not method.startswith("cnn"):
            raise UserError(
                f"--params sets the CNN methods' extractor; --method {method} has its own"
            )
        if plot is not None:
            if plot.suffix.lower() not in (".png", ".pdf", ".svg"):
                raise UserError(f"--plot {plot}: name a .png, .pdf or .svg file")
            check_output_file(plot, data, "image", "--plot")
        if method not in ("cnn", "cnn-only", "ransac", "derivative"):
            raise UserError(f"unknown --method {method!r}; use cnn, cnn-only, ransac or derivative")
        if groove_type is not None:
            from ..grooves import get_groove

            try:
                get_groove(groove_type)
            except ValueError as exc:
                raise UserError(f"--groove-type: {exc}") from None
        scan = _read_scan(
            data,
            poses,
            input_format.value,
            x_pitch,
            zero_invalid,
            units.value,
            tuple(invalid_value or ()),
            skip_columns,
        )
        n = len(scan.profiles)
        joints = np.unique(scan.meta["joint_id"]) if "joint_id" in scan.meta else []
        if len(joints) > 1:
            raise UserError(
                f"{data}: profiles of {len(joints)} joints (meta joint_id); a seam path is fitted "
                "to the scan of one joint (weldgroove simulate --scan full|sector)"
            )
        phi = np.radians(np.asarray(scan.meta.get("phi_deg", []), float))
        phi = np.unwrap(phi[np.isfinite(phi)])  # the scan's φ, radians, its known values
        steps = np.diff(phi)
        steps = steps[steps != 0]
        back = min(np.mean(steps > 0), np.mean(steps < 0)) if steps.size >= 8 else 0.0
        if back > 0.05:
            raise UserError(
                f"{data}: φ (meta phi_deg) runs against the scan's direction at {back:.0%} of the "
                "steps between profiles: the profiles are not in scan order"
            )
        fin = np.isfinite(scan.pose).all(axis=(1, 2))
        if fin.sum() > 1 and np.abs(scan.pose[fin] - scan.pose[fin][0]).max() < 1e-9:
            same = " (the identity)" if np.allclose(scan.pose[fin][0], np.eye(4)) else ""
            raise UserError(
                f"{data}: all {int(fin.sum())} profiles have the same pose{same}: no scan to "
                "follow; give each profile's pose T_world_sensor with --poses POSES.npy"
            )
        jumps = _order_jumps(scan.pose[fin, :3, 3])
        if jumps > 3.0:
            raise UserError(
                f"{data}: consecutive poses lie {jumps:.0f} times farther apart than each pose's "
                "nearest neighbour (median): the profiles are not in scan order (a seam path "
                "follows them in the order given)"
            )
        if scan.groove_type is not None and groove_type not in (None, scan.groove_type):
            raise UserError(f"{data}: a {scan.groove_type} dataset, --groove-type is {groove_type}")
        groove = scan.groove_type or groove_type
        net = None
        if method.startswith("cnn"):
            from ..model.runtime import ModelError, OnnxGrooveModel

            try:
                net = OnnxGrooveModel.load(model)
            except ModelError as exc:
                raise UserError(str(exc).splitlines()[0]) from None
            if groove is not None and net.groove_type != groove:
                what = "scan" if scan.groove_type is not None else "scan (--groove-type)"
                raise UserError(
                    f"{data}: a {groove} {what}, the model {model!r} is for {net.groove_type}"
                )
            groove = net.groove_type
        groove = groove or "tjoint"
        closed, default_closure, why = _closure(closed, phi)
        if plot is not None:
            plot.parent.mkdir(parents=True, exist_ok=True)
        read_as = {"mm": "mm", "m": "metres, scaled to mm", "um": "µm, scaled to mm"}.get(
            scan.units, scan.units
        )
        extras = (", z = 0 invalid" if zero_invalid else "") + (", mirrored" if mirror else "")
        typer.echo(
            f"{n} profiles from {data} ({scan.fmt}, {read_as}{extras}); poses: {scan.poses_from}",
            err=True,
        )
        if not zero_invalid:
            z = scan.profiles[..., 1]
            n_zero = int(np.count_nonzero(z == 0))
            if n_zero and n_zero >= 0.01 * np.count_nonzero(np.isfinite(z)):
                typer.echo(
                    f"note: {n_zero} points in {int(np.count_nonzero((z == 0).any(axis=1)))} "
                    "profiles have z = 0 exactly: if the scanner reports no reflection as z = 0 "
                    "(scanCONTROL), --zero-invalid marks them invalid",
                    err=True,
                )
        results = _extract_scan(scan.profiles, method, net, groove, mirror, settings, progress)
        pts = np.stack([r.points for r in results])
        ok = np.array([r.status is Status.OK for r in results])
        low = np.array([r.status is Status.LOW_CONFIDENCE for r in results])
        valid = ok if only_ok else ok | low
        fitted = "ok (--only-ok)" if only_ok else "ok or low_confidence"
        try:
            world = to_world(pts, scan.pose)
        except ValueError as exc:
            raise UserError(f"{data}: {exc}") from None
        usable = valid & np.isfinite(world).all(axis=(1, 2))
        if usable.sum() < 8:
            no_pose = int(np.count_nonzero(valid & ~fin))
            raise UserError(
                f"{data}: a seam path needs at least 8 usable profiles ({fitted}, with a pose), "
                f"got {int(usable.sum())} of {n}"
                + (f" ({no_pose} {fitted} without a finite pose)" if no_pose else "")
                + f"; {_status_reasons(results, ~usable)}"
            )
        no_pose = np.flatnonzero(valid & ~fin)
        if len(no_pose):
            first = ", ".join(str(i) for i in no_pose[:5]) + (" …" if len(no_pose) > 5 else "")
            typer.echo(
                f"note: {len(no_pose)} {fitted} profiles have a pose with NaN or infinite values "
                f"and are left out (rows {first})",
                err=True,
            )
        typer.echo(f"fitting the seam path to {int(usable.sum())} profiles …", err=True)
        try:
            path = fit_seam(world, valid=valid, closed=closed, spacing_mm=spacing)
        except ValueError as exc:
            reasons = f"; {_status_reasons(results, ~usable)}" if "usable" in str(exc) else ""
            raise UserError(f"{data}: {exc}{reasons}") from None
        if max_gap is not None and path.max_gap_mm > max_gap:
            raise UserError(
                f"{data}: the {path.used.sum()} profiles the fit used (of {n}) leave "
                f"{path.max_gap_mm:.0f} mm of the seam unmeasured, more than --max-gap "
                f"{max_gap:g} mm; nothing written"
            )
        _write_seam(path, out)
        if closed:
            kind = f"closed loop: {why}"
        else:
            kind = f"open path: {why}"
            if default_closure:
                step = path.s[-1] / max(int(path.used.sum()) - 1, 1)
                ends = float(np.linalg.norm(path.root[-1] - path.root[0]))
                if ends <= 3 * step and path.s[-1] > 20 * ends:
                    kind += (
                        f"; its ends lie {ends:.1f} mm apart, {ends / step:.1f} profile steps, "
                        "as a loop's would"
                    )
                kind += "; --closed fits a closed loop"
        n_ok = int(np.count_nonzero(path.used & ok))
        typer.echo(
            f"wrote {len(path.s)} stations over {path.s[-1]:.0f} mm ({kind}) "
            f"from {path.used.sum()} of {n} profiles ({n_ok} ok, "
            f"{path.used.sum() - n_ok} low_confidence) to {out}"
        )
        far = int(np.count_nonzero(path.support_mm > _FAR_MM))
        typer.echo(
            f"longest stretch without a used profile: {path.max_gap_mm:.0f} mm (bridged by the "
            f"spline); {far} of {len(path.s)} stations lie more than {_FAR_MM:g} mm from a used "
            "profile (column support_mm)"
        )
        if scan.truth is not None:
            truth = to_world(scan.truth, scan.pose)
            if np.isfinite(truth[:, 2]).all(axis=1).sum() >= n // 2:
                dev = path_deviation(path, truth[:, 2])
                typer.echo(
                    f"root-centre path vs the file's true points: rms {dev['rms_mm']:.3f} mm, "
                    f"p95 {dev['p95_mm']:.3f} mm, max {dev['max_mm']:.3f} mm"
                )
        if plot is not None:
            _plot_seam(path, plot)
            typer.echo(f"wrote {plot}")


def _order_jumps(origins) -> float:
    """Median over a scan's profiles of the step to the next sensor origin over the distance to
    the nearest other origin: about 1 in scan order (2 where a loop's steps are even), far more
    when the order is shuffled. 0 for fewer than 8 distinct origins."""
    import numpy as np
    from scipy.spatial import cKDTree

    t = np.asarray(origins, float)
    if len(t) < 8 or len(np.unique(t.round(6), axis=0)) < 8:
        return 0.0
    nn, _ = cKDTree(t).query(t, k=2)
    near = nn[:, 1]
    step = np.linalg.norm(np.diff(t, axis=0), axis=1)
    ok = (near[:-1] > 0) & (step > 0)
    if ok.sum() < 8:
        return 0.0
    return float(np.median(step[ok] / near[:-1][ok]))


#: Stations farther than this from a measured profile are counted in the seam summary, mm.
_FAR_MM = 10.0


def _write_seam(path, out: Path) -> None:
    """A SeamPath as CSV (the columns of ``SeamPath.as_table``)."""
    import numpy as np

    cols = path.as_table()
    out = output_target(out)  # a link's target; never a device or pipe (checked up front)
    out.parent.mkdir(parents=True, exist_ok=True)
    part = out.with_name(out.name + ".part")  # a complete file or none
    try:
        np.savetxt(
            part,
            np.column_stack(list(cols.values())),
            delimiter=",",
            header=",".join(cols),
            comments="",
            fmt="%.5f",
        )
        os.replace(part, out)
    finally:
        part.unlink(missing_ok=True)


def _plot_seam(path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    r = path.root
    ax.plot(*r.T, "-", color="tab:red", label="root centre P3 (fitted)")
    ax.plot(*path.points[:, 0].T, "-", color="0.5", lw=0.8, label="P1 / P5")
    ax.plot(*path.points[:, -1].T, "-", color="0.5", lw=0.8)
    step = max(len(r) // 40, 1)
    ax.quiver(
        *r[::step].T, *(-10 * path.approach[::step]).T, color="tab:blue", lw=0.6, label="torch axis"
    )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def register(app: typer.Typer) -> None:
    """Add ``bench``, ``demo`` and ``seam``."""
    app.command()(bench)
    app.command()(demo)
    app.command()(seam)
