"""Vendor-style scanner exports (the audit of ``weldgroove extract`` on them, findings F1–F19):
each small constructed file is either read to the points it was written with, or refused with
one line ``file:line: reason``.

Tolerances: points written with 4–6 decimals are compared exactly where the reader's arithmetic
is exact (pitch multiples of 0.5, 0.25) and to 1e-9 mm otherwise; a value scaled from m or µm
to 1e-9 mm relative to the scale.
"""

from __future__ import annotations

import gzip

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.io.profiles import ProfileFileError, apply_conventions, read_profiles

M = 20  # columns of the wide test files (at least 16 are needed)


def _z(k: int, m: int = M) -> np.ndarray:
    """Profile k of a wide file: a V around column m/2, 250 + k mm deep, 0.25 mm steps."""
    return 250.0 + k + 0.25 * np.abs(np.arange(m) - m // 2)


def _row(z, delim=";", comma=True, digits=4) -> str:
    cells = ["" if not np.isfinite(v) else f"{v:.{digits}f}" for v in z]
    if comma:
        cells = [c.replace(".", ",") for c in cells]
    return delim.join(cells)


def _x(m: int, pitch: float) -> np.ndarray:
    return (np.arange(m) - (m - 1) / 2) * pitch


def _err(path, *args, **kw) -> str:
    with pytest.raises(ProfileFileError) as exc:
        read_profiles(path, *args, **kw)
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def _cli(*args):
    res = CliRunner().invoke(app, [str(a) for a in args])
    return res, [ln for ln in res.stderr.splitlines() if ln.strip()]


# F2: a separate x row (Keyence LJ-X profile exports) ----------------------------------------


def test_x_row_gives_the_x_of_every_profile(tmp_path):
    x = np.round(np.linspace(-9.5, 9.5, M) * 0.7, 4)  # any strictly monotonic x, not a pitch
    f = tmp_path / "xrow.csv"
    f.write_text(_row(x) + "\n" + "".join(_row(_z(k)) + "\n" for k in range(3)))
    ps = read_profiles(f)
    assert ps.fmt == "csv-wide" and ps.names == ("0", "1", "2")  # the x row is no profile
    assert ps.profiles.shape == (3, M, 2)
    for k in range(3):
        np.testing.assert_allclose(ps.profiles[k, :, 0], x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ps.profiles[k, :, 1], _z(k), rtol=0, atol=1e-12)
    assert ps.notes == (
        f"line 1: {M} strictly monotonic values read as the x of every column (-6.65 … 6.65)",
    )
    # With --x-pitch too it is refused (which x is meant?), at the x row's line.
    assert _err(f, x_pitch=0.14) == (
        f"{f}:1: the first row holds {M} strictly increasing values without a gap: the x of every "
        "column (an x row)? Leave out --x-pitch to read it so, or put a header line above it if "
        "it is a profile"
    )
    res, lines = _cli("extract", f, "--out", tmp_path / "o.csv", "--x-pitch", "0.14")
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {f}:1: ")


def test_x_row_descending_in_metres_with_a_gap_in_the_z_rows(tmp_path):
    x = -_x(M, 0.5) / 1000.0  # x falling along the columns, metres
    z = _z(0) / 1000.0
    z[3] = np.nan
    f = tmp_path / "xrow_m.csv"
    f.write_text(_row(x, ",", False, 7) + "\n" + _row(z, ",", False, 7) + "\n")
    ps = read_profiles(f)
    assert ps.units == "m" and ps.profiles.shape == (1, M, 2)
    np.testing.assert_allclose(
        ps.profiles[0, :, 0], np.where(np.isnan(z), np.nan, x * 1000), rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(ps.profiles[0, :, 1], z * 1000, atol=1e-9)


def test_column_number_header_is_a_header_not_an_x_row(tmp_path):
    f = tmp_path / "numbered.csv"
    f.write_text(",".join(map(str, range(M))) + "\n" + _row(_z(0), ",", comma=False) + "\n")
    ps = read_profiles(f, x_pitch=0.5)
    assert ps.names == ("0",)
    np.testing.assert_array_equal(ps.profiles[0, :, 0], _x(M, 0.5))
    np.testing.assert_allclose(ps.profiles[0, :, 1], _z(0), atol=1e-12)
    # pandas' to_csv with its index column: an unnamed first column holding the row number.
    pd = tmp_path / "pandas.csv"
    pd.write_text("," + ",".join(map(str, range(M))) + "\n0," + _row(_z(0), ",", False) + "\n")
    assert _err(pd, x_pitch=0.5) == (
        f"{pd}:1: the header's first 1 column(s) ('') are not z columns (those are '0' … "
        f"'{M - 1}'); leave them out with --skip-columns 1"
    )
    ps = read_profiles(pd, x_pitch=0.5, skip_columns=1)
    np.testing.assert_array_equal(ps.profiles[0, :, 0], _x(M, 0.5))
    np.testing.assert_allclose(ps.profiles[0, :, 1], _z(0), atol=1e-12)


# F1: leading timestamp / encoder columns ---------------------------------------------------


def test_leading_non_z_columns_are_refused_by_name_then_skipped(tmp_path):
    f = tmp_path / "ts.csv"
    head = "Timestamp;Encoder;" + ";".join(f"Z{j}" for j in range(M))
    rows = [f"1000,{k}33;{120 * k};" + _row(_z(k)) for k in range(3)]
    f.write_text(head + "\n" + "\n".join(rows) + "\n")
    assert _err(f, x_pitch=0.5) == (
        f"{f}:1: the header's first 2 column(s) ('Timestamp', 'Encoder') are not z columns "
        f"(those are 'Z0' … 'Z{M - 1}'); leave them out with --skip-columns 2"
    )
    assert "--skip-columns 2" in _err(f, x_pitch=0.5, skip_columns=1)
    ps = read_profiles(f, x_pitch=0.5, skip_columns=2)
    assert ps.profiles.shape == (3, M, 2)
    for k in range(3):
        np.testing.assert_array_equal(ps.profiles[k, :, 0], _x(M, 0.5))  # not shifted
        np.testing.assert_allclose(ps.profiles[k, :, 1], _z(k), atol=1e-12)
    res, lines = _cli(
        "extract", f, "--out", tmp_path / "o.csv", "--x-pitch", "0.5", "--method", "ransac"
    )
    assert res.exit_code == 2 and lines == [
        "error: " + str(_err(f, x_pitch=0.5)),
    ]


def test_headerless_counter_column_is_noted_and_skipped(tmp_path):
    f = tmp_path / "counter.csv"
    f.write_text("".join(f"{100 + k};" + _row(_z(k % 3)) + "\n" for k in range(12)))
    ps = read_profiles(f, x_pitch=0.5)
    assert ps.profiles.shape == (12, M + 1, 2)  # read as written, but said:
    assert ps.notes == (
        "column 1 rises from row to row (100 … 111): a timestamp or counter? If it holds no z "
        "values, leave it out with --skip-columns 1",
    )
    ps = read_profiles(f, x_pitch=0.5, skip_columns=1)
    assert ps.notes == () and ps.profiles.shape == (12, M, 2)
    np.testing.assert_array_equal(ps.profiles[4, :, 0], _x(M, 0.5))
    np.testing.assert_allclose(ps.profiles[4, :, 1], _z(1), atol=1e-12)


def test_headers_that_do_not_name_z_columns_are_refused(tmp_path):
    trailing = tmp_path / "trailing.csv"
    trailing.write_text(
        ",".join(f"Z{j}" for j in range(M)) + ",Intensity\n" + _row(_z(0), ",", False) + ",7\n"
    )
    assert _err(trailing, x_pitch=0.5) == (
        f"{trailing}:1: the header's columns after 'Z{M - 1}' ('Intensity') are not z columns: "
        "a wide CSV ends with its z columns"
    )
    names = tmp_path / "names.csv"
    names.write_text(",".join(["a", "b", "c"] * 7) + "\n" + _row(_z(0, 21), ",", False) + "\n")
    assert _err(names, x_pitch=0.5) == (
        f"{names}:1: cannot tell the z columns from the header ('a', 'b', 'c', …): a wide CSV's "
        "header names one z column each, numbered (Z0, Z1, …)"
    )


# F11: a delimiter closing every row --------------------------------------------------------


def test_closing_delimiter_at_any_point_count(tmp_path):
    f = tmp_path / "w20.csv"
    f.write_text("".join(_row(_z(k)) + ";\n" for k in range(2)))
    ps = read_profiles(f, x_pitch=0.5)
    assert ps.profiles.shape == (2, M, 2)
    np.testing.assert_array_equal(ps.profiles[0, :, 0], _x(M, 0.5))  # centred on 20, not 21
    assert ps.notes == (
        f"every row ends in a delimiter: read as closing the row, not as an empty {M + 1}th "
        f"column ({M} values a row)",
    )
    # At a scanner's count (640 here) no note; a header line ending in the delimiter too.
    g = tmp_path / "w640.csv"
    g.write_text(";".join(f"Z{j}" for j in range(640)) + ";\n" + _row(_z(0, 640)) + ";\n")
    ps = read_profiles(g, x_pitch=0.25)
    assert ps.profiles.shape == (1, 640, 2) and ps.notes == ()
    np.testing.assert_array_equal(ps.profiles[0, :, 0], _x(640, 0.25))
    # 639 values and a delimiter make 640 cells, a scanner's count: the empty last column is an
    # edge point no row saw (as before), not a delimiter.
    h = tmp_path / "w639.csv"
    h.write_text(_row(_z(0, 639)) + ";\n")
    ps = read_profiles(h, x_pitch=0.25)
    assert ps.profiles.shape == (1, 640, 2) and np.isnan(ps.profiles[0, -1]).all()
    # A header that names the last column keeps it (an invalid point in every row).
    named = tmp_path / "named.csv"
    named.write_text(";".join(f"Z{j}" for j in range(M + 1)) + "\n" + _row(_z(0)) + ";\n")
    ps = read_profiles(named, x_pitch=0.5)
    assert ps.profiles.shape == (1, M + 1, 2) and np.isnan(ps.profiles[0, -1]).all()


# F10: x falling along the columns ----------------------------------------------------------


def test_negative_pitch_reads_descending_columns(tmp_path):
    f = tmp_path / "desc.csv"
    f.write_text(_row(_z(0)[::-1]) + "\n")
    ps = read_profiles(f, x_pitch=-0.5)
    np.testing.assert_array_equal(ps.profiles[0, :, 0], -_x(M, 0.5))  # 4.75 … -4.75
    assert ps.profiles[0, 0, 0] == 4.75
    np.testing.assert_allclose(ps.profiles[0, :, 1], _z(0)[::-1], atol=1e-12)
    for bad in (0.0, float("nan")):
        assert _err(f, x_pitch=bad) == (
            f"{f}: x pitch must be a non-zero number of mm (negative: x falls along the "
            f"columns), got {bad}"
        )


def test_extractor_on_descending_columns_gives_the_ascending_points(tmp_path, make_tjoint):
    from weldgroove.extract import make_extractor

    g = make_tjoint(psi=110, w_r=7)
    ok = np.isfinite(g.profile).all(axis=1)
    xp, zp = g.profile[ok, 0], g.profile[ok, 1]
    order = np.argsort(xp)
    pitch = 0.125
    zg = np.interp(_x(640, pitch), xp[order], zp[order], left=np.nan, right=np.nan)
    up, down = tmp_path / "up.csv", tmp_path / "down.csv"
    up.write_text(_row(zg, ",", False) + "\n")
    down.write_text(_row(zg[::-1], ",", False) + "\n")
    a = read_profiles(up, x_pitch=pitch)
    b = read_profiles(down, x_pitch=-pitch)
    np.testing.assert_array_equal(a.profiles[0], b.profiles[0, ::-1])
    fx = make_extractor("cnn", model="tjoint-v1")  # it reverses a falling profile itself
    ra, rb = fx(a.profiles[0]), fx(b.profiles[0])
    assert ra.status == rb.status
    np.testing.assert_allclose(rb.points, ra.points, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rb.noise_mask, ra.noise_mask[::-1])  # in the file's columns
    # and the points are where the groove is (measured: ok, 0.0005 mm from the true corners)
    assert np.abs(ra.points - g.truth).max() < 0.5


# F3 / F4 / F15: comment lines, sep= lines, headers, delimiters ------------------------------

_LONG = np.array([[-1.5, 250.25], [0.5, np.nan], [2.0, 251.5]])


def _long_lines(delim=",", comma=False):
    out = []
    for i, (x, z) in enumerate(_LONG):
        cells = ["a" if i < 2 else "b", f"{x:g}", "" if np.isnan(z) else f"{z:g}"]
        if comma:
            cells = [c.replace(".", ",") for c in cells]
        out.append(delim.join(cells))
    return out


_WANT = np.array([[[-1.5, 250.25], [np.nan, np.nan]], [[2.0, 251.5], [np.nan, np.nan]]])


@pytest.mark.parametrize(
    ("name", "text"),
    [
        (
            "comments.csv",
            "# Keyence LJ-X8000 Navigator export\n# Unit: mm\nprofile,x,z\n"
            + "\n".join(_long_lines())
            + "\n# end of export\n",
        ),
        (
            "timestamp.csv",
            "timestamp,encoder,profile,x,z\n"
            + "".join(f"1000.{i},{i},{ln}\n" for i, ln in enumerate(_long_lines())),
        ),
        ("sepline.csv", "sep=;\nprofile;x;z\n" + "\n".join(_long_lines(";", True)) + "\n"),
        ("units.csv", "Profile;X [mm];Z [mm]\n" + "\n".join(_long_lines(";", True)) + "\n"),
        ("trailing_rows.csv", "profile,x,z\n" + "".join(ln + ",\n" for ln in _long_lines())),
        ("trailing_head.csv", "profile,x,z,\n" + "\n".join(_long_lines()) + "\n"),
    ],
)
def test_long_csv_layouts_read_the_same_points(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    ps = read_profiles(f)
    assert ps.fmt == "csv-long" and ps.names == ("a", "b") and ps.units == "mm"
    np.testing.assert_array_equal(ps.profiles, _WANT)


def test_wide_csv_after_a_comment_block_takes_the_data_delimiter(tmp_path):
    f = tmp_path / "wide_comment.csv"
    f.write_text(
        "# Micro-Epsilon scanCONTROL 2610-100\n# Unit: mm\n"
        + _row(_z(0))
        + "\n# a comment between rows\n"
        + _row(_z(1))
        + "\n"
    )
    ps = read_profiles(f, x_pitch=0.5)
    assert ps.names == ("0", "1")
    np.testing.assert_allclose(ps.profiles[..., 1], [_z(0), _z(1)], atol=1e-12)
    np.testing.assert_array_equal(ps.profiles[1, :, 0], _x(M, 0.5))


def test_excel_na_cells_are_invalid_and_a_row_starting_with_one_is_a_profile(tmp_path):
    z = _z(0)
    cells = _row(z).split(";")
    cells[0] = cells[5] = "#N/A"
    f = tmp_path / "na.csv"
    f.write_text(";".join(cells) + "\n" + _row(_z(1)) + "\n")
    ps = read_profiles(f, x_pitch=0.5)
    assert ps.names == ("0", "1")  # the first row is no comment line
    assert np.isnan(ps.profiles[0, [0, 5]]).all()
    np.testing.assert_allclose(ps.profiles[0, 1:5, 1], z[1:5], atol=1e-12)
    bad = tmp_path / "ref.csv"
    cells[5] = "#REF!"
    bad.write_text(";".join(cells) + "\n")
    assert _err(bad, x_pitch=0.5) == f"{bad}:1: column 6 value '#REF!' is not a number"


def test_a_narrow_wide_file_looks_like_a_long_one(tmp_path):
    f = tmp_path / "narrow.csv"
    f.write_text("id;x;z\na;1,5;250\na;2,5;251\n")
    assert _err(f, x_pitch=0.5) == (
        f"{f}:1: 3 values a row, too few for a wide CSV (one profile a row of z values, at "
        "least 16); it looks like a long CSV (one point a row): give it a header line naming "
        "its columns profile, x, z"
    )


def test_header_units_are_used_or_refused(tmp_path):
    m = tmp_path / "metres.csv"
    m.write_text("Profile;X [m];Z [m]\na;-0,0015;0,25025\nb;0,002;0,2515\n")
    ps = read_profiles(m)
    assert ps.units == "m"
    np.testing.assert_allclose(ps.profiles[:, 0], [[-1.5, 250.25], [2.0, 251.5]], atol=1e-9)
    assert _err(m, units="mm") == (f"{m}:1: the header gives the coordinates in m, --units says mm")
    px = tmp_path / "px.csv"
    px.write_text("profile,x (px),z (px)\na,1,2\n")
    assert _err(px) == f"{px}:1: column 'x (px)': unit 'px' is not mm, m or µm"
    mixed = tmp_path / "mixed.csv"
    mixed.write_text("profile,x [mm],z [m]\na,1,2\n")
    assert _err(mixed) == f"{mixed}:1: the header names different units ('x [mm]', 'z [m]')"
    two = tmp_path / "two.csv"
    two.write_text("profile;x;X [mm];z\na;1;1;2\n")
    assert _err(two) == f"{two}:1: header 'profile;x;X [mm];z' has 2 columns 'x' ('x', 'X [mm]')"
    # the header is shown as written, with its own delimiter
    noz = tmp_path / "noz.csv"
    noz.write_text("Profile;X [mm];Height [mm]\na;1;2\n")
    assert _err(noz) == (
        f"{noz}:1: header 'Profile;X [mm];Height [mm]' lacks the column 'z' (a long CSV names "
        "its columns profile, x, z)"
    )


# F5 / F6: long CSVs with points left out, and appended exports ------------------------------


def test_profiles_with_points_left_out_are_noted(tmp_path):
    f = tmp_path / "omit.csv"
    rows = [f"0,{j},{250 + j}" for j in range(6)] + [f"1,{j},{250 + j}" for j in (0, 1, 4, 5)]
    f.write_text("profile,x,z\n" + "\n".join(rows) + "\n")
    ps = read_profiles(f)
    assert ps.notes == (
        "1 of 2 profiles hold fewer points than the longest (6): a long CSV should list invalid "
        "points too (empty or nan); their columns are padded at the end",
    )
    np.testing.assert_array_equal(ps.profiles[1, :4, 0], [0, 1, 4, 5])  # in file order
    assert np.isnan(ps.profiles[1, 4:]).all()
    res, lines = _cli("extract", f, "--out", tmp_path / "o.csv", "--method", "ransac")
    assert res.exit_code == 0 and f"note: {f}: {ps.notes[0]}" in lines


def test_a_profile_id_that_comes_back_is_refused(tmp_path):
    f = tmp_path / "concat.csv"
    block = "".join(f"{k},{j},{250 + j}\n" for k in range(2) for j in range(3))
    f.write_text("profile,x,z\n" + block + block)
    assert _err(f) == (
        f"{f}:8: profile '0' again after other profiles (its rows ended on line 4): a profile's "
        "rows must be contiguous (two exports appended?)"
    )


# F7 / F8 / F9: sentinels and units ---------------------------------------------------------


def test_metres_are_found_past_a_sentinel(tmp_path):
    f = tmp_path / "m_sentinel.csv"
    f.write_text("profile,x,z\na,-0.0015,0.25025\na,-99999,-99999\na,0.002,0.2515\n")
    ps = read_profiles(f)
    assert ps.units == "m"
    np.testing.assert_allclose(ps.profiles[0, [0, 2]], [[-1.5, 250.25], [2.0, 251.5]], atol=1e-9)
    # the sentinel is left far out of range, where the extractor takes it as invalid
    assert (np.abs(ps.profiles[0, 1]) > 1e4).all()
    w = tmp_path / "w_sentinel.csv"
    zm = _z(0) / 1000
    zm[2] = -99999
    w.write_text(_row(zm, ",", False) + "\n")
    assert read_profiles(w, x_pitch=0.5).units == "m"
    # z in µm (all beyond 1e4): not taken for metres by what is left (the pitch is mm)
    um = tmp_path / "w_um.csv"
    um.write_text(_row(_z(0) * 1000, ",", False, 0) + "\n")
    assert read_profiles(um, x_pitch=0.5).units == "mm"
    ps = read_profiles(um, x_pitch=0.5, units="um")
    np.testing.assert_allclose(ps.profiles[0, :, 1], _z(0), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ps.profiles[0, :, 0], _x(M, 0.5))


def test_invalid_values_and_micrometres(tmp_path):
    f = tmp_path / "sent.csv"
    f.write_text("profile,x,z\na,-1500,250250\na,500,-999.9999\na,2000,251500\n")
    ps = read_profiles(f, units="um", invalid_values=[-999.9999])
    assert ps.units == "um"
    np.testing.assert_allclose(ps.profiles[0, [0, 2]], [[-1.5, 250.25], [2.0, 251.5]], atol=1e-9)
    assert np.isnan(ps.profiles[0, 1]).all()
    # a float32 .npy holds -999.9999 rounded: still matched
    p = np.array([[[-1.5, 250.25], [0.5, -999.9999], [2.0, 251.5]]], np.float32)
    np.save(tmp_path / "s.npy", p)
    ps = read_profiles(tmp_path / "s.npy", invalid_values=[-999.9999])
    assert np.isnan(ps.profiles[0, 1]).all() and np.isfinite(ps.profiles[0, [0, 2]]).all()
    # the existing positional call of apply_conventions is unchanged
    q, units = apply_conventions(np.array([[[1.0, 0.0], [2.0, 250.0]]]), True, "mm")
    assert units == "mm" and np.isnan(q[0, 0]).all() and q[0, 1, 1] == 250.0
    res, lines = _cli(
        "extract",
        f,
        "--out",
        tmp_path / "o.csv",
        "--method",
        "ransac",
        "--units",
        "um",
        "--invalid-value",
        "-999.9999",
        "--invalid-value",
        "-99999",
        "--no-progress",
    )
    assert res.exit_code == 0, res.output
    assert any("(csv-long, um)" in ln for ln in lines)


# F13 / F14: compressed and non-UTF-8 files --------------------------------------------------


def test_gzip_csv_is_read(tmp_path):
    text = "profile,x,z\n" + "\n".join(_long_lines()) + "\n"
    f = tmp_path / "scan.csv.gz"
    with gzip.open(f, "wt") as fh:
        fh.write(text)
    np.testing.assert_array_equal(read_profiles(f).profiles, _WANT)
    other = tmp_path / "scan.dat"
    other.write_bytes(f.read_bytes())
    np.testing.assert_array_equal(read_profiles(other, fmt="csv-long").profiles, _WANT)
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(f.read_bytes()[:-12])
    assert _err(cut).startswith(f"{cut}: not a readable gzip file (")
    np.save(tmp_path / "a.npy", _WANT)
    with gzip.open(tmp_path / "a.npy.gz", "wb") as fh:
        fh.write((tmp_path / "a.npy").read_bytes())
    assert "cannot tell the format from the suffix '.npy.gz'" in _err(tmp_path / "a.npy.gz")


def test_windows_1252_header_is_read_and_data_must_be_utf8(tmp_path):
    f = tmp_path / "cp.csv"
    f.write_bytes("profile;x;z;Intensität\na;-1,5;250,25;0\nb;2;251,5;0\n".encode("cp1252"))
    ps = read_profiles(f)
    assert ps.names == ("a", "b") and ps.notes == ("line 1 is not UTF-8: read as Windows-1252",)
    np.testing.assert_array_equal(ps.profiles[:, 0], [[-1.5, 250.25], [2.0, 251.5]])
    bad = tmp_path / "cp_id.csv"
    bad.write_bytes("profile;x;z\na;1;250\nMessung-ä;1;250\n".encode("cp1252"))
    assert _err(bad) == (
        f"{bad}:3: not UTF-8 text (byte 0xe4 at column 9); save the file as UTF-8 "
        "(Excel: 'CSV UTF-8')"
    )
    u16 = tmp_path / "u16.csv"
    u16.write_bytes("profile,x,z\na,1,250\n".encode("utf-16"))
    assert _err(u16) == f"{u16}:1: UTF-16 text; save the file as UTF-8"


# F19: options that do not apply are refused ------------------------------------------------


def test_options_that_do_not_apply_are_refused(tmp_path, write_dataset):
    f = tmp_path / "long.csv"
    f.write_text("profile,x,z\n" + "\n".join(_long_lines()) + "\n")
    assert _err(f, x_pitch=0.1) == (
        f"{f}: --x-pitch applies to a wide CSV only; this file is read as csv-long"
    )
    assert _err(f, skip_columns=1) == (
        f"{f}: --skip-columns applies to a wide CSV only; this file is read as csv-long"
    )
    np.save(tmp_path / "p.npy", _WANT)
    assert "--x-pitch applies to a wide CSV only" in _err(tmp_path / "p.npy", x_pitch=0.1)
    h5 = _tiny_dataset(tmp_path / "d.h5", write_dataset)
    for kw, says in (
        ({"units": "m"}, "--units m does"),
        ({"zero_invalid": True}, "--zero-invalid does"),
        ({"invalid_values": [-1.0], "units": "um"}, "--units um and --invalid-value do"),
    ):
        assert _err(h5, **kw) == (
            f"{h5}: {says} not apply to an HDF5 dataset (always mm, NaN = invalid)"
        )
    assert "--x-pitch applies" in _err(h5, x_pitch=0.1)
    assert read_profiles(h5, units="mm").fmt == "h5"
    res, lines = _cli("extract", h5, "--out", tmp_path / "o.csv", "--units", "m")
    assert res.exit_code == 2 and lines == [f"error: {_err(h5, units='m')}"]


def _tiny_dataset(path, write_dataset):
    x = np.linspace(-20, 20, 64)
    prof = np.stack([np.c_[x, 250 + np.abs(x)]] * 2)
    return write_dataset(path, prof, np.zeros((2, 5, 2)), config={"test": True})


# F16: plots ---------------------------------------------------------------------------------


def test_plot_leaves_sentinels_out_and_wraps_the_reason(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from weldgroove.cli._extract import _plot
    from weldgroove.features import Status, failed

    seen = {}

    def record(fig, *args, **kwargs):
        ax = fig.axes[0]
        seen["xlim"], seen["ylim"] = ax.get_xlim(), ax.get_ylim()
        seen["title"] = ax.get_title()

    monkeypatch.setattr(Figure, "savefig", record)
    x = np.linspace(-20, 20, 64)
    p = np.c_[x, 250 + np.abs(x)]
    p[10] = [-99999.0, -99999.0]
    r = failed(Status.NO_GROOVE, "tjoint", 5, len(p), "cnn", "a long reason " * 20)
    assert _plot(p[None], [r], ["0"], tmp_path, 1) == 1
    assert max(map(abs, seen["xlim"])) < 100 and max(map(abs, seen["ylim"])) < 1000
    lines = seen["title"].splitlines()
    assert len(lines) > 1 and max(map(len, lines)) <= 100


def test_cr_only_lines_and_label_files_as_spreadsheets_save_them(tmp_path):
    """CR-only line ends (classic Mac Excel) read as lines; a label (feature) file opens as a
    profile file does: a sep= line, # comments; point columns must run without a gap."""
    from weldgroove.io.profiles import read_features

    cr = tmp_path / "cr.csv"
    cr.write_bytes(b"profile,x,z\ra,1,2\ra,2,3\rb,1,2\rb,2,4\r")
    ps = read_profiles(cr)
    assert ps.names == ("a", "b")
    np.testing.assert_array_equal(ps.profiles[1], [[1, 2], [2, 4]])
    lab = tmp_path / "lab.csv"
    lab.write_text("sep=;\n# exported by the cell\nprofile;p1_x;p1_z\na;1,5;2\n")
    t = read_features(lab)
    assert t.names == ("a",) and t.lines == (4,)
    np.testing.assert_array_equal(t.points, [[[1.5, 2.0]]])
    lab.write_text("profile,p1_x,p1_z,p3_x,p3_z\na,1,2,3,4\n")
    with pytest.raises(ProfileFileError, match=r"lab.csv:1: column 'p3_x' without 'p2_x'"):
        read_features(lab)


def test_x_row_below_a_header(tmp_path):
    """A header naming the z columns, then a row of x positions (no --x-pitch): the x row."""
    x = np.linspace(-10, 10, 20)
    z = 250 + np.abs(x)
    f = tmp_path / "hx.csv"
    f.write_text(
        ",".join(f"Z{i}" for i in range(20))
        + "\n"
        + ",".join(map(str, x))
        + "\n"
        + ",".join(map(str, z))
        + "\n"
    )
    ps = read_profiles(f)
    assert ps.names == ("0",) and any("read as the x of every column" in n for n in ps.notes)
    np.testing.assert_allclose(ps.profiles[0], np.c_[x, z])
