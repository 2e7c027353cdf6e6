"""Reflection and noise model: ghost geometry, selection, determinism, presets."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.geometry import GroovePrep, TJointSpec, VGrooveSpec
from weldgroove.geometry.vgroove import vgroove_section
from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.materials import Material, brdf
from weldgroove.simulate.noise import PRESETS, ReflectionConfig, render_profiles, select_candidates
from weldgroove.simulate.plan import PoseJitter, tjoint_poses, vgroove_poses
from weldgroove.simulate.raycast import SceneCaster, to_sensor
from weldgroove.simulate.scene import build_tjoint_scene, build_vgroove_scene

SPEC = ScannerSpec()

QUIET = dict(
    exposure_jitter=0.0,
    speckle_scale=0.0,
    dropout_rate=0.0,
    dropout_run_rate=0.0,
    spike_rate=0.0,
    glint_bias_max=0.0,
    quantise=False,
)


def _reflect_line(p, a, b):
    """Mirror points p (N, 2) across the line through a and b."""
    d = (b - a) / np.linalg.norm(b - a)
    v = p - a
    return a + 2 * (v @ d)[:, None] * d - v


def _line_distance(p, a, b):
    d = (b - a) / np.linalg.norm(b - a)
    v = p - a
    return np.abs(v[:, 0] * d[1] - v[:, 1] * d[0])


def test_ghosts_of_a_glossy_v_lie_on_the_mirror_image():
    """Left bevel a mirror, right bevel diffuse: the camera sees the right bevel's stripe mirrored
    in the left bevel; the sensor triangulates it on the right bevel's mirror image, behind the
    left bevel."""
    vs = VGrooveSpec(t=20, alpha_l=30, alpha_r=30, b=0, c=0)
    mats = {
        "left_bevel": Material(
            "mirror", albedo=0.02, specular=1.0, roughness_across=0.02, roughness_along=0.02
        ),
        "right_bevel": Material(
            "matte", albedo=0.9, specular=0.0, roughness_across=1.0, roughness_along=1.0
        ),
    }
    scene = build_vgroove_scene(vs, materials=mats)
    caster = SceneCaster(scene)
    T, _ = vgroove_poses(vs, [0.0], SPEC)
    cfg = ReflectionConfig(ghost_gain=20.0, bounces=False, **QUIET)
    out = render_profiles(caster, SPEC, T, cfg, np.random.default_rng(0))
    ghost = out.kind[0] == 1
    assert ghost.sum() >= 20
    sec = vgroove_section(vs)
    pts = np.c_[sec.points[:, 0], np.zeros(5), sec.points[:, 1]]
    p = to_sensor(T, pts[None])[0][:, [0, 2]]  # P1 … P5 in the sensor frame
    mirrored = _reflect_line(np.stack([p[2], p[4]]), p[0], p[2])  # right bevel across the left
    d = _line_distance(out.raw[0, ghost], mirrored[0], mirrored[1])
    assert np.max(d) < 1e-3
    # behind the left bevel: farther from the sensor than the left bevel at the same x
    zl = np.interp(out.raw[0, ghost, 0], [p[0, 0], p[2, 0]], [p[0, 1], p[2, 1]])
    assert np.all(out.raw[0, ghost, 1] > zl)
    # no ghosts without gloss
    out2 = render_profiles(
        caster, SPEC, T, cfg.model_copy(update={"ghosts": False}), np.random.default_rng(0)
    )
    assert np.sum(out2.kind[0] == 1) == 0


def test_select_candidates_modes():
    pose = np.array([0, 0, 0, 1, 1])
    col = np.array([3, 3, 4, 3, 3])
    key = np.array([1.0, 5.0, 2.0, -1.0, -2.0])
    win = select_candidates(pose, col, key, 2, 6)
    assert win[0, 3] == 1 and win[0, 4] == 2 and win[1, 3] == 3
    assert win[0, 0] == -1 and win[1, 4] == -1


def test_brdf_diffuse_and_glossy_peak():
    n = np.array([[0.0, 0.0, 1.0]])
    lay = np.array([[1.0, 0.0, 0.0]])
    wi = np.array([[0.0, 0.0, 1.0]])
    one = np.ones(1)
    f = brdf(wi, wi, n, lay, 0.6 * one, 0.0 * one, one, one, 0.5 * one)
    assert f[0] == pytest.approx(0.6 / np.pi)
    # the glossy lobe peaks at the mirror direction and falls off faster along the smooth lay
    tilt = np.radians(10)
    wo_x = np.array([[np.sin(tilt), 0, np.cos(tilt)]])
    wo_y = np.array([[0, np.sin(tilt), np.cos(tilt)]])
    args = (n, lay, 0.0 * one, one, 0.4 * one, 0.05 * one, 0.5 * one)
    f0, fx, fy = (brdf(wi, w, *args)[0] for w in (wi, wo_x, wo_y))
    assert f0 > fy > fx > 0


@pytest.fixture(scope="module")
def tscene():
    joint = TJointSpec(R=450, r=300, theta=80, t_b=25)
    prep = GroovePrep(bead_width=6.0)
    scene = build_tjoint_scene(joint, prep, 120.0)
    T, _ = tjoint_poses(
        joint, prep, [119.0, 120.0, 121.0, 122.0], SPEC, PoseJitter(), np.random.default_rng(2)
    )
    return SceneCaster(scene), T


def test_render_is_deterministic_and_ideal_is_noise_free(tscene):
    caster, T = tscene
    cfg = PRESETS["heavy-reflection"]
    a = render_profiles(caster, SPEC, T, cfg, np.random.default_rng(5))
    b = render_profiles(caster, SPEC, T, cfg, np.random.default_rng(5))
    c = render_profiles(caster, SPEC, T, cfg, np.random.default_rng(6))
    np.testing.assert_array_equal(a.raw, b.raw)
    assert not np.array_equal(a.raw, c.raw, equal_nan=True)
    np.testing.assert_array_equal(a.ideal, c.ideal)
    # raw primaries stay within speckle (+ glint bias) of the ideal profile
    prim = a.kind == 0
    dev = np.linalg.norm(a.raw[prim] - a.ideal[prim], axis=1)
    assert np.median(dev) < 0.05
    assert np.all(np.isfinite(a.ideal[prim]))


def test_heavy_preset_is_noisier(tscene):
    caster, T = tscene
    d = render_profiles(caster, SPEC, T, PRESETS["default"], np.random.default_rng(1))
    h = render_profiles(caster, SPEC, T, PRESETS["heavy-reflection"], np.random.default_rng(1))

    def outliers(s):
        dev = np.linalg.norm(s.raw - s.ideal, axis=2)
        return np.sum(dev > 0.5) + np.sum(np.isnan(s.raw[..., 0]) & np.isfinite(s.ideal[..., 0]))

    assert outliers(h) > 2 * outliers(d)


def test_selection_first_and_last_differ_only_where_several_peaks(tscene):
    caster, T = tscene
    base = PRESETS["heavy-reflection"].model_copy(update=QUIET)
    f = render_profiles(
        caster, SPEC, T, base.model_copy(update={"selection": "first"}), np.random.default_rng(3)
    )
    last = render_profiles(
        caster, SPEC, T, base.model_copy(update={"selection": "last"}), np.random.default_rng(3)
    )
    o = np.array([0.0, SPEC.fan_origin_z])
    both = np.isfinite(f.raw[..., 0]) & np.isfinite(last.raw[..., 0])
    rf = np.linalg.norm(f.raw[both] - o, axis=1)
    rl = np.linalg.norm(last.raw[both] - o, axis=1)
    differ = np.linalg.norm(f.raw[both] - last.raw[both], axis=1) > 1e-9
    # The heavy-reflection preset puts a ghost beside the primary in many columns (312 of the
    # 2,556 valid ones here): "first" takes the nearer peak, "last" the farther; where a column
    # has one peak both take it.
    assert differ.sum() > 100
    assert np.all(rf[differ] < rl[differ])
    np.testing.assert_array_equal(f.raw[both][~differ], last.raw[both][~differ])


def test_bead_glow_pushes_bead_points_away_from_the_sensor(tscene):
    """With only the glow on, primaries on the bead move along their laser ray, away from the
    sensor, by an exponential offset of the configured mean; other surfaces do not move."""
    caster, T = tscene
    base = dict(QUIET, ghosts=False, bounces=False)
    out = render_profiles(
        caster, SPEC, T, ReflectionConfig(bead_glow_mm=0.4, **base), np.random.default_rng(2)
    )
    bead = out.hits.surface == caster.scene.surface_names.index("bead")
    prim = out.kind == 0
    on, off = prim & bead, prim & ~bead
    assert on.sum() > 50
    shift = np.linalg.norm(out.raw[on] - out.ideal[on], axis=1)
    assert 0.3 < shift.mean() < 0.5  # exponential, mean 0.4 mm
    assert np.median(shift) < shift.mean()  # skewed like an exponential
    assert np.all(out.raw[on][:, 1] >= out.ideal[on][:, 1] - 1e-9)  # farther (z grows away)
    assert np.max(np.linalg.norm(out.raw[off] - out.ideal[off], axis=1)) < 1e-9
