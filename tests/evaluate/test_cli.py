"""The Section IV commands on tiny data: evaluate's report, bench's keys, the demo's outputs."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app

runner = CliRunner()

BENCH_KEYS = {
    "cnn_batch1_median_ms",
    "correction_median_ms",
    "extract_median_ms",
    "extract_p99_ms",
    "ransac_median_ms",
    "speedup_vs_ransac",
}


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    path = tmp_path_factory.mktemp("scan") / "joint.h5"
    generate_dataset(load_config("test"), path, 36, seed=11, scan="full")
    return path


def test_evaluate_writes_the_report(scan, tmp_path):
    r = runner.invoke(
        app, ["evaluate", str(scan), "--method", "cnn", "--out", str(tmp_path), "--no-progress"]
    )
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "metrics.json").read_text())
    cnn = m["methods"]["cnn"]
    assert {"inner", "all", "points", "status_counts", "wrong_ok_rate", "sections", "noise"} <= set(
        cnn
    )
    assert [s["section"] for s in cnn["sections"]] == list(range(6))
    assert cnn["wall_s"] > 0 and m["n_profiles"] == 36
    # CNN + correction on a test-distribution joint (36 profiles all round it, the calibrated
    # reflections): inner corners under a millimetre (measured 0.55 mm with tjoint-v1)
    assert cnn["inner"]["mean_mm"] < 0.8
    assert (tmp_path / "report.md").read_text().count("![") >= 4


def test_bench_json_keys(scan, tmp_path):
    out = tmp_path / "bench.json"
    r = runner.invoke(app, ["bench", "--data", str(scan), "--n", "12", "--json", str(out)])
    assert r.exit_code == 0, r.output
    b = json.loads(out.read_text())
    assert BENCH_KEYS <= set(b)
    assert all(b[k] > 0 for k in BENCH_KEYS)
    assert b["speedup_vs_ransac"] == pytest.approx(b["ransac_median_ms"] / b["extract_median_ms"])
    assert "faster than RANSAC" in r.output


def test_demo_outputs(tmp_path):
    out = tmp_path / "demo"
    r = runner.invoke(app, ["demo", "--out", str(out), "--n", "24", "--workers", "1"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert set(m["methods"]) == {"cnn", "cnn-only", "ransac"}
    assert BENCH_KEYS <= set(m["bench"])
    for f in ("report.md", "fig4_noisy_profile.png", "fig6_sections.png", "joint_scan.h5"):
        assert (out / f).exists(), f
    assert "report:" in r.output and "faster than RANSAC" in r.output
    # The robot's seam path from the same results: 23 of the 24 profiles fitted here (one every
    # 120 mm round a 2.8 m seam; measured 1.07 mm RMS from the truth; 0.047 with the default 650).
    table = np.genfromtxt(out / "seam.csv", delimiter=",", names=True)
    assert table.dtype.names[-1] == "support_mm" and len(table) > 100
    text = " ".join(r.output.split())
    rms = float(text.split("simulated truth rms ")[1].split(" mm")[0])
    assert rms < 2.0


def test_evaluate_all_runs_every_method(scan, tmp_path):
    args = ["evaluate", str(scan), "--method", "all", "--limit", "4", "--out", str(tmp_path)]
    r = runner.invoke(app, [*args, "--no-report", "--no-progress"])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "metrics.json").read_text())
    want = ["cnn-only", "cnn", "ransac", "ransac-conventional", "derivative"]
    assert list(m["methods"]) == want
    assert all(sum(m["methods"][k]["status_counts"].values()) == 4 for k in want)


def test_bench_bad_data_is_one_line(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    r = runner.invoke(app, ["bench", "--data", str(bad)])
    assert r.exit_code == 2 and "bad.h5" in r.output and "Traceback" not in r.output


def test_bench_refuses_a_json_directory_before_timing(tmp_path):
    # The data file is never opened: the output is checked first (timing takes minutes).
    r = runner.invoke(
        app, ["bench", "--data", str(tmp_path / "missing.h5"), "--json", str(tmp_path)]
    )
    assert r.exit_code == 2 and "is a directory" in r.output and "missing.h5" not in r.output


def test_bench_without_data_simulates_the_models_groove_type():
    # It simulated T-joints whatever the model, and then refused them for the V-groove model.
    r = runner.invoke(app, ["bench", "--model", "vgroove-v1", "--n", "5", "--no-ransac"])
    assert r.exit_code == 0, r.output
    assert "simulate vgroove test profiles" in r.output and "extract" in r.output


def test_bad_options_and_outputs_leave_nothing_behind(scan, tmp_path):
    """One-line errors (exit 2) that write nothing: evaluate with a model that does not load
    leaves no folder; extract to a pipe or a device is refused up front, the pipe left as it was;
    a --groove-type that is not the model's, or not a groove type, is refused; a symbolic link
    is written through."""
    import os
    import stat

    def err(args):
        r = runner.invoke(app, [*map(str, args), "--no-progress"])
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        return r.exit_code, lines

    deep = tmp_path / "a" / "b" / "ev"
    code, lines = err(["evaluate", scan, "--out", deep, "--model", "no-such-model"])
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), lines
    assert not (tmp_path / "a").exists()
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    code, lines = err(["extract", scan, "--out", fifo])
    assert code == 2 and "is not a regular file" in lines[0], lines
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    code, lines = err(["extract", scan, "--out", tmp_path / "f.csv", "--groove-type", "vgroove"])
    assert code == 2 and "--groove-type vgroove: the model 'tjoint-v1' is for tjoint" in lines[0]
    code, lines = err(["extract", scan, "--out", tmp_path / "f.csv", "--groove-type", "butt"])
    assert code == 2 and "choose one of tjoint, vgroove" in lines[0], lines
    assert not (tmp_path / "f.csv").exists()
    link = tmp_path / "link.csv"
    link.symlink_to("features.csv")
    r = runner.invoke(app, ["extract", str(scan), "--out", str(link), "--no-progress"])
    assert r.exit_code == 0 and link.is_symlink() and (tmp_path / "features.csv").is_file()


def test_evaluate_refuses_a_file_without_ground_truth(scan, tmp_path):
    """Every true point NaN: nothing to compare against, refused before any folder is made."""
    import shutil

    import h5py

    src = tmp_path / "nan_truth.h5"
    shutil.copy(scan, src)
    with h5py.File(src, "r+") as f:
        f["features"][...] = np.nan
    out = tmp_path / "ev"
    r = runner.invoke(app, ["evaluate", str(src), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2 and "no profile has a complete ground truth" in r.stderr, r.output
    assert not out.exists()
