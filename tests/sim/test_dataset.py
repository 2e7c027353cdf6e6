"""HDF5 schema v1: round trip, atomic writes and clear errors for bad files."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from weldgroove.io.dataset import DatasetError, DatasetWriter, load_dataset, read_attrs
from weldgroove.sensor import ScannerSpec


def _rows(n, m=640, k=5, seed=0):
    r = np.random.default_rng(seed)
    prof = r.normal(250, 5, (n, m, 2)).astype(np.float32)
    prof[:, :10] = np.nan
    return dict(
        profiles=prof,
        ideal=prof + 0.01,
        features=r.normal(0, 1, (n, k, 2)),
        features_derivative=r.normal(0, 1, (n, k, 2)),
        pose=np.tile(np.eye(4), (n, 1, 1)),
        meta={
            "phi_deg": r.uniform(0, 360, n),
            "section": np.arange(n) % 6,
            "backend": np.array(["raycast"] * n),
        },
    )


def _write(path, chunks):
    with DatasetWriter(
        path, "tjoint", ["P1", "P2", "P3", "P4", "P5"], ScannerSpec(), {"seed": 3}
    ) as w:
        for c in chunks:
            w.append(
                c["profiles"],
                c["ideal"],
                c["features"],
                c["features_derivative"],
                c["pose"],
                c["meta"],
            )


def test_round_trip(tmp_path):
    a, b = _rows(7, seed=1), _rows(5, seed=2)
    p = tmp_path / "d.h5"
    _write(p, [a, b])
    ds = load_dataset(p)
    assert len(ds) == 12
    np.testing.assert_array_equal(ds.profiles[:7], a["profiles"])
    np.testing.assert_array_equal(ds.meta["section"][7:], b["meta"]["section"])
    assert ds.meta["backend"][0] == "raycast"
    assert ds.groove_type == "tjoint" and ds.point_names == ("P1", "P2", "P3", "P4", "P5")
    assert ds.spec == ScannerSpec()
    assert ds.attrs["config"] == {"seed": 3} and ds.attrs["schema_version"] == 1
    sub = load_dataset(p, [9, 2, 2])
    np.testing.assert_array_equal(sub.profiles[0], b["profiles"][2])
    np.testing.assert_array_equal(sub.profiles[1], a["profiles"][2])
    np.testing.assert_array_equal(sub.profiles[2], a["profiles"][2])
    assert read_attrs(p)["n"] == 12


def test_failed_write_leaves_no_file(tmp_path):
    p = tmp_path / "x.h5"
    with pytest.raises(RuntimeError):
        with DatasetWriter(p, "tjoint", ["P1"], ScannerSpec(), {}) as w:
            c = _rows(2)
            w.append(c["profiles"], None, c["features"][:, :1], None, c["pose"], {})
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_missing_truncated_corrupted_and_wrong_schema(tmp_path):
    with pytest.raises(DatasetError, match="no such file"):
        load_dataset(tmp_path / "nope.h5")
    p = tmp_path / "d.h5"
    _write(p, [_rows(40)])
    data = p.read_bytes()
    t = tmp_path / "trunc.h5"
    t.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"trunc\.h5.*(truncated|corrupted)"):
        load_dataset(t)
    c = tmp_path / "corrupt.h5"
    c.write_bytes(b"\0" * 64 + data[64:])
    with pytest.raises(DatasetError, match=r"corrupt\.h5"):
        load_dataset(c)
    with h5py.File(p, "a") as f:
        f.attrs["schema_version"] = 2
    with pytest.raises(DatasetError, match="schema version 2"):
        load_dataset(p)
    q = tmp_path / "rows.h5"
    _write(q, [_rows(3)])
    with h5py.File(q, "a") as f:
        f.attrs["n"] = 4
    with pytest.raises(DatasetError, match="expected 4"):
        load_dataset(q)


@pytest.mark.parametrize(("start", "step"), [(512, 7), (2048, 101), (30_000, 13)])
def test_flipped_bytes_inside_the_file_are_a_dataset_error(tmp_path, start, step):
    """Damage past the superblock (a bad symbol table, a misaligned message: h5py raises
    RuntimeError or KeyError there, not OSError) is reported like a truncated file."""
    p = tmp_path / "d.h5"
    _write(p, [_rows(40)])
    data = bytearray(p.read_bytes())
    for i in range(start, len(data), step):
        data[i] ^= 0xA5
    bad = tmp_path / "flipped.h5"
    bad.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=r"flipped\.h5: .*(corrupted|truncated)"):
        load_dataset(bad)
    with pytest.raises(DatasetError, match=r"flipped\.h5"):
        read_attrs(bad)


def test_arrays_of_the_wrong_shape_or_type_are_refused(tmp_path):
    p = tmp_path / "shape.h5"
    _write(p, [_rows(3)])
    with h5py.File(p, "a") as f:
        del f["profiles"]
        f["profiles"] = np.zeros((3, 640, 3), np.float32)
    with pytest.raises(
        DatasetError, match=r"'profiles' has shape \(3, 640, 3\), expected \(N, M, 2\)"
    ):
        load_dataset(p)
    q = tmp_path / "dtype.h5"
    _write(q, [_rows(3)])
    with h5py.File(q, "a") as f:
        del f["pose"]
        f["pose"] = np.array([b"x"] * 3)
    with pytest.raises(DatasetError, match="'pose' holds"):
        load_dataset(q)


def test_missing_attributes_groups_and_point_counts_are_refused(tmp_path):
    """A file that lacks an attribute the reader needs, holds a group where an array belongs, or
    more or fewer points a row than it names gets a DatasetError naming it (not a KeyError)."""
    cases = {
        "no groove_type attribute": lambda f: f.attrs.__delitem__("groove_type"),
        "'profiles' is a group": lambda f: (f.__delitem__("profiles"), f.create_group("profiles")),
        "'features' holds 4 points a row, point_names 5": lambda f: (
            f.__setitem__("f4", f["features"][:, :4]),
            f.__delitem__("features"),
            f.move("f4", "features"),
        ),
        "schema_version 'abc' is not a version number": lambda f: f.attrs.__setitem__(
            "schema_version", "abc"
        ),
    }
    for i, (says, damage) in enumerate(cases.items()):
        p = tmp_path / f"bad{i}.h5"
        _write(p, [_rows(3)])
        with h5py.File(p, "a") as f:
            damage(f)
        with pytest.raises(DatasetError, match=says):
            load_dataset(p)
        with pytest.raises(DatasetError, match=says):
            read_attrs(p)


def test_writers_write_through_a_link_and_refuse_a_device(tmp_path):
    """The atomic rename into place would swap a symbolic link for a file and remove a device or
    pipe: a link's target is written (the link kept), a FIFO is refused and left as it was."""
    import os
    import stat

    target = tmp_path / "real.h5"
    link = tmp_path / "link.h5"
    link.symlink_to(target.name)
    _write(link, [_rows(2)])
    assert link.is_symlink() and target.is_file() and len(load_dataset(link)) == 2
    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="is not a regular file"):
        _write(fifo, [_rows(2)])
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.h5", "pipe.h5", "real.h5"]
