"""Training: a short run learns, checkpoints load with weights_only, resume continues exactly."""

from __future__ import annotations

import csv

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from weldgroove.model.data import TrainingData, split_indices, split_parts  # noqa: E402
from weldgroove.model.train import (  # noqa: E402
    TrainArgs,
    euclidean_loss,
    load_checkpoint,
    train,
)

NAMES = ("P1", "P2", "P3", "P4", "P5")


@pytest.fixture(scope="module")
def data(grooves):
    p, lab = grooves
    return TrainingData(
        p, lab, "vgroove", NAMES, {"path": "synthetic V-grooves", "n_profiles": 400}
    )


def _args(tmp_path, name, epochs, **kw):
    return TrainArgs(
        data="synthetic", out=str(tmp_path / name), epochs=epochs, batch_size=32, threads=1, **kw
    )


def test_loss_is_the_mean_euclidean_distance_in_mm():
    pred = torch.zeros(2, 4)
    target = torch.tensor([[0.3, 0.4, 0.0, 0.0], [0.0, 0.0, 0.6, 0.8]])
    # Distances 0.5, 0, 0, 1.0 normalised units; times a 20 mm scale, mean = 7.5 mm.
    assert float(euclidean_loss(pred, target, 20.0)) == pytest.approx(7.5, abs=1e-5)


def test_split_is_seeded_disjoint_and_ten_percent():
    tr, va = split_indices(1000, 0.1, seed=3)
    assert len(va) == 100 and len(tr) == 900
    assert not set(tr) & set(va)
    _, va2 = split_indices(1000, 0.1, seed=3)
    assert np.array_equal(va, va2)
    assert not np.array_equal(va, split_indices(1000, 0.1, seed=4)[1])


def test_short_run_lowers_the_validation_error_threefold(tmp_path, data):
    # 400 profiles (360 train / 40 val), 10 epochs of 11 batches: the error falls from ≈ 10 mm
    # (untrained: points at the profile's median) to ≈ 2 mm.
    res = train(_args(tmp_path, "run", 10), data=data, progress=False)
    assert res["initial_val_mm"] > 5.0
    assert res["best_val_mm"] < res["initial_val_mm"] / 3
    rows = list(csv.DictReader(open(tmp_path / "run" / "log.csv")))
    assert [int(r["epoch"]) for r in rows] == list(range(10))
    # LR halved every round(10 / 6) = 2 epochs.
    lrs = [float(r["lr"]) for r in rows]
    assert lrs[0] == pytest.approx(1e-3) and lrs[2] == pytest.approx(5e-4)
    assert lrs[9] == pytest.approx(1e-3 / 16)
    best = load_checkpoint(tmp_path / "run" / "best.pt")  # weights_only=True
    assert set(best) >= {"model", "optimizer", "scheduler", "epoch", "args", "encoding"}
    assert best["args"]["epochs"] == 10 and best["val"]["mean_mm"] == res["best_val_mm"]


def test_resume_continues_as_if_never_stopped(tmp_path, data):
    full = train(_args(tmp_path, "full", 4, augment=True), data=data, progress=False)
    train(_args(tmp_path, "part", 2, augment=True), data=data, progress=False)
    resumed = train(_args(tmp_path, "part", 4, resume=True), data=data, progress=False)
    a = [r["val_mean_mm"] for r in full["history"]]
    b = [r["val_mean_mm"] for r in resumed["history"]]
    np.testing.assert_allclose(b, a, rtol=1e-4)
    wa = load_checkpoint(tmp_path / "full" / "checkpoint.pt")["model"]
    wb = load_checkpoint(tmp_path / "part" / "checkpoint.pt")["model"]
    for k in wa:
        torch.testing.assert_close(wb[k], wa[k], rtol=1e-4, atol=1e-5)


def test_a_run_directory_is_not_overwritten(tmp_path, data):
    train(_args(tmp_path, "run", 1), data=data, progress=False)
    with pytest.raises(FileExistsError, match="--resume"):
        train(_args(tmp_path, "run", 1), data=data, progress=False)


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="labels"):
        _args(tmp_path, "x", 1, labels="corners")
    with pytest.raises(ValueError, match="epochs"):
        _args(tmp_path, "x", 0)


def test_init_from_starts_at_the_parents_weights(tmp_path, data):
    parent = train(_args(tmp_path, "parent", 2), data=data, progress=False)
    child = train(
        _args(tmp_path, "child", 1, init_from=str(tmp_path / "parent")), data=data, progress=False
    )
    # Same seed, same split, the parent's best weights: the same validation error before training.
    assert child["initial_val_mm"] == pytest.approx(parent["best_val_mm"], rel=1e-6)
    ckpt = load_checkpoint(tmp_path / "child" / "checkpoint.pt")
    assert ckpt["parent"]["checkpoint"] == str(tmp_path / "parent")
    assert ckpt["parent"]["best_val_mm"] == pytest.approx(parent["best_val_mm"])


def test_init_from_keeps_the_parents_validation_split(tmp_path, data):
    # A child with another seed on the same data validates on the parent's validation profiles
    # (never trained on by either), so its error before training equals the parent's best.
    parent = train(_args(tmp_path, "parent", 2, seed=0), data=data, progress=False)
    child = train(
        _args(tmp_path, "child", 1, seed=5, init_from=str(tmp_path / "parent")),
        data=data,
        progress=False,
    )
    assert child["initial_val_mm"] == pytest.approx(parent["best_val_mm"], rel=1e-6)
    ckpt = load_checkpoint(tmp_path / "child" / "checkpoint.pt")
    assert ckpt["args"]["split_seed"] == 0 and ckpt["args"]["seed"] == 5
    assert ckpt["data"]["n_val"] == 40

    # Other data: the child's own seed draws the split; an explicit split seed is kept.
    other = TrainingData(
        data.profiles, data.labels, "vgroove", NAMES, {"path": "other grooves", "n_profiles": 400}
    )
    train(
        _args(tmp_path, "other", 1, seed=5, init_from=str(tmp_path / "parent")),
        data=other,
        progress=False,
    )
    assert load_checkpoint(tmp_path / "other" / "checkpoint.pt")["args"]["split_seed"] == 5
    train(
        _args(tmp_path, "explicit", 1, seed=5, split_seed=3, init_from=str(tmp_path / "parent")),
        data=data,
        progress=False,
    )
    assert load_checkpoint(tmp_path / "explicit" / "checkpoint.pt")["args"]["split_seed"] == 3


def test_init_from_another_part_of_the_same_file_warns(tmp_path, data, capsys):
    train(_args(tmp_path, "parent", 1, seed=0), data=data, progress=False)
    part = TrainingData(
        data.profiles[:300],
        data.labels[:300],
        "vgroove",
        NAMES,
        {"path": "synthetic V-grooves", "n_profiles": 300},
    )
    train(
        _args(tmp_path, "part", 1, seed=5, init_from=str(tmp_path / "parent")),
        data=part,
        progress=False,
    )
    assert "another part of this file" in capsys.readouterr().err
    assert load_checkpoint(tmp_path / "part" / "checkpoint.pt")["args"]["split_seed"] == 5


def test_split_of_stacked_files_is_each_files_own_split():
    train_idx, val_idx = split_parts((300, 100), 0.1, [2, 7])
    t0, v0 = split_indices(300, 0.1, 2)
    t1, v1 = split_indices(100, 0.1, 7)
    np.testing.assert_array_equal(val_idx, np.concatenate([v0, v1 + 300]))
    np.testing.assert_array_equal(train_idx, np.concatenate([t0, t1 + 300]))
    # one file: exactly split_indices
    for a, b in zip(split_parts((400,), 0.1, [5]), split_indices(400, 0.1, 5), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="one split seed per file"):
        split_parts((300, 100), 0.1, [2])


def _files_a_and_b(data):
    """Two one-file sources (the fixture's file A, a file B with the same profiles) and the two
    stacked, as ``--data A --data B`` reads them."""
    src_a = dict(data.source, labels="geometric", n_in_file_read=400)
    src_b = {"path": "grooves B", "n_profiles": 400, "n_in_file_read": 400, "labels": "geometric"}
    stacked = TrainingData(
        np.concatenate([data.profiles, data.profiles]),
        np.concatenate([data.labels, data.labels]),
        "vgroove",
        NAMES,
        {"path": ["synthetic V-grooves", "grooves B"], "n_profiles": 800, "files": [src_a, src_b]},
        parts=(400, 400),
    )
    return src_a, src_b, stacked


def test_init_from_keeps_the_split_of_each_file_the_parent_read(tmp_path, data):
    # Parent on file A (seed 0); child on A and B (seed 5): A keeps split seed 0, B gets 5, and
    # A's validation profiles are the parent's.
    src_a, _, stacked = _files_a_and_b(data)
    parent_a = TrainingData(data.profiles, data.labels, "vgroove", NAMES, src_a)
    train(_args(tmp_path, "parent-a", 1, seed=0), data=parent_a, progress=False)
    train(
        _args(tmp_path, "child", 1, seed=5, init_from=str(tmp_path / "parent-a")),
        data=stacked,
        progress=False,
    )
    ckpt = load_checkpoint(tmp_path / "child" / "checkpoint.pt")
    assert ckpt["args"]["split_seed"] == [0, 5]
    assert ckpt["data"]["n_val"] == 80


def test_the_split_of_a_file_an_earlier_run_of_the_chain_read_is_kept(tmp_path, data, capsys):
    # The stage-5 pattern without --split-seed: G on file A (seed 4), P on file B from G (seed
    # 6), C on A and B from P (seed 8). A keeps G's split, though P never read A: C validates on
    # no profile G or P trained on (before, A was split by C's own seed 8 and all of C's
    # validation profiles of A had been G's training profiles).
    src_a, src_b, both = _files_a_and_b(data)
    file_a = TrainingData(data.profiles, data.labels, "vgroove", NAMES, src_a)
    file_b = TrainingData(data.profiles, data.labels, "vgroove", NAMES, src_b)
    train(_args(tmp_path, "g", 1, seed=4), data=file_a, progress=False)
    train(
        _args(tmp_path, "p", 1, seed=6, init_from=str(tmp_path / "g")), data=file_b, progress=False
    )
    train(_args(tmp_path, "c", 1, seed=8, init_from=str(tmp_path / "p")), data=both, progress=False)
    ckpt = load_checkpoint(tmp_path / "c" / "checkpoint.pt")
    assert ckpt["args"]["split_seed"] == [4, 6]
    g_train, _ = split_indices(400, 0.1, 4)
    _, c_val = split_parts((400, 400), 0.1, [4, 6])
    assert not set(c_val[c_val < 400]) & set(g_train)
    assert "no run of its chain trained on" in capsys.readouterr().err
    # The record travels on: every file of the chain with its split, nearest run first.
    chain = ckpt["split_ancestry"]
    assert [(a["path"], a["split_seed"]) for a in chain] == [
        ("synthetic V-grooves", 4),
        ("grooves B", 6),
        ("grooves B", 6),
        ("synthetic V-grooves", 4),
    ]
