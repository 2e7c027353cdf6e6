"""User mistakes across the commands: one line on stderr, ``error: ...``, exit code 2, and no
output file left behind (the CLI audit of 2026-12-13)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app

runner = CliRunner()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    d = tmp_path_factory.mktemp("errors")
    generate_dataset(load_config("test"), d / "scan.h5", 20, seed=5, scan="full")
    (d / "scan.csv").write_text("profile,x,z\na,1.0,250.0\na,2.0,250.5\n")
    np.save(d / "arr.npy", np.zeros((2, 640, 2)))
    (d / "old.h5").write_text("not a dataset\n")
    return d


CASES = [
    (["info", "{d}/scan.csv"], "a text file (a CSV?), not an HDF5 file"),
    (["info", "{d}/arr.npy"], "a .npy array, not an HDF5 file"),
    (["bench", "--data", "{d}/scan.csv", "--no-ransac"], "not an HDF5 file"),
    (["simulate", "--n", "5", "--out", "{d}/new.csv"], "a dataset is an HDF5 file; name a .h5"),
    (["simulate", "--n", "5", "--out", "{d}/old.h5"], "exists and is not a dataset this reader"),
    (
        ["seam", "{d}/scan.h5", "--out", "{d}/path.csv", "--poses", "{d}/scan.csv"],
        "not a .npy file: poses are read from an (N, 4, 4) array",
    ),
    (["seam", "{d}/scan.h5", "--out", "{d}/path.json"], "written as CSV; name a .csv file"),
    (
        ["extract", "{d}/scan.h5", "--input-format", "csv-long", "--out", "{d}/f.csv"],
        "scan.h5: an HDF5 file, not a CSV text file",
    ),
    (
        ["extract", "{d}/arr.npy", "--input-format", "csv-wide", "--out", "{d}/f.csv"],
        "arr.npy: a .npy array, not a CSV text file",
    ),
    (
        ["seam", "{d}/scan.h5", "--out", "{d}/path.csv", "--spacing", "inf"],
        "--spacing must be a finite step",
    ),
]


@pytest.mark.parametrize(("args", "says"), CASES)
def test_one_line_error_and_nothing_written(files, args, says):
    before = {p.name for p in files.iterdir()}
    r = runner.invoke(app, [a.format(d=files) for a in args])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2, r.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], lines
    assert {p.name for p in files.iterdir()} == before
    assert (files / "old.h5").read_text() == "not a dataset\n"


def test_evaluate_says_when_a_method_places_no_points(files, tmp_path):
    """Flat plates only: RANSAC places no point on any profile, and the summary says so instead
    of printing NaN means."""
    import shutil

    import h5py

    flat = tmp_path / "flat.h5"
    shutil.copy(files / "scan.h5", flat)
    with h5py.File(flat, "r+") as f:
        p = f["profiles"][...]
        p[..., 1] = 250.0  # every profile a plate seen square-on
        f["profiles"][...] = p
    args = ["evaluate", str(flat), "--method", "ransac", "--no-report", "--no-progress"]
    r = runner.invoke(app, [*args, "--out", str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
    said = " ".join(r.stderr.split())
    assert "ransac: no points placed on any of 20 profiles (20 no_groove)" in said, said
    assert "nan" not in said
