"""Correction on the simulator's profiles (ghosts, spikes, toe fillets, wavy bevels), from a
CNN-like start (the true points ±1 mm), and the metrics.json of ``weldgroove evaluate``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.evaluate.metrics import method_metrics
from weldgroove.extract import ExtractorParams, FeatureExtractor
from weldgroove.features import Status
from weldgroove.io.dataset import load_dataset
from weldgroove.model.runtime import shipped_models


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "test.h5"
    res = CliRunner().invoke(
        app,
        ["simulate", "--n", "60", "--distribution", "test", "--seed", "4242", "--out", str(out)],
    )
    assert res.exit_code == 0, res.output[-2000:]
    return out, load_dataset(out)


class _Rows:
    """Perturbed truth by row (the extractor keeps the batch order)."""

    groove_type = "tjoint"

    def __init__(self, init):
        self.init = init
        self.i = 0

    def predict(self, profiles):
        out = self.init[self.i : self.i + len(profiles)]
        self.i += len(profiles)
        return out


def test_correction_on_simulated_profiles(simulated):
    _, ds = simulated
    profiles = np.asarray(ds.profiles, float)
    truth = np.asarray(ds.features, float)
    rng = np.random.default_rng(0)
    init = truth + rng.uniform(-1.0, 1.0, truth.shape)
    res = FeatureExtractor(model=_Rows(init)).batch(profiles)
    pred = np.stack([r.points for r in res])
    m = method_metrics(pred, truth, [r.status for r in res], ds.attrs["point_names"])
    # Measured on this set (seed 4242, the calibrated noise defaults: a ghost run in every
    # profile): ok 16 of 60, inner mean 0.124 mm and all-point p95 0.26 mm among them, no wrong
    # ok; all-profile mean 0.33 mm.
    assert m["wrong_ok_rate"] == 0.0
    assert m["ok_rate"] >= 0.2
    assert m["inner_ok"]["mean_mm"] <= 0.16
    assert m["all_ok"]["p95_mm"] <= 0.35
    # The corrected points beat the ±1 mm start (mean error ≈ 0.76 mm) by far.
    start = np.hypot(*(init - truth).transpose(2, 0, 1))
    assert m["all"]["mean_mm"] < 0.5 * start.mean()
    assert all(r.status in Status for r in res)


def test_evaluate_cli_writes_documented_metrics(simulated, tmp_path):
    path, _ = simulated
    out = tmp_path / "ev"
    res = CliRunner().invoke(
        app,
        [
            "evaluate",
            str(path),
            "--method",
            "ransac",
            "--method",
            "ransac-conventional",
            "--method",
            "ransac",
            "--out",
            str(out),
            "--limit",
            "12",
            "--no-progress",
            "--no-report",
        ],
    )
    assert res.exit_code == 0, res.output
    m = json.loads((out / "metrics.json").read_text())
    # --method repeats (each method once, in order); --no-report writes metrics only.
    assert list(m["methods"]) == ["ransac", "ransac-conventional"]
    assert not (out / "report.md").exists() and not list(out.glob("*.png"))
    r = m["methods"]["ransac"]
    for key in ("inner", "all"):
        assert {"mean_mm", "p50_mm", "p95_mm", "max_mm"} <= set(r[key])
    assert set(r["points"]) == {"P1", "P2", "P3", "P4", "P5"}
    assert set(r["status_counts"]) == {s.value for s in Status}
    assert sum(r["status_counts"].values()) == 12
    # Measured on these 12 profiles: RANSAC inner mean 0.28 mm, no wrong ok; the conventional
    # variant (no outlier handling) 21 mm, all low_confidence.
    assert r["wrong_ok_rate"] == 0.0
    assert r["inner"]["mean_mm"] < 0.4
    conv = m["methods"]["ransac-conventional"]
    assert conv["inner"]["mean_mm"] > 10 * r["inner"]["mean_mm"]
    assert conv["status_counts"]["ok"] == 0
    assert (out / "features_ransac.csv").exists()


def test_h5_reader_and_extract_cli_end_to_end(simulated, tmp_path):
    from weldgroove.io.profiles import feature_columns, read_profiles

    path, ds = simulated
    ps = read_profiles(path)
    assert ps.fmt == "h5" and ps.groove_type == "tjoint" and ps.profiles.shape == (60, 640, 2)
    np.testing.assert_allclose(ps.features, ds.features, atol=1e-6)
    # The same profiles as a long CSV in metres with the SDK's zeros and ROS's +Inf for invalid.
    csv_path = tmp_path / "scan.csv"
    with csv_path.open("w") as fh:
        fh.write("profile,x,z\n")
        for i, p in enumerate(ps.profiles[:6]):
            for j, (x, z) in enumerate(p):
                if not np.isfinite(x):
                    fh.write(f"p{i},0,0\n" if j % 2 else f"p{i},inf,inf\n")
                else:
                    fh.write(f"p{i},{x / 1000:.7f},{z / 1000:.7f}\n")
    back = read_profiles(csv_path, zero_invalid=True)
    assert back.units == "m" and back.names == tuple(f"p{i}" for i in range(6))
    np.testing.assert_allclose(back.profiles, ps.profiles[:6], atol=1e-4, equal_nan=True)
    out = tmp_path / "features.csv"
    res = CliRunner().invoke(
        app,
        [
            "extract",
            str(csv_path),
            "--out",
            str(out),
            "--method",
            "ransac",
            "--zero-invalid",
            "--no-progress",
            "--plot",
            str(tmp_path / "plots"),
            "--plot-limit",
            "2",
        ],
    )
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == feature_columns(5) and len(lines) == 7
    assert "median time per profile" in res.output
    assert len(list((tmp_path / "plots").glob("*.png"))) == 2


def test_pretrained_tjoint_v1_end_to_end(simulated):
    assert "tjoint-v1" in shipped_models()
    _, ds = simulated
    profiles = np.asarray(ds.profiles, float)
    truth = np.asarray(ds.features, float)
    fx = FeatureExtractor.pretrained("tjoint-v1")
    res = fx.batch(profiles)
    assert len(res) == len(profiles)
    single = fx(profiles[0])
    np.testing.assert_allclose(single.points, res[0].points, atol=1e-6)
    m = method_metrics(
        np.stack([r.points for r in res]), truth, [r.status for r in res], ds.attrs["point_names"]
    )
    only = FeatureExtractor.pretrained("tjoint-v1", method="cnn-only").batch(profiles)
    m_only = method_metrics(
        np.stack([r.points for r in only]), truth, [r.status for r in only], ds.attrs["point_names"]
    )
    # Measured on these 60 profiles: network + correction inner mean 0.134 mm (all points 0.106,
    # 40 ok), the network alone 0.475 mm; no wrong ok for either.
    assert m["inner"]["mean_mm"] < 0.2
    assert m_only["inner"]["mean_mm"] < 0.6
    assert m["all"]["mean_mm"] < 0.5 * m_only["all"]["mean_mm"]
    assert m["ok_rate"] >= 0.5
    assert m["wrong_ok_rate"] == 0.0 and m_only["wrong_ok_rate"] == 0.0
    # Two onnxruntime threads: the same network, so the same statuses and (to float32
    # rounding of the network's output) the same points.
    two = FeatureExtractor.pretrained("tjoint-v1", threads=2).batch(profiles[:10])
    assert [r.status for r in two] == [r.status for r in res[:10]]
    np.testing.assert_allclose([r.points for r in two], [r.points for r in res[:10]], atol=1e-4)


@pytest.mark.parametrize(
    ("name", "config", "limit"),
    [
        ("tjoint-v1", "matte", 0.55),
        ("vgroove-v1", "matte", 0.75),
        ("tjoint-v1", "wide", 1.5),
        ("vgroove-v1", "wide", 2.0),
    ],
)
def test_shipped_models_off_the_calibrated_default(name, config, limit, tmp_path):
    """The shipped networks alone on 100 `test`-distribution profiles (25 scenes) that the
    calibrated default leaves out. ``matte``: no mirror ghosts, which the default puts on the bevel
    of nearly every profile and which networks trained on it alone used as a cue (inner corners
    0.73 mm off for tjoint, 0.94 mm for vgroove, before the models' ghost-free stage; 0.39 and
    0.51 mm now). ``wide``: scanner poses up to 16 mm off the seam and rolled up to 20° (before
    the wide-pose stage 3.56 and 5.36 mm; after it 0.72 and 0.89 mm)."""
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    assert name in shipped_models()
    fx = FeatureExtractor.pretrained(name, method="cnn-only")
    cfg = load_config(
        "test", config_file=config, overrides={"groove": fx.groove.name, "poses_per_scene": 4}
    )
    ds = load_dataset(generate_dataset(cfg, tmp_path / f"{config}.h5", 100, seed=31))
    res = fx.batch(ds.profiles)
    m = method_metrics(
        np.stack([r.points for r in res]),
        ds.features,
        [r.status for r in res],
        fx.groove.point_names,
    )
    assert m["inner"]["mean_mm"] < limit, m["inner"]


def test_isolated_far_points_are_noise_before_the_network_sees_them(simulated):
    """One point 1000 mm off (a scanner's far outlier) in each profile: without the spike filter
    the network's estimate is thrown off (measured: inner mean 5.13 mm, 2 of 30 ok); with it the
    result is that of the clean profile less one point (measured: inner mean 0.134 mm as clean,
    29 of 30 statuses the same, points within 0.03 mm but one at 0.48) and the far point is in
    ``noise_mask``."""
    import math

    from weldgroove.extract import ExtractorParams

    _, ds = simulated
    profiles = np.asarray(ds.profiles[:30], float)
    truth = np.asarray(ds.features[:30], float)
    spiked = profiles.copy()
    rng = np.random.default_rng(3)
    where = []
    for q in spiked:
        j = rng.choice(np.flatnonzero(np.isfinite(q[:, 1])))
        q[j, 1] += 1000.0
        where.append(j)
    fx = FeatureExtractor.pretrained("tjoint-v1")
    clean = fx.batch(profiles)
    res = fx.batch(spiked)
    off = FeatureExtractor.pretrained("tjoint-v1", params=ExtractorParams(spike_mm=math.inf))
    unfiltered = off.batch(spiked)
    assert all(r.noise_mask[j] for r, j in zip(res, where, strict=True))
    assert sum(r.status == c.status for r, c in zip(res, clean, strict=True)) >= 27
    diff = [np.abs(r.points - c.points).max() for r, c in zip(res, clean, strict=True)]
    assert np.median(diff) < 0.01 and max(diff) < 1.0

    def inner(results):
        pts = np.stack([r.points for r in results])
        return np.nanmean(np.hypot(*(pts - truth).transpose(2, 0, 1))[:, [1, 3]])

    assert abs(inner(res) - inner(clean)) < 0.02
    assert inner(unfiltered) > 1.0
    assert sum(r.ok for r in unfiltered) < sum(r.ok for r in res) / 2


def test_a_side_that_never_joins_its_fit_is_reported_uncapped(simulated):
    """P2 started 1.3 mm along x: on many of these bevels (shorter than 20 mm) the final bevel
    fit does not join the profile within guard_max_mm (3 mm) of P2. join_mm reports that;
    guard_mm, capped at guard_frac (0.15) of the bevel's length, cannot reach 3 mm there, and
    the status rule "does not join … the corner is extrapolated" used to read it and never
    fire. Where the bevel does join, the rule stays silent."""
    from weldgroove.correct import correct_corners
    from weldgroove.extract import decide_status
    from weldgroove.grooves import get_groove

    _, ds = simulated
    groove, prm = get_groove("tjoint"), ExtractorParams()
    g_max = prm.correction.guard_max_mm
    hits = fired = hidden = 0
    for i in range(len(ds.profiles)):
        p = np.asarray(ds.profiles[i], float)
        start = np.asarray(ds.features[i], float).copy()
        start[1, 0] += 1.3
        c = correct_corners(p, start, groove)
        joined, guard = c.join_mm["bevel"][1], c.guard_mm["bevel"][1]
        status, msg = decide_status(c, groove, int(np.isfinite(p[:, 0]).sum()), prm, "cnn")
        if joined >= g_max:
            hits += 1
            hidden += guard < g_max  # capped: the old rule could not see these
            if c.shift_mm[1] > prm.max_extrapolated_shift_mm and not c.apex:
                assert status is not Status.OK
            fired += "does not join its fit" in msg
        else:
            assert "does not join its fit" not in msg
    # measured: 29 of the 60 profiles, 13 of them with a guard band capped below 3 mm, the rule's
    # message on 21 (a coverage rule came first on the others)
    assert hits >= 15 and hidden >= 8 and fired >= 10


@pytest.fixture(scope="module")
def simulated_v(tmp_path_factory):
    out = tmp_path_factory.mktemp("simv") / "v.h5"
    res = CliRunner().invoke(
        app,
        [
            *("simulate", "--groove", "vgroove", "--n", "60", "--distribution", "test"),
            *("--seed", "4343", "--out", str(out)),
        ],
    )
    assert res.exit_code == 0, res.output[-2000:]
    return load_dataset(out)


def test_limit_cycles_measure_their_size_from_real_corners(simulated_v):
    """Starts up to several mm off: when a cycle spanned a damped round with an unchanged
    assignment, its size was measured from corners never written ((0, 0): 278.7 mm on one of
    these 600 runs); it is the corners' movement, at most damping step × rounds (10 mm)."""
    from weldgroove.correct import correct_corners

    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(10):
        for i in range(len(simulated_v.profiles)):
            start = np.asarray(simulated_v.features[i], float) + rng.normal(0, 2.5, (5, 2))
            c = correct_corners(np.asarray(simulated_v.profiles[i], float), start, "vgroove")
            if np.isfinite(c.last_move_mm):
                worst = max(worst, c.last_move_mm)
    assert worst <= 10.0  # measured: 2.0
