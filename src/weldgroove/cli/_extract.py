"""``weldgroove extract`` (profile file → feature file) and ``weldgroove evaluate`` (dataset file →
metrics.json), issue 4. Heavy imports happen inside the commands."""

from __future__ import annotations

import json
import math
import time
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ._common import (
    UserError,
    check_output_dir,
    check_output_file,
    compile_note,
    say,
    user_errors,
)


class InputFormat(str, Enum):
    auto = "auto"
    csv_long = "csv-long"
    csv_wide = "csv-wide"
    npy = "npy"
    h5 = "h5"


class OutputFormat(str, Enum):
    auto = "auto"
    csv = "csv"
    jsonl = "jsonl"
    json = "json"


class ProfileUnits(str, Enum):
    """Units of a profile or label file's coordinates."""

    auto = "auto"
    mm = "mm"
    m = "m"
    um = "um"


class Method(str, Enum):
    cnn = "cnn"
    cnn_only = "cnn-only"
    ransac = "ransac"
    ransac_conventional = "ransac-conventional"
    derivative = "derivative"


class EvalMethod(str, Enum):
    cnn = "cnn"
    cnn_only = "cnn-only"
    ransac = "ransac"
    ransac_conventional = "ransac-conventional"
    derivative = "derivative"
    all = "all"


_CHUNK = 256
_FEATURE_SUFFIXES = (".csv", ".txt", ".tsv", ".json", ".jsonl", ".ndjson")


_PARAMS_HELP = (
    "YAML file of extractor settings to change (ExtractorParams fields, correction: {...}), "
    "e.g. max_apex_gap_mm: 4.0; the CNN methods only."
)


def load_params_option(path: Path | None):  # -> ExtractorParams | None
    """The ``--params FILE.yaml`` option's settings; a bad file is a one-line UserError."""
    if path is None:
        return None
    from ..extract import load_params

    try:
        return load_params(path)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _build(method: str, model: str, groove_type: str, mirror: bool, params=None):  # -> extractor
    from ..extract import make_extractor
    from ..model.runtime import ModelError

    if method in ("cnn", "cnn-only"):
        compile_note()
    try:
        return make_extractor(
            method, model=model, groove_type=groove_type, mirror=mirror, params=params
        )
    except ModelError as exc:
        raise UserError(str(exc).splitlines()[0]) from None
    except ValueError as exc:
        raise UserError(str(exc).splitlines()[0]) from None


def _run(extractor, profiles, label: str, console) -> tuple[list, float]:
    """Run an extractor over profiles in chunks with a progress bar; (results, wall seconds)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    results = []
    t0 = time.perf_counter()
    with Progress(
        TextColumn(f"[bold]{label}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    ) as bar:
        task = bar.add_task(label, total=len(profiles))
        for i in range(0, len(profiles), _CHUNK):
            chunk = profiles[i : i + _CHUNK]
            results.extend(extractor.batch(chunk))
            bar.advance(task, len(chunk))
    return results, time.perf_counter() - t0


def _median_ms(results) -> float:
    import numpy as np

    t = [r.timings_ms.get("total", math.nan) for r in results]
    t = np.asarray(t, dtype=float)
    t = t[np.isfinite(t)]
    return float(np.median(t)) if t.size else math.nan


def _summary(results, console, title: str) -> None:
    from rich.table import Table

    from ..evaluate.metrics import status_counts

    counts = status_counts([r.status for r in results])
    table = Table(title=title)
    table.add_column("status")
    table.add_column("profiles", justify="right")
    table.add_column("share", justify="right")
    n = max(len(results), 1)
    for s, c in counts.items():
        table.add_row(s, str(c), f"{c / n:.1%}")
    console.print(table)
    console.print(f"median time per profile: {_median_ms(results):.3f} ms")
    for hint, option in (("in metres?", "--units m"), ("in µm?", "--units um")):
        k = sum(hint in r.message for r in results)
        if k > len(results) / 2:
            console.print(
                f"note: {k} of {len(results)} profiles look like coordinates {hint[:-1]}; the "
                f"extractor takes mm: read the file with {option}"
            )


def _mirror_hint(fx, profiles, results, mirror: bool, n_try: int = 20) -> str:
    """A note when almost no profile is ok (≤ 2 %) but a fifth or more of a sample would be, read
    the other way round (brace on +x: a scanner mounted the other way round), else ''."""
    import numpy as np

    from ..extract import FeatureExtractor
    from ..features import Status

    if not isinstance(fx, FeatureExtractor) or len(results) < 10:
        return ""
    ok = sum(r.status is Status.OK for r in results)
    if ok > 0.02 * len(results):
        return ""
    other = FeatureExtractor(model=fx.model, method=fx.method, mirror=not mirror, params=fx.params)
    idx = np.linspace(0, len(profiles) - 1, min(n_try, len(profiles))).astype(int)
    ok_other = sum(other(profiles[i]).status is Status.OK for i in idx)
    if ok_other < max(3, 0.2 * len(idx)):
        return ""
    flag = "without --mirror" if mirror else "with --mirror"
    return (
        f"note: {ok} of {len(results)} profiles are ok, but {ok_other} of {len(idx)} tried are "
        f"ok {flag} (read the other way round: the brace on the other side); a scanner mounted "
        "the other way round?"
    )


def _plot(profiles, results, names, out_dir: Path, limit: int, max_abs: float = 1.0e4) -> int:
    """Draw the first ``limit`` profiles: the points the extractor took as valid (finite and
    within ±``max_abs``, its ``max_abs_mm``), noise, the initial estimate, the feature points and
    the status with its reason (wrapped to the figure's width)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir.mkdir(parents=True, exist_ok=True)
    done = 0
    taken: set[str] = set()
    for i, (p, r, name) in enumerate(zip(profiles, results, names, strict=True)):
        if done >= limit:
            break
        fig, ax = plt.subplots(figsize=(7, 4))
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(p).all(axis=1) & (np.abs(p) <= max_abs).all(axis=1)
        noise = np.asarray(r.noise_mask, bool)
        noise = noise & ok if noise.shape == ok.shape else np.zeros_like(ok)
        ax.plot(p[ok & ~noise, 0], p[ok & ~noise, 1], ".", ms=2, color="0.2", label="profile")
        if noise.any():
            ax.plot(p[noise, 0], p[noise, 1], ".", ms=3, color="0.65", label="noise")
        if r.initial is not None and np.isfinite(r.initial).all():
            ax.plot(*r.initial.T, "o", mfc="none", color="tab:blue", label="initial estimate")
        if np.isfinite(r.points).all():
            ax.plot(*r.points.T, "x", color="tab:red", ms=8, label="feature points")
        ax.invert_yaxis()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        title = f"profile {name}: {r.status.value}" + (f" — {r.message}" if r.message else "")
        ax.set_title(textwrap.fill(title, 100), fontsize=8)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(name))
        if safe in taken:  # ids "a/b" and "a_b" would share a file name
            safe = f"{safe}_row{i}"
        taken.add(safe)
        fig.savefig(out_dir / f"profile_{safe}.png", dpi=110)
        plt.close(fig)
        done += 1
    return done


_X_PITCH_HELP = (
    "Wide CSV: column pitch, mm; negative when x falls along the columns. The z values must lie "
    "on a uniform x grid centred on the optical axis (vendor-resampled); raw columns of a "
    "fan-geometry scanner need their own x (a long CSV, or an x row)."
)
_SKIP_HELP = "Wide CSV: leading columns that hold no z values (timestamp, encoder)."
_INVALID_HELP = "z equal to this value marks an invalid point (repeat for several), e.g. -999.9999."
# The profile-reading options, shared by extract, import and seam.
InputFormatOpt = Annotated[
    InputFormat, typer.Option("--input-format", help="Format of the input (auto: by its name).")
]
XPitchOpt = Annotated[float | None, typer.Option("--x-pitch", help=_X_PITCH_HELP)]
SkipColumnsOpt = Annotated[int, typer.Option("--skip-columns", min=0, help=_SKIP_HELP)]
ZeroInvalidOpt = Annotated[
    bool, typer.Option("--zero-invalid", help="z = 0 marks an invalid point (scanCONTROL).")
]
InvalidValueOpt = Annotated[list[float] | None, typer.Option("--invalid-value", help=_INVALID_HELP)]
UnitsOpt = Annotated[
    ProfileUnits,
    typer.Option(
        "--units", help="Units of the profiles (auto: metres when every |value| < 1.5; see docs)."
    ),
]
_MIRROR_HELP = (
    "Scanner mounted the other way round (brace on +x). Not for a file whose columns run from +x "
    "to -x: give that a negative --x-pitch."
)


def _read(
    input: Path,
    input_format: str,
    x_pitch: float | None,
    skip_columns: int,
    zero_invalid: bool,
    invalid_value: list[float] | tuple[float, ...] | None,
    units: str,
):  # -> ProfileSet
    """read_profiles with the CLI's options (their values); its notes printed, one line each."""
    from ..io.profiles import ProfileFileError, read_profiles

    bad = [v for v in invalid_value or () if not math.isfinite(v)]
    if bad:
        raise UserError(f"--invalid-value must be a finite number, got {bad[0]}")
    try:
        ps = read_profiles(
            input,
            fmt=input_format,
            x_pitch=x_pitch,
            zero_invalid=zero_invalid,
            units=units,
            invalid_values=tuple(invalid_value or ()),
            skip_columns=skip_columns,
        )
    except ProfileFileError as exc:
        raise UserError(str(exc)) from None
    for note in ps.notes:
        typer.echo(f"note: {input}: {note}", err=True)
    return ps


def extract(
    input: Path = typer.Argument(..., help="Profile file: CSV (long or wide), .npy or .h5."),
    out: Path = typer.Option(
        ...,
        "--out",
        help="Feature file to write: CSV, JSON lines (.jsonl) or a JSON array (.json).",
    ),
    model: str = typer.Option("tjoint-v1", "--model", help="Shipped model name or NAME.onnx path."),
    method: Method = typer.Option(Method.cnn, "--method", help="Extraction method."),
    plot: Path | None = typer.Option(None, "--plot", help="Directory for per-profile plots."),
    plot_limit: int = typer.Option(50, "--plot-limit", min=0, help="Plot at most this many."),
    fmt: OutputFormat = typer.Option(OutputFormat.auto, "--format", help="Output format."),
    input_format: InputFormatOpt = InputFormat.auto,
    x_pitch: XPitchOpt = None,
    skip_columns: SkipColumnsOpt = 0,
    zero_invalid: ZeroInvalidOpt = False,
    invalid_value: InvalidValueOpt = None,
    units: UnitsOpt = ProfileUnits.auto,
    mirror: bool = typer.Option(False, "--mirror", help=_MIRROR_HELP),
    groove_type: str | None = typer.Option(
        None,
        "--groove-type",
        help="tjoint or vgroove, for the baselines (default: the dataset's, else tjoint); the CNN "
        "methods take the model's, and refuse another.",
    ),
    params: Path | None = typer.Option(None, "--params", help=_PARAMS_HELP),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
) -> None:
    """Find the feature points of every profile in a file.

    Example: weldgroove extract scans.csv --out features.csv --model tjoint-v1 --plot plots/
    """
    with user_errors():
        from rich.console import Console

        from ..io.profiles import write_features

        console = Console(stderr=True, quiet=not progress)
        settings = load_params_option(params)
        check_output_file(out, input, "features")
        if fmt.value == "auto" and out.suffix.lower() not in _FEATURE_SUFFIXES:
            raise UserError(
                f"--out {out}: cannot tell the feature format from the suffix "
                f"{out.suffix or '(none)'!r}; name a .csv, .jsonl or .json file, or give --format"
            )
        if plot is not None:
            check_output_dir(plot, "--plot")
        ps = _read(
            input,
            input_format.value,
            x_pitch,
            skip_columns,
            zero_invalid,
            invalid_value,
            units.value,
        )
        if settings is not None and method.value not in ("cnn", "cnn-only"):
            raise UserError(
                f"--params sets the CNN methods' extractor; --method {method.value} has its own"
            )
        from ..grooves import GROOVES

        if groove_type is not None and groove_type not in GROOVES:
            raise UserError(f"--groove-type {groove_type!r}: choose one of {', '.join(GROOVES)}")
        fx = _build(
            method.value, model, groove_type or ps.groove_type or "tjoint", mirror, settings
        )
        fx_groove = getattr(getattr(fx, "groove", None), "name", None)
        if groove_type is not None and fx_groove is not None and groove_type != fx_groove:
            raise UserError(
                f"--groove-type {groove_type}: the model {model!r} is for {fx_groove} (give "
                "--model for the groove, e.g. vgroove-v1)"
            )
        if ps.groove_type is not None and fx_groove is not None and ps.groove_type != fx_groove:
            what = (
                f"the model {model!r} is for {fx_groove}"
                if method.value in ("cnn", "cnn-only")
                else f"--groove-type is {fx_groove}"
            )
            raise UserError(f"{input}: a {ps.groove_type} dataset, {what}")
        out.parent.mkdir(parents=True, exist_ok=True)  # once the input has been read
        results, wall = _run(fx, ps.profiles, f"extract ({method.value})", console)
        try:
            write_features(out, results, ps.names, fmt=fmt.value)
        except OSError as exc:
            raise UserError(f"{out}: cannot write ({exc.strerror or exc})") from None
        say(f"{len(results)} profiles from {input} ({ps.fmt}, {ps.units}) → {out} in {wall:.2f} s")
        _summary(results, Console(stderr=True), f"weldgroove extract --method {method.value}")
        hint = _mirror_hint(fx, ps.profiles, results, mirror)
        if hint:
            say(hint)
        if plot is not None:
            max_abs = getattr(getattr(fx, "params", None), "max_abs_mm", 1.0e4)
            n = _plot(ps.profiles, results, ps.names, plot, plot_limit, float(max_abs))
            say(f"{n} plots in {plot}")


def evaluate(
    data: Path = typer.Argument(..., help="Dataset file (HDF5, schema v1) with ground truth."),
    out: Path = typer.Option(..., "--out", help="Directory for metrics.json and per-method CSVs."),
    method: list[EvalMethod] = typer.Option(
        [EvalMethod.cnn], "--method", help="Method (repeat the option for several), or all."
    ),
    model: str = typer.Option("tjoint-v1", "--model", help="Shipped model name or NAME.onnx path."),
    limit: int | None = typer.Option(None, "--limit", min=1, help="Evaluate the first N profiles."),
    wrong_mm: float = typer.Option(2.0, "--wrong-mm", help="Error of a wrong 'ok', mm."),
    params: Path | None = typer.Option(None, "--params", help=_PARAMS_HELP),
    report: bool = typer.Option(
        True, "--report/--no-report", help="Also write figures and report.md (the paper's Sec. IV)."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
) -> None:
    """Compare methods against a dataset's ground-truth feature points; write DIR/metrics.json,
    per-method feature CSVs and (by default) the report: accuracy per section of a joint scan,
    error against noise level, the paper's Figs. 4–6 and report.md.

    Example: weldgroove evaluate data/tjoint-test.h5 --method cnn --method cnn-only --out results/test
    """
    with user_errors():
        import numpy as np
        from rich.console import Console

        from ..evaluate.metrics import method_metrics, results_arrays
        from ..grooves import get_groove
        from ..io.profiles import ProfileFileError, read_profiles, write_features

        console = Console(stderr=True, quiet=not progress)
        settings = load_params_option(params)
        check_output_dir(out)
        if not 0 < wrong_mm < math.inf:
            raise UserError(f"--wrong-mm must be a positive distance in mm, got {wrong_mm}")
        if data.suffix.lower() not in (".h5", ".hdf5") and data.is_file():
            raise UserError(
                f"{data}: evaluate needs a dataset file (.h5) with the true points; make one "
                "from a profile file and your labels with `weldgroove import`"
            )
        try:
            ps = read_profiles(data, fmt="h5")
        except ProfileFileError as exc:
            raise UserError(str(exc)) from None
        if ps.features is None:
            raise UserError(f"{data}: no ground-truth 'features' dataset")
        profiles, truth = ps.profiles, ps.features
        if limit is not None:
            profiles, truth = profiles[:limit], truth[:limit]
        try:
            groove = get_groove(ps.groove_type or "tjoint")
        except ValueError as exc:
            raise UserError(f"{data}: {exc}") from None
        if truth.shape[1:] != (groove.num_points, 2):
            raise UserError(
                f"{data}: ground truth 'features' has shape {truth.shape}, a {groove.name} "
                f"dataset needs ({len(truth)}, {groove.num_points}, 2)"
            )
        if not np.isfinite(truth).all(axis=(1, 2)).any():
            raise UserError(f"{data}: no profile has a complete ground truth (all 'features' NaN)")
        every = EvalMethod.all in method
        methods = (
            ["cnn-only", "cnn", "ransac", "ransac-conventional", "derivative"]
            if every
            else list(dict.fromkeys(m.value for m in method))  # in order, each once
        )
        if settings is not None and not any(m.startswith("cnn") for m in methods):
            raise UserError("--params sets the CNN methods' extractor; no cnn method is evaluated")
        ids = [str(i) for i in range(len(profiles))]
        try:
            import h5py

            with h5py.File(data, "r") as f:
                if "meta/profile_id" in f:  # an imported file: the user's own ids
                    raw = f["meta/profile_id"][: len(profiles)]
                    ids = [v.decode() if isinstance(v, bytes) else str(v) for v in raw]
        except OSError:
            pass
        # Every extractor is built (and its model checked against the data) before anything is
        # written: a bad --model leaves no folder behind.
        extractors = {}
        for name in methods:
            try:
                fx = _build(name, model, groove.name, False, settings)
            except UserError as exc:
                if every and name == "derivative":
                    say(f"skipping {name}: {exc}")
                    continue
                raise
            fx_groove = getattr(getattr(fx, "groove", None), "name", None)
            if fx_groove is not None and fx_groove != groove.name:
                raise UserError(
                    f"{model}: a {fx_groove!r} model cannot be evaluated on {data}, a "
                    f"{groove.name!r} dataset"
                )
            extractors[name] = fx
        out.mkdir(parents=True, exist_ok=True)
        summary: dict[str, object] = {
            "data": str(data),
            "n_profiles": len(profiles),
            "groove_type": groove.name,
            "point_names": list(groove.point_names),
            "model": model,
            "extractor_params": None if settings is None else settings.to_dict(),
            "methods": {},
        }
        all_results = {}
        for name, fx in extractors.items():
            results, wall = _run(fx, profiles, f"evaluate ({name})", console)
            pred, statuses = results_arrays(results)
            m = method_metrics(pred, truth, statuses, groove.point_names, groove.inner, wrong_mm)
            m["median_ms"] = _median_ms(results)
            m["wall_s"] = round(wall, 3)
            summary["methods"][name] = m  # type: ignore[index]
            all_results[name] = results
            write_features(out / f"features_{name}.csv", results, ids)
            if m["inner"]["n"] == 0:
                counts = ", ".join(f"{c} {k}" for k, c in m["status_counts"].items() if c)
                say(f"{name}: no points placed on any of {len(results)} profiles ({counts})")
            else:
                say(
                    f"{name}: inner mean {m['inner']['mean_mm']:.3f} mm, p95 "
                    f"{m['inner']['p95_mm']:.3f} mm; all mean {m['all']['mean_mm']:.3f} mm; "
                    f"wrong-ok {m['wrong_ok_rate']:.2%}; ok {m['ok_rate']:.1%}"
                )

        if report:
            from ..evaluate.report import write_report
            from ..io.dataset import DatasetError, load_dataset

            try:
                ds = load_dataset(data, None if limit is None else slice(0, limit))
            except DatasetError as exc:
                raise UserError(str(exc)) from None
            extra = {
                "data": str(data),
                "model": model,
                "extractor_params": summary["extractor_params"],
            }
            method_extra = {k: {"wall_s": v["wall_s"]} for k, v in summary["methods"].items()}  # type: ignore[union-attr]
            write_report(
                out,
                ds,
                all_results,
                source=str(data),
                wrong_mm=wrong_mm,
                extra=extra,
                method_extra=method_extra,
                title=f"weldgroove evaluate {data.name}",
            )
            say(f"wrote {out / 'metrics.json'} and {out / 'report.md'}")
            return

        path = out / "metrics.json"
        from ..evaluate.metrics import json_safe

        path.write_text(json.dumps(json_safe(summary), indent=2) + "\n")
        say(f"wrote {path}")


def import_(
    input: Path = typer.Argument(..., help="Profile file: CSV (long or wide), .npy or .h5."),
    labels: Path = typer.Option(
        ...,
        "--labels",
        help="Feature file with the true points: profile, p1_x, p1_z, … (CSV, .jsonl or .json).",
    ),
    out: Path = typer.Option(..., "--out", help="Dataset file to write (HDF5, schema v1)."),
    groove_type: str = typer.Option("tjoint", "--groove-type", help="tjoint or vgroove."),
    poses: Path | None = typer.Option(
        None, "--poses", help="T_world_sensor per profile, (N, 4, 4) .npy (default identity)."
    ),
    input_format: InputFormatOpt = InputFormat.auto,
    x_pitch: XPitchOpt = None,
    skip_columns: SkipColumnsOpt = 0,
    zero_invalid: ZeroInvalidOpt = False,
    invalid_value: InvalidValueOpt = None,
    units: UnitsOpt = ProfileUnits.auto,
    label_units: ProfileUnits = typer.Option(
        ProfileUnits.auto, "--label-units", help="Units of the labels (auto: as for profiles)."
    ),
    any_status: bool = typer.Option(
        False,
        "--any-status",
        help="Import rows whatever their status column says (default: extract's verdicts other "
        "than ok are left out, as points no one reviewed).",
    ),
    mirror: bool = typer.Option(
        False, "--mirror", help="Scanner mounted the other way round: x → −x of everything."
    ),
    max_gap: float = typer.Option(
        25.0, "--max-label-gap", help="Refuse a label point farther than this from its profile, mm."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file."),
) -> None:
    """Make a dataset file from your own labelled scans, for evaluate and train.

    Labels are matched to profiles by profile id (the long CSV's profile column, otherwise the
    profile's index, as extract writes them): the output of extract, corrected by hand, is a
    label file. Rows with an empty point are left out and counted.

    Example: weldgroove import scans.csv --labels labels.csv --out real.h5 --groove-type tjoint
    """
    with user_errors():
        import shlex
        import sys

        from ..grooves import GROOVES
        from ..io.importing import import_labelled, read_poses
        from ..io.profiles import ProfileFileError, read_features

        if groove_type not in GROOVES:
            raise UserError(f"--groove-type {groove_type!r}: choose one of {', '.join(GROOVES)}")
        if not (math.isfinite(max_gap) and max_gap > 0):
            raise UserError(f"--max-label-gap must be a positive distance in mm, got {max_gap}")
        check_output_file(out, input, "dataset")
        check_output_file(out, labels, "dataset")
        if out.suffix.lower() not in (".h5", ".hdf5"):
            raise UserError(f"--out {out}: a dataset is an HDF5 file; name a .h5 file")
        if out.exists() and not overwrite:
            raise UserError(f"--out {out} exists; pass --overwrite to replace it")
        ps = _read(
            input,
            input_format.value,
            x_pitch,
            skip_columns,
            zero_invalid,
            invalid_value,
            units.value,
        )
        try:
            table = read_features(labels)
            pose = None if poses is None else read_poses(poses, len(ps.profiles))
            summary = import_labelled(
                ps,
                table,
                out,
                groove_type,
                poses=pose,
                mirror=mirror,
                label_units=label_units.value,
                max_gap_mm=max_gap,
                any_status=any_status,
                config={"command": shlex.join(["weldgroove", *sys.argv[1:]])},
            )
        except ProfileFileError as exc:
            raise UserError(str(exc)) from None
        except OSError as exc:
            raise UserError(f"{out}: cannot write ({exc.strerror or exc})") from None
        left = []
        if summary.n_unlabelled:
            left.append(f"{summary.n_unlabelled} without a label row")
        if summary.n_incomplete:
            left.append(f"{summary.n_incomplete} with a point left empty")
        for st, c in sorted(summary.n_status.items(), key=lambda kv: -kv[1]):
            left.append(f"{c} with status {st} (not reviewed: --any-status imports them)")
        say(
            f"{summary.n_written} labelled {groove_type} profiles of {len(ps.profiles)} from "
            f"{input} ({ps.units}; labels {summary.label_units}) → {out}"
            + (f"; left out: {', '.join(left)}" if left else "")
            + f"; labels at most {summary.max_gap_mm:.2f} mm from their profiles' points"
            + (
                f"; {summary.n_far_points} points beyond ±1e4 mm stored as invalid"
                if summary.n_far_points
                else ""
            )
        )


def register(app: typer.Typer) -> None:
    """Add ``extract``, ``evaluate`` and ``import`` to ``app``."""
    app.command("extract")(extract)
    app.command("evaluate")(evaluate)
    app.command("import")(import_)
