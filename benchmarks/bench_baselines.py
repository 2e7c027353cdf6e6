"""Time and accuracy of the baselines (and CNN + correction, given a model) on the same profiles.

Usage::

    python benchmarks/bench_baselines.py                         # generated grooves, both types
    python benchmarks/bench_baselines.py --noise clean --n 100
    python benchmarks/bench_baselines.py --dataset data/test.h5 --n 300 --model tjoint-v1
    python benchmarks/bench_baselines.py --json > baselines.json

Without ``--dataset`` it falls back to random known grooves
(:func:`weldgroove.baselines.bench.synthetic_set`): exact profiles of piecewise-linear T-joint and
V-groove sections, optionally with roughness (σ = 0.02 mm), one ghost run and six spikes.
Timing is wall time per profile, one call at a time, single process, after three warm-up calls
(median, p95, p99, mean, max; the machine record names the CPU model).
Accuracy is the Euclidean error per feature point against the ground truth (``features`` of the
dataset); a profile fails when P2 or P4 is missing or off by more than 1 mm. For the RANSAC
methods the rows also carry the reference's §5 data fit (:func:`weldgroove.baselines.bench.data_fit`):
per profile the RMS and the maximum distance of the points not removed as noise to the final
template (the comparator: to its lines), as medians over the profiles with a fit, and the mean
fraction of valid points removed as noise. With ``--model``, a model for another groove type than
the profiles' is refused (one line, exit status 1).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from weldgroove.baselines import DerivativeExtractor, RansacExtractor
from weldgroove.baselines.bench import compare_methods, format_table, synthetic_set
from weldgroove.evaluate.bench import machine_info

BASELINES = ("ransac", "ransac-conventional", "derivative")


def _extractors(groove: str, seed: int, model: str | None) -> dict[str, object]:
    methods: dict[str, object] = {}
    if model is not None:
        from weldgroove.extract import make_extractor

        cnn = make_extractor("cnn", model=model)
        if cnn.groove.name != groove:  # the check of `weldgroove evaluate` / `extract`
            raise SystemExit(
                f"error: a {groove} dataset, the model {model!r} is for {cnn.groove.name}"
            )
        methods["cnn"] = cnn
    methods["ransac"] = RansacExtractor(groove, seed=seed)
    methods["ransac-conventional"] = RansacExtractor(groove, seed=seed, conventional=True)
    methods["derivative"] = DerivativeExtractor(groove)
    return methods


def _sets(args: argparse.Namespace) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(label, groove type, profiles, truth) per profile set."""
    if args.dataset:
        from weldgroove.io.dataset import load_dataset

        ds = load_dataset(args.dataset, slice(0, args.n) if args.n else None)
        return [(os.path.basename(args.dataset), ds.groove_type, ds.profiles, ds.features)]
    grooves = ("tjoint", "vgroove") if args.groove == "both" else (args.groove,)
    out = []
    for k, g in enumerate(grooves):
        prof, truth = synthetic_set(g, args.n or 100, seed=args.seed + k, noise=args.noise)
        out.append((f"generated {g} ({args.noise})", g, prof, truth))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dataset", help="HDF5 dataset file (weldgroove.io.dataset)")
    ap.add_argument("--n", type=int, default=0, help="profiles per set (default all / 100)")
    ap.add_argument("--groove", default="both", choices=["tjoint", "vgroove", "both"])
    ap.add_argument("--noise", default="ghosts", choices=["clean", "rough", "ghosts"])
    ap.add_argument("--seed", type=int, default=0, help="data seed and RANSAC seed")
    ap.add_argument("--model", help="also time CNN + correction with this model (name or path)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = ap.parse_args(argv)

    report = {"machine": machine_info(numpy=np.__version__), "sets": []}
    table = []
    for label, groove, profiles, truth in _sets(args):
        methods = _extractors(groove, args.seed, args.model)
        ref = "cnn" if "cnn" in methods else "ransac"
        rows = compare_methods(methods, profiles, truth, reference=ref)
        report["sets"].append(
            {"label": label, "groove_type": groove, "n": len(profiles), "rows": rows}
        )
        table += [{"set": f"{label} n={len(profiles)}", **r} for r in rows]
    if args.json:
        json.dump(report, sys.stdout, indent=2, default=float)
        print()
    else:
        m = report["machine"]
        print(format_table(table))
        print(
            f"× ref: median time / the set's {table[0]['reference']} median. fit rms / max: "
            "medians over the fitted profiles of the data-fit RMS / max (mm, points not removed); "
            "removed: mean fraction of valid points removed as noise.\n"
            f"{m['processor']} ({m['machine']}), {m['cpu_count']} cores, Python {m['python']}, "
            f"numpy {m['numpy']}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
