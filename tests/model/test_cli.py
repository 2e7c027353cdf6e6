"""End to end through the CLI: a tiny dataset file → weldgroove train → export → load → predict.

This is the run CI makes: it trains a tiny model from an HDF5 file of schema v1 (written with the
simulator's DatasetWriter from exact synthetic scans) and loads the exported model with
onnxruntime alone.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("onnxscript")
dataset = pytest.importorskip("weldgroove.io.dataset")

from typer.testing import CliRunner  # noqa: E402

from weldgroove.cli import app  # noqa: E402
from weldgroove.sensor import ScannerSpec  # noqa: E402


def _write(path, profiles, labels):
    n = len(profiles)
    meta = {
        "joint_id": np.zeros(n, np.int64),
        "phi_deg": np.zeros(n),
        "psi_deg": np.full(n, 180.0),
        "section": np.arange(n, dtype=np.int64),
        "root_width": np.full(n, 4.0),
        "groove_angle": np.full(n, 60.0),
        "seed": np.zeros(n, np.int64),
        "backend": np.array(["profile2d"] * n),
    }
    with dataset.DatasetWriter(
        path, "vgroove", ("P1", "P2", "P3", "P4", "P5"), ScannerSpec(), {"source": "test"}
    ) as w:
        w.append(
            profiles=profiles,
            ideal=profiles,
            features=labels,
            features_derivative=labels,
            pose=np.broadcast_to(np.eye(4), (n, 4, 4)).copy(),
            meta=meta,
        )


@pytest.fixture(scope="module")
def files(tmp_path_factory, make_grooves):
    root = tmp_path_factory.mktemp("cli")
    p, lab = make_grooves(300, np.random.default_rng(21))
    _write(root / "train.h5", p, lab)
    p, lab = make_grooves(60, np.random.default_rng(22))
    _write(root / "test.h5", p, lab)
    return root


def test_train_export_and_load(files):
    runner = CliRunner()
    run = files / "run"
    res = runner.invoke(
        app,
        [
            "train",
            "--data",
            str(files / "train.h5"),
            "--out",
            str(run),
            "--epochs",
            "3",
            "--batch-size",
            "32",
            "--threads",
            "1",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(open(run / "log.csv")))
    assert len(rows) == 3
    out = files / "models" / "tiny-v1.onnx"
    res = runner.invoke(
        app, ["export", str(run), "--out", str(out), "--test-data", str(files / "test.h5")]
    )
    assert res.exit_code == 0, res.output
    card = json.loads(out.with_suffix(".json").read_text())
    assert card["training"]["command"].startswith("weldgroove train --data")
    assert card["training"]["data"]["n_profiles"] == 300
    assert card["metrics"]["n"] == 60 and set(card["metrics"]["per_point"]) == {
        "P1",
        "P2",
        "P3",
        "P4",
        "P5",
    }
    assert card["metrics"]["onnx_vs_torch_max_abs_mm"] <= 1e-4

    from weldgroove.model.runtime import OnnxGrooveModel

    model = OnnxGrooveModel.load(out)
    assert model.predict(np.zeros((640, 2))).shape == (5, 2)


def test_resume_extends_a_run(files):
    runner = CliRunner()
    run = files / "run2"
    base = [
        "train",
        "--data",
        str(files / "train.h5"),
        "--out",
        str(run),
        "--batch-size",
        "32",
        "--threads",
        "1",
        "--no-progress",
    ]
    assert runner.invoke(app, [*base, "--epochs", "1"]).exit_code == 0
    res = runner.invoke(app, [*base, "--epochs", "1"])
    assert res.exit_code == 2 and "--resume" in res.output
    res = runner.invoke(app, [*base, "--epochs", "2", "--resume"])
    assert res.exit_code == 0, res.output
    assert len(list(csv.DictReader(open(run / "log.csv")))) == 2


def test_user_errors_are_one_line(files):
    res = CliRunner().invoke(
        app, ["train", "--data", str(files / "none.h5"), "--out", str(files / "x"), "--epochs", "1"]
    )
    assert res.exit_code == 2 and "no dataset file" in res.output


def test_augment_config_file_overrides_the_defaults(files):
    cfg = files / "aug.yaml"
    cfg.write_text("p_ghosts: 0.0\nspike_mm: [2.0, 5.0]\n")
    run = files / "run-aug"
    base = ["train", "--data", str(files / "train.h5"), "--out", str(run), "--epochs", "1"]
    opts = ["--batch-size", "32", "--threads", "1", "--max-profiles", "64", "--no-progress"]
    res = CliRunner().invoke(app, [*base, *opts, "--augment-config", str(cfg)])
    assert res.exit_code == 0, res.output
    aug = json.loads((run / "args.json").read_text())["augmentation"]
    assert aug["p_ghosts"] == 0.0 and aug["spike_mm"] == [2.0, 5.0]
    assert aug["p_affine"] == 0.9  # untouched fields keep their defaults
    cfg.write_text("p_ghost: 0.0\n")
    res = CliRunner().invoke(app, [*base, *opts, "--augment-config", str(cfg)])
    assert res.exit_code == 2 and "unknown field(s) p_ghost" in res.output
