"""Speed of the input encoding, the network, corner correction and the whole ``fx(profile)``, batch 1,
one thread.

    python benchmarks/bench_extract.py                 # constructed T-joint grooves
    python benchmarks/bench_extract.py --data data/v0/tjoint-test.h5 --model tjoint-v1 --json

Targets (issue 4): correction median ≤ 0.2 ms and p99 ≤ 1 ms per profile; whole ``fx(profile)``
median ≤ 0.25 ms. The correction starts from the ground truth perturbed by ±1 mm (a CNN-like
start). ``fx`` uses the shipped model when it loads, otherwise a stand-in estimator that returns the
perturbed truth (reported as ``estimator``), so the figure then excludes the network (and the
encoding and network timings are left out).
"""

from __future__ import annotations

import os

# One thread everywhere before numpy / onnxruntime start their pools.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402


def _constructed(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Noisy T-joint profiles of the test suite's constructor (tests/extract/conftest.py)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "tests" / "extract" / "conftest.py"
    spec = importlib.util.spec_from_file_location("_extract_grooves", path)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(seed)
    profiles, truth = [], []
    for _ in range(n):
        g = mod.tjoint_groove(
            psi=rng.uniform(90, 130),
            phi_g=rng.uniform(35, 60),
            w_r=rng.uniform(3, 10),
            e_r=rng.uniform(-0.3, 1.5),
            R=rng.uniform(150, 800),
            rho_edge=rng.uniform(0, 1.0),
            tilt=rng.uniform(-10, 10),
        )
        p = g.profile.copy()
        p[:, 1] += rng.normal(0, 0.02, len(p))
        profiles.append(p)
        truth.append(g.truth)
    return np.array(profiles), np.array(truth)


class _Lookup:
    """Stand-in estimator: perturbed truth by row order (the benchmark feeds profiles in order)."""

    groove_type = "tjoint"
    point_names = ("P1", "P2", "P3", "P4", "P5")

    def __init__(self, init: np.ndarray) -> None:
        self.init = init
        self.i = 0

    def predict(self, profiles: np.ndarray) -> np.ndarray:
        n = len(profiles)
        out = self.init[(self.i + np.arange(n)) % len(self.init)]
        self.i = (self.i + n) % len(self.init)
        return out


def _stats(t: list[float], cpu: list[float]) -> dict[str, float]:
    a = np.asarray(t) * 1e3
    c = np.asarray(cpu) * 1e3
    return {
        "median_ms": round(float(np.median(a)), 4),
        "p99_ms": round(float(np.percentile(a, 99)), 4),
        "mean_ms": round(float(a.mean()), 4),
        # Thread CPU time: what the call costs when the machine is shared (wall time then also
        # holds the waits for a core).
        "cpu_median_ms": round(float(np.median(c)), 4),
        "cpu_p99_ms": round(float(np.percentile(c, 99)), 4),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, help="Dataset file (HDF5) to take profiles from.")
    ap.add_argument("--model", default="tjoint-v1", help="Model for fx (name or ONNX path).")
    ap.add_argument("--n", type=int, default=500, help="Profiles.")
    ap.add_argument("--repeat", type=int, default=3, help="Passes over the profiles.")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="Print one JSON object.")
    args = ap.parse_args(argv)

    from weldgroove.correct import correct_corners, warmup
    from weldgroove.extract import FeatureExtractor

    if args.data is not None:
        from weldgroove.io.dataset import load_dataset

        ds = load_dataset(args.data)
        profiles = np.asarray(ds.profiles[: args.n], dtype=np.float64)
        truth = np.asarray(ds.features[: args.n], dtype=np.float64)
        source = str(args.data)
    else:
        profiles, truth = _constructed(args.n, args.seed)
        source = "constructed tjoint grooves (tests/extract/conftest.py), sigma 0.02 mm"
    rng = np.random.default_rng(args.seed)
    init = truth + rng.uniform(-1.0, 1.0, truth.shape)

    warmup()
    t_corr: list[float] = []
    c_corr: list[float] = []
    n_rej = 0
    for _ in range(args.repeat):
        for p, s in zip(profiles, init, strict=True):
            c0 = time.thread_time()
            t0 = time.perf_counter()
            r = correct_corners(p, s, "tjoint")
            t_corr.append(time.perf_counter() - t0)
            c_corr.append(time.thread_time() - c0)
            n_rej += r.rejected

    estimator = "stand-in (perturbed truth)"
    model = _Lookup(init)
    try:
        from weldgroove.model.runtime import OnnxGrooveModel

        model = OnnxGrooveModel.load(args.model, intra_op_threads=1)
        estimator = f"{model!r}"
    except (ImportError, ValueError) as exc:
        print(
            f"note: model {args.model!r} not loaded ({exc}); fx uses the stand-in", file=sys.stderr
        )
    stages: dict[str, dict[str, float]] = {}
    if not isinstance(model, _Lookup):
        from weldgroove.model.encoding import encode

        for name, fn in (
            ("encode_batch1", lambda p: encode(p[None], model.encoding)),
            ("cnn_batch1", lambda p: model.predict(p[None])),  # encode + network + decode
        ):
            t_s: list[float] = []
            c_s: list[float] = []
            for p in profiles[:50]:
                fn(p)
            for _ in range(args.repeat):
                for p in profiles:
                    c0 = time.thread_time()
                    t0 = time.perf_counter()
                    fn(p)
                    t_s.append(time.perf_counter() - t0)
                    c_s.append(time.thread_time() - c0)
            stages[name] = _stats(t_s, c_s)
    fx = FeatureExtractor(model=model)
    for p in profiles[:50]:
        fx(p)
    if isinstance(model, _Lookup):
        model.i = 0
    t_fx: list[float] = []
    c_fx: list[float] = []
    statuses: dict[str, int] = {}
    for _ in range(args.repeat):
        for p in profiles:
            c0 = time.thread_time()
            t0 = time.perf_counter()
            r = fx(p)
            t_fx.append(time.perf_counter() - t0)
            c_fx.append(time.thread_time() - c0)
            statuses[r.status.value] = statuses.get(r.status.value, 0) + 1
    if isinstance(model, _Lookup):
        model.i = 0
    t0 = time.perf_counter()
    for i in range(0, len(profiles), 256):
        fx.batch(profiles[i : i + 256])
    batch_rate = len(profiles) / (time.perf_counter() - t0)

    out = {
        "source": source,
        "n_profiles": len(profiles),
        "repeat": args.repeat,
        "correction": {**_stats(t_corr, c_corr), "rejected": int(n_rej)},
        **stages,
        "fx_batch1": _stats(t_fx, c_fx),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpu_count": os.cpu_count(),
        "fx_statuses": statuses,
        "fx_batch256_profiles_per_s": round(batch_rate, 1),
        "estimator": estimator,
        "targets": {"correction_median_ms": 0.2, "correction_p99_ms": 1.0, "fx_median_ms": 0.25},
    }
    if args.json:
        print(json.dumps(out))
    else:
        c, f = out["correction"], out["fx_batch1"]
        print(f"profiles: {source}, n = {len(profiles)} x {args.repeat}")
        for name, st in stages.items():
            print(
                f"{name:<15}median {st['median_ms']:.3f} ms  p99 {st['p99_ms']:.3f} ms  "
                f"(cpu median {st['cpu_median_ms']:.3f} ms)"
            )
        print(
            f"correction     median {c['median_ms']:.3f} ms  p99 {c['p99_ms']:.3f} ms  "
            f"(target 0.2 / 1.0; ratio {c['median_ms'] / 0.2:.2f} / {c['p99_ms'] / 1.0:.2f})"
        )
        print(
            f"fx(profile)    median {f['median_ms']:.3f} ms  p99 {f['p99_ms']:.3f} ms  "
            f"(target 0.25; ratio {f['median_ms'] / 0.25:.2f}); estimator: {estimator}"
        )
        print(
            f"cpu time       correction median {c['cpu_median_ms']:.3f} ms p99 "
            f"{c['cpu_p99_ms']:.3f} ms; fx median {f['cpu_median_ms']:.3f} ms p99 "
            f"{f['cpu_p99_ms']:.3f} ms (load average {out['load_average_1min']} on "
            f"{out['cpu_count']} cores)"
        )
        print(f"fx.batch(256)  {batch_rate:.0f} profiles/s;  statuses {statuses}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
