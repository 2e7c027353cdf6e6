"""The accuracy table of docs/extractor.md ("Measured") from the metrics.json files that
``benchmarks/readme_results.sh`` writes.

Usage: python benchmarks/results_table.py [OUT_DIR]   (default results/)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

SETS = (
    ("tjoint-test", "T-joint test"),
    ("tjoint-heavy", "heavy-reflection"),
    ("tjoint-robust", "robust reflections"),
    ("tjoint-matte", "ghost-free T-joint"),
    ("tjoint-wide", "wide-pose T-joint"),
    ("vgroove-test", "V-groove test"),
    ("vgroove-matte", "ghost-free V-groove"),
    ("vgroove-wide", "wide-pose V-groove"),
)
METHODS = ("cnn-only", "cnn", "ransac", "derivative")


def _mm(v: float | None) -> str:
    return "–" if v is None else f"{v:.3f}"


def main(out: Path) -> None:
    if not out.is_dir():
        raise SystemExit(f"error: {out} is not a directory of <set>/metrics.json results")
    print(
        "| set | method | inner mean | inner p95 | all mean | ok | ok: inner mean "
        "| ok: inner p95 | wrong-ok |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, label in SETS:
        f = out / name / "metrics.json"
        if not f.exists():
            continue
        m = json.loads(f.read_text())
        for meth in METHODS:
            x = m["methods"].get(meth)
            if x is None:
                continue
            bold = "**" if meth == "cnn" else ""
            shown = "**cnn** (network + correction)" if name == "tjoint-test" and bold else meth
            shown = f"**{meth}**" if bold and name != "tjoint-test" else shown
            print(
                f"| {label} ({m['n_profiles']}) | {shown} | {bold}{_mm(x['inner']['mean_mm'])}{bold} "
                f"| {_mm(x['inner']['p95_mm'])} | {bold}{_mm(x['all']['mean_mm'])}{bold} "
                f"| {100 * x['ok_rate']:.1f} % | {_mm(x['inner_ok']['mean_mm'])} "
                f"| {_mm(x['inner_ok']['p95_mm'])} | {bold}{100 * x['wrong_ok_rate']:.1f} %{bold} |"
            )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument(
        "out", nargs="?", default="results", help="results directory (default results/)"
    )
    main(Path(ap.parse_args().out))
