"""Merge several ``weldgroove bench --json`` runs into one file with every run's figures.

    python benchmarks/bench_repeats.py results/bench-*.json --out results/bench.json

This 2-core VM is quiet or contended from one run to the next, so one run's medians say little;
the README quotes the range over the runs. The merged file's top level is the run with the
median whole-extraction time; ``repeats`` holds each run's flat medians and p99s in run order.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEYS = (
    "cnn_batch1_median_ms",
    "correction_median_ms",
    "extract_median_ms",
    "ransac_median_ms",
    "speedup_vs_ransac",
    "extract_p99_ms",
    "correction_p99_ms",
    "cnn_batch1_p99_ms",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="bench JSON files, in run order")
    ap.add_argument("--out", type=Path, required=True, help="merged JSON file to write")
    ap.add_argument("--note", default="", help="how the runs were made (kept as repeats_note)")
    args = ap.parse_args(argv)
    runs = []
    for f in args.runs:
        try:
            runs.append(json.loads(f.read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            print(f"error: {f}: {exc}", file=sys.stderr)
            return 2
    missing = [str(f) for f, r in zip(args.runs, runs, strict=True) if "extract_median_ms" not in r]
    if missing:
        print(f"error: not weldgroove bench output: {', '.join(missing)}", file=sys.stderr)
        return 2
    order = sorted(range(len(runs)), key=lambda i: runs[i]["extract_median_ms"])
    merged = dict(runs[order[(len(runs) - 1) // 2]])
    merged["repeats"] = [{k: r[k] for k in KEYS if r.get(k) is not None} for r in runs]
    merged["repeats_note"] = (
        f"{len(runs)} runs of weldgroove bench; the top-level figures are the run with the median "
        "extract time" + (f"; {args.note}" if args.note else "")
    )
    args.out.write_text(json.dumps(merged, indent=2) + "\n")
    ext = sorted(r["extract_median_ms"] for r in runs)
    print(
        f"{len(runs)} runs: extract median {ext[0]:.3f}–{ext[-1]:.3f} ms; wrote {args.out}",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
