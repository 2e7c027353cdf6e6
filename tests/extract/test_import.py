"""``weldgroove import``: labelled scans → a dataset file that ``evaluate`` and ``train`` read.

Known grooves in (constructed T-joints with exact corners), labels in the extractor's feature
columns; the dataset must hold exactly those profiles and labels, and evaluate on it must find
the constructed corners.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.features import GrooveFeatures, Status
from weldgroove.io.dataset import load_dataset
from weldgroove.io.importing import import_labelled
from weldgroove.io.profiles import (
    ProfileFileError,
    read_features,
    read_profiles,
    write_features,
)
from weldgroove.seam import to_world

IDS = ("scan_a", "scan_b", "scan_c", "scan_d", "scan_e", "scan_f")


@pytest.fixture(scope="module")
def grooves(make_tjoint):
    rng = np.random.default_rng(5)
    gs = [make_tjoint(psi=rng.uniform(95, 125), w_r=rng.uniform(4, 9)) for _ in IDS]
    return [g.profile for g in gs], np.array([g.truth for g in gs])


def _long_csv(path, profiles, ids=IDS, scale=1.0, mirror=False):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["profile", "x", "z"])
        for name, p in zip(ids, profiles, strict=True):
            for x, z in p:
                w.writerow([name, "" if np.isnan(x) else (-x if mirror else x) * scale, z * scale])
    return path


def _labels_csv(path, truth, ids, *, delim=",", scale=1.0, mirror=False, section=None, blank=()):
    """Label rows in the feature file's columns; ``blank``: ids whose P3 cell is left empty."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh, delimiter=delim)
        cols = ["profile", "status"] + [f"p{k}_{a}" for k in range(1, 6) for a in "xz"]
        w.writerow(cols + (["section"] if section is not None else []))
        for name in ids:
            i = IDS.index(name)
            pts = truth[i] * scale * ([-1.0, 1.0] if mirror else 1.0)
            cells = [repr(float(v)) for v in pts.ravel()]
            if delim == ";":
                cells = [c.replace(".", ",") for c in cells]
            if name in blank:
                cells[4] = ""
            w.writerow([name, "ok", *cells] + ([section[i]] if section is not None else []))
    return path


def test_import_round_trip_then_evaluate(tmp_path, grooves):
    profiles, truth = grooves
    prof = _long_csv(tmp_path / "scans.csv", profiles)
    # labels in another order, as a spreadsheet saves them (';', decimal commas); scan_c has no
    # label row, scan_e leaves P3 empty
    lab = _labels_csv(
        tmp_path / "labels.csv",
        truth,
        ["scan_f", "scan_b", "scan_a", "scan_d", "scan_e"],
        delim=";",
        section=[0, 1, 2, 3, 4, 5],
        blank=("scan_e",),
    )
    out = tmp_path / "real.h5"
    r = CliRunner().invoke(app, ["import", str(prof), "--labels", str(lab), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "4 labelled tjoint profiles of 6" in " ".join(r.output.split())
    assert "1 without a label row, 1 with a point left empty" in " ".join(r.output.split())
    ds = load_dataset(out)
    keep = [0, 1, 3, 5]  # the profile file's order
    assert ds.groove_type == "tjoint" and len(ds) == 4
    assert list(ds.meta["profile_id"]) == [IDS[i] for i in keep]
    np.testing.assert_array_equal(ds.meta["source_index"], keep)
    np.testing.assert_array_equal(ds.meta["section"], keep)  # section i was written for IDS[i]
    assert set(ds.meta["backend"]) == {"import"}
    np.testing.assert_allclose(ds.features, truth[keep], atol=1e-4)  # float32 storage
    for row, i in enumerate(keep):
        n = len(profiles[i])
        np.testing.assert_allclose(ds.profiles[row, :n], profiles[i], atol=1e-4, equal_nan=True)
    np.testing.assert_array_equal(ds.pose, np.broadcast_to(np.eye(4), (4, 4, 4)))
    assert ds.attrs["config"]["source"] == "weldgroove import"

    # evaluate reads it: RANSAC finds the constructed corners (exact grooves: ≤ 0.05 mm)
    res_dir = tmp_path / "eval"
    r = CliRunner().invoke(
        app, ["evaluate", str(out), "--method", "ransac", "--out", str(res_dir), "--no-progress"]
    )
    assert r.exit_code == 0, r.output
    m = json.loads((res_dir / "metrics.json").read_text())["methods"]["ransac"]
    assert m["status_counts"]["ok"] == 4
    assert all(p["max_mm"] < 0.05 for p in m["points"].values())
    assert [s["section"] for s in m["sections"]] == keep


def test_import_metres_mirror_and_poses_keep_world_coordinates(tmp_path, grooves):
    profiles, truth = grooves
    # a scanner mounted the other way round, exporting metres
    prof = _long_csv(tmp_path / "scans.csv", profiles, scale=1e-3, mirror=True)
    lab = _labels_csv(tmp_path / "labels.csv", truth, IDS, scale=1e-3, mirror=True)
    rng = np.random.default_rng(1)
    poses = np.tile(np.eye(4), (len(IDS), 1, 1))
    for T in poses:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        T[:3, :3] = q * np.sign(np.linalg.det(q))
        T[:3, 3] = rng.uniform(-500, 500, 3)
    np.save(tmp_path / "poses.npy", poses)
    out = tmp_path / "real.h5"
    args = ["import", str(prof), "--labels", str(lab), "--out", str(out), "--mirror"]
    r = CliRunner().invoke(app, [*args, "--poses", str(tmp_path / "poses.npy")])
    assert r.exit_code == 0, r.output
    ds = load_dataset(out)
    # stored as the extractor reads them: brace on -x, mm
    np.testing.assert_allclose(ds.features, truth, atol=1e-4)
    assert ds.attrs["config"]["label_units"] == "m" and ds.attrs["config"]["mirror"] is True
    # the same world points as the scanner's own frame and poses give
    scanner_frame = truth * [-1.0, 1.0]
    np.testing.assert_allclose(
        to_world(ds.features.astype(float), ds.pose), to_world(scanner_frame, poses), atol=1e-3
    )


def _invoke_error(args):
    r = CliRunner().invoke(app, args)
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    return r.exit_code, lines


@pytest.mark.parametrize(
    "case, expect",
    [
        ("unknown_id", "labels.csv:3: profile 'scan_z' is not in"),
        ("repeated_id", "labels.csv:3: profile 'scan_a' again (first on line 2)"),
        ("not_a_number", "labels.csv:2: p1_x value 'abc' is not a number"),
        ("wrong_units", "of profile 'scan_a' lies"),
        ("no_complete_row", "no label row gives all 5 points"),
        ("no_point_columns", "labels.csv:1: no point columns"),
    ],
)
def test_import_refuses_labels_that_do_not_fit(tmp_path, grooves, case, expect):
    profiles, truth = grooves
    prof = _long_csv(tmp_path / "scans.csv", profiles)
    lab = tmp_path / "labels.csv"
    if case == "unknown_id":
        _labels_csv(lab, truth, ["scan_a", "scan_b"])
        lab.write_text(lab.read_text().replace("scan_b", "scan_z"))
    elif case == "repeated_id":
        _labels_csv(lab, truth, ["scan_a", "scan_b"])
        lab.write_text(lab.read_text().replace("scan_b", "scan_a"))
    elif case == "not_a_number":
        _labels_csv(lab, truth, ["scan_a"])
        head, row = lab.read_text().splitlines()
        cells = row.split(",")
        cells[2] = "abc"
        lab.write_text(head + "\n" + ",".join(cells) + "\n")
    elif case == "wrong_units":
        _labels_csv(lab, truth, ["scan_a"], scale=1e3)  # µm
    elif case == "no_complete_row":
        _labels_csv(lab, truth, ["scan_a"], blank=("scan_a",))
    else:
        lab.write_text("profile,status\nscan_a,ok\n")
    out = tmp_path / "real.h5"
    code, lines = _invoke_error(["import", str(prof), "--labels", str(lab), "--out", str(out)])
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("error: ") and expect in lines[0], lines
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))  # nothing half-written


def test_import_refuses_bad_poses_and_options(tmp_path, grooves):
    profiles, truth = grooves
    prof = _long_csv(tmp_path / "scans.csv", profiles)
    lab = _labels_csv(tmp_path / "labels.csv", truth, IDS)
    out = tmp_path / "real.h5"
    base = ["import", str(prof), "--labels", str(lab), "--out", str(out)]
    np.save(tmp_path / "short.npy", np.tile(np.eye(4), (2, 1, 1)))
    scaled = np.tile(np.eye(4), (len(IDS), 1, 1))
    scaled[3, :3, :3] *= 2.0
    np.save(tmp_path / "scaled.npy", scaled)
    for extra, expect in [
        (["--poses", str(tmp_path / "short.npy")], "expected (6, 4, 4)"),
        (["--poses", str(tmp_path / "scaled.npy")], "pose 3 is not a rigid transform"),
        (["--groove-type", "fillet"], "--groove-type 'fillet': choose one of tjoint, vgroove"),
        (["--max-gap", "0"], "--max-gap must be a positive distance"),
    ]:
        code, lines = _invoke_error(base + extra)
        assert code == 2 and len(lines) == 1 and expect in lines[0], (extra, lines)
    code, lines = _invoke_error(["import", str(prof), "--labels", str(lab), "--out", str(prof)])
    assert code == 2 and "is the input file" in lines[0]
    # a V-groove has five points too, but a label file of four points is not a T-joint's
    four = tmp_path / "four.csv"
    four.write_text(
        "profile," + ",".join(f"p{k}_{a}" for k in range(1, 5) for a in "xz") + "\n"
        "scan_a," + ",".join(["1.0"] * 8) + "\n"
    )
    code, lines = _invoke_error(["import", str(prof), "--labels", str(four), "--out", str(out)])
    assert code == 2 and "4 points per row, a tjoint has 5" in lines[0]


def _result(points, status=Status.OK):
    return GrooveFeatures(
        points=np.asarray(points, float),
        status=status,
        groove_type="tjoint",
        noise_mask=np.zeros(10, bool),
        segment_rms={},
        rms_mm=0.01,
        method="cnn",
        initial=np.asarray(points, float),
        timings_ms={},
        message='a, message; with "quotes"',
    )


@pytest.mark.parametrize("suffix", [".csv", ".jsonl", ".json"])
def test_read_features_reads_what_write_features_writes(tmp_path, suffix):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-20, 260, (3, 5, 2))
    pts[1] = np.nan  # a failed profile: no points
    res = [_result(pts[0]), _result(pts[1], Status.NO_GROOVE), _result(pts[2])]
    path = write_features(tmp_path / f"f{suffix}", res, ["a", "b", "7"])
    t = read_features(path)
    assert t.names == ("a", "b", "7")
    assert t.status == ("ok", "no_groove", "ok")
    tol = 1e-4 if suffix == ".csv" else 0.0  # the CSV holds 4 decimals
    np.testing.assert_allclose(t.points, pts, atol=tol, rtol=0, equal_nan=True)


def test_read_features_takes_to_dict_records(tmp_path):
    pts = np.arange(10.0).reshape(5, 2)
    rec = {"profile": "p0", **_result(pts).to_dict()}
    path = tmp_path / "f.jsonl"
    path.write_text(json.dumps(rec) + "\n")
    t = read_features(path)
    np.testing.assert_array_equal(t.points[0], pts)
    with pytest.raises(ProfileFileError, match=r"f.jsonl:1: 'points' is not a list of 5"):
        path.write_text(json.dumps({"profile": "p0", "points": [[1, 2]] * 4}) + "\n")
        read_features(path, num_points=5)


def test_imported_file_is_training_data(tmp_path, grooves):
    from weldgroove.model.data import load_training_data

    profiles, truth = grooves
    prof = _long_csv(tmp_path / "scans.csv", profiles)
    lab = _labels_csv(tmp_path / "labels.csv", truth, IDS)
    ps, table = read_profiles(prof), read_features(lab)
    summary = import_labelled(ps, table, tmp_path / "real.h5", "tjoint")
    assert summary.n_written == 6 and summary.n_unlabelled == 0 and summary.label_units == "mm"
    assert summary.max_gap_mm < 0.5  # exact corners of constructed grooves lie on their profiles
    td = load_training_data(tmp_path / "real.h5")
    assert td.groove_type == "tjoint" and td.point_names == ("P1", "P2", "P3", "P4", "P5")
    np.testing.assert_allclose(td.labels, truth, atol=1e-4)
