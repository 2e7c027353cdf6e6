"""Dataset generation: determinism (seed, workers, N), shards and resume, CLI."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.io.dataset import load_dataset
from weldgroove.simulate.config import ConfigError, load_config
from weldgroove.simulate.generate import GenerationError, generate_dataset

SMALL = {"poses_per_scene": 4, "scenes_per_shard": 1}


def _same(a, b):
    for k in ("profiles", "ideal", "features", "features_derivative", "pose"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    for k in a.meta:
        np.testing.assert_array_equal(a.meta[k], b.meta[k])


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    cfg = load_config("train", overrides=SMALL)
    p = tmp_path_factory.mktemp("g") / "w1.h5"
    generate_dataset(cfg, p, 10, seed=4, workers=1)
    return cfg, load_dataset(p)


def test_schema_and_labels(one_worker):
    _cfg, ds = one_worker
    assert len(ds) == 10 and ds.profiles.shape == (10, 640, 2)
    assert ds.features.shape == (10, 5, 2) and np.all(np.isfinite(ds.features))
    for k in (
        "phi_deg",
        "psi_deg",
        "section",
        "joint_id",
        "root_width",
        "groove_angle",
        "seed",
        "backend",
    ):
        assert k in ds.meta and len(ds.meta[k]) == 10
    assert ds.attrs["config"]["generator"]["poses_per_scene"] == 4
    np.testing.assert_array_equal(ds.meta["joint_id"], [0, 0, 0, 0, 1, 1, 1, 1, 2, 2])
    d = np.linalg.norm(ds.features_derivative - ds.features, axis=2)
    assert np.nanmedian(d[:, [0, 4]]) < 0.2


def test_same_data_for_two_workers_and_any_n(one_worker, tmp_path):
    cfg, ds = one_worker
    p2 = tmp_path / "w2.h5"
    generate_dataset(cfg, p2, 10, seed=4, workers=2)
    _same(ds, load_dataset(p2))
    p3 = tmp_path / "n6.h5"
    generate_dataset(cfg, p3, 6, seed=4, workers=1)
    _same(load_dataset(ds.path, np.arange(6)), load_dataset(p3))
    p4 = tmp_path / "s5.h5"
    generate_dataset(cfg, p4, 6, seed=5, workers=1)
    assert not np.array_equal(load_dataset(p4).features, load_dataset(p3).features)


def test_resume_after_interruption(one_worker, tmp_path):
    cfg, ds = one_worker
    out = tmp_path / "r.h5"
    calls = []

    def stop_after_one(done, total):
        calls.append(done)
        if done > 0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_dataset(cfg, out, 10, seed=4, progress=stop_after_one)
    parts = sorted((tmp_path / "r.h5.parts").glob("part-*.h5"))
    assert len(parts) == 1 and not out.exists()
    first = parts[0].stat().st_mtime_ns
    seen = []
    generate_dataset(cfg, out, 10, seed=4, progress=lambda d, t: seen.append(d), keep_parts=True)
    assert seen[0] == 4  # the finished shard was reused, not redone
    assert (tmp_path / "r.h5.parts" / "part-00000.h5").stat().st_mtime_ns == first
    _same(ds, load_dataset(out))
    # shards of another run are not mixed in: refused, or discarded with overwrite
    out.unlink()
    with pytest.raises(GenerationError, match=r"different run.*--overwrite to discard"):
        generate_dataset(cfg, out, 10, seed=9)
    generate_dataset(cfg, out, 10, seed=9, overwrite=True)
    fresh = tmp_path / "fresh9.h5"
    generate_dataset(cfg, fresh, 10, seed=9)
    _same(load_dataset(fresh), load_dataset(out))
    assert not (tmp_path / "r.h5.parts").exists()
    with pytest.raises(GenerationError, match="is a directory"):
        generate_dataset(cfg, tmp_path, 10, seed=9, overwrite=True)


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="unknown distribution"):
        load_config("nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("tjoint:\n  beta: [0.9, 0.3]\n")
    with pytest.raises(ConfigError, match=r"tjoint\.beta"):
        load_config("train", bad)
    with pytest.raises(ConfigError, match="unknown preset"):
        load_config("train", preset="shiny")


def test_cli_simulate_info_show(tmp_path):
    r = CliRunner()
    cfg = tmp_path / "c.yaml"
    cfg.write_text("poses_per_scene: 3\n")
    out = tmp_path / "v.h5"
    res = r.invoke(
        app,
        ["simulate", "--groove", "vgroove", "--n", "5", "--out", str(out), "--config", str(cfg)],
    )
    assert res.exit_code == 0, res.output
    again = ["simulate", "--groove", "vgroove", "--n", "5", "--out", str(out), "--config", str(cfg)]
    mtime = out.stat().st_mtime_ns
    assert r.invoke(app, again).exit_code == 0  # the same run again: up to date
    assert out.stat().st_mtime_ns == mtime
    res = r.invoke(app, ["info", str(out)])
    assert res.exit_code == 0 and "5 profiles" in res.output
    fig = tmp_path / "f.png"
    res = r.invoke(app, ["show", str(out), "--index", "4", "--out", str(fig)])
    assert res.exit_code == 0 and fig.stat().st_size > 10_000
    for args in (
        ["show", str(out), "--index", "9", "--out", str(fig)],
        ["info", str(tmp_path / "missing.h5")],
        ["simulate", "--n", "6", "--out", str(out)],  # exists, made with other arguments
        ["simulate", "--n", "5", "--out", str(tmp_path / "y.h5"), "--distribution", "nope"],
        ["simulate", "--n", "5", "--out", str(tmp_path / "y.h5"), "--scan", "sector"],
    ):
        res = r.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)


def test_cli_scan_plan(tmp_path):
    r = CliRunner()
    out = tmp_path / "j.h5"
    res = r.invoke(
        app,
        [
            "simulate",
            "--scan",
            "sector",
            "--phi-start",
            "0",
            "--phi-end",
            "30",
            "--n",
            "12",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    ds = load_dataset(out)
    np.testing.assert_allclose(ds.meta["phi_deg"], np.linspace(0, 30, 12))
    assert len(np.unique(ds.meta["joint_id"])) == 1
    np.testing.assert_array_equal(ds.meta["section"], (np.linspace(0, 30, 12) >= 30).astype(int))


def test_reflection_ranges_draw_per_scene_within_bounds():
    from weldgroove.simulate.generate import scene_reflection

    cfg = load_config("train")
    assert cfg.reflection_ranges["ghost_gain"] == (1.0, 8.0)
    draws = [scene_reflection(cfg, np.random.default_rng(s)) for s in range(50)]
    gains = np.array([d.ghost_gain for d in draws])
    glow = np.array([d.bead_glow_mm for d in draws])
    assert gains.min() >= 1.0 and gains.max() <= 8.0 and gains.std() > 1.0
    assert glow.min() >= 0.0 and glow.max() <= 0.5
    # fields without a range keep the configured value; the draw is reproducible
    assert {d.spike_rate for d in draws} == {cfg.reflection.spike_rate}
    assert scene_reflection(cfg, np.random.default_rng(3)) == draws[3]
    # no ranges: the configured model itself, and no random draw is consumed
    plain = load_config("test")
    rng = np.random.default_rng(0)
    assert scene_reflection(plain, rng) is plain.reflection
    assert rng.random() == np.random.default_rng(0).random()


def test_reflection_ranges_refuse_unknown_or_reversed_fields():
    with pytest.raises(ConfigError, match="not a numeric ReflectionConfig field"):
        load_config("train", overrides={"reflection_ranges": {"selection": [0, 1]}})
    with pytest.raises(ConfigError, match="high < low"):
        load_config("train", overrides={"reflection_ranges": {"ghost_gain": [3.0, 1.0]}})


def test_robust_noise_config_spans_default_to_heavy_reflection():
    """configs/noise/robust.yaml (the training data of the shipped T-joint model's last stage)
    draws each noise field from a range that holds both the calibrated default and the
    heavy-reflection preset, except the bead glow, which stays at train.yaml's range."""
    from importlib import resources

    from weldgroove.simulate.generate import scene_reflection
    from weldgroove.simulate.noise import PRESETS

    path = resources.files("weldgroove").joinpath("configs", "noise", "robust.yaml")
    cfg = load_config("train", config_file=str(path))
    assert load_config("train", config_file="robust") == cfg  # a shipped config, by name
    with pytest.raises(ConfigError, match="shipped: matte, robust, wide"):
        load_config("train", config_file="robustt")
    train = load_config("train")
    default, heavy = PRESETS["default"], PRESETS["heavy-reflection"]
    ranges = cfg.reflection_ranges
    assert ranges["bead_glow_mm"] == train.reflection_ranges["bead_glow_mm"] == (0.0, 0.2)
    for name, (lo, hi) in ranges.items():
        if name == "bead_glow_mm":
            continue
        for preset in (default, heavy):
            assert lo <= getattr(preset, name) <= hi, (name, preset)
    # every field the heavy preset changes is drawn, except the glow
    changed = {k for k, v in heavy.model_dump().items() if v != getattr(default, k)}
    assert changed - {"bead_glow_mm"} <= set(ranges)
    draws = [scene_reflection(cfg, np.random.default_rng(s)) for s in range(40)]
    ghost = np.array([d.ghost_gain for d in draws])
    assert ghost.max() > heavy.ghost_gain * 0.9 and ghost.min() < default.ghost_gain


def test_matte_noise_config_has_no_ghosts(tmp_path):
    """configs/noise/matte.yaml (ghost-free training data of both shipped models' sixth stage):
    ghosts and bounces off, speckle from none. Measured on 50 profiles each (seed 3): 0.8 % of
    matte points lie more than 0.3 mm off the noise-free surface, 6 % with train.yaml's ghosts."""
    from weldgroove.io.dataset import load_dataset
    from weldgroove.simulate.generate import generate_dataset

    cfg = load_config("train", config_file="matte")
    assert not cfg.reflection.ghosts and not cfg.reflection.bounces
    assert cfg.reflection_ranges["speckle_scale"][0] == 0.0
    assert cfg.reflection_ranges["bead_glow_mm"] == (0.0, 0.2)  # train.yaml's, merged
    off = {}
    for name, c in (("matte", cfg), ("train", load_config("train"))):
        path = generate_dataset(c, tmp_path / f"{name}.h5", 50, seed=3)
        ds = load_dataset(path)
        dz = np.abs(ds.profiles[..., 1] - ds.ideal[..., 1])
        off[name] = float(np.nanmean(dz > 0.3))
    assert off["matte"] < 0.015 and off["train"] > 0.03, off


def test_wide_pose_config_widens_every_jitter():
    """configs/poses/wide.yaml (a shipped config in a second folder, taken by name): each pose
    jitter at least as wide as train.yaml's, the lateral offset three times; the rest unchanged."""
    wide = load_config("train", config_file="wide")
    train = load_config("train")
    for name, v in train.jitter.model_dump().items():
        assert getattr(wide.jitter, name) >= v, name
    assert wide.jitter.lateral >= 3 * train.jitter.lateral
    assert wide.model_dump(exclude={"jitter"}) == train.model_dump(exclude={"jitter"})


def test_cli_option_mistakes_are_one_line(tmp_path):
    """Invalid YAML points at its line and column; a bad figure name or model name is one line."""
    from typer.testing import CliRunner

    from weldgroove.cli import app

    bad = tmp_path / "bad.yaml"
    bad.write_text("reflection:\n  ghosts: [1, 2\n  b: }\n")
    runner = CliRunner()
    res = runner.invoke(
        app, ["simulate", "--n", "5", "--out", str(tmp_path / "a.h5"), "--config", str(bad)]
    )
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and f"{bad}:3:4: not valid YAML" in lines[0], res.output
    binary = tmp_path / "utf16.yaml"
    binary.write_bytes(b"\xff\xfe\x00bad")
    res = runner.invoke(
        app, ["simulate", "--n", "5", "--out", str(tmp_path / "a.h5"), "--config", str(binary)]
    )
    assert res.exit_code == 2 and f"{binary}: not a UTF-8 text file" in res.output, res.output
    for seed in ("-1", str(2**32)):  # the simulator's streams are seeded by 32 bits
        res = runner.invoke(
            app, ["simulate", "--n", "1", "--out", str(tmp_path / "s.h5"), "--seed", seed]
        )
        assert res.exit_code == 2 and "--seed" in res.output and "Traceback" not in res.output
    data = tmp_path / "d.h5"
    assert runner.invoke(app, ["simulate", "--n", "4", "--out", str(data)]).exit_code == 0
    res = runner.invoke(app, ["show", str(data), "--out", str(tmp_path / "fig.xyz")])
    assert res.exit_code == 2 and "name a .png, .pdf or .svg file" in res.output
    for name in ("", "."):
        res = runner.invoke(app, ["model-info", name])
        assert res.exit_code == 2 and f"no model named {name!r}" in res.output
    res = runner.invoke(
        app, ["evaluate", str(data), "--out", str(tmp_path / "ev"), "--wrong-mm", "-1"]
    )
    assert res.exit_code == 2 and "--wrong-mm must be a positive" in res.output


def test_a_reflection_value_pins_an_inherited_range(tmp_path):
    """`reflection: {speckle_scale: 0}` over train means no speckle (train.yaml draws it 1–3 per
    scene); a preset pins its values; `reflection_ranges: {}` drops every inherited range; a range
    given beside the value in the same layer wins."""
    base = load_config("train")
    assert {"ghost_gain", "speckle_scale", "bead_glow_mm"} <= set(base.reflection_ranges)
    f = tmp_path / "c.yaml"
    f.write_text("reflection: {speckle_scale: 0.0}\n")
    cfg = load_config("train", f)
    assert cfg.reflection.speckle_scale == 0.0 and "speckle_scale" not in cfg.reflection_ranges
    assert "ghost_gain" in cfg.reflection_ranges  # the others stay
    f.write_text(
        "reflection: {speckle_scale: 0.0}\nreflection_ranges: {speckle_scale: [0.5, 1.0]}\n"
    )
    assert load_config("train", f).reflection_ranges["speckle_scale"] == (0.5, 1.0)
    f.write_text("reflection_ranges: {}\n")
    assert load_config("train", f).reflection_ranges == {}
    assert load_config("train", preset="heavy-reflection").reflection_ranges == {}
    # with every noise source pinned to zero the measured profile is the noise-free one
    f.write_text(
        "reflection: {ghosts: false, bounces: false, speckle_scale: 0.0, glint_bias_max: 0.0,"
        " bead_glow_mm: 0.0, dropout_rate: 0.0, dropout_run_rate: 0.0, spike_rate: 0.0,"
        " exposure_jitter: 0.0, ghost_gain: 0.0}\n"
    )
    ds = load_dataset(generate_dataset(load_config("train", f), tmp_path / "z.h5", 12, seed=4))
    both = np.isfinite(ds.profiles[..., 1]) & np.isfinite(ds.ideal[..., 1])
    assert np.abs(ds.profiles[..., 1] - ds.ideal[..., 1])[both].max() <= 0.0026  # quantisation


def test_sector_bounds_are_checked(tmp_path):
    cfg = load_config("test", overrides={"scan": {"phi_start": 10.0, "phi_end": 10.0}})
    with pytest.raises(ValueError, match="differ by more than 0"):
        generate_dataset(cfg, tmp_path / "s.h5", 5, seed=1, scan="sector")
    back = load_config("test", overrides={"scan": {"phi_start": 100.0, "phi_end": 40.0}})
    ds = load_dataset(generate_dataset(back, tmp_path / "b.h5", 7, seed=1, scan="sector"))
    np.testing.assert_allclose(ds.meta["phi_deg"], np.linspace(100, 40, 7))


@pytest.mark.parametrize(("start", "end"), [(0.0, 180.0), (180.0, 0.0), (10.0, -10.0)])
def test_every_scan_patch_covers_at_most_its_scene_span(start, end):
    """One mesh patch per 40 mm of seam (scan.scene_span), forwards and backwards. On a θ = 55°,
    β = 0.9 joint, whose seam length per degree varies most, a backward 180→0° sector was grouped
    by the reversed list of arc lengths: up to 62.4 mm per patch. Now ≤ 40 mm in both directions:
    patch k holds the poses 40k to 40(k + 1) mm of seam from the scan's start."""
    from weldgroove.geometry.tjoint import _saddle_derivative
    from weldgroove.simulate.generate import JOINT_KEY, make_plan, sample_tjoint, scene_rng

    joint = {
        "leg_diameter": [600, 600],
        "beta": [0.9, 0.9],
        "theta": [55, 55],
        "brace_wall": [20, 20],
    }
    over = {"scan": {"phi_start": start, "phi_end": end}, "tjoint": joint}
    cfg = load_config("test", overrides=over)
    plan = make_plan(cfg, 300, "sector", seed=1)
    spec, _ = sample_tjoint(scene_rng(1, cfg.seed_salt, JOINT_KEY), cfg)
    fine = np.linspace(min(start, end), max(start, end), 20001)
    d = np.linalg.norm(_saddle_derivative(spec, fine), axis=-1) * np.radians(fine[1] - fine[0])
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]))])
    from_start = np.abs(np.interp(plan.phi, fine, arc) - np.interp(start, fine, arc))
    spans = [
        np.ptp(from_start[a:b]) for a, b in zip(plan.starts[:-1], plan.starts[1:], strict=True)
    ]
    assert max(spans) <= cfg.scan.scene_span
    assert np.all(np.diff(from_start) > 0)  # poses in scan order
    # patch k holds the poses 40k … 40(k+1) mm from the start
    for k, (a, b) in enumerate(zip(plan.starts[:-1], plan.starts[1:], strict=True)):
        assert np.all((from_start[a:b] >= 40 * k - 1e-9) & (from_start[a:b] < 40 * (k + 1)))
