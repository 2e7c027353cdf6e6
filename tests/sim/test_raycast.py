"""Ray casting: hits on the analytic surfaces, ground truth in the laser plane, occlusion."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.geometry import GroovePrep, TJointSpec, VGrooveSpec, tjoint_sections
from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.plan import PoseJitter, tjoint_poses, vgroove_poses
from weldgroove.simulate.profile2d import scan_polyline
from weldgroove.simulate.raycast import SceneCaster, cast_fan, ideal_profiles, to_sensor
from weldgroove.simulate.scene import build_tjoint_scene, build_vgroove_scene, ground_truth

SPEC = ScannerSpec()
JOINT = TJointSpec(R=400, r=240, theta=75, t_b=22)
PREP = GroovePrep(bead_width=6.5, bead_convexity=1.0, toe_radius=0.8, waviness_amplitude=0.2)
PHI = 63.0


@pytest.fixture(scope="module")
def tjoint():
    scene = build_tjoint_scene(JOINT, PREP, PHI)
    return scene, SceneCaster(scene)


def _ray_cylinder(o, d, axis_point, axis, radius):
    """First intersection distance of rays (N, 3) with an infinite cylinder."""
    po = o - axis_point
    dp = d - (d @ axis)[:, None] * axis
    pp = po - (po @ axis)[:, None] * axis
    a = np.sum(dp * dp, 1)
    b = 2 * np.sum(dp * pp, 1)
    c = np.sum(pp * pp, 1) - radius**2
    disc = np.sqrt(np.maximum(b * b - 4 * a * c, 0))
    return (-b - disc) / (2 * a)


def _polyline_distance(p, v):
    """Distance of points p (N, 2) to the polyline v (V, 2)."""
    a, b = v[:-1][None], v[1:][None]
    ab = b - a
    t = np.clip(np.sum((p[:, None] - a) * ab, -1) / np.sum(ab * ab, -1), 0, 1)
    return np.min(np.linalg.norm(p[:, None] - (a + t[..., None] * ab), axis=-1), axis=1)


def test_leg_and_brace_hits_on_the_cylinders(tjoint):
    scene, caster = tjoint
    T, _ = tjoint_poses(
        JOINT, PREP, [PHI - 3, PHI, PHI + 4], SPEC, PoseJitter(), np.random.default_rng(1)
    )
    h = cast_fan(caster, SPEC, T)
    o = np.repeat(h.laser, SPEC.n_points, 0)
    d = h.laser_dir.reshape(-1, 3)
    hit = h.world.reshape(-1, 3)
    surf = h.surface.ravel()
    leg = surf == scene.surface_id("leg")
    assert leg.sum() > 300
    # distance of the hits to the analytic surface (the mesh's chord error), and, along the ray,
    # to the analytic ray-cylinder intersection (larger at grazing incidence)
    assert np.max(np.abs(np.hypot(hit[leg, 1], hit[leg, 2]) - JOINT.R)) < 0.01
    dist = np.linalg.norm(hit - o, axis=1)
    t_leg = _ray_cylinder(o[leg], d[leg], np.zeros(3), np.array([1.0, 0, 0]), JOINT.R)
    assert np.max(np.abs(dist[leg] - t_leg)) < 0.05
    wall = surf == scene.surface_id("brace_wall")
    assert wall.sum() > 200
    a = JOINT.brace_axis
    v = hit[wall] - np.array([0, JOINT.e, 0.0])
    rad = np.linalg.norm(v - (v @ a)[:, None] * a, axis=1)
    assert np.max(np.abs(rad - JOINT.r)) < 0.01
    t_wall = _ray_cylinder(o[wall], d[wall], np.array([0, JOINT.e, 0.0]), a, JOINT.r)
    assert np.max(np.abs(dist[wall] - t_wall)) < 0.05


def test_ideal_profile_matches_the_section_polyline(tjoint):
    """A nominal pose at the patch centre: the laser plane is the section plane Π(φ)."""
    _scene, caster = tjoint
    T, _ = tjoint_poses(JOINT, PREP, [PHI], SPEC)
    ideal = ideal_profiles(cast_fan(caster, SPEC, T))[0]
    sec = tjoint_sections(JOINT, PREP, [PHI], n_arc=32)
    v2, lab = sec.polyline(0, wall_length=150, leg_length=250, n_leg=400)
    v3 = sec.frame.to_world(v2[None])  # (1, V, 3)
    vs = to_sensor(T, v3)[0]
    assert np.max(np.abs(vs[:, 1])) < 1e-9
    ref, _ = scan_polyline(vs[:, [0, 2]], SPEC, lab)
    both = np.isfinite(ideal[:, 0]) & np.isfinite(ref[:, 0])
    assert both.sum() > 550
    # distance of every hit to the analytic section polyline
    pv = vs[:, [0, 2]]
    dist = _polyline_distance(ideal[both], pv)
    assert np.max(dist) < 0.01, np.max(dist)
    # and column by column along the rays, away from grazing incidence
    err = np.linalg.norm(ideal[both] - ref[both], axis=1)
    assert np.median(err) < 0.005


def test_ground_truth_nominal_and_tilted(tjoint):
    scene, _ = tjoint
    T, _ = tjoint_poses(JOINT, PREP, [PHI], SPEC)
    sec = tjoint_sections(JOINT, PREP, [PHI])
    expect = to_sensor(T, sec.frame.to_world(sec.points))[0][:, [0, 2]]
    np.testing.assert_allclose(ground_truth(scene, T[0]), expect, atol=1e-9)
    # tilted/rolled pose: independent check on a fine resampling of the feature curves
    jit = PoseJitter(standoff=15, tilt=5, roll=8, yaw=3, lateral=4)
    Tj, _ = tjoint_poses(JOINT, PREP, [PHI + 1.0] * 4, SPEC, jit, np.random.default_rng(3))
    gt = ground_truth(scene, Tj)
    fine = np.linspace(PHI - 6, PHI + 6, 3001)
    fs = tjoint_sections(JOINT, PREP, fine, n_bevel=8)
    curves = fs.frame.to_world(fs.points)  # (S, 5, 3)
    for p in range(len(Tj)):
        cs = to_sensor(np.repeat(Tj[p : p + 1], len(fine), 0), curves)
        for k in range(5):
            y = cs[:, k, 1]
            j = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0]
            w = y[j] / (y[j] - y[j + 1])
            ref = cs[j, k] + w * (cs[j + 1, k] - cs[j, k])
            assert np.linalg.norm(gt[p, k] - ref[[0, 2]]) < 0.005


def test_vgroove_prism_exact():
    vs = VGrooveSpec(t=15, alpha_l=30, alpha_r=25, b=1.5, c=1.0, bead_width=5.0, bead_convexity=0.8)
    scene = build_vgroove_scene(vs)
    caster = SceneCaster(scene)
    T, _ = vgroove_poses(vs, [0.0, 12.0], SPEC)
    ideal = ideal_profiles(cast_fan(caster, SPEC, T))
    from weldgroove.geometry.vgroove import vgroove_section

    sec = vgroove_section(vs)
    v3 = np.stack([sec.vertices[:, 0], np.zeros(len(sec.vertices)), sec.vertices[:, 1]], 1)
    for p in range(2):
        v3p = v3.copy()
        v3p[:, 1] = T[p, 1, 3]
        vsen = to_sensor(T[p : p + 1], v3p[None])[0]
        ref, _ = scan_polyline(vsen[:, [0, 2]], SPEC)
        both = np.isfinite(ideal[p, :, 0]) & np.isfinite(ref[:, 0])
        assert both.sum() > 600
        assert np.max(np.linalg.norm(ideal[p, both] - ref[both], axis=1)) < 1e-6
        gt = ground_truth(scene, T[p])
        np.testing.assert_allclose(
            gt,
            to_sensor(
                T[p : p + 1],
                np.c_[sec.points[:, 0], np.full(5, T[p, 1, 3]), sec.points[:, 1]][None],
            )[0][:, [0, 2]],
            atol=1e-9,
        )


def test_camera_occlusion_in_a_narrow_groove():
    """Laser line along the seam (yaw 90°): the camera, displaced across the groove, cannot see
    the bottom of a narrow deep V, but sees the bottom of a wide one."""
    seen = []
    for alpha in (8.0, 35.0):
        vs = VGrooveSpec(t=25, alpha_l=alpha, alpha_r=alpha, b=0.0, c=0.0)
        scene = build_vgroove_scene(vs)
        caster = SceneCaster(scene)
        T, _ = vgroove_poses(vs, [0.0], SPEC)
        # rotate the sensor 90° about its optical axis, about the aim point (the groove bottom)
        from weldgroove.simulate.plan import look_pose

        aim = np.array([[0.0, 0.0, -25.0]])
        T = look_pose(aim, np.array([[0, 0, -1.0]]), np.array([[0, 1.0, 0]]), np.array([250.0]))
        h = cast_fan(caster, SPEC, T)
        bottom = np.abs(h.world[0, :, 2] + 25.0) < 0.5
        assert bottom.sum() > 100
        seen.append(h.visible[0, bottom].mean())
    assert seen[0] < 0.05
    assert seen[1] > 0.95
