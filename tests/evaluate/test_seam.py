"""Seam path: world mapping, smoothing with outlier rejection, closed loops, the CLI."""

import re

import numpy as np
import pytest

from weldgroove.seam import fit_seam, path_deviation, to_world


def test_to_world_applies_the_pose():
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # sensor x -> world y, sensor z -> world x
    pose[:3, 3] = [10, 20, 30]
    w = to_world(np.array([[[1.0, 2.0]]]), pose[None])
    assert np.allclose(w[0, 0], [10 + 2, 20 + 1, 30 + 0])
    poses = np.stack([pose, pose, pose])
    poses[1, :3, :3] *= 2.0  # a scaled rotation: a unit mistake, not a pose
    with pytest.raises(ValueError, match=r"pose 1 is not a rigid transform.*1 of 3"):
        to_world(np.zeros((3, 1, 2)), poses)
    poses[1] = np.nan  # unknown poses give NaN points, not an error
    assert np.isnan(to_world(np.zeros((3, 1, 2)), poses)[1]).all()


def _circle(n, r=500.0):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    root = np.c_[r * np.cos(a), r * np.sin(a), np.zeros(n)]
    radial = np.c_[np.cos(a), np.sin(a), np.zeros(n)]
    up = np.array([0.0, 0.0, 8.0])
    p5 = root + 10 * radial + up  # groove mouth 6 mm wide, 8 mm above the root
    p1 = p5 - 6 * radial
    return np.stack([p1, root, root, root, p5], axis=1)


def test_closed_path_recovers_a_circle_despite_noise_and_outliers():
    rng = np.random.default_rng(0)
    truth = _circle(400)
    noisy = truth + rng.normal(0, 0.1, truth.shape)
    noisy[::25, 2] += [0, 0, 6.0]  # 16 wrong profiles
    path = fit_seam(noisy, closed=True, spacing_mm=5.0)
    assert path.closed and not path.used[::25].any()
    dev = path_deviation(path, truth[:, 2])
    # 0.1 mm noise per axis is 0.17 mm in 3D: the fitted path stays closer to the truth than that
    assert dev["rms_mm"] < 0.1 and dev["max_mm"] < 0.3
    assert path.used.sum() >= 400 - 16 - 8  # the outliers go, almost all good profiles stay
    assert np.allclose(np.linalg.norm(path.root, axis=1), 500.0, atol=0.3)
    # unit tangents along the circle, approach points away from the root into the mouth
    assert np.allclose(np.linalg.norm(path.tangent, axis=1), 1)
    assert np.abs((path.tangent * path.root).sum(1)).max() / 500 < 0.02  # within 1.2°
    assert (path.approach[:, 2] > 0.5).all()
    assert np.allclose(path.depth, 8.0, atol=0.4) and np.allclose(path.width, 6.0, atol=0.4)
    assert path.s[-1] == pytest.approx(2 * np.pi * 500 - 5.0, abs=6.0)
    cols = path.as_table()
    assert {"s", "p3_x", "t_z", "a_x", "width", "depth", "support_mm"} <= set(cols)
    # Profiles 7.85 mm apart, every 25th dropped (the first too): no station is farther than one
    # step from a used profile, across the loop's start too.
    step = 2 * np.pi * 500 / 400
    assert path.support_mm.max() <= 1.01 * step
    assert path.support_mm[0] == pytest.approx(step, rel=0.05)


def test_open_path_and_errors():
    truth = _circle(200)[:100]
    path = fit_seam(truth, closed=False, spacing_mm=2.0)
    assert not path.closed and path_deviation(path, truth[:, 2])["max_mm"] < 0.01
    valid = np.ones(100, bool)
    valid[40:60] = False  # 20 profiles 15.7 mm apart: a hole of 21 steps
    holed = fit_seam(truth, valid=valid, closed=False)
    step = np.linalg.norm(truth[1, 2] - truth[0, 2])
    assert holed.max_gap_mm == pytest.approx(21 * step, rel=0.03)  # chords, not arcs
    # Stations in the hole are bridged: the one in its middle is half the hole from a profile.
    assert holed.support_mm.max() == pytest.approx(holed.max_gap_mm / 2, abs=2.0)
    mid = np.argmax(holed.support_mm)
    assert holed.s[mid] == pytest.approx(49.5 * step, rel=0.01)
    assert np.median(holed.support_mm) < step / 2 + 1e-9
    with pytest.raises(ValueError, match="at least 8"):
        fit_seam(truth[:5])
    with pytest.raises(
        ValueError, match="8 usable profiles at distinct positions along the scan, got 1"
    ):
        fit_seam(np.zeros((20, 5, 3)))  # every pose the same: no scan to follow
    with pytest.raises(ValueError, match="spacing"):
        fit_seam(truth, spacing_mm=0)


def test_seam_from_a_simulated_joint_scan_follows_the_truth(tmp_path):
    from weldgroove.io.dataset import load_dataset
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    path = tmp_path / "joint.h5"
    generate_dataset(load_config("test"), path, 90, seed=3, scan="full")
    ds = load_dataset(path)
    world = to_world(ds.features, ds.pose)
    seam = fit_seam(world, closed=True, spacing_mm=5.0)
    # a 90-pose scan (~50 mm between poses) is followed within a few hundredths of a millimetre
    assert path_deviation(seam, world[:, 2])["max_mm"] < 0.05


def test_seam_cli_writes_the_path_and_refuses_a_bridged_one(tmp_path):
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    scan = tmp_path / "joint.h5"
    generate_dataset(load_config("test"), scan, 120, seed=1, scan="full")
    out = tmp_path / "seam.csv"
    res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(out), "--spacing", "5"])
    assert res.exit_code == 0, res.output
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert table.dtype.names[-3:] == ("width", "depth", "support_mm")
    assert np.all(np.diff(table["s"]) == pytest.approx(5.0))
    assert "(closed loop: φ in meta/phi_deg covers 360°)" in res.output
    assert "column support_mm" in res.output
    rms = float(res.output.split("rms ")[1].split(" mm")[0])
    assert rms < 0.5  # measured 0.05 mm on this scan (120 poses round a 736 mm seam)
    gap = float(res.output.split("without a used profile: ")[1].split(" mm")[0])
    assert table["support_mm"].max() <= gap / 2 + 5.0
    used = int(re.search(r"from (\d+) of 120 profiles", res.output).group(1))
    n_ok = int(res.output.split("profiles (")[1].split(" ok")[0])
    assert used > n_ok  # low_confidence profiles are fitted too by default
    plot = tmp_path / "new" / "seam.png"  # its folder is made, as --out's is
    res = CliRunner().invoke(
        app,
        [
            "seam",
            str(scan),
            "--out",
            str(tmp_path / "ok.csv"),
            "--spacing",
            "5",
            "--only-ok",
            "--plot",
            str(plot),
        ],
    )
    assert res.exit_code == 0, res.output
    assert plot.stat().st_size > 10_000
    assert f"from {n_ok} of 120 profiles ({n_ok} ok, 0 low_confidence)" in res.output
    # A longest gap above --max-gap: exit 2, one line, nothing written.
    out2 = tmp_path / "refused.csv"
    res = CliRunner().invoke(
        app, ["seam", str(scan), "--out", str(out2), "--spacing", "5", "--max-gap", "0.5"]
    )
    assert res.exit_code == 2 and "more than --max-gap 0.5 mm; nothing written" in res.output
    assert not out2.exists()
    # Option mistakes are one line each, exit code 2, nothing written.
    for extra, says in (
        (["--method", "foo"], "unknown --method"),
        (["--model", "foo"], "no model file foo.onnx"),
        (["--model", "vgroove-v1"], "a tjoint scan, the model 'vgroove-v1' is for vgroove"),
        (["--spacing", "1e9"], "fewer than three stations"),
        (["--plot", str(tmp_path / "p.xyz")], "name a .png, .pdf or .svg file"),
    ):
        res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(out2), *extra])
        assert res.exit_code == 2 and says in res.output, (extra, res.output)
        assert "Traceback" not in res.output and not out2.exists()
    res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(scan)])
    assert res.exit_code == 2 and "is the input file" in res.output and scan.stat().st_size > 10**5


def test_seam_cli_refuses_what_is_not_one_joints_scan(tmp_path):
    import h5py
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    # A coarse full scan (30 poses, φ 0°–348°: 360° with its step of 12°) is still a closed loop.
    scan = tmp_path / "joint.h5"
    generate_dataset(load_config("test"), scan, 30, seed=1, scan="full")
    out = tmp_path / "seam.csv"
    res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(out), "--spacing", "5"])
    assert res.exit_code == 0 and "(closed loop: φ in meta/phi_deg covers 360°)" in res.output, (
        res.output
    )
    out.unlink()
    with h5py.File(scan, "r+") as f:  # the same scan, shuffled
        order = np.random.default_rng(0).permutation(30)
        phi = f["meta/phi_deg"][:]
        f["meta/phi_deg"][:] = phi[order]
    res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(out)])
    assert res.exit_code == 2 and "not in scan order" in res.output and not out.exists()
    with h5py.File(scan, "r+") as f:
        f["meta/phi_deg"][:] = phi
        f["meta/joint_id"][:10] = 7
    res = CliRunner().invoke(app, ["seam", str(scan), "--out", str(out)])
    assert res.exit_code == 2 and "profiles of 2 joints" in res.output and not out.exists()
