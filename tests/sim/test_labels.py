"""The second-derivative labeller against known geometry and the geometric ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.geometry import GroovePrep, TJointSpec, VGrooveSpec
from weldgroove.labels import derivative_corners
from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.plan import PoseJitter, tjoint_poses, vgroove_poses
from weldgroove.simulate.raycast import SceneCaster, cast_fan, ideal_profiles
from weldgroove.simulate.scene import build_tjoint_scene, build_vgroove_scene, ground_truth

SPEC = ScannerSpec()


def test_sharp_v_corners_exact():
    x = np.linspace(-20, 20, 401)
    z = 250 + np.clip(10 - np.abs(x), 0, None)
    pts = derivative_corners(np.stack([x, z], 1), "vgroove")
    np.testing.assert_allclose(pts[[0, 2, 4], 0], [-10, 0, 10], atol=0.06)
    np.testing.assert_allclose(pts[[0, 2, 4], 1], [250, 260, 250], atol=0.06)


@pytest.mark.parametrize(
    ("profile", "no_corners"),
    [
        (np.full((640, 2), np.nan), True),
        (np.zeros((640, 2)), True),
        (np.c_[np.linspace(-50, 50, 640), np.full(640, 250.0)], True),  # flat: no groove
        (np.c_[np.linspace(-50, 50, 10), np.linspace(200, 250, 10)], True),  # too few points
        (np.random.default_rng(0).normal(250, 5, (640, 2)), False),  # garbage: any (5, 2)
    ],
)
def test_never_raises_on_bad_profiles(profile, no_corners):
    for g in ("tjoint", "vgroove"):
        out = derivative_corners(profile, g)
        assert out.shape == (5, 2)
        if no_corners:
            assert np.isnan(out).all()


def test_wrong_shape_is_an_error():
    with pytest.raises(ValueError, match="shape"):
        derivative_corners(np.zeros((640, 3)))


def test_vgroove_with_bead_against_truth():
    vs = VGrooveSpec(
        t=15,
        alpha_l=30,
        alpha_r=30,
        b=1.5,
        c=1.0,
        bead_width=5.0,
        bead_convexity=0.8,
        toe_radius=0.5,
    )
    scene = build_vgroove_scene(vs)
    T, _ = vgroove_poses(vs, [0.0, 5.0], SPEC, PoseJitter(), np.random.default_rng(0))
    ideal = ideal_profiles(cast_fan(SceneCaster(scene), SPEC, T))
    gt = ground_truth(scene, T)
    for p in range(2):
        err = np.linalg.norm(derivative_corners(ideal[p], "vgroove") - gt[p], axis=1)
        assert np.all(err[[0, 4]] < 0.15)  # sharp plate edges
        assert np.all(err[[1, 3]] < 0.6)  # toes: the fillet pulls the peak off the sharp corner
        assert err[2] < 0.3


def test_tjoint_labels_vs_geometric_truth():
    """Tolerances (mm) on ideal profiles: P1 and P5 ≤ 0.25; the toes P2/P4, where the toe fillet
    (radius ρ ≤ 1.5 mm) puts the curvature peak off the sharp-corner point, ≤ 2.0 (mean ≤ 1.0);
    P3 ≤ 1.0."""
    rng = np.random.default_rng(11)
    errs = []
    for _ in range(4):
        R = rng.uniform(300, 1000)
        joint = TJointSpec(
            R=R, r=R * rng.uniform(0.3, 0.9), theta=rng.uniform(60, 90), t_b=rng.uniform(12, 35)
        )
        prep = GroovePrep(
            bead_width=rng.uniform(3, 10),
            bead_convexity=rng.uniform(-0.5, 2),
            toe_radius=rng.uniform(0.3, 1.5),
            waviness_amplitude=rng.uniform(0, 0.25),
            waviness_wavelength=rng.uniform(6, 15),
        )
        phi = rng.uniform(0, 360)
        scene = build_tjoint_scene(joint, prep, phi)
        T, _ = tjoint_poses(joint, prep, phi + rng.uniform(-1, 1, 5), SPEC, PoseJitter(), rng)
        ideal = ideal_profiles(cast_fan(SceneCaster(scene), SPEC, T))
        gt = ground_truth(scene, T)
        lab = np.stack([derivative_corners(p, "tjoint") for p in ideal])
        errs.append(np.linalg.norm(lab - gt, axis=2))
    e = np.concatenate(errs)
    assert np.all(np.isfinite(e))
    assert np.max(e[:, [0, 4]]) < 0.25
    assert np.max(e[:, [1, 3]]) < 2.0
    assert np.mean(e[:, [1, 3]]) < 1.0
    assert np.max(e[:, 2]) < 1.0


@pytest.mark.parametrize("centre", [0.0, 3.5, -30.0, 35.0])
def test_vgroove_corners_wherever_the_groove_lies_in_the_field(centre):
    """A V 6 mm wide and 4 mm deep (corners at centre − 3, centre, centre + 3) anywhere across a
    100 mm line: P1/P5 are placed either side of the groove's bottom, not of the field's middle
    (before, every off-centre groove came back all NaN). Tolerance 0.15 mm: the 640 columns are
    0.157 mm apart, so the sampled apex lies up to 0.105 mm below the true one."""
    x = np.linspace(-50, 50, 640)
    z = 250 + np.clip(4 - np.abs(x - centre) * 4 / 3, 0, None)
    pts = derivative_corners(np.stack([x, z], 1), "vgroove")
    want = np.array([[-3, 250], [0, 254], [0, 254], [0, 254], [3, 250]]) + np.array([centre, 0])
    np.testing.assert_allclose(pts, want, atol=0.15)
    np.testing.assert_allclose(pts[[0, 4], 0], want[[0, 4], 0], atol=0.06)


def test_vgroove_corners_on_a_tilted_line_and_a_sparsely_sampled_steep_bevel():
    """The same V seen rolled by 25° (the plates slope across the line) and a V whose right bevel
    is 84° steep, which 0.16 mm columns sample 1.5 mm apart along the face: that is no open root
    (no column is missing), so P2 = P3 = P4 stay at the apex (before: 6.4 mm up the steep face, at
    the middle of the "gap"). Tolerances 0.15 mm (sampled apex, as above) and 0.25 mm next to the
    steep face, which the columns sample only every 1.57 mm."""
    x = np.linspace(-50, 50, 640)
    z = 250 + np.clip(4 - np.abs(x - 10) * 4 / 3, 0, None)
    a = np.radians(25)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = np.array([[7, 250], [10, 254], [10, 254], [10, 254], [13, 250]])
    pts = derivative_corners(np.stack([x, z], 1) @ rot.T, "vgroove")
    np.testing.assert_allclose(pts, corners @ rot.T, atol=0.15)
    steep = 250 + np.clip(np.minimum((x + 5) * 4 / 3, (5.5 - x) * 10), 0, None)
    pts = derivative_corners(np.stack([x, steep], 1), "vgroove")
    # corners at x = -5 (z 250), the apex (where the two faces meet) and x = 5.5 (z 250)
    apex_x = (5.5 * 10 - 5 * 4 / 3) / (10 + 4 / 3)
    apex = [apex_x, 250 + (apex_x + 5) * 4 / 3]
    np.testing.assert_allclose(pts[0], [-5, 250], atol=0.06)
    np.testing.assert_allclose(pts[1:4], [apex] * 3, atol=0.25)
    np.testing.assert_allclose(pts[4], [5.5, 250], atol=0.25)


def test_vgroove_labels_on_wide_poses_against_truth():
    """Rendered V-grooves seen 14 mm off the optical axis and rolled by ±18° (the `wide` config's
    poses): every label is placed and within the tolerances of the centred case."""
    from weldgroove.simulate.plan import look_pose

    for spec in (
        VGrooveSpec(t=15, alpha_l=30, alpha_r=30, b=1.5, c=1.0, bead_width=5.0,
                    bead_convexity=0.8, toe_radius=0.5),
        VGrooveSpec(t=12, alpha_l=25, alpha_r=28, b=2.0, c=1.0),  # open root
    ):  # fmt: skip
        scene = build_vgroove_scene(spec)
        aim = np.tile([0.0, 0.0, -spec.t / 2], (4, 1))
        T = look_pose(
            aim, np.tile([0.0, 0.0, -1.0], (4, 1)), np.tile([1.0, 0.0, 0.0], (4, 1)),
            np.full(4, 250.0), roll=[18, -18, 18, -18], lateral=[14, -14, -14, 14],
        )  # fmt: skip
        ideal = ideal_profiles(cast_fan(SceneCaster(scene), SPEC, T))
        gt = ground_truth(scene, T)
        for p in range(4):
            err = np.linalg.norm(derivative_corners(ideal[p], "vgroove") - gt[p], axis=1)
            assert np.all(np.isfinite(err)), (p, err)
            assert np.all(err[[0, 4]] < 0.3), (p, err)
            assert np.all(err[1:4] < 0.6), (p, err)
