"""Simulator throughput: labelled T-joint profiles per second with 1 and 2 workers.

Each profile is fully labelled (geometric ground truth and second-derivative labels) and uses the
full reflection model (ghosts, out-of-plane bounces, multi-peak selection, speckle, dropouts,
spikes). The run goes through ``generate_dataset`` exactly as ``weldgroove simulate`` does: mesh
building, Embree, labelling, shard files and the final assembly are all inside the timing.

    python benchmarks/bench_simulate.py                 # 2000 profiles, 1 and 2 workers
    python benchmarks/bench_simulate.py --n 10000       # the target: <= 60 s on 2 cores
    python benchmarks/bench_simulate.py --stages 200    # per-stage breakdown in one process

Prints wall time, profiles/s, the 2-worker speed-up, and the machine's load average (the timings
on a shared machine depend on what else runs on it).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from weldgroove.simulate.config import load_config
from weldgroove.simulate.generate import generate_dataset, make_plan, render_scene


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def run(n: int, workers: int, seed: int, preset: str | None) -> tuple[float, float]:
    """Wall and CPU seconds (this process and its workers) of one generation run."""
    cfg = load_config("train", preset=preset)
    with tempfile.TemporaryDirectory() as d:
        c0 = _cpu()
        t0 = time.perf_counter()
        generate_dataset(cfg, Path(d) / "bench.h5", n, seed=seed, workers=workers)
        return time.perf_counter() - t0, _cpu() - c0


def stages(n: int, seed: int) -> None:
    cfg = load_config("train")
    plan = make_plan(cfg, n)
    render_scene(cfg, seed, plan, 0)  # warm up (imports, first BVH)
    t = {}
    c0 = time.process_time()
    w0 = time.perf_counter()
    for k in range(plan.n_scenes):
        render_scene(cfg, seed, plan, k, timings=t)
    wall = time.perf_counter() - w0
    cpu = time.process_time() - c0
    print(f"stages over {n} profiles ({plan.n_scenes} scenes), one process:")
    for name, v in t.items():
        print(f"  {name:7s} {1000 * v / n:6.2f} ms/profile  ({100 * v / wall:4.1f} %)")
    print(f"  total   {1000 * wall / n:6.2f} ms/profile wall, {1000 * cpu / n:6.2f} ms/profile CPU")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=2000, help="profiles per run")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--preset", default=None, help="noise preset (default: the train distribution's)"
    )
    ap.add_argument(
        "--stages", type=int, default=0, help="also time the stages over this many profiles"
    )
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    if args.stages:
        stages(args.stages, args.seed)
    res = {}
    for w in args.workers:
        dt, cpu = run(args.n, w, args.seed, args.preset)
        res[w] = dt
        print(
            f"workers={w}: {args.n} labelled profiles in {dt:6.1f} s = {args.n / dt:7.1f} profiles/s"
            f"; CPU {1000 * cpu / args.n:.2f} ms/profile (load average {os.getloadavg()[0]:.2f})"
        )
    if 1 in res and len(res) > 1:
        for w, dt in res.items():
            if w != 1:
                print(f"speed-up {w} vs 1 worker: {res[1] / dt:.2f}x")
    best = min(res.values())
    print(f"10,000 profiles at the best rate: {10_000 * best / args.n:.0f} s (target <= 60 s)")


if __name__ == "__main__":
    main()
