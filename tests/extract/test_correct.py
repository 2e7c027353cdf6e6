"""Corner correction on constructed grooves: known geometry in, known corners out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from weldgroove import fit
from weldgroove.correct import (
    CorrectionParams,
    _circle,
    _intersect,
    _tls,
    correct_corners,
    smooth_share,
)


def _noisy(profile, rng, sigma=0.02):
    p = profile.copy()
    p[:, 1] += rng.normal(0.0, sigma, len(p))
    return p


@pytest.mark.parametrize(
    "kw",
    [
        dict(c=0.0),  # straight leg (crown: the leg looks flat)
        dict(R=600.0, c=1.0),  # gently curved leg (saddle of a large chord)
        dict(R=150.0, c=1.0),  # strongly curved leg
        dict(psi=125.0, phi_g=55.0, w_r=3.5, e_r=1.2, tilt=8.0),
        dict(psi=92.0, phi_g=38.0, w_r=9.0, e_r=0.0, tilt=-6.0),  # flat (ground) bead
        dict(rho_edge=1.0),  # rounded brace edge: the guard band keeps the fits off it
    ],
)
def test_tjoint_corners_exact_on_clean_grooves(make_tjoint, kw):
    g = make_tjoint(**kw)
    res = correct_corners(g.profile, g.truth + 0.6, "tjoint")
    assert not res.rejected, res.reason
    assert res.converged
    # Exact up to the polyline discretisation of the bead arc (80 chords) and leg (400 chords).
    np.testing.assert_allclose(res.points, g.truth, atol=2e-3)
    assert res.noise_mask.sum() == 0
    assert all(v > 0.9 for v in res.coverage.values()), res.coverage


def test_curved_leg_is_fitted_with_a_circle(make_tjoint):
    g = make_tjoint(R=150.0, c=1.0)
    res = correct_corners(g.profile, g.truth, "tjoint")
    assert res.segment_kind["leg"] == "circle"
    circ = res.models[3]
    assert circ[3] == pytest.approx(150.0, rel=0.02)
    straight = correct_corners(g.profile, g.truth, "tjoint", CorrectionParams(curve="line"))
    # A line on a curved leg biases P4/P5 measurably; the circle does not.
    err_line = np.abs(straight.points - g.truth).max()
    err_circ = np.abs(res.points - g.truth).max()
    assert err_circ < 2e-3 < err_line


@pytest.mark.parametrize("root_width,e_r", [(4.0, 0.5), (6.0, 0.0), (0.0, 0.0)])
def test_vgroove_corners_exact(make_vgroove, root_width, e_r):
    g = make_vgroove(root_width=root_width, e_r=e_r, rho_edge=0.8)
    res = correct_corners(g.profile, g.truth + np.array([0.7, -0.5]), "vgroove")
    assert not res.rejected, res.reason
    np.testing.assert_allclose(res.points, g.truth, atol=2e-3)
    assert res.apex == (root_width == 0.0)


@pytest.mark.parametrize("root_width,e_r", [(2.0, 0.0), (3.0, 0.3), (3.4, 0.1)])
def test_narrow_vgroove_bead_is_not_taken_for_an_open_root(make_vgroove, root_width, e_r):
    """A bead narrower than open_root_mm runs both hypotheses. Without noise the open root's two
    side lines fit their own points exactly (RMS ~0), but they leave the bead's points 0.3 mm
    and more away: the bead must win, its corners exact."""
    g = make_vgroove(root_width=root_width, e_r=e_r, rho_edge=0.8)
    res = correct_corners(g.profile, g.truth, "vgroove")
    assert not res.apex
    assert not res.rejected, res.reason
    np.testing.assert_allclose(res.points, g.truth, atol=2e-3)


@pytest.mark.parametrize("spread", [1.6, 2.5, 3.4])
def test_open_v_started_as_a_narrow_bead_collapses_to_its_apex(make_vgroove, spread):
    """The other way round: an open V (P2 = P3 = P4) whose estimate puts the toes ``spread`` mm
    apart — inside the two-hypothesis band — ends on the apex."""
    g = make_vgroove(root_width=0.0, rho_edge=0.8)
    init = g.truth.copy()
    init[1, 0] -= spread / 2
    init[3, 0] += spread / 2
    res = correct_corners(g.profile, init, "vgroove")
    assert res.apex
    assert not res.rejected, res.reason
    np.testing.assert_allclose(res.points, g.truth, atol=2e-3)


def test_the_open_root_start_keeps_the_callers_shift_bound(make_vgroove):
    """The V-groove's second hypothesis starts from P2 = P3 = P4 at their mean; its guard must
    still bound the moves from the caller's estimate. A start with P2 and P4 3.18 mm from the
    apex (1.87 mm from their mean) used to come back as an accepted open root moved 3.18 mm
    (> max_shift_mm, 3 mm); now that hypothesis is rejected, and the bead hypothesis is kept."""
    g = make_vgroove(root_width=0.0)
    apex = g.truth[2]
    init = g.truth.copy()
    init[1], init[3] = apex + np.array([-1.5, -2.8]), apex + np.array([1.5, -2.8])
    c = correct_corners(g.profile, init, "vgroove")
    prm = CorrectionParams()
    assert not c.apex
    assert c.rejected or np.hypot(*(c.points - init).T).max() <= prm.max_shift_mm


def test_corners_no_fit_placed_are_the_callers_estimate(make_tjoint):
    """A corner whose fits are degenerate is returned as the initial estimate ("kept from the
    CNN", corrected False), not wherever an earlier round moved it."""
    g = make_tjoint(psi=110.0, phi_g=45.0, w_r=6.0, R=400.0)
    p = g.profile.copy()
    wall = np.flatnonzero(p[:, 0] < g.truth[0, 0] - 0.3)
    p[wall[:-3]] = np.nan  # three brace-wall points left: too few to fit
    init = g.truth + np.array([[0.8, -0.5], [0.3, 0.2], [0.0, 0.3], [0.2, 0.1], [-0.6, 0.4]])
    c = correct_corners(p, init, "tjoint")
    assert not c.rejected
    np.testing.assert_array_equal(c.corrected, [False, True, True, True, False])
    np.testing.assert_array_equal(c.points[[0, 4]], init[[0, 4]])
    assert np.hypot(*(c.points[1:4] - g.truth[1:4]).T).max() < 0.05  # the rest is corrected


def test_pickled_settings_keep_the_kernels_compiled_signature(make_tjoint):
    """pickle / deepcopy restore the parameter vector writeable, which numba types as another
    array: the first profile then compiled the correction kernel again (19-31 s on a cold cache,
    measured by the concurrency audit). The restored vector is read-only again, and correcting
    with the copy adds no signature."""
    import copy
    import pickle

    from weldgroove.correct import _correct_profile

    g = make_tjoint()
    correct_corners(g.profile, g.truth, "tjoint")  # the default settings' signature
    n = len(_correct_profile.signatures)
    for prm in (pickle.loads(pickle.dumps(CorrectionParams())), copy.deepcopy(CorrectionParams())):
        assert not prm._array().flags.writeable and prm == CorrectionParams()
        correct_corners(g.profile, g.truth, "tjoint", prm)
        assert len(_correct_profile.signatures) == n


def test_perturbed_starts_are_pulled_back(make_tjoint):
    """±1.5 mm starts on 60 random noisy grooves (σ = 0.02 mm): every point back within 0.3 mm,
    inner corners within 0.05 mm on average."""
    rng = np.random.default_rng(7)
    errs = []
    for _ in range(60):
        g = make_tjoint(
            psi=rng.uniform(90, 130),
            phi_g=rng.uniform(35, 60),
            w_r=rng.uniform(3, 10),
            e_r=rng.uniform(-0.3, 1.5),
            R=rng.uniform(150, 800),
            rho_edge=rng.uniform(0, 1.0),
            tilt=rng.uniform(-10, 10),
        )
        init = g.truth + rng.uniform(-1.5, 1.5, (5, 2))
        res = correct_corners(_noisy(g.profile, rng), init, "tjoint")
        assert not res.rejected, res.reason
        errs.append(np.hypot(*(res.points - g.truth).T))
    e = np.array(errs)
    assert e.max() < 0.3
    assert e[:, [1, 3]].mean() < 0.05
    assert e[:, [0, 4]].mean() < 0.02


def test_ghosts_and_spikes_are_flagged(make_tjoint):
    rng = np.random.default_rng(3)
    g = make_tjoint()
    p = _noisy(g.profile, rng)
    valid = np.isfinite(p).all(axis=1)
    # A ghost run on the leg: 20 points 1.5 mm behind the surface (farther from the sensor).
    leg_idx = np.flatnonzero(valid & (g.labels > 0) & (p[:, 0] > g.truth[4, 0] + 3))[:20]
    p[leg_idx, 1] += 1.5
    # Isolated spikes on the brace wall.
    wall_idx = np.flatnonzero(valid & (p[:, 0] < g.truth[0, 0] - 5))[::25][:6]
    p[wall_idx, 1] -= 4.0
    res = correct_corners(p, g.truth + 0.8, "tjoint")
    assert not res.rejected, res.reason
    flagged = np.zeros(len(p), bool)
    flagged[leg_idx] = True
    flagged[wall_idx] = True
    assert res.noise_mask[flagged].mean() == 1.0
    assert res.noise_mask[valid & ~flagged].mean() < 0.005
    np.testing.assert_allclose(res.points, g.truth, atol=0.05)


def test_guard_keeps_the_estimate_on_a_poor_start(make_tjoint):
    g = make_tjoint()
    far = g.truth + np.array([6.0, 0.0])
    res = correct_corners(g.profile, far, "tjoint")
    assert res.rejected and res.reason
    np.testing.assert_array_equal(res.points, far)
    swapped = g.truth[[3, 1, 2, 0, 4]]
    res = correct_corners(g.profile, swapped, "tjoint")
    assert res.rejected
    np.testing.assert_array_equal(res.points, swapped)


def test_non_finite_estimate_and_empty_profile_are_rejected(make_tjoint):
    g = make_tjoint()
    bad = g.truth.copy()
    bad[2, 0] = np.nan
    assert correct_corners(g.profile, bad, "tjoint").rejected
    res = correct_corners(np.full((640, 2), np.nan), g.truth, "tjoint")
    assert res.rejected and res.noise_mask.shape == (640,)
    with pytest.raises(ValueError, match=r"shape \(5, 2\)"):
        correct_corners(g.profile, g.truth[:4], "tjoint")
    with pytest.raises(ValueError, match="unknown groove type"):
        correct_corners(g.profile, g.truth, "fillet")


def test_dropout_gaps_lower_coverage(make_tjoint):
    g = make_tjoint(w_r=8.0)
    p = g.profile.copy()
    bead = (p[:, 0] > g.truth[1, 0] + 0.5) & (p[:, 0] < g.truth[3, 0] - 3.5)
    p[bead] = np.nan  # most of the bead drops out
    res = correct_corners(p, g.truth, "tjoint")
    full = correct_corners(g.profile, g.truth, "tjoint")
    assert res.coverage["bead"] < 0.6 < full.coverage["bead"]


def test_numba_kernels_agree_with_reference_fits():
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = np.linspace(-10, 10, 150)
        a = rng.uniform(-1, 1)
        p = np.c_[s, a * s + 250] + rng.normal(0, 0.05, (150, 2))
        keep = np.ones(len(p), bool)
        ok, mx, mz, ux, uz, rms, cnt = _tls(p[:, 0].copy(), p[:, 1].copy(), keep, len(p))
        ref = fit.fit_line(p)
        assert ok and cnt == 150
        np.testing.assert_allclose([mx, mz], ref.m, atol=1e-9)
        np.testing.assert_allclose([ux, uz], ref.u, atol=1e-9)
        assert rms == pytest.approx(ref.rms, rel=1e-9)

        t = np.linspace(0, rng.uniform(0.3, 2.0), 120)
        r0 = rng.uniform(5, 300)
        q = np.c_[r0 * np.cos(t) + 3, r0 * np.sin(t) + 240] + rng.normal(0, 0.02, (120, 2))
        keep = np.ones(len(q), bool)
        ok, cx, cz, r, crms, _ = _circle(q[:, 0].copy(), q[:, 1].copy(), keep, len(q))
        cref = fit.fit_circle(q)
        assert ok
        np.testing.assert_allclose([cx, cz, r], [*cref.c, cref.r], rtol=1e-6, atol=1e-6)
        assert crms == pytest.approx(cref.rms, rel=1e-5)

    la = fit.fit_line(np.array([[0.0, 0.0], [1.0, 1.0]]))
    lb = fit.fit_line(np.array([[0.0, 2.0], [2.0, 0.0]]))
    circ = fit.fit_circle(
        np.c_[5 * np.cos(np.linspace(0, 3, 50)), 5 * np.sin(np.linspace(0, 3, 50)) + 1]
    )
    row = lambda ln: np.array([0.0, *ln.m, *ln.u])  # noqa: E731
    ok, x, z, _ = _intersect(row(la), row(lb), 0.0, 0.0)
    np.testing.assert_allclose([x, z], fit.intersect_lines(la, lb), atol=1e-12)
    horiz = fit.fit_line(np.array([[-10.0, 1.0], [10.0, 1.0]]))
    ok, x, z, _ = _intersect(row(horiz), np.array([1.0, *circ.c, circ.r, 0.0]), 4.0, 1.0)
    np.testing.assert_allclose(
        [x, z], fit.intersect_line_circle(horiz, circ, near=[4, 1]), atol=1e-9
    )


def test_smooth_share_tells_a_plate_from_a_groove(make_tjoint):
    s = np.linspace(-40, 40, 640)
    assert smooth_share(np.c_[s, 250 + 0.1 * s]) == 1.0
    arc = np.c_[s, 250 + np.sqrt(300**2 - s**2) - 300]
    assert smooth_share(arc) > 0.99
    assert smooth_share(make_tjoint().profile) < 0.8


def test_ghost_cluster_behind_the_bevel_is_not_fitted(make_tjoint):
    """Heavy reflection: most of the bevel replaced by a ghost cluster 3-6 mm behind it (inside
    the metal, where the camera cannot see). The ghosts outnumber the remaining bevel points, so a
    robust fit alone would follow them; the visibility test against the corner polyline does not."""
    rng = np.random.default_rng(11)
    g = make_tjoint(psi=105.0, phi_g=45.0, w_r=6.0)
    p = _noisy(g.profile, rng)
    valid = np.isfinite(p).all(axis=1)
    bevel = np.flatnonzero(
        valid & (p[:, 0] > g.truth[0, 0] + 1.0) & (p[:, 0] < g.truth[1, 0] - 1.0)
    )
    ghost = bevel[::3][: 2 * len(bevel) // 3]
    ghost = np.union1d(ghost, bevel[1::3])
    p[ghost, 1] += rng.uniform(3.0, 6.0, len(ghost))
    assert len(ghost) > 0.6 * len(bevel)
    res = correct_corners(p, g.truth + 0.7, "tjoint")
    assert not res.rejected, res.reason
    assert res.noise_mask[ghost].mean() == 1.0
    np.testing.assert_allclose(res.points, g.truth, atol=0.1)


def test_read_only_and_strided_inputs_give_the_same_result(make_tjoint):
    g = make_tjoint()
    ref = correct_corners(g.profile, g.truth + 0.5, "tjoint")
    ro = g.profile.copy()
    ro.flags.writeable = False
    init = (g.truth + 0.5).copy()
    init.flags.writeable = False
    strided = np.asfortranarray(g.profile)
    for prof, start in ((ro, init), (strided, g.truth + 0.5)):
        res = correct_corners(prof, start, "tjoint")
        np.testing.assert_array_equal(res.points, ref.points)
        np.testing.assert_array_equal(res.noise_mask, ref.noise_mask)


def test_ghost_run_beneath_the_plate_edge_is_not_fitted(make_vgroove):
    """A glossy right bevel shows, in every other column of its lower part, the mirror image of the
    bead running on beneath the right plate, past P5 in x (where the corner polyline does not
    reach). The ghost test beyond the outer corners flags those points and the corners stay
    exact; without it (outer_reach_mm=0) the bevel fit follows them."""
    rng = np.random.default_rng(5)
    g = make_vgroove(root_width=4.0, e_r=0.5)
    p = _noisy(g.profile, rng)
    p4, p5 = g.truth[3], g.truth[4]
    valid = np.isfinite(p).all(axis=1)
    bevel = np.flatnonzero(valid & (p[:, 0] > p4[0] + 0.5) & (p[:, 1] > p5[1] + 3.0))
    ghost = bevel[::2]
    t = np.linspace(0.0, 1.0, len(ghost))
    p[ghost, 0] = p5[0] + 0.5 + 6.0 * t
    p[ghost, 1] = p4[1] - 0.5 + 0.8 * t  # 9-10 mm beneath the plate surface at P5
    assert len(ghost) >= 10
    start = g.truth + np.array([0.3, -0.2])
    res = correct_corners(p, start, "vgroove")
    assert not res.rejected, res.reason
    assert res.noise_mask[ghost].all()
    np.testing.assert_allclose(res.points, g.truth, atol=0.1)
    blind = correct_corners(p, start, "vgroove", CorrectionParams(outer_reach_mm=0.0))
    assert blind.rejected or np.abs(blind.points - g.truth).max() > 0.3


def test_extent_measures_how_much_of_a_side_is_fitted(make_tjoint):
    """``extent``: the share of the bevel's P1-P2 chord that its fitted points span. A clean
    bevel is fitted over most of it (all but the guard bands); with its lower 70 % missing (a
    dropout), only the upper stretch is, and the extent says so."""
    g = make_tjoint()
    res = correct_corners(g.profile, g.truth + 0.3, "tjoint")
    assert not res.rejected
    assert 0.6 < res.extent["bevel"] <= 1.0
    assert np.isnan(res.extent["leg"]) and np.isnan(res.extent["brace_wall"])
    p = g.profile.copy()
    p1, p2 = g.truth[0], g.truth[1]
    u = (p2 - p1) / np.linalg.norm(p2 - p1)
    t = (p - p1) @ u / np.linalg.norm(p2 - p1)
    d = np.abs((p - p1) @ np.array([-u[1], u[0]]))
    p[(t > 0.3) & (t < 1.0) & (d < 0.5)] = np.nan
    short = correct_corners(p, g.truth, "tjoint")
    assert short.extent["bevel"] < 0.3


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("step_mm", -1.0, r"step_mm must be finite and > 0.001"),  # divided by in the kernel
        ("step_mm", 0.0, "step_mm"),  # no corner would move, yet the loop "converges"
        ("step_mm", 5e-4, "step_mm"),  # below tol_mm: the same
        ("outer_max_points", 0, "outer_max_points must be an integer >= 5"),  # a stride divisor
        ("behind_mm", 0.0, "behind_mm"),
        ("behind_mm", math.nan, "behind_mm"),
        ("trim_floor_mm", math.nan, "trim_floor_mm"),
        ("noise_k", -2.0, "noise_k"),
        ("max_iter", 2.5, "max_iter must be an integer"),
        ("max_radius_mm", 0.5, "max_radius_mm"),  # below min_radius_mm
        ("guard_max_mm", 0.1, "guard_max_mm"),  # below guard_min_mm
        ("min_sin", 1.0, "min_sin"),
        ("curve_f", math.inf, "curve_f must be finite"),
    ],
)
def test_bad_settings_are_refused_when_made(field, value, match):
    """Every field is checked on construction, with a message naming it: a bad value used to be
    accepted and then divide by zero inside the kernel at the first profile, or (step_mm = 0)
    leave every corner where the network put it with status ok."""
    with pytest.raises(ValueError, match=match):
        CorrectionParams(**{field: value})


def test_settings_at_their_limits_are_accepted():
    p = CorrectionParams(behind_mm=math.inf, open_root_mm=0.0, apex_mm=0.0, curve_f=0.0)
    assert p.behind_mm == math.inf
    assert CorrectionParams(max_iter=np.int64(3)).max_iter == 3  # numpy integers are integers
    # whole floats (from a YAML or JSON file) are integers too, stored as int
    p = CorrectionParams(min_segment_points=6.0, outer_max_points=80.0)
    assert type(p.min_segment_points) is int and p.outer_max_points == 80
    with pytest.raises(ValueError, match=r"step_mm must be finite and > 0.001 \(tol_mm\)"):
        CorrectionParams(step_mm=0.001)
