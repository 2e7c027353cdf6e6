"""``weldgroove seam`` on a scan as it comes in: vendor conventions (z = 0 invalid, metres, a
mirrored scanner), profile files with ``--poses``, and why a path is open or cannot be fitted.

Every case is a copy of one simulated full scan (120 poses round a 732 mm T-joint seam) and is
checked against the path from the original: the CSV is written with five decimals, and the copies
give the same path to 1e-4 mm (metres: 1e-3 mm, the float32 rounding of the metre values; measured
1.3e-4 mm)."""

import re
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app

N = 120


def _seam(*args):
    res = CliRunner().invoke(app, ["seam", *map(str, args), "--spacing", "2"])
    return res, res.output


def _path(csv):
    return np.loadtxt(csv, delimiter=",", skiprows=1)


def _used(output):
    used, of = re.search(r"from (\d+) of (\d+) profiles", output).groups()
    return int(used), int(of)


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    """The scan, its path (closed, from φ) and its path fitted open, with the output."""
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    d = tmp_path_factory.mktemp("seam_inputs")
    h5 = d / "joint.h5"
    generate_dataset(load_config("test"), h5, N, seed=1, scan="full")
    res, out = _seam(h5, "--out", d / "ref.csv")
    assert res.exit_code == 0, out
    res_open, out_open = _seam(h5, "--out", d / "ref_open.csv", "--open")
    assert res_open.exit_code == 0, out_open
    return {
        "dir": d,
        "h5": h5,
        "ref": _path(d / "ref.csv"),
        "ref_open": _path(d / "ref_open.csv"),
        "out": out,
    }


def _copy(scan, name, profiles=None, pose=None, drop_meta=False, features=None):
    """A copy of the scan's dataset with some arrays replaced."""
    dst = scan["dir"] / name
    shutil.copy(scan["h5"], dst)
    with h5py.File(dst, "r+") as f:
        for key, arr in (("profiles", profiles), ("pose", pose), ("features", features)):
            if arr is not None:
                del f[key]
                f[key] = arr
        if drop_meta:
            del f["meta"]
    return dst


def _arrays(scan):
    with h5py.File(scan["h5"], "r") as f:
        return f["profiles"][:], f["pose"][:], f["features"][:]


def test_reference_path(scan):
    # 119 of 120 profiles fitted, closed from φ; 0.057 mm RMS from the simulated root centre
    out = scan["out"]
    assert _used(out) == (119, N), out
    assert "(closed loop: φ in meta/phi_deg covers 360°)" in out
    assert "(h5, mm); poses: the dataset" in out
    rms = float(re.search(r"true points: rms ([\d.]+) mm", out).group(1))
    assert rms < 0.1  # measured 0.057
    assert len(scan["ref"]) == 367 and len(scan["ref_open"]) == 366


def _profile_file(scan, name, profiles):
    """The scan's profiles as a .npy profile file, with its poses beside it."""
    _, pose, _ = _arrays(scan)
    np.save(scan["dir"] / name, profiles)
    np.save(scan["dir"] / "poses.npy", pose)
    return scan["dir"] / name, scan["dir"] / "poses.npy"


def test_zero_invalid_gives_the_path_of_the_nan_original(scan):
    prof, _, _ = _arrays(scan)
    z0, poses = _profile_file(scan, "zero.npy", np.where(np.isnan(prof), 0.0, prof))
    out_csv = scan["dir"] / "zero.csv"
    res, out = _seam(z0, "--poses", poses, "--closed", "--out", out_csv, "--zero-invalid")
    assert res.exit_code == 0, out
    assert "z = 0 invalid" in out and "note:" not in out
    assert _used(out) == (119, N)
    a = _path(out_csv)
    assert a.shape == scan["ref"].shape and np.abs(a - scan["ref"]).max() <= 1e-4
    # Without the option the points at z = 0 are taken for points: 31 profiles fewer fitted
    # (measured 88 of 120), and a note says what the option does.
    res, out = _seam(z0, "--poses", poses, "--closed", "--out", scan["dir"] / "zero_noflag.csv")
    assert res.exit_code == 0, out
    assert "have z = 0 exactly" in out and "--zero-invalid marks them invalid" in out
    assert _used(out)[0] <= 100
    # A dataset file is mm with NaN for invalid points by its schema: the options are refused
    for opt in (["--zero-invalid"], ["--units", "m"], ["--invalid-value", "-99999"]):
        res, out = _seam(scan["h5"], "--out", scan["dir"] / "no.csv", *opt)
        assert res.exit_code == 2 and "does not apply to an HDF5 dataset" in out, (opt, out)


def test_metres_are_found_or_named_and_a_refusal_says_why(scan):
    prof, _, _ = _arrays(scan)
    m, poses = _profile_file(scan, "metres.npy", prof * 1e-3)
    for extra in ([], ["--units", "m"]):
        out_csv = scan["dir"] / f"metres{len(extra)}.csv"
        res, out = _seam(m, "--poses", poses, "--closed", "--out", out_csv, *extra)
        assert res.exit_code == 0, out
        assert "(npy, metres, scaled to mm)" in out and _used(out) == (119, N)
        a = _path(out_csv)
        assert a.shape == scan["ref"].shape and np.abs(a - scan["ref"]).max() <= 1e-3
    # Read as mm, no profile is usable: the error counts the statuses and names the reason.
    out_csv = scan["dir"] / "metres_mm.csv"
    res, out = _seam(m, "--poses", poses, "--out", out_csv, "--units", "mm")
    assert res.exit_code == 2 and not out_csv.exists(), out
    assert (
        "needs at least 8 usable profiles (ok or low_confidence, with a pose), got 0 of 120" in out
    )
    assert f"statuses {N} no_groove" in out
    assert f"most common message ({N} of {N} profiles)" in out and "coordinates in metres?" in out
    assert "Traceback" not in out
    res, out = _seam(m, "--poses", poses, "--out", out_csv, "--invalid-value", "nan")
    assert res.exit_code == 2 and "Traceback" not in out and "finite" in out, out


def test_numeric_ids_sorted_as_text_are_refused(scan):
    """Poses go with the profiles in file order: a long CSV whose numeric ids were sorted as text
    (0, 1, 10, 100, …, 109, 11, …) would pair them wrongly (a path up to 7 mm off) — refused."""
    prof, pose, _ = _arrays(scan)
    d = scan["dir"]
    np.save(d / "poses.npy", pose)
    order = sorted(range(N), key=str)
    with (d / "text_sorted.csv").open("w") as fh:
        fh.write("profile,x,z\n")
        for i in order:
            for x, z in prof[i]:
                fh.write(f"{i},{'' if np.isnan(x) else x},{'' if np.isnan(z) else z}\n")
    res, out = _seam(d / "text_sorted.csv", "--poses", d / "poses.npy", "--out", d / "t.csv")
    assert res.exit_code == 2 and "not increasing in the file ('109' then '11'" in out, out


def test_profile_files_need_poses_and_give_the_datasets_path(scan):
    prof, pose, _ = _arrays(scan)
    d = scan["dir"]
    np.save(d / "profiles.npy", prof)
    np.save(d / "poses.npy", pose)
    # a long CSV of the same profiles, invalid points as empty cells
    rows = ["profile,x,z"]
    for i, p in enumerate(prof):
        rows += [f"{i},{x!r},{z!r}" if np.isfinite(x) else f"{i},," for x, z in p.tolist()]
    (d / "profiles.csv").write_text("\n".join(rows) + "\n")
    for src in ("profiles.npy", "profiles.csv"):
        out_csv = d / f"{src}.seam.csv"
        res, out = _seam(d / src, "--out", out_csv)
        assert res.exit_code == 2 and not out_csv.exists(), out
        assert "a profile file holds no scanner poses" in out and "--poses POSES.npy" in out
        assert "HDF5" not in out
        res, out = _seam(d / src, "--out", out_csv, "--poses", d / "poses.npy")
        assert res.exit_code == 0, out
        assert f"poses: {d / 'poses.npy'}" in out and _used(out) == (119, N)
        # no φ in a profile file: open, as the dataset's path with --open
        assert "(open path: no φ (meta/phi_deg)" in out
        a = _path(out_csv)
        assert a.shape == scan["ref_open"].shape and np.abs(a - scan["ref_open"]).max() <= 1e-4
    res, out = _seam(
        d / "profiles.npy", "--out", d / "c.csv", "--poses", d / "poses.npy", "--closed"
    )
    assert res.exit_code == 0 and "(closed loop: --closed)" in out, out
    assert np.abs(_path(d / "c.csv") - scan["ref"]).max() <= 1e-4
    # poses that do not fit the profiles, and poses that are no scan
    np.save(d / "short.npy", pose[:-1])
    res, out = _seam(d / "profiles.npy", "--out", d / "x.csv", "--poses", d / "short.npy")
    assert res.exit_code == 2 and "poses of shape (119, 4, 4)" in out and "(120, 4, 4)" in out
    np.save(d / "eye.npy", np.broadcast_to(np.eye(4), (N, 4, 4)))
    for data in (d / "profiles.npy", scan["h5"]):  # --poses replaces a dataset's
        res, out = _seam(data, "--out", d / "x.csv", "--poses", d / "eye.npy")
        assert res.exit_code == 2 and "all 120 profiles have the same pose (the identity)" in out
    assert not (d / "x.csv").exists()


def test_mirror_gives_the_same_path(scan):
    # A scanner mounted the other way round: turned 180° about its optical axis, it sees x → −x,
    # and its poses are the original's times diag(−1, −1, 1, 1). With --mirror the extractor
    # reads the profiles as the original's: the same path, to the last digit written.
    prof, pose, feat = _arrays(scan)
    flip = np.array([-1.0, 1.0], np.float32)
    mir = _copy(
        scan,
        "mirror.h5",
        profiles=prof * flip,
        pose=pose @ np.diag([-1.0, -1.0, 1.0, 1.0]),
        features=feat * flip,
    )
    out_csv = scan["dir"] / "mirror.csv"
    res, out = _seam(mir, "--out", out_csv, "--mirror")
    assert res.exit_code == 0, out
    assert "mirrored" in out and _used(out) == (119, N)
    assert np.abs(_path(out_csv) - scan["ref"]).max() <= 1e-4
    assert re.search(r"true points: rms ([\d.]+)", out).group(1) == re.search(
        r"true points: rms ([\d.]+)", scan["out"]
    ).group(1)
    # Without it every profile is refused, and the error says so.
    res, out = _seam(mir, "--out", scan["dir"] / "mirror_no.csv")
    assert (
        res.exit_code == 2 and "got 0 of 120" in out and f"statuses {N} correction_rejected" in out
    )


def test_open_path_says_why_and_how_to_close_it(scan):
    feat = _arrays(scan)[2]
    bare = _copy(scan, "bare.h5", drop_meta=True, features=np.full_like(feat, np.nan))
    out_csv = scan["dir"] / "bare.csv"
    res, out = _seam(bare, "--out", out_csv)
    assert res.exit_code == 0, out
    # the first and last profiles are one step (5.7 mm) apart on a 730 mm path
    m = re.search(
        r"\(open path: no φ \(meta/phi_deg\) tells whether the scan goes round the joint; its "
        r"ends lie ([\d.]+) mm apart, ([\d.]+) profile steps, as a loop's would; --closed fits "
        r"a closed loop\)",
        out,
    )
    assert m, out
    assert 3.0 < float(m.group(1)) < 10.0 and float(m.group(2)) <= 1.5
    assert "truth" not in out  # no true points in the file
    assert np.abs(_path(out_csv) - scan["ref_open"]).max() <= 1e-4
    res, out = _seam(bare, "--out", out_csv, "--closed")
    assert res.exit_code == 0 and "(closed loop: --closed)" in out
    assert np.abs(_path(out_csv) - scan["ref"]).max() <= 1e-4
    # Half the joint (φ 0°–177°): open by φ, and its ends are far apart, so no hint of a loop.
    half = scan["dir"] / "half.h5"
    with h5py.File(scan["h5"], "r") as src, h5py.File(half, "w") as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        for k in src:
            if isinstance(src[k], h5py.Dataset):
                dst[k] = src[k][: N // 2]
        g = dst.create_group("meta")
        for k in src["meta"]:
            g[k] = src["meta"][k][: N // 2]
        dst.attrs["n"] = N // 2
    res, out = _seam(half, "--out", scan["dir"] / "half.csv")
    assert res.exit_code == 0, out
    assert "(open path: φ in meta/phi_deg covers 180°, less than 350°; --closed fits" in out
    assert "ends lie" not in out


def test_a_dataset_pose_with_nan_is_left_out_and_named(scan):
    """A profile whose stored pose holds NaN cannot be placed in the world: it is left out of the
    fit, and the output says which (a --poses file with NaN is refused instead)."""
    _, pose, _ = _arrays(scan)
    pose = pose.copy()
    pose[[5, 40]] = np.nan
    src = _copy(scan, "nan_pose.h5", pose=pose)
    res, out = _seam(src, "--out", scan["dir"] / "nan_pose.csv", "--no-progress")
    assert res.exit_code == 0, out
    assert "note: 2 ok or low_confidence profiles have a pose with NaN" in " ".join(out.split())
    assert "(rows 5, 40)" in out
    assert _used(out) == (117, N), out  # 119 of 120 before


def test_profiles_out_of_scan_order_are_refused(scan):
    """A profile file shuffled with its poses (no φ to check) would give a path zigzagging round
    the joint: consecutive poses far apart against their nearest neighbours is refused."""
    profiles, pose, _ = _arrays(scan)
    order = np.random.default_rng(3).permutation(N)
    prof, poses = _profile_file(scan, "shuffled.npy", profiles[order])
    np.save(poses, pose[order])
    out = scan["dir"] / "shuffled.csv"
    res, said = _seam(prof, "--poses", poses, "--out", out, "--no-progress")
    assert res.exit_code == 2 and "the profiles are not in scan order" in said, said
    assert not out.exists()
