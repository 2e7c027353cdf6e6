"""Closed forms of tjoint_geometry.md §2–§7 and the V-groove construction."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from weldgroove.geometry import (
    GroovePrep,
    TJointSpec,
    VGrooveSpec,
    brace_normal,
    dihedral_angle,
    groove_angle_for,
    leg_normal,
    saddle_point,
    saddle_tangent,
    section_frame,
    section_index,
    tjoint_sections,
    vgroove_section,
)

SPECS = [
    TJointSpec(R=600, r=300, theta=45, t_b=20),
    TJointSpec(R=500, r=450, theta=90, t_b=30),
    TJointSpec(R=300, r=90, theta=60, t_b=12),
    TJointSpec(R=1000, r=700, theta=75, t_b=40, e=50),
]


def test_dihedral_table_row():
    spec = TJointSpec(R=600, r=300, theta=45, t_b=20)
    psi = dihedral_angle(spec, [0, 45, 90, 135, 180])
    np.testing.assert_allclose(psi, [45.0, 77.4, 120.0, 135.9, 135.0], atol=0.05)


@pytest.mark.parametrize("spec", [s for s in SPECS if s.e == 0])
def test_dihedral_heel_toe_saddle(spec):
    psi = dihedral_angle(spec, [0.0, 180.0, 90.0, -90.0])
    saddle = 90.0 + np.degrees(np.arcsin(spec.beta))
    np.testing.assert_allclose(psi, [spec.theta, 180 - spec.theta, saddle, saddle], atol=1e-9)


@pytest.mark.parametrize("spec", SPECS)
def test_saddle_points_on_both_cylinders(spec):
    phi = np.linspace(0, 360, 73)
    p = saddle_point(spec, phi)
    np.testing.assert_allclose(np.hypot(p[:, 1], p[:, 2]), spec.R, atol=1e-9)
    a = spec.brace_axis
    v = p - np.array([0.0, spec.e, 0.0])
    radial = v - (v @ a)[:, None] * a
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), spec.r, atol=1e-9)


@pytest.mark.parametrize("spec", SPECS)
def test_tangent_parallel_to_normal_cross_product(spec):
    phi = np.linspace(1, 359, 41)
    t = saddle_tangent(spec, phi)
    c = np.cross(brace_normal(spec, phi), leg_normal(spec, phi))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    assert np.max(np.linalg.norm(np.cross(t, c), axis=1)) < 1e-9
    # finite differences of the curve give the same tangent
    h = 1e-5
    fd = (saddle_point(spec, phi + h) - saddle_point(spec, phi - h)) / (2 * h)
    fd /= np.linalg.norm(fd, axis=1, keepdims=True)
    assert np.max(np.linalg.norm(fd - t, axis=1)) < 1e-7


@pytest.mark.parametrize("spec", SPECS)
def test_section_frame_and_wall_angle(spec):
    phi = np.linspace(0, 350, 36)
    fr = section_frame(spec, phi)
    for a, b in ((fr.u, fr.n), (fr.u, fr.t), (fr.n, fr.t)):
        np.testing.assert_allclose(np.sum(a * b, axis=1), 0.0, atol=1e-12)
    # the brace normal lies in Π at (sin ψ, −cos ψ): the wall runs at angle ψ from u_c
    nb = brace_normal(spec, phi)
    psi = np.radians(dihedral_angle(spec, phi))
    np.testing.assert_allclose(np.sum(nb * fr.u, 1), np.sin(psi), atol=1e-9)
    np.testing.assert_allclose(np.sum(nb * fr.n, 1), -np.cos(psi), atol=1e-9)


@pytest.mark.parametrize("spec", SPECS)
def test_feature_points_on_their_surfaces(spec):
    prep = GroovePrep(bead_width=6.0, bead_convexity=1.0, toe_radius=0.8)
    phi = np.linspace(0, 330, 12)
    sec = tjoint_sections(spec, prep, phi)
    fr = sec.frame
    w = fr.to_world(sec.points)
    a = spec.brace_axis
    v = w[:, 0] - np.array([0.0, spec.e, 0.0])
    rad = np.linalg.norm(v - (v @ a)[:, None] * a, axis=1)
    np.testing.assert_allclose(rad, spec.r, atol=1e-8)  # P1 on the brace outer cylinder
    for k in (3, 4):  # P4 and P5 on the leg
        np.testing.assert_allclose(np.hypot(w[:, k, 1], w[:, k, 2]), spec.R, atol=1e-8)
    p = sec.points
    np.testing.assert_allclose(np.linalg.norm(p[:, 1] - p[:, 3], axis=1), sec.bead_width, atol=1e-6)
    # P3 half way along the (circular) bead arc: equidistant from both toes
    np.testing.assert_allclose(
        np.linalg.norm(p[:, 2] - p[:, 1], axis=1),
        np.linalg.norm(p[:, 2] - p[:, 3], axis=1),
        atol=1e-9,
    )
    # P2 on the bevel line O_f → P1
    d = p[:, 0] - sec.root_face_end
    e = p[:, 1] - sec.root_face_end
    cross = d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]
    np.testing.assert_allclose(cross / np.linalg.norm(d, axis=1), 0.0, atol=1e-9)
    assert np.all(sec.groove_angle <= sec.psi - prep.min_wall_angle + 1e-9)


def test_p5_at_crown_is_the_saddle_point():
    spec = TJointSpec(R=600, r=300, theta=70, t_b=25)
    sec = tjoint_sections(spec, GroovePrep(), [0.0, 180.0])
    np.testing.assert_allclose(sec.points[:, 4], 0.0, atol=1e-9)


def test_groove_angle_zones_are_continuous_and_below_psi():
    psi = np.linspace(40, 180, 1401)
    g = groove_angle_for(psi, 0.5, 20.0)
    assert np.max(np.abs(np.diff(g))) < 0.2
    assert np.all(g <= psi - 20 + 1e-12)
    assert g[-1] == pytest.approx(52.5)


def test_section_index():
    np.testing.assert_array_equal(
        section_index([0, 29, 31, 89, 91, 179, 181, 270, 359]), [0, 0, 1, 2, 3, 5, 5, 3, 0]
    )


def test_polyline_profile_order_and_labels():
    spec = TJointSpec(R=500, r=250, theta=80, t_b=20)
    sec = tjoint_sections(spec, GroovePrep(), [45.0])
    v, lab = sec.polyline(0)
    assert len(lab) == len(v) - 1
    assert list(np.unique(lab)) == [0, 1, 2, 3]
    assert np.all(np.diff(lab) >= 0)  # brace wall → bevel → bead → leg


def test_invalid_specs_name_the_value():
    with pytest.raises(ValueError, match="theta"):
        TJointSpec(theta=10)
    with pytest.raises(ValueError, match="r < R"):
        TJointSpec(R=300, r=300)
    with pytest.raises(ValueError, match="bead_fill"):
        GroovePrep(bead_fill=2.0)
    with pytest.raises(ValueError, match="min_toe_angle"):
        GroovePrep(min_toe_angle=180.0)
    with pytest.raises(ValueError, match="min_toe_angle"):
        VGrooveSpec(min_toe_angle=-1.0)
    with pytest.raises(ValueError, match="bead_width"):
        VGrooveSpec(b=3.0, bead_width=3.2)


def test_vgroove_open_root_and_bead():
    s = vgroove_section(VGrooveSpec(t=10, alpha_l=30, alpha_r=30, b=0, c=0))
    np.testing.assert_allclose(s.points[1:4], [[0, -10]] * 3, atol=1e-12)
    np.testing.assert_allclose(s.points[0], [-10 * np.tan(np.radians(30)), 0], atol=1e-12)
    np.testing.assert_allclose(s.points[4], [10 * np.tan(np.radians(30)), 0], atol=1e-12)
    g = vgroove_section(VGrooveSpec(t=12, alpha_l=25, alpha_r=35, b=2, c=1))
    np.testing.assert_allclose(g.points[1:4], [[0, -11]] * 3, atol=1e-12)  # gap centre
    assert len(g.pieces()) == 2
    b = vgroove_section(
        VGrooveSpec(t=12, b=2, c=1, m=0.5, bead_width=5.0, bead_convexity=0.8, min_toe_angle=0.0)
    )
    np.testing.assert_allclose(np.linalg.norm(b.points[3] - b.points[1]), 5.0, atol=1e-9)
    mid = 0.5 * (b.points[1] + b.points[3])
    assert np.linalg.norm(b.points[2] - mid) == pytest.approx(0.8, abs=1e-9)
    assert b.points[2][1] > mid[1]  # convex: above the chord


def _toe_angles(points):
    """Air-side angles (degrees) at P2 and P4 between the bead arc through P2, P3, P4 (P3 its
    midpoint) and the faces towards P1 and P5."""
    p1, p2, p3, p4, p5 = np.asarray(points, float)
    # circle through the three bead points
    a = np.array([p3 - p2, p4 - p2]) * 2
    rhs = np.array([p3 @ p3 - p2 @ p2, p4 @ p4 - p2 @ p2])
    centre = np.linalg.solve(a, rhs)
    out = []
    for toe, face in ((p2, p1), (p4, p5)):
        r = toe - centre
        t = np.array([-r[1], r[0]])
        t *= np.sign(t @ (p3 - toe))  # tangent pointing along the bead
        f = face - toe
        out.append(np.degrees(np.arccos(t @ f / np.linalg.norm(t) / np.linalg.norm(f))))
    return np.array(out)


def test_convex_bead_meets_its_faces_at_the_least_toe_angle():
    # Symmetric 60° V, bead chord 5 mm: a flat bead meets each bevel at 120° (air side), so a
    # convex bead may turn its toe tangents by 30° at most: sagitta <= 2.5 tan(15°) = 0.670 mm.
    spec = VGrooveSpec(t=12, alpha_l=30, alpha_r=30, b=2, c=1, bead_width=5.0, bead_convexity=2.0)
    assert spec.min_toe_angle == 90.0
    s = vgroove_section(spec)
    mid = 0.5 * (s.points[1] + s.points[3])
    assert np.linalg.norm(s.points[2] - mid) == pytest.approx(
        2.5 * np.tan(np.radians(15)), abs=1e-9
    )
    np.testing.assert_allclose(_toe_angles(s.points), [90.0, 90.0], atol=1e-6)
    # A bead that already meets the faces at more than the limit keeps its sagitta.
    low = vgroove_section(replace(spec, bead_convexity=0.3))
    mid = 0.5 * (low.points[1] + low.points[3])
    assert np.linalg.norm(low.points[2] - mid) == pytest.approx(0.3, abs=1e-9)
    assert np.all(_toe_angles(low.points) > 90.0)
    # Without the rule only the 8° geometric margin holds: 2 mm keeps its overlapping toes.
    old = vgroove_section(replace(spec, min_toe_angle=0.0))
    assert np.linalg.norm(old.points[2] - 0.5 * (old.points[1] + old.points[3])) == pytest.approx(
        2.0, abs=1e-9
    )
    assert np.all(_toe_angles(old.points) < 60.0)


def test_tjoint_convex_bead_toes_respect_the_least_toe_angle_round_the_joint():
    spec = TJointSpec(R=600, r=300, theta=45, t_b=20)
    phi = np.linspace(0, 360, 37)[:-1]

    def toes(prep):
        pts = tjoint_sections(spec, prep, phi).points
        sag = np.linalg.norm(pts[:, 2] - 0.5 * (pts[:, 1] + pts[:, 3]), axis=1)
        return np.array([_toe_angles(p) for p in pts]), sag

    angles, sag = toes(GroovePrep(bead_convexity=2.0, toe_radius=0.8))
    convex = sag > 1e-3  # where the chord itself meets the bevel below 90° the bead stays flat
    assert convex.sum() >= 12
    # P2 on the straight bevel is exact; P4's face here is the chord to P5 on the curved leg,
    # within a degree of the leg's tangent.
    assert angles[convex, 0].min() >= 90.0 - 1e-6
    assert angles[convex, 1].min() >= 89.0
    assert np.isclose(angles[convex].min(axis=1), 90.0, atol=1e-6).sum() >= 6  # the rule binds
    old, _ = toes(GroovePrep(bead_convexity=2.0, toe_radius=0.8, min_toe_angle=0.0))
    assert old[:, 0].min() < 30.0


def _swept_fold(spec, prep, phi, h=1e-3):
    """Numerical fold of the sections at ``phi``: d(O_b)/dφ along the seam tangent over the
    saddle curve's own speed (1 = the root keeps pace with the outer curve, ≤ 0 = folded)."""
    from weldgroove.geometry.tjoint import _saddle_derivative

    phi = np.asarray(phi, float)
    a = tjoint_sections(spec, prep, np.concatenate([phi - h, phi + h]))
    n = len(phi)
    x = a.frame.to_world(a.root[:, None])[:, 0]
    dx = (x[n:] - x[:n]) / (2 * h)
    speed = np.linalg.norm(_saddle_derivative(spec, phi), axis=-1) * np.pi / 180
    return np.sum(dx * a.frame.t[:n], axis=1) / speed


@pytest.mark.parametrize(
    ("R", "r", "t_b", "e", "g"),
    [(300, 270, 40, 0, 3), (300, 280, 25, 0, 0), (1000, 960, 40, 0, 5), (600, 500, 30, 40, 2)],
)
def test_fold_margin_closed_form_is_the_swept_sections_fold(R, r, t_b, e, g):
    """saddle_fold_margin (closed form at the saddle of a T joint) against the fold of the swept
    sections themselves, its minimum over φ: equal within 0.005."""
    from weldgroove.geometry import saddle_fold_margin

    spec = TJointSpec(R=R, r=r, theta=90, t_b=t_b, e=e)
    prep = GroovePrep(root_gap=g, waviness_amplitude=0)
    phi = np.concatenate(
        [np.arange(0, 360, 2.0), np.arange(80, 100, 0.1), np.arange(260, 280, 0.1)]
    )
    numeric = _swept_fold(spec, prep, phi).min()
    assert float(saddle_fold_margin(R, r, t_b, e, g)) == pytest.approx(numeric, abs=0.005)
    if e == 0 and g == 0:  # the dimensionless form
        b, tau = r / R, t_b / R
        want = 2 - tau / b - np.sqrt(1 - (b - tau) ** 2) / np.sqrt(1 - b * b)
        assert float(saddle_fold_margin(R, r, t_b)) == pytest.approx(want, abs=1e-12)


def test_beta_too_close_to_one_is_refused_in_one_line():
    """β = 0.97 at R = 300, t_b = 40 folds (audit: P2/P3 6 mm off their own section); β = 0.99
    at θ = 60° crashed. Both are refused with the values and the largest β (0.942); β = 0.94
    passes (margin 0.126) but not with a 3 mm root gap (0.07)."""
    for args in ((300, 291, 90, 40), (300, 297, 60, 40), (1000, 990, 90, 40)):
        with pytest.raises(ValueError, match=r"beta = 0\.9[79]0 is too close to 1") as err:
            TJointSpec(*args)
        assert "\n" not in str(err.value) and "fold margin" in str(err.value)
    with pytest.raises(ValueError, match=r"beta <= 0\.942 for this R, t_b and e"):
        TJointSpec(300, 291, 90, 40)
    spec = TJointSpec(300, 282, 90, 40)
    tjoint_sections(spec, GroovePrep(root_gap=1.0), [90.0])
    with pytest.raises(ValueError, match=r"root gap 3 mm cannot be simulated.*beta <= 0\.93"):
        tjoint_sections(spec, GroovePrep(root_gap=3.0), [0.0])  # refused at any φ: the joint


@pytest.mark.parametrize("theta", [90.0, 60.0])
def test_joint_at_the_beta_limit_keeps_its_labels_on_its_sections(theta):
    """The largest accepted β for R = 300, t_b = 40, g = 3 (margin 0.1): the sections still sweep
    forwards and the ground truth of the nominal pose is the section's own points (< 0.01 mm) at
    φ = 85…95°, where a folded joint is 0.4–6 mm off."""
    from weldgroove.geometry.tjoint import _largest_beta
    from weldgroove.sensor import ScannerSpec
    from weldgroove.simulate.plan import tjoint_poses
    from weldgroove.simulate.scene import build_tjoint_scene, ground_truth

    b = _largest_beta(300.0, 40.0, 0.0, 3.0)
    assert b == pytest.approx(0.9377, abs=5e-4)
    spec, prep = TJointSpec(300, 300 * b, theta, 40), GroovePrep(root_gap=3.0, waviness_amplitude=0)
    assert _swept_fold(spec, prep, np.arange(80, 100.1, 0.5)).min() > 0.09
    for phi in (85.0, 90.0, 95.0):
        scene = build_tjoint_scene(spec, prep, phi)
        T, _ = tjoint_poses(spec, prep, [phi], ScannerSpec())
        s = tjoint_sections(spec, prep, [phi])
        own = ((s.frame.to_world(s.points)[0] - T[0, :3, 3]) @ T[0, :3, :3])[:, [0, 2]]
        assert np.max(np.linalg.norm(ground_truth(scene, T)[0] - own, axis=1)) < 0.01


def test_min_wall_angle_is_honoured_or_refused():
    """ε = ψ − φ_g ≥ min_wall_angle in every section; where ψ leaves too little groove (the least
    groove angle is ½·min(band low end, ψ − 1°)) the value is refused. Before, ε was 11.25° at
    ψ = 15° with the 20° default, and 71.25° at ψ = 90° with 80°."""
    from weldgroove.geometry import max_wall_angle

    np.testing.assert_allclose(max_wall_angle([15.0, 60.0, 90.0]), [11.25, 45.0, 71.25])
    with pytest.raises(ValueError, match=r"psi = 15\.00 deg.*min_wall_angle <= 11\.25"):
        groove_angle_for([15.0, 25.0, 90.0], 0.5, 20.0)
    with pytest.raises(ValueError, match=r"min_wall_angle <= 71\.25"):
        groove_angle_for([90.0], 0.5, 80.0)
    assert float(15.0 - groove_angle_for([15.0], 0.5, 11.25)[0]) == pytest.approx(11.25)
    psi = np.linspace(26.7, 180, 500)
    for m in (0.0, 10.0, 20.0):
        assert np.all(psi - groove_angle_for(psi, 1.0, m) >= m - 1e-9)
    # a whole joint: refused when its heel (ψ = θ = 20°) cannot honour the value, at any φ
    y = TJointSpec(R=600, r=300, theta=20, t_b=20)
    with pytest.raises(ValueError, match=r"psi = 20\.00 deg at phi = 0\.0 deg, allows at most 15"):
        tjoint_sections(y, GroovePrep(), [90.0])
    sec = tjoint_sections(y, GroovePrep(min_wall_angle=15.0), np.linspace(0, 350, 36))
    assert np.all(sec.psi - sec.groove_angle >= 15.0 - 1e-9)
    with pytest.raises(ValueError, match="min_wall_angle"):
        GroovePrep(min_wall_angle=-1.0)
