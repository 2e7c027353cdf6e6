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
