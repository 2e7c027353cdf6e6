"""The Blender backend scans the same scenes and poses as the fast backend (no bpy needed)."""

from __future__ import annotations

import numpy as np

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.blender.render import build_plan_scene, plans_from_config, sample_plans
from weldgroove.simulate.config import load_config
from weldgroove.simulate.generate import make_plan, render_scene
from weldgroove.simulate.scene import ground_truth


def test_plans_match_the_simulators_rows() -> None:
    config = load_config("test", overrides={"poses_per_scene": 3})
    n, seed = 7, 11
    plans = plans_from_config(config, n, seed)
    sim_plan = make_plan(config, n, None, seed)
    assert len(plans) == sim_plan.n_scenes == 3
    assert sum(len(p.poses) for p in plans) == n
    for k, p in enumerate(plans):
        rows = render_scene(config, seed, sim_plan, k)
        np.testing.assert_allclose(p.poses, rows["pose"], atol=1e-9)
        scene = build_plan_scene(p)
        np.testing.assert_allclose(ground_truth(scene, p.poses), rows["features"], atol=1e-6)
        for key in ("phi_deg", "psi_deg", "root_width", "groove_angle"):
            np.testing.assert_allclose(p.meta[key], rows["meta"][key], atol=1e-9)


def test_calibration_plans_are_seeded_and_sized() -> None:
    spec = ScannerSpec()
    a = sample_plans(13, np.random.default_rng(4), spec, poses_per_scene=6)
    b = sample_plans(13, np.random.default_rng(4), spec, poses_per_scene=6)
    assert [len(p.poses) for p in a] == [6, 6, 1]
    for pa, pb in zip(a, b, strict=True):
        np.testing.assert_array_equal(pa.poses, pb.poses)
        assert pa.seed == pb.seed


def test_scan_plan_matches_the_simulators_rows() -> None:
    config = load_config("test", overrides={"scan": {"phi_start": 80.0, "phi_end": 100.0}})
    n, seed = 6, 2
    plans = plans_from_config(config, n, seed, scan="sector")
    sim_plan = make_plan(config, n, "sector", seed)
    assert sum(len(p.poses) for p in plans) == n
    for k, p in enumerate(plans):
        rows = render_scene(config, seed, sim_plan, k)
        np.testing.assert_allclose(p.poses, rows["pose"], atol=1e-9)
        assert p.joint_id == 0
