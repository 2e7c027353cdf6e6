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
    r = CliRunner().invoke(app, ["info", str(out)])
    assert r.exit_code == 0 and f"imported from {prof} (mm) with the labels of {lab}" in " ".join(
        r.output.split()
    ), r.output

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
        (["--max-label-gap", "0"], "--max-label-gap must be a positive distance"),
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


def test_import_leaves_out_unreviewed_rows_and_vendor_no_point_values(tmp_path, grooves):
    """A label file that is extract's output keeps its status column: rows whose status is an
    extractor verdict other than ok (nobody reviewed them) are left out and counted, unless
    --any-status; a profile point at a vendor's "no point" value (-99999) is stored invalid
    (training reads every finite point as surface); labels in µm are read with --label-units
    um; a label's "no value" mark is named."""
    profiles, truth = grooves
    prof = [p.copy() for p in profiles]
    prof[0][:5] = -99999.0  # five points the scanner did not see, as a vendor writes them
    src = _long_csv(tmp_path / "scans.csv", prof)
    lab = _labels_csv(tmp_path / "labels.csv", truth, IDS)
    text = lab.read_text().splitlines()
    text[2] = text[2].replace(",ok,", ",low_confidence,")  # scan_b
    text[3] = text[3].replace(",ok,", ",correction_rejected,")  # scan_c
    text[4] = text[4].replace(",ok,", ",,")  # scan_d: a corrected row, its status cleared
    lab.write_text("\n".join(text) + "\n")
    out = tmp_path / "real.h5"
    r = CliRunner().invoke(app, ["import", str(src), "--labels", str(lab), "--out", str(out)])
    said = " ".join(r.output.split())
    assert r.exit_code == 0, r.output
    assert "4 labelled tjoint profiles of 6" in said
    assert "1 with status low_confidence" in said and "1 with status correction_rejected" in said
    assert "5 points beyond ±1e4 mm stored as invalid" in said
    ds = load_dataset(out)
    assert list(ds.meta["profile_id"]) == ["scan_a", "scan_d", "scan_e", "scan_f"]
    assert np.isnan(ds.profiles[0, :5]).all() and np.isfinite(ds.profiles[0, 5:20]).all()
    args = ["import", str(src), "--labels", str(lab), "--out", str(out), "--any-status"]
    r = CliRunner().invoke(app, args)  # the file exists: refused, and left as it was
    assert r.exit_code == 2 and f"--out {out} exists; pass --overwrite" in r.stderr
    assert len(load_dataset(out)) == 4
    r = CliRunner().invoke(app, [*args, "--overwrite"])
    assert r.exit_code == 0 and "6 labelled tjoint profiles of 6" in " ".join(r.output.split())
    # labels in µm
    um = _labels_csv(tmp_path / "um.csv", truth, IDS, scale=1e3)
    args = ["import", str(src), "--labels", str(um), "--out", str(out), "--label-units", "um"]
    args.append("--overwrite")
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    np.testing.assert_allclose(load_dataset(out).features, truth, atol=1e-4)
    # a labeller's -99999 for a point they could not place
    mark = _labels_csv(tmp_path / "mark.csv", truth, ["scan_a"])
    head, row = mark.read_text().splitlines()
    cells = row.split(",")
    cells[6], cells[7] = "-99999", "-99999"  # P3
    mark.write_text(head + "\n" + ",".join(cells) + "\n")
    code, lines = _invoke_error(
        ["import", str(src), "--labels", str(mark), "--out", str(out), "--overwrite"]
    )
    assert (
        code == 2
        and "P3 of profile 'scan_a' is [-99999.0, -99999.0]: a 'no value' mark?" in (lines[0])
    )


def test_mirrored_poses_stay_rigid(tmp_path, grooves):
    """--mirror stores the scanner turned half a turn about its optical axis (x and y negated):
    a rigid pose that read_poses accepts, and the same world points."""
    from weldgroove.io.importing import read_poses

    profiles, truth = grooves
    src = _long_csv(tmp_path / "scans.csv", profiles, mirror=True)
    lab = _labels_csv(tmp_path / "labels.csv", truth, IDS, mirror=True)
    poses = np.tile(np.eye(4), (len(IDS), 1, 1))
    poses[:, :3, 3] = np.arange(len(IDS))[:, None] * [10.0, 0.0, 0.0]
    np.save(tmp_path / "poses.npy", poses)
    out = tmp_path / "real.h5"
    args = ["import", str(src), "--labels", str(lab), "--out", str(out), "--mirror"]
    r = CliRunner().invoke(app, [*args, "--poses", str(tmp_path / "poses.npy")])
    assert r.exit_code == 0, r.output
    ds = load_dataset(out)
    assert np.allclose(np.linalg.det(ds.pose[:, :3, :3]), 1.0)
    np.save(tmp_path / "stored.npy", ds.pose)
    read_poses(tmp_path / "stored.npy", len(IDS))  # a rigid transform: accepted
    np.testing.assert_allclose(
        to_world(ds.features.astype(float), ds.pose),
        to_world(truth * [-1.0, 1.0], poses),
        atol=1e-3,
    )


def test_labels_numbered_off_by_one_and_poses_in_metres_are_refused(tmp_path, make_tjoint):
    """Profiles numbered from 0 and labels from 1 (each label row names its profile's
    neighbour): the labels lie far from their profiles and near the neighbours' — refused, naming
    the shift. Poses whose translations are all below 1.5 are metres, not mm — refused."""
    # a scan along a seam: the groove drifts 3 mm across the view from profile to profile
    g = make_tjoint()
    drift = [np.array([3.0 * i, 0.0]) for i in range(12)]
    profiles = [g.profile + d for d in drift]
    truth = np.array([g.truth + d for d in drift])
    ids = [str(i) for i in range(12)]
    prof = _long_csv(tmp_path / "scans.csv", profiles, ids=ids)
    lab = tmp_path / "labels.csv"
    with lab.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["profile"] + [f"p{k}_{a}" for k in range(1, 6) for a in "xz"])
        for i in range(11):
            w.writerow([i + 1] + [repr(float(v)) for v in truth[i].ravel()])
    out = tmp_path / "real.h5"
    code, lines = _invoke_error(["import", str(prof), "--labels", str(lab), "--out", str(out)])
    assert code == 2 and "label ids off by one" in lines[0] and "profiles -1 in id" in lines[0], (
        lines
    )
    assert not out.exists()
    poses = np.tile(np.eye(4), (12, 1, 1))
    poses[:, 0, 3] = np.arange(12) * 0.002  # 2 mm steps written in metres
    np.save(tmp_path / "poses_m.npy", poses)
    lab_ok = tmp_path / "labels_ok.csv"
    lab_ok.write_text(
        "\n".join(
            [lab.read_text().splitlines()[0]]
            + [",".join([str(i)] + [repr(float(v)) for v in truth[i].ravel()]) for i in range(12)]
        )
        + "\n"
    )
    args = ["import", str(prof), "--labels", str(lab_ok), "--out", str(out)]
    code, lines = _invoke_error([*args, "--poses", str(tmp_path / "poses_m.npy")])
    assert code == 2 and "in metres? poses are mm" in lines[0], lines
    code, lines = _invoke_error(args)
    assert code == 0, lines


def test_evaluate_on_an_imported_file_keeps_ids_and_records_settings(tmp_path, grooves):
    """evaluate writes the user's profile ids (meta/profile_id) into features_<method>.csv and
    the --params settings into metrics.json, with the report too; --params with baselines only,
    a profile file instead of a dataset, and a feature file of unknown suffix are one-line errors."""
    profiles, truth = grooves
    prof = _long_csv(tmp_path / "scans.csv", profiles)
    lab = _labels_csv(tmp_path / "labels.csv", truth, ["scan_b", "scan_d", "scan_f"])
    out = tmp_path / "real.h5"
    r = CliRunner().invoke(app, ["import", str(prof), "--labels", str(lab), "--out", str(out)])
    assert r.exit_code == 0, r.output
    prm = tmp_path / "p.yaml"
    prm.write_text("max_apex_gap_mm: 4.0\n")
    res_dir = tmp_path / "ev"
    args = ["evaluate", str(out), "--method", "ransac", "--method", "cnn", "--out", str(res_dir)]
    r = CliRunner().invoke(app, [*args, "--params", str(prm), "--no-progress"])
    assert r.exit_code == 0, r.output
    m = json.loads((res_dir / "metrics.json").read_text())
    assert m["extractor_params"]["max_apex_gap_mm"] == 4.0
    rows = (res_dir / "features_ransac.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rows[1:]] == ["scan_b", "scan_d", "scan_f"]
    for bad, says in (
        (
            [
                "evaluate",
                str(out),
                "--method",
                "ransac",
                "--out",
                str(res_dir),
                "--params",
                str(prm),
            ],
            "no cnn method is evaluated",
        ),
        (["evaluate", str(prof), "--out", str(res_dir)], "make one from a profile file"),
        (["extract", str(prof), "--out", str(tmp_path / "f.xlsx")], "name a .csv, .jsonl or .json"),
        (
            [
                "extract",
                str(prof),
                "--out",
                str(tmp_path / "f.csv"),
                "--method",
                "ransac",
                "--params",
                str(prm),
            ],
            "--method ransac has its own",
        ),
    ):
        code, lines = _invoke_error(bad)
        assert code == 2 and len(lines) == 1 and says in lines[0], (bad, lines)


def test_settings_that_no_profile_could_pass_are_refused():
    from weldgroove.extract import ExtractorParams

    with pytest.raises(ValueError, match=r"min_bead_extent .* must be below max_bead_extent"):
        ExtractorParams(min_bead_extent=1.5)
    with pytest.raises(ValueError, match=r"min_apex_gap_mm .* must be below max_apex_gap_mm"):
        ExtractorParams(min_apex_gap_mm=3.0)
