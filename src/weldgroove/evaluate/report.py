"""The paper's Section IV on a dataset: run methods, then metrics, sections, figures and a report.

``weldgroove evaluate DATA.h5 --method all --out DIR`` and ``weldgroove demo`` both end here. The
output folder holds ``metrics.json`` (per method the keys of
:func:`weldgroove.evaluate.metrics.method_metrics`, plus ``sections`` and ``noise``), the figures as
PNGs and ``report.md`` that embeds them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..features import GrooveFeatures, Status
from ..grooves import get_groove
from .metrics import json_safe, method_metrics, point_errors, results_arrays
from .sections import error_by_level, noise_level, section_table

SECTION_NAMES = ("heel 0–30°", "30–60°", "60–90°", "90–120°", "120–150°", "toe 150–180°")
"""Display names of the simulator's six T-joint sections (``meta/section``; φ folded to 0–180°)."""

METHODS_ALL = ("cnn", "cnn-only", "ransac", "ransac-conventional", "derivative")


def run_methods(
    profiles: np.ndarray,
    methods: Sequence[str],
    model: Any = None,
    groove_type: str = "tjoint",
    seed: int = 0,
    progress: Callable[[str, int, int], None] | None = None,
    chunk: int = 64,
) -> dict[str, list[GrooveFeatures]]:
    """Run each method over all profiles.

    Parameters
    ----------
    profiles : ndarray, shape (N, M, 2)
    methods : sequence of str
        Names understood by :func:`weldgroove.extract.make_extractor`.
    model : OnnxGrooveModel or str, optional
        The network for the CNN methods (loaded once and shared).
    groove_type : str
        Groove type for the baselines.
    seed : int
        RANSAC seed.
    progress : callable(method, done, total), optional
    chunk : int
        Profiles per ``batch`` call (progress granularity).
    """
    from ..extract import make_extractor

    if model is None or isinstance(model, str):
        if any(m.startswith("cnn") for m in methods):
            from ..model.runtime import OnnxGrooveModel

            model = OnnxGrooveModel.load(model or f"{groove_type}-v1")
    out: dict[str, list[GrooveFeatures]] = {}
    n = len(profiles)
    for m in methods:
        fx = make_extractor(m, model=model, groove_type=groove_type, seed=seed)
        res: list[GrooveFeatures] = []
        for lo in range(0, n, chunk):
            res.extend(fx.batch(profiles[lo : lo + chunk]))
            if progress is not None:
                progress(m, min(lo + chunk, n), n)
        out[m] = res
    return out


def _median_ms(results: Sequence[GrooveFeatures]) -> float:
    """Median of each profile's whole time (``timings_ms["total"]``, which includes the parts)."""
    t = [r.timings_ms["total"] for r in results if "total" in r.timings_ms]
    return float(np.median(t)) if t else float("nan")


def compute_metrics(
    truth: np.ndarray,
    results: Mapping[str, Sequence[GrooveFeatures]],
    groove_type: str,
    sections: np.ndarray | None = None,
    level: np.ndarray | None = None,
    wrong_mm: float = 2.0,
) -> dict[str, dict[str, Any]]:
    """Per method: :func:`method_metrics`, plus ``sections`` (per-section statistics, when the data
    carry sections), ``noise`` (inner error against the noise level) and ``median_ms``."""
    groove = get_groove(groove_type)
    out: dict[str, dict[str, Any]] = {}
    for m, res in results.items():
        pred, statuses = results_arrays(res)
        met = method_metrics(pred, truth, statuses, groove.point_names, groove.inner, wrong_mm)
        err = point_errors(pred, truth)
        if sections is not None:
            names = SECTION_NAMES if groove_type == "tjoint" else None
            met["sections"] = section_table(err, sections, groove.inner, names)
        if level is not None:
            met["noise"] = error_by_level(err, level, inner=groove.inner)
        met["median_ms"] = _median_ms(res)
        out[m] = met
    return out


def _pick_noisy(level: np.ndarray, results: Mapping[str, Sequence[GrooveFeatures]]) -> int:
    """The noisiest profile on which the main method still reported ``ok`` (Fig. 4's choice)."""
    main = results.get("cnn") or next(iter(results.values()))
    ok = np.array([r.status is Status.OK for r in main])
    order = np.argsort(-level)
    for i in order:
        if ok[i]:
            return int(i)
    return int(order[0])


def _fmt(v: Any) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def write_report(
    out_dir: str | Path,
    data: Any,
    results: Mapping[str, Sequence[GrooveFeatures]],
    bench: Mapping[str, Any] | None = None,
    title: str = "weldgroove evaluation",
    source: str = "",
    wrong_mm: float = 2.0,
    extra: Mapping[str, Any] | None = None,
    method_extra: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """Write ``metrics.json``, the figures and ``report.md`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path
    data : Dataset
        What :func:`weldgroove.io.dataset.load_dataset` returns (profiles, ideal, features, meta).
    results : mapping of method name to list of GrooveFeatures
        One result per profile of ``data``.
    bench : mapping, optional
        :func:`weldgroove.evaluate.bench.run_bench` output, stored under ``bench``.
    title, source : str
        Report heading and the data's origin (a path or a command).
    wrong_mm : float
        Error (mm) beyond which an ``ok`` profile counts as a wrong ok.
    extra, method_extra : mapping, optional
        More top-level keys, and more keys per method (e.g. wall time), for ``metrics.json``.

    Returns
    -------
    dict
        The content of ``metrics.json``.
    """
    from .figures import figure_error_vs_noise, figure_profile, figure_sections

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    groove_type = data.groove_type
    groove = get_groove(groove_type)
    truth = np.asarray(data.features, float)
    sections = data.meta.get("section") if groove_type == "tjoint" else None
    level = noise_level(data.profiles, data.ideal) if data.ideal is not None else None
    per_method = compute_metrics(truth, results, groove_type, sections, level, wrong_mm)
    for m, more in (method_extra or {}).items():
        per_method[m].update(more)

    figs: dict[str, str] = {}
    if level is not None:
        i = _pick_noisy(level, results)
        figure_profile(
            out / "fig4_noisy_profile.png",
            data.profiles[i],
            {m: results[m][i] for m in results if m in ("cnn", "ransac")},
            truth=truth[i],
            ideal=data.ideal[i],
            title=f"profile {i}: {100 * level[i]:.0f}% corrupted points",
        )
        figs["Noisy profile (cf. the paper's Fig. 4)"] = "fig4_noisy_profile.png"
        figure_error_vs_noise(
            out / "error_vs_noise.png", {m: v["noise"] for m, v in per_method.items()}
        )
        figs["Error against noise level"] = "error_vs_noise.png"
    if "phi_deg" in data.meta and groove_type == "tjoint":
        phi = np.mod(np.asarray(data.meta["phi_deg"], float), 360.0)
        folded = np.where(phi > 180, 360 - phi, phi)
        for tag, target in (("flat", 0.0), ("curved", 90.0)):
            i = int(np.argmin(np.abs(folded - target)))
            figure_profile(
                out / f"fig5_{tag}_leg.png",
                data.profiles[i],
                {m: results[m][i] for m in results if m in ("cnn", "ransac")},
                truth=truth[i],
                title=f"profile {i}, φ = {phi[i]:.0f}° ({tag} leg section)",
            )
            figs[f"Leg curvature: {tag} (cf. Fig. 5)"] = f"fig5_{tag}_leg.png"
    if sections is not None:
        figure_sections(
            out / "fig6_sections.png", {m: v["sections"] for m, v in per_method.items()}
        )
        figs["Inner-corner error per section (cf. Fig. 6)"] = "fig6_sections.png"

    metrics = {
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "version": __version__,
        "source": source,
        "groove_type": groove_type,
        "n_profiles": len(truth),
        "point_names": list(groove.point_names),
        **dict(extra or {}),
        "methods": per_method,
    }
    if bench is not None:
        metrics["bench"] = dict(bench)
    metrics = json_safe(metrics)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    (out / "report.md").write_text(_markdown(metrics, figs, title, groove.point_names))
    return metrics


def _markdown(
    metrics: dict[str, Any], figs: Mapping[str, str], title: str, names: Sequence[str]
) -> str:
    m = metrics["methods"]
    lines = [
        f"# {title}",
        "",
        f"{metrics['n_profiles']} profiles ({metrics['groove_type']}), "
        f"{metrics['source']}; weldgroove {metrics['version']}, {metrics['created']}.",
        "",
    ]
    lines += [
        "## Accuracy (mm; inner corners P2, P4 first)",
        "",
        "| method | inner mean | inner p95 | all mean | all p95 | max | ok | wrong ok | median ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for k, v in m.items():
        lines.append(
            f"| {k} | {_fmt(v['inner']['mean_mm'])} | {_fmt(v['inner']['p95_mm'])} | "
            f"{_fmt(v['all']['mean_mm'])} | {_fmt(v['all']['p95_mm'])} | {_fmt(v['all']['max_mm'])} | "
            f"{_fmt(v['ok_rate'])} | {_fmt(v['wrong_ok_rate'])} | {_fmt(v.get('median_ms'))} |"
        )
    lines += [
        "",
        "## Per point (mean ± std / p50 / p95 / max, mm)",
        "",
        "| method | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for k, v in m.items():
        cells = [
            f"{_fmt(v['points'][p]['mean_mm'])} ± {_fmt(v['points'][p].get('std_mm'))} / "
            f"{_fmt(v['points'][p]['p50_mm'])} / {_fmt(v['points'][p]['p95_mm'])} / "
            f"{_fmt(v['points'][p]['max_mm'])}"
            for p in names
        ]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    first = next(iter(m.values()))
    if "sections" in first:
        secs = [s["name"] for s in first["sections"]]
        lines += [
            "",
            "## Inner-corner error per section (mean ± std, mm)",
            "",
            "| method | " + " | ".join(secs) + " |",
            "|---|" + "---|" * len(secs),
        ]
        for k, v in m.items():
            cells = [
                f"{_fmt(s['inner']['mean_mm'])} ± {_fmt(s['inner']['std_mm'])}"
                for s in v["sections"]
            ]
            lines.append(f"| {k} | " + " | ".join(cells) + " |")
    if "bench" in metrics:
        b = metrics["bench"]
        lines += [
            "",
            "## Execution time (one thread, medians)",
            "",
            "| stage | median ms | p99 ms |",
            "|---|---|---|",
        ]
        for name, s in b.get("stages", {}).items():
            lines.append(f"| {name} | {_fmt(s['median_ms'])} | {_fmt(s['p99_ms'])} |")
        if b.get("speedup_vs_ransac") is not None:
            lines.append(f"\nCNN + correction is {b['speedup_vs_ransac']:.1f}× faster than RANSAC.")
    lines.append("")
    for cap, f in figs.items():
        lines += [f"### {cap}", "", f"![{cap}]({f})", ""]
    return "\n".join(lines)
