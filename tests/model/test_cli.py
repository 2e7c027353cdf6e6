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
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.io import dataset
from weldgroove.sensor import ScannerSpec


def _write(write_dataset, path, profiles, labels, spec=None):
    n = len(profiles)
    meta = {
        "psi_deg": np.full(n, 180.0),
        "section": np.arange(n, dtype=np.int64),
        "root_width": np.full(n, 4.0),
        "groove_angle": np.full(n, 60.0),
        "backend": np.array(["profile2d"] * n),
    }
    write_dataset(path, profiles, labels, "vgroove", meta=meta, spec=spec)


@pytest.fixture(scope="module")
def files(tmp_path_factory, make_grooves, write_dataset):
    root = tmp_path_factory.mktemp("cli")
    p, lab = make_grooves(300, np.random.default_rng(21))
    _write(write_dataset, root / "train.h5", p, lab)
    p, lab = make_grooves(60, np.random.default_rng(22))
    _write(write_dataset, root / "test.h5", p, lab)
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
    test = dataset.load_dataset(files / "test.h5")
    pred = model.predict(np.asarray(test.profiles, np.float64))
    err = np.hypot(*(pred - np.asarray(test.features, np.float64)).transpose(2, 0, 1))
    # The loaded model reproduces the card's held-out metrics (same ONNX file, same encoding).
    assert abs(err.mean() - card["metrics"]["all_mean_mm"]) < 1e-4
    assert abs(err[:, 1].mean() - card["metrics"]["per_point"]["P2"]["mean_mm"]) < 1e-4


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
    # A file that is not a checkpoint, for --init-from or export: one line, and no run folder.
    fake = files / "fake.pt"
    fake.write_bytes(b"not a checkpoint")
    base = ["train", "--data", str(files / "train.h5"), "--epochs", "1", "--no-progress"]
    res = CliRunner().invoke(app, [*base, "--out", str(files / "y"), "--init-from", str(fake)])
    assert res.exit_code == 2 and "not a weldgroove training checkpoint" in res.output
    assert not (files / "x").exists() and not (files / "y").exists()
    res = CliRunner().invoke(app, ["export", str(fake), "--out", str(files / "z.onnx")])
    assert res.exit_code == 2 and "not a weldgroove training checkpoint" in res.output
    assert not (files / "z.onnx").exists()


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


def test_train_on_several_files_splits_each_file_as_alone(files, make_grooves, write_dataset):
    from weldgroove.model.data import load_training_data
    from weldgroove.model.train import load_checkpoint

    def train(out, *extra):
        opts = ["--epochs", "1", "--batch-size", "32", "--threads", "1", "--no-progress"]
        return CliRunner().invoke(app, ["train", "--out", str(files / out), *opts, *extra])

    p, lab = make_grooves(100, np.random.default_rng(23))
    _write(write_dataset, files / "more.h5", p, lab)
    data = ["--data", str(files / "train.h5"), "--data", str(files / "more.h5")]
    res = train("run-two", *data, "--seed", "4")
    assert res.exit_code == 0, res.output
    ckpt = load_checkpoint(files / "run-two" / "checkpoint.pt")
    src = ckpt["data"]
    assert src["path"] == [str(files / "train.h5"), str(files / "more.h5")]
    assert [f["n_profiles"] for f in src["files"]] == [300, 100]
    assert src["n_profiles"] == 400 and src["n_val"] == 30 + 10
    assert ckpt["args"]["data"] == src["path"] and ckpt["args"]["split_seed"] == 4
    assert (
        f"--data {files / 'train.h5'} --data {files / 'more.h5'} --out" in ckpt["args"]["command"]
    )
    # The stacked data: the first file's profiles, then the second's.
    both = load_training_data(src["path"])
    np.testing.assert_array_equal(both.profiles[300:], p)
    assert both.part_sizes == (300, 100)
    # Profiles written in falling x are read in rising x, labels as they are.
    _write(write_dataset, files / "falling.h5", p[:, ::-1], lab)
    back = load_training_data(files / "falling.h5")
    np.testing.assert_array_equal(back.profiles, p)
    np.testing.assert_array_equal(back.labels, lab)
    assert (
        back.source["reversed_profiles"] == 100
        and both.source["files"][1]["reversed_profiles"] == 0
    )

    # A child on the same two files, initialised from a run on the first alone (split seed 2),
    # keeps that file's split and draws the new file's from its own seed.
    assert train("run-solo", *data[:2], "--seed", "2").exit_code == 0
    res = train("run-child", *data, "--seed", "7", "--init-from", str(files / "run-solo"))
    assert res.exit_code == 0, res.output
    assert load_checkpoint(files / "run-child" / "checkpoint.pt")["args"]["split_seed"] == [2, 7]
    assert "kept of" in res.output

    # The card names each file; mismatched seeds and files are refused in one line.
    out = files / "models" / "two-v1.onnx"
    assert (
        CliRunner().invoke(app, ["export", str(files / "run-two"), "--out", str(out)]).exit_code
        == 0
    )
    card = json.loads(out.with_suffix(".json").read_text())
    assert len(card["training"]["data"]["files"]) == 2
    assert card["training"]["data_command"] == [None, None]  # not made by `weldgroove simulate`
    res = train("x3", *data, *["--split-seed", "1"] * 3)
    assert res.exit_code == 2 and "one per data file" in res.output
    wide, wide_lab = make_grooves(10, np.random.default_rng(24), m=1024)
    _write(write_dataset, files / "wide.h5", wide, wide_lab, ScannerSpec(n_points=1024))
    res = train("x4", *data[:2], "--data", str(files / "wide.h5"))
    assert res.exit_code == 2 and "cannot be trained on together" in res.output


def test_data_command_remakes_the_stored_config_or_is_none():
    from weldgroove.model.export import simulate_command
    from weldgroove.simulate.config import load_config

    def source(**kwargs):
        gen = load_config("train", overrides={"groove": "tjoint"}, **kwargs).to_json_dict()
        return {"path": "d.h5", "config": {"generator": gen, "n": 50, "seed": 3, "mode": "random"}}

    base = "weldgroove simulate --groove tjoint --n 50 --distribution train --seed 3"
    assert simulate_command(source()) == f"{base} --out d.h5"
    assert simulate_command(source(config_file="robust")) == f"{base} --config robust --out d.h5"
    heavy = simulate_command(source(preset="heavy-reflection"))
    assert heavy == f"{base} --preset heavy-reflection --out d.h5"
    # A config no shipped file gives (a user's YAML, an older distribution): no command.
    odd = source()
    odd["config"]["generator"]["poses_per_scene"] = 3
    assert simulate_command(odd) is None
    assert simulate_command({"path": "d.h5"}) is None


def test_a_failed_export_leaves_the_model_there_as_it_was(files):
    runner = CliRunner()
    run = files / "run-keep"
    base = ["train", "--data", str(files / "train.h5"), "--out", str(run), "--epochs", "1"]
    assert runner.invoke(app, [*base, "--batch-size", "32", "--no-progress"]).exit_code == 0
    out = files / "keep" / "keep-v1.onnx"
    res = runner.invoke(app, ["export", str(run), "--out", str(out)])
    assert res.exit_code == 0, res.output
    before = out.read_bytes(), out.with_suffix(".json").read_bytes()
    bad = files / "flipped.h5"
    data = bytearray((files / "test.h5").read_bytes())
    for i in range(2048, len(data), 101):
        data[i] ^= 0xA5
    bad.write_bytes(bytes(data))
    for test_data in (files / "missing.h5", bad):
        res = runner.invoke(
            app, ["export", str(run), "--out", str(out), "--test-data", str(test_data)]
        )
        assert res.exit_code == 2 and test_data.name in res.output, res.output
        assert (out.read_bytes(), out.with_suffix(".json").read_bytes()) == before
        assert sorted(p.name for p in out.parent.iterdir()) == ["keep-v1.json", "keep-v1.onnx"]


def test_resume_to_more_epochs_follows_the_longer_schedule(files):
    """6 epochs resumed to 12: from epoch 6 on the learning rate is that of a 12-epoch run (halved
    every 2 epochs), and the card records both commands."""
    runner = CliRunner()
    base = ["train", "--data", str(files / "train.h5"), "--batch-size", "32", "--threads", "1"]
    base += ["--max-profiles", "80", "--no-progress"]
    short, full = files / "lr-short", files / "lr-full"
    assert runner.invoke(app, [*base, "--out", str(short), "--epochs", "6"]).exit_code == 0
    res = runner.invoke(app, [*base, "--out", str(short), "--epochs", "12", "--resume"])
    assert res.exit_code == 0, res.output
    assert runner.invoke(app, [*base, "--out", str(full), "--epochs", "12"]).exit_code == 0
    lr = {d: [float(r["lr"]) for r in csv.DictReader(open(d / "log.csv"))] for d in (short, full)}
    assert lr[short][:6] == [1e-3 * 0.5**e for e in range(6)]  # the 6-epoch run: every epoch
    assert lr[short][6:] == lr[full][6:] == [1e-3 * 0.5 ** (e // 2) for e in range(6, 12)]
    out = files / "models" / "lr-short.onnx"
    assert runner.invoke(app, ["export", str(short), "--out", str(out)]).exit_code == 0
    training = json.loads(out.with_suffix(".json").read_text())["training"]
    command = training["command"]
    assert command.count("weldgroove train") == 2
    assert "--epochs 12" in command and "--resume" in command
    # the whole run, whichever epoch the exported best checkpoint is
    assert training["epochs_run"] == 12 and training["last_log_row"]["epoch"] == 11
    # and the run's arguments, whichever checkpoint holds the weights (best.pt keeps those of
    # the leg it was written in: a best epoch before the resume had epochs 6, no resume)
    assert training["args"]["epochs"] == 12 and training["args"]["resume"] is True
