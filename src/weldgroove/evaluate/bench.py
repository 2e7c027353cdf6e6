"""Execution time on the same profiles in one run: CNN, correction, whole extractor, RANSAC.

The paper times the network as the mean of 300 single forward passes (1.2 ms CPU) and reports
5.4 ms for correction and 6–7 ms in all, at least five times faster than RANSAC [7]. Here every
stage is timed per call with ``time.perf_counter_ns`` after a warm-up, on one thread, and reported as
median, p95 and p99 (the RANSAC reference's §5 protocol asks for p95); the speed-up is the ratio of
medians measured in the same run. The machine record names the CPU model (:func:`cpu_model`).
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable

import numpy as np


def cpu_model() -> str:
    """The CPU's model name: ``model name`` of ``/proc/cpuinfo`` on Linux, else
    :func:`platform.processor`, else the architecture (:func:`platform.machine`)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, sep, value = line.partition(":")
                if sep and key.strip() == "model name" and value.strip():
                    return " ".join(value.split())
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine_info(**extra: object) -> dict[str, object]:
    """What a timing depends on: ``processor`` (the CPU model, :func:`cpu_model`), ``machine``
    (the architecture), ``python``, ``cpu_count``, plus ``extra``."""
    return {
        "processor": cpu_model(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        **extra,
    }


def _time_calls(fn: Callable[[int], object], n: int, warmup: int = 20) -> np.ndarray:
    """Milliseconds per call of ``fn(i)`` for i = 0 … n-1, after ``warmup`` untimed calls."""
    for i in range(warmup):
        fn(i)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter_ns()
        fn(i)
        out[i] = (time.perf_counter_ns() - t0) * 1e-6
    return out


def _summary(ms: np.ndarray) -> dict[str, float]:
    return {
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
        "n": len(ms),
    }


def run_bench(
    profiles: np.ndarray,
    model_name: str = "tjoint-v1",
    n_cnn: int = 300,
    n_profiles: int | None = None,
    ransac: bool = True,
    seed: int = 0,
    groove_type: str | None = None,
) -> dict[str, object]:
    """Time every stage on the same profiles.

    Parameters
    ----------
    profiles : ndarray, shape (N, M, 2)
        Profiles to time on (cycled if fewer than the number of calls).
    model_name : str
        Shipped model name or path to an ONNX file with its card.
    n_cnn : int
        Single forward passes of the network (the paper: 300).
    n_profiles : int, optional
        Profiles for the correction, extractor and RANSAC timings (default: all, at most 300).
    ransac : bool
        Also time the RANSAC baseline (the slow one).
    seed : int
        RANSAC seed.
    groove_type : str, optional
        Groove type of ``profiles`` (a dataset's ``groove_type``). When given, it must be the
        model's: the T-joint model and ``RansacExtractor("tjoint")`` timed on V-groove profiles
        measure nothing meaningful.

    Returns
    -------
    dict
        Flat keys ``cnn_batch1_median_ms``, ``cnn_batch1_p99_ms``, ``correction_median_ms``,
        ``correction_p99_ms``, ``extract_median_ms``, ``extract_p99_ms``, ``ransac_median_ms``,
        ``ransac_p99_ms``, ``speedup_vs_ransac`` (RANSAC median / extractor median), the same
        stages' ``*_p95_ms``, plus ``stages`` with full summaries (``median_ms``, ``p95_ms``,
        ``p99_ms``, ``mean_ms``, ``n``) and ``machine`` (:func:`machine_info`).

    Raises
    ------
    weldgroove.model.runtime.ModelError
        The model cannot be loaded, or ``groove_type`` is not the model's (one line, as
        ``weldgroove bench`` reports it).
    """
    from ..correct import correct_corners
    from ..extract import FeatureExtractor
    from ..model.runtime import ModelError, OnnxGrooveModel

    profiles = np.asarray(profiles, dtype=np.float64)
    if profiles.ndim != 3 or profiles.shape[-1] != 2 or len(profiles) == 0:
        raise ValueError(f"profiles must be (N > 0, M, 2), got {profiles.shape}")
    n = min(len(profiles), 300) if n_profiles is None else n_profiles
    model = OnnxGrooveModel.load(model_name, intra_op_threads=1)
    groove = model.groove_type
    if groove_type is not None and groove_type != groove:
        # the wording of evaluate's and extract's check
        raise ModelError(f"a {groove_type} dataset, the model {model_name!r} is for {groove}")
    fx = FeatureExtractor(model=model)
    n_all = len(profiles)

    def pick(i: int) -> np.ndarray:
        return profiles[i % n_all]

    stages: dict[str, dict[str, float]] = {}
    stages["cnn_batch1"] = _summary(_time_calls(lambda i: model.predict(pick(i)[None]), n_cnn))
    initial = model.predict(profiles[: min(n, n_all)])
    stages["correction"] = _summary(
        _time_calls(lambda i: correct_corners(pick(i), initial[i % len(initial)], groove), n)
    )
    stages["extract"] = _summary(_time_calls(lambda i: fx(pick(i)), n))
    out: dict[str, object] = {
        "cnn_batch1_median_ms": stages["cnn_batch1"]["median_ms"],
        "cnn_batch1_p99_ms": stages["cnn_batch1"]["p99_ms"],
        "correction_median_ms": stages["correction"]["median_ms"],
        "correction_p99_ms": stages["correction"]["p99_ms"],
        "extract_median_ms": stages["extract"]["median_ms"],
        "extract_p99_ms": stages["extract"]["p99_ms"],
    }
    for name in ("cnn_batch1", "correction", "extract"):
        out[f"{name}_p95_ms"] = stages[name]["p95_ms"]
    if ransac:
        from ..baselines import RansacExtractor

        rx = RansacExtractor(groove_type=groove, seed=seed)
        stages["ransac"] = _summary(_time_calls(lambda i: rx(pick(i)), n, warmup=3))
        out["ransac_median_ms"] = stages["ransac"]["median_ms"]
        out["ransac_p99_ms"] = stages["ransac"]["p99_ms"]
        out["ransac_p95_ms"] = stages["ransac"]["p95_ms"]
        out["speedup_vs_ransac"] = stages["ransac"]["median_ms"] / stages["extract"]["median_ms"]
    out["stages"] = stages
    out["model"] = model_name
    out["n_profiles"] = n
    out["machine"] = machine_info(threads=1)
    return out


def format_bench(result: dict[str, object]) -> str:
    """A plain-text table of :func:`run_bench` output."""
    stages = result["stages"]
    assert isinstance(stages, dict)
    ext = stages["extract"]["median_ms"]
    lines = [
        f"{'stage':<14}{'median ms':>11}{'p95 ms':>10}{'p99 ms':>10}{'× extract':>11}{'calls':>7}"
    ]
    for name, s in stages.items():
        p95 = s.get("p95_ms", float("nan"))
        lines.append(
            f"{name:<14}{s['median_ms']:>11.4f}{p95:>10.4f}{s['p99_ms']:>10.4f}"
            f"{s['median_ms'] / ext:>11.2f}{s['n']:>7}"
        )
    if "speedup_vs_ransac" in result:
        lines.append(
            f"CNN + correction is {result['speedup_vs_ransac']:.1f}× faster than RANSAC (medians)"
        )
    return "\n".join(lines)
