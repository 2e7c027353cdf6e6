"""Profile readers and feature writers, the CLI's one-line errors, metrics and metrics.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.evaluate.metrics import error_stats, method_metrics, point_errors, wrong_ok_rate
from weldgroove.features import GrooveFeatures, Status, failed
from weldgroove.io.profiles import (
    ProfileFileError,
    apply_conventions,
    feature_columns,
    read_profiles,
    write_features,
)


def _profile(m=640):
    x = np.linspace(-40, 40, m)
    return np.c_[x, 250 + 0.1 * np.abs(x)]


def test_csv_long_with_vendor_conventions(tmp_path):
    f = tmp_path / "long.csv"
    f.write_text(
        "profile,x,z,intensity\n"
        "scan-1,-1.0,250.0,10\n"
        "scan-1,0.0,,0\n"  # empty: invalid
        "scan-1,1.0,inf,0\n"  # ROS: +Inf = no point
        "scan-1,2.0,0,0\n"  # SDK: z = 0 = no point (with zero_invalid)
        "scan-2,5.0,251.0,3\n"
        "scan-2,6.0,NaN,3\n"
    )
    ps = read_profiles(f, zero_invalid=True)
    assert ps.fmt == "csv-long" and ps.names == ("scan-1", "scan-2") and ps.units == "mm"
    assert ps.profiles.shape == (2, 4, 2)
    np.testing.assert_array_equal(ps.profiles[0, 0], [-1.0, 250.0])
    assert np.isnan(ps.profiles[0, 1:]).all()
    np.testing.assert_array_equal(ps.profiles[1, 0], [5.0, 251.0])
    assert np.isnan(ps.profiles[1, 1:]).all()  # NaN and padding
    assert ps.notes == (
        "1 of 2 profiles hold fewer points than the longest (4): a long CSV should list invalid "
        "points too (empty or nan); their columns are padded at the end",
    )
    kept = read_profiles(f, zero_invalid=False)
    np.testing.assert_array_equal(kept.profiles[0, 3], [2.0, 0.0])


def test_csv_long_in_metres_is_scaled(tmp_path):
    p = _profile(50) / 1000.0
    f = tmp_path / "m.csv"
    f.write_text("profile,x,z\n" + "".join(f"0,{float(x)!r},{float(z)!r}\n" for x, z in p))
    auto = read_profiles(f)
    assert auto.units == "m"
    np.testing.assert_allclose(auto.profiles[0], p * 1000.0)
    forced = read_profiles(f, units="mm")
    np.testing.assert_allclose(forced.profiles[0], p)
    assert read_profiles(f, units="m").units == "m"


def test_csv_wide_with_pitch_and_zero_invalid(tmp_path):
    f = tmp_path / "wide.csv"
    f.write_text(
        ",".join(f"z{j}" for j in range(16))
        + "\n250,0,251,inf"
        + ",252" * 12
        + "\n252,253,,254"
        + ",255" * 12
        + "\n"
    )
    ps = read_profiles(f, x_pitch=0.5, zero_invalid=True)
    assert ps.fmt == "csv-wide" and ps.profiles.shape == (2, 16, 2) and ps.notes == ()
    # x_j = (j - 7.5) * 0.5, exact
    np.testing.assert_array_equal(ps.profiles[0, :4, 0], [-3.75, np.nan, -2.75, np.nan])
    np.testing.assert_array_equal(ps.profiles[1, :4, 0], [-3.75, -3.25, np.nan, -2.25])
    np.testing.assert_array_equal(ps.profiles[1, :4, 1], [252, 253, np.nan, 254])
    assert ps.profiles[0, -1, 0] == 3.75
    with pytest.raises(ProfileFileError, match="x-pitch"):
        read_profiles(f)


def test_csv_wide_rows_keep_their_places(tmp_path):
    # A row of empty cells is a profile without points (not a blank line to skip): the results
    # stay row for row with the file. A delimiter closing every 641-cell row is not a column.
    z = np.full((3, 640), 250.0)
    lines = [",".join(f"{v:g}" for v in row) + "," for row in z]
    lines.insert(1, "," * 640)
    f = tmp_path / "wide.csv"
    f.write_text("\n".join(lines) + "\n\n")
    ps = read_profiles(f, x_pitch=0.1)
    assert ps.profiles.shape == (4, 640, 2) and ps.names == ("0", "1", "2", "3")
    assert np.isnan(ps.profiles[1]).all() and np.isfinite(ps.profiles[[0, 2, 3]]).all()
    assert ps.profiles[0, 0, 0] == pytest.approx(-31.95)  # (0 - 639 / 2) * 0.1: no 641st column
    # One mistyped value in the first row is reported, not taken for a header.
    bad = tmp_path / "typo.csv"
    bad.write_text("250,25o.5" + ",251" * 14 + "\n" + "250," * 15 + "252\n")
    with pytest.raises(ProfileFileError, match=r"typo.csv:1: column 2 value '25o.5'"):
        read_profiles(bad, x_pitch=0.1)


def test_csv_wide_in_metres_keeps_the_pitch_in_mm(tmp_path):
    f = tmp_path / "m.csv"
    z = 0.25 + 0.0005 * np.abs(np.arange(17) - 8)  # 17 values: x_j = (j - 8) * 0.5 mm
    f.write_text(",".join(f"{v:.4f}" for v in z) + "\n")
    for units in ("auto", "m"):
        ps = read_profiles(f, x_pitch=0.5, units=units)
        assert ps.units == "m"
        np.testing.assert_allclose(ps.profiles[0, :, 0], (np.arange(17) - 8) * 0.5, atol=1e-12)
        np.testing.assert_allclose(ps.profiles[0, :, 1], z * 1000.0, atol=1e-9)


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("comma.csv", "profile,x,z\na,-1.5,250.25\na,0.5,\nb,2,251.5\n"),
        ("excel_de.csv", "profile;x;z\na;-1,5;250,25\na;0,5;\nb;2;251,5\n"),
        ("semicolon_point.csv", "profile;x;z\na;-1.5;250.25\na;0.5;nan\nb;2;251.5\n"),
        ("tabs.tsv", "profile\tx\tz\na\t-1.5\t250.25\na\t0.5\t\nb\t2\t251.5\n"),
        ("windows.csv", "\ufeffprofile,x,z\r\na,-1.5,250.25\r\na,0.5,inf\r\nb,2,251.5\r\n"),
        ("quoted.csv", '"profile","x","z"\n"a","-1.5","250.25"\n"a","0.5",""\n"b","2","251.5"\n'),
    ],
)
def test_csv_long_as_spreadsheets_write_it(tmp_path, name, text):
    """Byte-order mark, CRLF, ';' or tab delimiters with decimal commas, quoted cells: the same
    two profiles."""
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    ps = read_profiles(path, units="mm")
    assert ps.fmt == "csv-long" and ps.names == ("a", "b")
    want = np.array([[[-1.5, 250.25], [np.nan, np.nan]], [[2.0, 251.5], [np.nan, np.nan]]])
    np.testing.assert_array_equal(ps.profiles, want)


def test_csv_wide_with_semicolons_and_decimal_commas(tmp_path):
    path = tmp_path / "wide.csv"
    # 17 columns z1..z17 (x_j = (j - 8) * 0.5): the last is an empty cell the header names, so
    # it is an invalid point, not a closing delimiter.
    path.write_text(
        ";".join(f"z{j}" for j in range(1, 18))
        + "\n250,5;251,25"
        + ";252" * 14
        + ";\n0;252;253,75"
        + ";254" * 14
        + "\n"
    )
    ps = read_profiles(path, x_pitch=0.5, zero_invalid=True, units="mm")
    assert ps.fmt == "csv-wide" and ps.profiles.shape == (2, 17, 2)
    np.testing.assert_array_equal(ps.profiles[0, [0, 1, -1], 1], [250.5, 251.25, np.nan])
    np.testing.assert_array_equal(ps.profiles[1, :3, 1], [np.nan, 252, 253.75])
    np.testing.assert_array_equal(ps.profiles[1, :3, 0], [np.nan, -3.5, -3.0])  # centred
    bad = tmp_path / "bad.csv"
    bad.write_text("profile;x;z\na;1,2,3;250\n")
    with pytest.raises(ProfileFileError, match=r"bad.csv:2: x value '1,2,3' is not a number"):
        read_profiles(bad)


def test_npy_single_and_stack(tmp_path):
    p = _profile()
    p[5] = [0.0, 0.0]
    np.save(tmp_path / "one.npy", p)
    np.save(tmp_path / "many.npy", np.stack([p, p]).astype(np.float32))
    one = read_profiles(tmp_path / "one.npy", zero_invalid=True)
    assert one.profiles.shape == (1, 640, 2) and np.isnan(one.profiles[0, 5]).all()
    many = read_profiles(tmp_path / "many.npy")
    assert many.profiles.shape == (2, 640, 2) and many.profiles.dtype == np.float64
    np.save(tmp_path / "bad.npy", np.zeros((3, 3)))
    with pytest.raises(ProfileFileError, match=r"bad.npy: shape \(3, 3\)"):
        read_profiles(tmp_path / "bad.npy")
    # Files that are not one .npy array, and an empty array: one line each.
    (tmp_path / "zero.npy").write_bytes(b"")
    np.savez(tmp_path / "arch.npz", p)
    (tmp_path / "arch.npz").rename(tmp_path / "arch.npy")
    (tmp_path / "text.npy").write_text("profile,x,z\n")
    for name, says in (
        ("zero.npy", "empty file"),
        ("arch.npy", "a .npz archive"),
        ("text.npy", "not a .npy file"),
    ):
        with pytest.raises(ProfileFileError, match=f"{name}: {says}"):
            read_profiles(tmp_path / name)
    for shape in [(0, 640, 2), (0, 2), (2, 0, 2)]:
        np.save(tmp_path / "empty.npy", np.zeros(shape))
        with pytest.raises(ProfileFileError, match=r"empty.npy: shape .* holds no profile points"):
            read_profiles(tmp_path / "empty.npy")


@pytest.mark.parametrize(
    "text,line,reason",
    [
        ("profile,x,z\na,1,250\na,2,abc\n", 3, "z value 'abc' is not a number"),
        ("profile,x,z\na,1,250\na,2\n", 3, "2 fields, the header has 3"),
        ("profile,x\na,1\n", 1, "lacks the column 'z'"),
        ("profile,x,z\n", 2, "no data rows"),
        ("", 1, "empty file"),
    ],
)
def test_bad_csv_names_file_and_line(tmp_path, text, line, reason):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ProfileFileError) as exc:
        read_profiles(f)
    msg = str(exc.value)
    assert msg.startswith(f"{f}:{line}: ") and reason in msg and "\n" not in msg


def test_cli_bad_line_exits_2_with_one_line(tmp_path):
    f = tmp_path / "scan.csv"
    f.write_text("profile,x,z\n0,1.0,250\n0,2.0,250\n0,x3,250\n")
    res = CliRunner().invoke(app, ["extract", str(f), "--out", str(tmp_path / "o.csv")])
    assert res.exit_code == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines == [f"error: {f}:4: x value 'x3' is not a number"]
    missing = CliRunner().invoke(app, ["extract", str(tmp_path / "nope.csv"), "--out", "o.csv"])
    assert missing.exit_code == 2 and "no such file" in missing.stderr


def test_cli_refuses_to_write_over_its_input_or_into_a_directory(tmp_path):
    f = tmp_path / "scan.csv"
    f.write_text("profile,x,z\n0,1.0,250\n0,2.0,250\n")
    before = f.read_bytes()
    res = CliRunner().invoke(app, ["extract", str(f), "--out", str(tmp_path / "." / "scan.csv")])
    assert res.exit_code == 2 and "is the input file" in res.stderr
    assert f.read_bytes() == before
    res = CliRunner().invoke(app, ["extract", str(f), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "is a directory" in res.stderr
    res = CliRunner().invoke(app, ["evaluate", str(f), "--out", str(f)])
    assert res.exit_code == 2 and "is a file" in res.stderr
    res = CliRunner().invoke(app, ["extract", str(f), "--out", str(f / "x.csv")])
    assert res.exit_code == 2 and f"{f} is a file, not a folder" in res.stderr
    # nothing is made for an input that cannot be read
    res = CliRunner().invoke(
        app, ["extract", str(tmp_path / "no.csv"), "--out", str(tmp_path / "d" / "f.csv")]
    )
    assert res.exit_code == 2 and not (tmp_path / "d").exists()
    # a missing output folder is made (as simulate, seam and export do)
    out = tmp_path / "new" / "dir" / "f.csv"
    res = CliRunner().invoke(app, ["extract", str(f), "--out", str(out), "--method", "ransac"])
    assert res.exit_code == 0, res.output
    assert out.read_text().splitlines()[0].startswith("profile,status,p1_x")
    # profile ids that make the same file name get one plot each
    two = tmp_path / "two.csv"
    two.write_text("profile,x,z\na/b,1.0,250\na/b,2.0,250\na_b,1.0,250\na_b,2.0,250\n")
    plots = tmp_path / "plots"
    res = CliRunner().invoke(
        app, ["extract", str(two), "--out", str(out), "--method", "ransac", "--plot", str(plots)]
    )
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in plots.iterdir()) == ["profile_a_b.png", "profile_a_b_row1.png"]


def test_conventions_and_writers(tmp_path):
    p, units = apply_conventions(np.array([[[1.0, 0.0], [2.0, np.inf], [3.0, 250.0]]]), True)
    assert units == "mm" and np.isnan(p[0, :2]).all()
    good = GrooveFeatures(
        points=np.arange(10.0).reshape(5, 2),
        status=Status.OK,
        groove_type="tjoint",
        noise_mask=np.array([True, False, True]),
        rms_mm=0.0123,
    )
    bad = failed(Status.TOO_FEW_POINTS, "tjoint", 5, 3, "cnn", "3 valid points, need 40")
    out = write_features(tmp_path / "f.csv", [good, bad], ["a", "b"])
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == feature_columns(5)
    assert lines[1].startswith("a,ok,0.0000,1.0000,") and ",0.0123,2," in lines[1]
    assert lines[2].startswith("b,too_few_points,,,")
    out = write_features(tmp_path / "f.jsonl", [good, bad], ["a", "b"])
    rows = [json.loads(ln) for ln in out.read_text().splitlines()]
    assert rows[0]["p5_z"] == 9.0 and rows[0]["n_noise"] == 2
    assert rows[1]["p1_x"] is None and rows[1]["status"] == "too_few_points"
    # .json is one strict JSON document (an array of the same objects), not JSON lines
    out = write_features(tmp_path / "f.json", [good, bad], ["a", "b"])
    doc = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert doc == rows


def test_metric_functions():
    truth = np.zeros((4, 5, 2))
    pred = truth.copy()
    pred[:, :, 0] = [[0.1] * 5, [0.2] * 5, [3.0] + [0.0] * 4, [np.nan] * 5]
    err = point_errors(pred, truth)
    st = error_stats(err[:, [1, 3]])
    assert st["mean_mm"] == pytest.approx(0.1) and st["n"] == 6 and st["n_missing"] == 2
    statuses = [Status.OK, Status.LOW_CONFIDENCE, Status.OK, Status.TOO_FEW_POINTS]
    assert wrong_ok_rate(err, statuses) == pytest.approx(0.25)
    m = method_metrics(pred, truth, statuses, ("P1", "P2", "P3", "P4", "P5"))
    assert m["status_counts"]["ok"] == 2 and m["status_counts"]["no_groove"] == 0
    assert m["points"]["P1"]["max_mm"] == pytest.approx(3.0)
    assert m["all_ok"]["n"] == 10 and m["ok_rate"] == 0.5


def test_evaluate_writes_metrics_json(tmp_path, make_tjoint, write_dataset):
    rng = np.random.default_rng(0)
    profiles, feats = [], []
    for _ in range(4):
        g = make_tjoint(psi=rng.uniform(95, 125), w_r=rng.uniform(4, 9))
        profiles.append(g.profile)
        feats.append(g.truth)
    n = len(profiles)
    path = write_dataset(tmp_path / "tiny.h5", profiles, feats, config={"test": True})
    out = tmp_path / "eval"
    res = CliRunner().invoke(
        app, ["evaluate", str(path), "--method", "ransac", "--out", str(out), "--no-progress"]
    )
    assert res.exit_code == 0, res.output
    m = json.loads((out / "metrics.json").read_text())
    r = m["methods"]["ransac"]
    for key in ("inner", "all"):
        assert set(r[key]) >= {"mean_mm", "p50_mm", "p95_mm", "max_mm"}
    assert set(r["points"]) == {"P1", "P2", "P3", "P4", "P5"}
    assert sum(r["status_counts"].values()) == n
    # Exact constructed grooves: RANSAC finds every corner (measured ≤ 0.003 mm, all ok).
    assert r["status_counts"]["ok"] == n and r["wrong_ok_rate"] == 0.0
    assert all(r["points"][k]["max_mm"] < 0.05 for k in r["points"])


def test_write_features_is_whole_or_nothing(tmp_path):
    five = failed(Status.TOO_FEW_POINTS, "tjoint", 5, 3, "cnn", "")
    four = failed(Status.TOO_FEW_POINTS, "x", 4, 3, "cnn", "")
    out = tmp_path / "f.csv"
    with pytest.raises(ValueError, match="different numbers of points"):
        write_features(out, [five, four])
    assert list(tmp_path.iterdir()) == []
