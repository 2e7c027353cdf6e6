"""The reusable timing / accuracy helpers and the benchmark script."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from weldgroove.baselines import RansacExtractor
from weldgroove.baselines.bench import (
    accuracy,
    compare_methods,
    format_table,
    point_errors,
    synthetic_set,
    time_method,
)
from weldgroove.features import Status


def test_point_errors_and_accuracy():
    truth = np.zeros((2, 5, 2))
    pred = truth.copy()
    pred[0, 1] = [3.0, 4.0]  # P2 off by 5 mm: profile 0 fails
    pred[1, 3] = np.nan  # P4 missing: profile 1 fails
    e = point_errors(pred, truth)
    assert e.shape == (2, 5) and e[0, 1] == 5.0 and np.isnan(e[1, 3])
    acc = accuracy(e, [Status.OK, Status.LOW_CONFIDENCE])
    assert acc["fail_rate"] == 1.0
    assert acc["ok_rate"] == 0.5 and acc["ok_wrong"] == 0.5
    assert acc["inner_max_mm"] == 5.0


def test_time_method_and_compare():
    profiles, truth = synthetic_set("vgroove", 3, seed=2, noise="clean")
    timing, results = time_method(RansacExtractor("vgroove"), profiles, warmup=1)
    assert timing["n"] == 3 and timing["median_ms"] > 0
    assert len(results) == 3
    rows = compare_methods(
        {
            "ransac": RansacExtractor("vgroove"),
            "conv": RansacExtractor("vgroove", conventional=True),
        },
        profiles,
        truth,
        warmup=0,
    )
    assert [r["method"] for r in rows] == ["ransac", "conv"]
    # time_ratio: median time over the reference's (the first method's), from the same run.
    assert rows[1]["time_ratio"] == rows[1]["median_ms"] / rows[0]["median_ms"]
    assert rows[0]["inner_max_mm"] < 0.05 and rows[0]["ok_rate"] == 1.0
    # Measured: the conventional variant finds none of these three clean V grooves.
    assert rows[1]["fail_rate"] == 1.0 and rows[1]["ok_wrong"] == 0.0
    assert "P2/P4 mean" in format_table(rows)


def test_bench_script_json(capsys):
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_baselines.py"
    spec = importlib.util.spec_from_file_location("bench_baselines", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--n", "2", "--groove", "tjoint", "--noise", "rough", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["sets"][0]["rows"]
    assert [r["method"] for r in rows] == ["ransac", "ransac-conventional", "derivative"]
    # Measured on these two rough T-joints: inner worst 0.13 / 0.08 / 0.37 mm, all ok.
    for r, limit in zip(rows, (0.3, 0.3, 0.6), strict=True):
        assert r["inner_max_mm"] < limit and r["ok_rate"] == 1.0 and r["ok_wrong"] == 0.0, r
