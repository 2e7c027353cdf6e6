"""FeatureExtractor: statuses from evidence, batch = single, mirror, threads, garbage in."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import weldgroove
from weldgroove.extract import ExtractorParams, FeatureExtractor, make_extractor, prepare_profile
from weldgroove.features import GrooveFeatures, Status


def _noisy(g, seed=0, sigma=0.02):
    rng = np.random.default_rng(seed)
    p = g.profile.copy()
    p[:, 1] += rng.normal(0.0, sigma, len(p))
    return p


@pytest.fixture
def groove(make_tjoint):
    g = make_tjoint(psi=110.0, phi_g=45.0, w_r=6.0, R=400.0)
    return g, _noisy(g)


def test_public_import_and_ok_on_a_clean_groove(groove, oracle):
    g, p = groove
    fx = weldgroove.FeatureExtractor(model=oracle(1.5).add(p, g.truth))
    res = fx(p)
    assert isinstance(res, GrooveFeatures)
    assert res.status is Status.OK, res.message
    np.testing.assert_allclose(res.points, g.truth, atol=0.1)
    assert res.noise_mask.shape == (640,) and res.n_noise == 0
    assert set(res.segment_rms) == {"brace_wall", "bevel", "bead", "leg"}
    assert res.rms_mm < 0.03
    assert res.initial is not None and np.abs(res.initial - g.truth).max() > 0.3
    assert {"prepare", "cnn", "correct", "total"} <= set(res.timings_ms)
    assert res.method == "cnn"


def test_cnn_only_returns_the_network_points(groove, oracle):
    g, p = groove
    est = oracle(0.2).add(p, g.truth)
    res = FeatureExtractor(model=est, method="cnn-only")(p)
    np.testing.assert_array_equal(res.points, res.initial)
    assert res.status is Status.OK  # within agree_mm of the fits
    far = FeatureExtractor(model=oracle(1.5, seed=2).add(p, g.truth), method="cnn-only")(p)
    assert far.status is Status.LOW_CONFIDENCE and "from the corner fits" in far.message


def test_statuses_on_constructed_cases(groove, oracle):
    g, p = groove
    flat = np.c_[np.linspace(-40, 40, 640), 250 + 0.05 * np.linspace(-40, 40, 640)]
    every_other = p.copy()
    every_other[1::2] = np.nan
    leg_only = p.copy()
    leg_only[p[:, 0] < g.truth[3, 0] + 1.0] = np.nan
    wall_bevel = p.copy()
    wall_bevel[p[:, 0] > g.truth[1, 0] - 0.5] = np.nan
    one = p[:1]
    est = oracle(1.0)
    for q in (p, every_other, leg_only, wall_bevel, flat):
        est.add(q, g.truth)
    fx = FeatureExtractor(model=est)
    cases = {
        "flat plate": (flat, {Status.NO_GROOVE}),
        "half the points (every other)": (every_other, {Status.OK}),
        "groove side missing (leg only)": (leg_only, {Status.NO_GROOVE}),
        "bead and leg missing": (
            wall_bevel,
            {Status.NO_GROOVE, Status.LOW_CONFIDENCE, Status.CORRECTION_REJECTED},
        ),
        "all NaN": (np.full((640, 2), np.nan), {Status.TOO_FEW_POINTS}),
        "all zeros (every point the same)": (np.zeros((640, 2)), {Status.NO_GROOVE}),
        "one point": (one, {Status.TOO_FEW_POINTS}),
        "transposed": (p.T, {Status.INVALID_INPUT}),
        "text": ("not a profile", {Status.INVALID_INPUT}),
    }
    for name, (q, want) in cases.items():
        res = fx(q)
        assert res.status in want, f"{name}: {res.status} ({res.message})"
        if res.status is not Status.OK:
            assert res.message, name
    res = fx(every_other)
    np.testing.assert_allclose(res.points, g.truth, atol=0.1)


def test_network_failure_and_poor_starts(groove, oracle):
    g, p = groove
    nan_fx = FeatureExtractor(model=oracle(default=np.full((5, 2), np.nan)))
    res = nan_fx(p)
    assert res.status is Status.LOW_CONFIDENCE and "no estimate" in res.message
    far = g.truth + np.array([7.0, 0.0])
    res = FeatureExtractor(model=oracle(default=far))(p)
    assert res.status is Status.CORRECTION_REJECTED
    np.testing.assert_array_equal(res.points, far)


def test_ghosts_are_in_the_noise_mask(groove, oracle):
    g, p = groove
    q = p.copy()
    idx = np.flatnonzero(np.isfinite(q).all(axis=1) & (q[:, 0] < g.truth[0, 0] - 4))[::30][:5]
    q[idx, 1] -= 6.0
    res = FeatureExtractor(model=oracle(1.0).add(q, g.truth))(q)
    assert res.status is Status.OK, res.message
    assert res.noise_mask[idx].all() and res.n_noise == len(idx)


def test_batch_equals_single_and_threads(make_tjoint, oracle):
    rng = np.random.default_rng(5)
    est = oracle(1.0)
    profiles, truths = [], []
    for i in range(12):
        g = make_tjoint(psi=rng.uniform(95, 125), w_r=rng.uniform(4, 9), tilt=rng.uniform(-8, 8))
        p = _noisy(g, seed=i)
        est.add(p, g.truth)
        profiles.append(p)
        truths.append(g.truth)
    fx = FeatureExtractor(model=est)
    batch = fx.batch(np.stack(profiles))
    singles = [fx(p) for p in profiles]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(fx, profiles))
    for b, s, t, truth in zip(batch, singles, threaded, truths, strict=True):
        np.testing.assert_array_equal(b.points, s.points)
        np.testing.assert_array_equal(t.points, s.points)
        assert b.status == s.status == t.status
        assert np.abs(b.points - truth).max() < 0.3
    # A bad profile in a batch gets its status; the others are unaffected.
    mixed = fx.batch([profiles[0], np.zeros((3, 3)), profiles[1]])
    assert [r.status for r in mixed][1] is Status.INVALID_INPUT
    np.testing.assert_array_equal(mixed[2].points, singles[1].points)


def test_mirror_serves_a_scanner_mounted_the_other_way(groove, oracle):
    g, p = groove
    flipped = p[::-1].copy()
    flipped[:, 0] *= -1
    truth_flipped = g.truth.copy()
    truth_flipped[:, 0] *= -1
    est = oracle(1.0).add(flipped, truth_flipped, mirror=True)
    res = FeatureExtractor(model=est, mirror=True)(flipped)
    assert res.status is Status.OK, res.message
    np.testing.assert_allclose(res.points, truth_flipped, atol=0.1)
    # Points stay in brace → leg order, now with x decreasing.
    assert np.all(np.diff(res.points[[0, 1, 3], 0]) < 0)


def test_columns_in_falling_x_are_read_in_rising_x(groove, oracle):
    # A scanner (or an export) that lists its columns right to left: the same groove, the same
    # points; the noise mask stays in the caller's column order.
    g, p = groove
    p = p.copy()
    p[100] = [p[100, 0], p[100, 1] - 200.0]  # an isolated spike, flagged as noise
    est = oracle(1.0).add(np.where(np.arange(len(p))[:, None] == 100, np.nan, p), g.truth)
    fx = FeatureExtractor(model=est)
    fwd, rev = fx(p), fx(p[::-1].copy())
    assert fwd.status is rev.status is Status.OK, (fwd.message, rev.message)
    np.testing.assert_array_equal(rev.points, fwd.points)
    np.testing.assert_array_equal(rev.noise_mask, fwd.noise_mask[::-1])
    assert fwd.noise_mask[100] and rev.noise_mask[len(p) - 101]
    [b] = fx.batch(p[None, ::-1])
    np.testing.assert_array_equal(b.noise_mask, rev.noise_mask)


def test_constructor_checks(oracle):
    with pytest.raises(ValueError, match="method"):
        FeatureExtractor(model=oracle(), method="ransac")
    with pytest.raises(TypeError, match="predict"):
        FeatureExtractor(model=object())
    with pytest.raises(ValueError, match="does not match"):
        FeatureExtractor(model=oracle(), groove_type="vgroove")
    with pytest.raises(ValueError, match="known methods"):
        make_extractor("magic")
    with pytest.raises(ValueError, match="min_valid_points"):
        ExtractorParams(min_valid_points=1)
    with pytest.raises(ValueError, match="spike_mm"):
        ExtractorParams(spike_mm=0.0)


def test_isolated_far_points_are_flagged_and_left_out(groove, oracle):
    """Points more than spike_mm from all their neighbours are noise before anything sees them:
    a lone far point and a lone point in front of the surface; a real step of the surface (the
    constructed groove's deepest jump between columns) is left alone."""
    g, p = groove
    q = p.copy()
    valid = np.flatnonzero(np.isfinite(q[:, 1]))
    far, near = valid[100], valid[400]
    q[far, 1] += 1000.0
    q[near, 1] -= 200.0
    seen = q.copy()
    seen[[far, near]] = np.nan  # what the estimator must be given
    est = oracle(0.3)
    est.add(seen, g.truth)
    est.add(p, g.truth)
    fx = FeatureExtractor(model=est)
    res, ref = fx(q), fx(p)
    assert res.noise_mask[far] and res.noise_mask[near]
    assert res.noise_mask.sum() == ref.noise_mask.sum() + 2
    np.testing.assert_allclose(res.points, ref.points, atol=0.01)
    assert np.nanmax(np.abs(np.diff(p[valid, 1]))) < 150.0  # spike_mm is no real step


def test_make_extractor_builds_baselines(make_tjoint, make_vgroove):
    # Each baseline by name finds the corners of a clean constructed groove: RANSAC to 0.01 mm
    # (lines through exact points), the second-derivative detector to 0.15 mm (its smoothing).
    for make, groove_type in ((make_tjoint, "tjoint"), (make_vgroove, "vgroove")):
        g = make()
        for method, tol in (("ransac", 0.01), ("derivative", 0.15)):
            ext = make_extractor(method, groove_type=groove_type)
            res = ext(g.profile)
            assert res.method == method and res.groove_type == groove_type
            assert res.ok, (method, groove_type, res.message)
            np.testing.assert_allclose(res.points, g.truth, atol=tol)
            assert len(ext.batch([g.profile, g.profile])) == 2
    assert make_extractor("ransac-conventional").method == "ransac-conventional"


def test_prepare_profile_sanitises():
    p = np.c_[np.arange(6.0), np.full(6, 250.0)]
    p[1, 1] = np.inf
    p[2, 0] = 1e30
    q, m, n_valid, msg = prepare_profile(p)
    assert (m, n_valid, msg) == (6, 4, "")
    assert np.isnan(q[1]).all() and np.isnan(q[2]).all()
    q, *_ = prepare_profile(p, mirror=True)
    assert q[0, 0] == -5.0 and q[-1, 0] == 0.0  # rows in rising x
    q, *_ = prepare_profile(p[::-1])
    assert q[0, 0] == 0.0 and np.isnan(q[1]).all()
    assert prepare_profile(np.zeros((4, 2), complex))[0] is None
    # The column order follows the run of the points, not the first and last valid ones: one
    # stray x at either end (+60 mm on the left) does not turn a rising profile round.
    r = np.c_[np.linspace(-40.0, 40.0, 640), np.full(640, 250.0)]
    r[:3] = np.nan
    r[3, 0] = 60.0
    q, *_ = prepare_profile(r)
    np.testing.assert_array_equal(q[4:], r[4:])
    q, *_ = prepare_profile(r[::-1])
    np.testing.assert_array_equal(q[4:], r[4:])


# --------------------------------------------------------------------------------------------
# Property tests: whatever comes in, a documented outcome comes out.
# --------------------------------------------------------------------------------------------
_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _check(res, n_rows):
    assert isinstance(res, GrooveFeatures)
    assert isinstance(res.status, Status)
    assert res.points.shape == (5, 2)
    assert res.noise_mask.shape == (n_rows,) and res.noise_mask.dtype == bool
    if res.status is Status.OK:
        assert np.isfinite(res.points).all()
        assert res.message == ""
    else:
        assert res.message
    if res.status in (Status.INVALID_INPUT, Status.TOO_FEW_POINTS, Status.NO_GROOVE):
        assert not res.ok


@pytest.fixture(scope="module")
def garbage_fx(oracle):
    return FeatureExtractor(model=oracle())


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    arr=hnp.arrays(
        dtype=st.sampled_from([np.float64, np.float32, np.int64, np.int16]),
        shape=st.tuples(st.integers(0, 700), st.just(2)),
        elements=None,
    )
)
def test_random_arrays_get_a_documented_outcome(garbage_fx, arr):
    _check(garbage_fx(arr), len(arr))


@pytest.fixture(scope="module")
def shipped_fx():
    return FeatureExtractor.pretrained("tjoint-v1")


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    arr=hnp.arrays(
        dtype=st.sampled_from([np.float64, np.float32]),
        shape=st.tuples(st.integers(0, 700), st.just(2)),
        elements=st.one_of(st.floats(-500, 500, width=32), st.just(np.nan)),
    )
)
def test_random_arrays_through_the_shipped_network(shipped_fx, arr):
    """The real network has its own limits (at least 128 columns to encode): a documented
    outcome for every array, alone and inside a batch."""
    _check(shipped_fx(arr), len(arr))
    res = shipped_fx.batch([arr, np.full((640, 2), np.nan)])
    _check(res[0], len(arr))
    assert res[1].status is Status.TOO_FEW_POINTS


def test_a_profile_too_short_for_the_network_is_invalid_input(shipped_fx):
    x = np.linspace(-10, 10, 100)
    short = np.c_[x, 250 + np.abs(x)]  # 100 valid points: more than min_valid_points
    res = shipped_fx(short)
    assert res.status is Status.INVALID_INPUT and "at least 128" in res.message
    assert res.noise_mask.shape == (100,)
    good = np.c_[np.linspace(-10, 10, 640), 250 + np.abs(np.linspace(-10, 10, 640))]
    out = shipped_fx.batch([good, short, good])
    assert [r.status for r in out][1] is Status.INVALID_INPUT
    np.testing.assert_array_equal(out[0].points, out[2].points)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    data=st.data(),
    kind=st.sampled_from(["shape", "dtype", "object", "scalar", "list"]),
)
def test_garbage_gets_invalid_input(garbage_fx, data, kind):
    if kind == "shape":
        shape = data.draw(
            st.lists(st.integers(0, 5), min_size=0, max_size=4).filter(
                lambda s: not (len(s) == 2 and s[1] == 2)
            )
        )
        x = np.zeros(shape)
    elif kind == "dtype":
        x = np.zeros((640, 2), dtype=data.draw(st.sampled_from([bool, complex, "U4", "S2"])))
    elif kind == "object":
        x = np.array([[None, 1.0]] * 10, dtype=object)
    elif kind == "scalar":
        x = data.draw(st.one_of(st.none(), st.integers(), st.text(max_size=5), _FLOATS))
    else:
        x = data.draw(st.lists(st.lists(_FLOATS, min_size=1, max_size=3), max_size=5))
        if len({len(r) for r in x}) == 1 and x and len(x[0]) == 2:
            x = [*x, [1.0]]  # ragged: never a valid (M, 2)
    res = garbage_fx(x)
    assert res.status is Status.INVALID_INPUT, (kind, res.status, res.message)
    assert res.points.shape == (5, 2) and np.isnan(res.points).all()


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_spikes=st.integers(0, 40),
    n_drop=st.integers(0, 400),
    huge=st.booleans(),
    amp=st.floats(0.0, 8.0),
)
def test_corrupted_grooves_get_a_documented_outcome(
    make_tjoint, oracle, seed, n_spikes, n_drop, huge, amp
):
    rng = np.random.default_rng(seed)
    g = make_tjoint(psi=rng.uniform(92, 130), w_r=rng.uniform(3, 10), tilt=rng.uniform(-10, 10))
    p = g.profile.copy()
    p[:, 1] += rng.normal(0, 0.03, len(p))
    p[rng.integers(0, len(p), n_spikes), 1] += rng.normal(0, 10, n_spikes)
    start = int(rng.integers(0, len(p)))
    p[start : start + n_drop] = np.nan
    if huge:
        p[rng.integers(0, len(p), 3)] = [1e300, -1e300]
    est = oracle(amp, seed=seed).add(p, g.truth)
    res = FeatureExtractor(model=est)(p)
    _check(res, len(p))
    if res.status is Status.OK:
        # 'ok' must be trustworthy: every point within 2 mm of the truth.
        assert np.abs(res.points - g.truth).max() < 2.0, res


def test_far_start_is_rejected_or_retried_but_never_ok(groove, oracle):
    """P2 and P3 3.5 mm off: the guard rejects the correction and the network's estimate is kept
    (the default); with the opt-in wider retry the corners are found, and the result is
    low_confidence (the guard's doubt stays), with accurate points."""
    g, p = groove
    start = g.truth.copy()
    start[1:3] += [3.5, -0.5]
    res = FeatureExtractor(model=oracle(default=start))(p)
    assert res.status is Status.CORRECTION_REJECTED
    np.testing.assert_array_equal(res.points, start)
    wide = ExtractorParams(retry_shift_mm=8.0)
    res = FeatureExtractor(model=oracle(default=start), params=wide)(p)
    assert res.status is Status.LOW_CONFIDENCE, res.message
    assert "max_shift_mm" in res.message
    np.testing.assert_allclose(res.points, g.truth, atol=0.1)


def _judge(groove):
    """The correction of a clean constructed T-joint from its truth, and a judge of edited copies
    of it: ``judge(**changes)`` -> (status, message) of ``decide_status`` with default params."""
    import dataclasses

    from weldgroove.correct import correct_corners
    from weldgroove.extract import decide_status
    from weldgroove.grooves import get_groove

    g, p = groove
    corr = correct_corners(p, g.truth, "tjoint")
    tj = get_groove("tjoint")
    n_valid = int(np.isfinite(p).all(axis=1).sum())

    def judge(**changes):
        return decide_status(dataclasses.replace(corr, **changes), tj, n_valid, ExtractorParams())

    return corr, judge


def test_a_side_fitted_on_a_short_stretch_is_not_ok(groove):
    """The status evidence: a bevel whose fitted points span less than ``min_side_extent`` of
    P1-P2 makes the result low_confidence (the bevel's direction, hence P1 and P2, is
    extrapolated), and the message names the segment and the share."""
    corr, judge = _judge(groove)
    status, msg = judge()
    assert status is Status.OK, msg
    status, msg = judge(extent={**corr.extent, "bevel": 0.25})
    assert status is Status.LOW_CONFIDENCE
    assert "bevel" in msg and "25%" in msg


def test_an_extrapolated_corner_must_agree_with_the_network(groove):
    """A bevel that does not join its fit within guard_max_mm of P2 leaves P2 extrapolated: the
    result stays ok only while the correction moved P2 at most max_extrapolated_shift_mm (1 mm)
    from the network's estimate."""
    corr, judge = _judge(groove)
    g_max = ExtractorParams().correction.guard_max_mm
    # where the bevel joins its fit (join_mm), not its guard band, which is capped on short sides
    joins = {**corr.join_mm, "bevel": (corr.join_mm["bevel"][0], g_max)}
    for offset, want in ((0.6, Status.OK), (1.4, Status.LOW_CONFIDENCE)):
        initial = corr.points.copy()
        initial[1, 0] += offset
        status, msg = judge(join_mm=joins, initial=initial)
        assert status is want, (offset, msg)
    assert "P2" in msg and "not confirmed" in msg


def test_a_deep_heel_is_not_ok(groove):
    """T-joint: brace wall and bevel meeting at P1 at less than asin(min_heel_sin) = 24° (the
    deep heel zone) make the result low_confidence; at 30° the evidence does not object."""
    corr, judge = _judge(groove)
    for deg, want in ((30.0, Status.OK), (20.0, Status.LOW_CONFIDENCE)):
        csin = corr.corner_sin.copy()
        csin[0] = np.sin(np.radians(deg))
        status, msg = judge(corner_sin=csin)
        assert status is want, (deg, msg)
    assert "heel" in msg and "20°" in msg


def test_an_open_root_with_an_ambiguous_bottom_is_not_ok(make_vgroove):
    """An open V whose points reach its apex is ok; with the sides' intersection 0.3 mm up to
    guard_mm (1 mm) from the nearest point — neither closed nor a clear root gap — it is
    low_confidence, and from guard_mm on (a gap, bottom at the sides' ends) ok again."""
    import dataclasses

    from weldgroove.correct import correct_corners
    from weldgroove.extract import decide_status
    from weldgroove.grooves import get_groove

    g = make_vgroove(root_width=0.0, rho_edge=0.8)
    corr = correct_corners(g.profile, g.truth, "vgroove")
    assert corr.apex
    # the nearest scanned point lies within half a point spacing of the apex (~0.16 mm here)
    assert corr.apex_gap_mm < ExtractorParams().min_apex_gap_mm
    vg = get_groove("vgroove")
    n_valid = int(np.isfinite(g.profile).all(axis=1).sum())
    for gap, want in ((0.1, Status.OK), (0.6, Status.LOW_CONFIDENCE), (1.5, Status.OK)):
        status, msg = decide_status(
            dataclasses.replace(corr, apex_gap_mm=gap), vg, n_valid, ExtractorParams()
        )
        assert status is want, (gap, msg)
        if want is Status.LOW_CONFIDENCE:
            assert "0.60 mm" in msg and "ambiguous" in msg


def test_a_far_extrapolated_p5_is_not_ok(groove):
    """T-joint P5 is the brace wall's line carried to the leg: with |P1-P5| / sin(angle at P5)
    above max_edge_lever_mm (100 mm) the result is low_confidence, below it ok. (P5 is placed
    60 mm from P1 along the wall line; the angle at P5 is set.)"""
    corr, judge = _judge(groove)
    pts = corr.points.copy()
    u = (pts[4] - pts[0]) / np.hypot(*(pts[4] - pts[0]))
    pts[4] = pts[0] + 60.0 * u
    for sin5, want in ((0.9, Status.OK), (0.5, Status.LOW_CONFIDENCE)):
        sin = corr.corner_sin.copy()
        sin[4] = sin5
        status, msg = judge(points=pts, initial=pts.copy(), corner_sin=sin)
        assert status is want, (sin5, msg)
    assert "P5 is extrapolated 60 mm" in msg and "lever 120 mm" in msg


def test_a_corner_without_points_beside_it_must_agree_with_the_network(groove):
    """A fit with no points within guard_max_mm of its inner corner (join_mm NaN: a dropout
    there) is the most extrapolated case: like a fit that does not join, the corner is ok only
    while the correction moved it at most max_extrapolated_shift_mm. This holds for the bead's
    side of P2 and P4 too, not only the bevel's and the leg's."""
    corr, judge = _judge(groove)
    for seg, end, k in (("bevel", 1, 1), ("bead", 0, 1), ("bead", 1, 3), ("leg", 0, 3)):
        j = list(corr.join_mm[seg])
        j[end] = float("nan")
        joins = {**corr.join_mm, seg: tuple(j)}
        for offset, want in ((0.6, Status.OK), (1.4, Status.LOW_CONFIDENCE)):
            initial = corr.points.copy()
            initial[k, 0] += offset
            status, msg = judge(join_mm=joins, initial=initial)
            assert status is want, (seg, offset, msg)
        assert f"segment {seg} has no points within 3.0 mm of P{k + 1}" in msg


def test_a_groove_too_coarse_to_fit_is_not_said_to_be_missed(groove):
    """No fit on the bevel or the bead (coverage 0) while points lie between their corners — a
    coarse profile, 128 columns: 0.8 mm apart — is low_confidence saying so; only without points
    there is it no_groove, "the profile misses the groove"."""
    corr, judge = _judge(groove)
    empty = {**corr.coverage, "bevel": 0.0, "bead": 0.0}
    labels = corr.labels.copy()
    bevel, bead = np.flatnonzero(labels == 1), np.flatnonzero(labels == 2)
    labels[bevel[3:]] = -1
    labels[bead[4:]] = -1  # 3 and 4 points left
    status, msg = judge(coverage=empty, labels=labels)
    assert status is Status.LOW_CONFIDENCE
    assert "bevel and bead hold 3, 4 points, too few to fit" in msg
    labels[np.isin(labels, (1, 2))] = -1
    status, msg = judge(coverage=empty, labels=labels)
    assert status is Status.NO_GROOVE and "misses the groove" in msg


def test_a_bead_fitted_short_of_or_beyond_its_corners_is_not_ok(groove):
    """Bead points spanning less than min_bead_extent (0.5) of the chord P2-P4 leave a toe
    extrapolated along the bead (a dropout over it); more than max_bead_extent (1.3): points of
    the neighbouring segments were fitted to the bead. Either is low_confidence."""
    corr, judge = _judge(groove)
    assert 0.8 < corr.extent["bead"] <= 1.0  # the clean bead: its fitted points span the chord
    for ext, want, says in (
        (0.6, Status.OK, ""),
        (0.4, Status.LOW_CONFIDENCE, "span 40% of P2–P4 only"),
        (1.2, Status.OK, ""),
        (2.0, Status.LOW_CONFIDENCE, "span 200% of P2–P4 (> 130%)"),
    ):
        status, msg = judge(extent={**corr.extent, "bead": ext})
        assert status is want and says in msg, (ext, msg)


def test_p5_from_a_short_brace_wall_is_not_ok(groove):
    """T-joint P5's expected error from the wall fit, lever * rms * sqrt(12 / n) / span, above
    max_edge_sigma_mm (0.15 mm) is low_confidence: a wall seen over 2 mm only (a cut view)."""
    corr, judge = _judge(groove)
    wall = corr.span_mm["brace_wall"]
    n = corr.segment_points["brace_wall"]
    assert wall > 15.0 and n > 50  # the clean groove's wall, seen over its fitting window
    rms = {**corr.segment_rms, "brace_wall": 0.03}
    for span, pts, want in ((20.0, 150, Status.OK), (2.0, 15, Status.LOW_CONFIDENCE)):
        status, msg = judge(
            span_mm={**corr.span_mm, "brace_wall": span},
            segment_points={**corr.segment_points, "brace_wall": pts},
            segment_rms=rms,
        )
        assert status is want, (span, msg)
    p = corr.points
    lever = np.hypot(*(p[4] - p[0])) / corr.corner_sin[4]
    expect = lever * 0.03 * np.sqrt(12 / 15) / 2.0
    assert f"expected error {expect:.2f} mm" in msg and "fitted over 2.0 mm" in msg


def test_an_unseen_closed_v_bottom_is_not_ok(make_vgroove):
    """A closed V whose bottom is lost in a 2.5 mm dropout looks like a root gap: the sides'
    intersection lies more than max_apex_gap_mm (2 mm) from every point, the bottom taken at the
    midpoint of the sides' ends is 2.5 mm too shallow, and the result must not be ok. (Before
    the rule: ok, P3 2.49 mm off.) A real gap whose intersection lies 1.5 mm off stays ok."""
    import dataclasses

    from weldgroove.correct import correct_corners
    from weldgroove.extract import decide_status
    from weldgroove.grooves import get_groove

    g = make_vgroove(half_angle=25.0, depth=8.0, root_width=0.0)
    p = _noisy(g, seed=3)
    apex = g.truth[2]
    p[np.hypot(*(p - apex).T) < 2.5] = np.nan
    corr = correct_corners(p, g.truth, "vgroove")
    assert corr.apex and corr.apex_gap_mm > 2.0
    assert np.hypot(*(corr.points[2] - apex)) > 2.0  # the midpoint of the ends: too shallow
    # a network fooled the same way (the audit's cases: its P3 1.3-2.5 mm too shallow): the
    # correction confirms it, so only this rule is left to object
    corr = dataclasses.replace(corr, initial=corr.points.copy())
    vg = get_groove("vgroove")
    n_valid = int(np.isfinite(p).all(axis=1).sum())
    status, msg = decide_status(corr, vg, n_valid, ExtractorParams())
    assert status is Status.LOW_CONFIDENCE
    assert "bottom was not seen" in msg and f"{corr.apex_gap_mm:.2f} mm" in msg
    gap = dataclasses.replace(corr, apex_gap_mm=1.5)
    status, msg = decide_status(gap, vg, n_valid, ExtractorParams())
    assert status is Status.OK, msg


def test_settings_from_a_mapping_or_a_yaml_file(tmp_path):
    """ExtractorParams.from_dict / load_params (the CLI's --params FILE.yaml): the fields given
    change, the rest keep their defaults; to_dict round-trips; an unknown field or a value out
    of range is a ValueError naming the file and the field."""
    from weldgroove.extract import load_params

    prm = ExtractorParams.from_dict({"max_apex_gap_mm": 4.0, "correction": {"max_shift_mm": 4}})
    assert prm.max_apex_gap_mm == 4.0 and prm.correction.max_shift_mm == 4.0
    assert prm.min_coverage == ExtractorParams().min_coverage
    assert ExtractorParams.from_dict(prm.to_dict()) == prm
    f = tmp_path / "cell.yaml"
    f.write_text("max_bead_rms_mm: 0.07\nmax_apex_gap_mm: 1e6\ncorrection:\n  max_iter: 20\n")
    got = load_params(f)  # 1e6 is a string to YAML 1.1 (PyYAML): read as the number
    assert got.max_bead_rms_mm == 0.07 and got.correction.max_iter == 20
    assert got.max_apex_gap_mm == 1e6
    for text, says in (
        ("max_apex_gap: 3\n", "cell.yaml: unknown setting 'max_apex_gap'; ExtractorParams has"),
        ("correction: {max_shift: 3}\n", "unknown setting 'correction.max_shift'"),
        ("max_apex_gap_mm: -3\n", "cell.yaml: ExtractorParams.max_apex_gap_mm must be"),
        ("[1, 2\n", "cell.yaml:2:1: not a readable YAML file"),
        (
            "max_bead_rms_mm: 0.05\nmin_coverage: 0.3\nmax_bead_rms_mm: 0.07\n",
            "cell.yaml:3:1: not a readable YAML file (the key 'max_bead_rms_mm' is given twice",
        ),
        ("- 1\n", "cell.yaml: extractor settings must be a mapping"),
    ):
        f.write_text(text)
        with pytest.raises(ValueError) as exc:
            load_params(f)
        assert says in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    f.write_text("max_apex_gap: 3\n")
    with pytest.raises(
        ValueError, match=r"\(and correction: a mapping of CorrectionParams fields\)"
    ):
        load_params(f)


def test_cli_params_option(tmp_path, groove):
    """--params reaches the extractor: a setting that no profile can pass (every segment's
    coverage must be 100 %) turns the clean groove's ok into low_confidence; a bad file stops
    with one line and exit code 2 before anything is written."""
    from typer.testing import CliRunner

    from weldgroove.cli import app

    _, p = groove
    src = tmp_path / "p.npy"
    np.save(src, p[None])
    runner = CliRunner()
    out = tmp_path / "f.csv"
    strict = tmp_path / "strict.yaml"
    strict.write_text("min_side_extent: 1.0\n")
    r0 = runner.invoke(app, ["extract", str(src), "--out", str(out), "--no-progress"])
    assert r0.exit_code == 0, r0.output
    base = out.read_text().splitlines()[1].split(",")[1]
    r1 = runner.invoke(
        app, ["extract", str(src), "--out", str(out), "--params", str(strict), "--no-progress"]
    )
    assert r1.exit_code == 0, r1.output
    row = out.read_text().splitlines()[1]
    assert base == "ok" and row.split(",")[1] == "low_confidence" and "fitted over" in row
    bad = tmp_path / "bad.yaml"
    bad.write_text("no_such_setting: 1\n")
    out2 = tmp_path / "g.csv"
    r2 = runner.invoke(app, ["extract", str(src), "--out", str(out2), "--params", str(bad)])
    lines = [ln for ln in r2.output.splitlines() if ln.strip()]
    assert r2.exit_code == 2 and len(lines) == 1 and "unknown setting 'no_such_setting'" in lines[0]
    assert not out2.exists()


def test_masked_points_are_invalid_points(groove, oracle):
    """A numpy masked array's masked points are invalid points (the mask was ignored: junk under
    it was used as data); an integer spike_mm is stored as a float (an int compiled another
    signature of the despike kernel on the first profile)."""
    g, p = groove
    est = oracle(default=g.truth + 0.3)  # the same start for both profiles
    fx = FeatureExtractor(model=est, params=ExtractorParams(spike_mm=200))
    assert type(fx.params.spike_mm) is float
    junk = p.copy()
    junk[100:160, 1] += 4.0  # a ghost run, masked out
    masked = np.ma.masked_array(junk, mask=np.zeros_like(junk, bool))
    masked.mask[100:160] = True
    nan = p.copy()
    nan[100:160] = np.nan
    a, b = fx(masked), fx(nan)
    assert a.status is b.status and a.message == b.message
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.noise_mask, b.noise_mask)
    assert fx(np.ma.masked_array(np.array([["a", "b"]] * 50))).status is Status.INVALID_INPUT


def test_results_as_strict_json_and_every_timing_key(groove, oracle):
    """to_dict() is plain values and strict JSON (NaN -> null); the four timing keys are there
    for every outcome, also for profiles refused before the network ran."""
    import json

    g, p = groove
    fx = FeatureExtractor(model=oracle(1.0).add(p, g.truth))
    good, bad = fx(p), fx(np.full((640, 2), np.nan))
    assert bad.status is Status.TOO_FEW_POINTS
    for res in (good, bad, fx(None)):
        assert set(res.timings_ms) == {"prepare", "cnn", "correct", "total"}
        d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
        assert d["status"] == res.status.value and d["message"] == res.message
    d = good.to_dict()
    np.testing.assert_allclose(np.array(d["points"], float), good.points)
    assert d["n_points"] == 640 and d["noise"] == np.flatnonzero(good.noise_mask).tolist()
    assert bad.to_dict()["points"] == [[None, None]] * 5 and bad.to_dict()["rms_mm"] is None
    assert good.as_row()["message"] == good.message


def test_a_profile_in_other_units_gets_a_status_that_says_so(groove, oracle):
    """Metres (the profile spans 0.08 mm) and micrometres (every point beyond ±1e4 mm) are never
    ok, and the message names the likely cause."""
    g, p = groove
    fx = FeatureExtractor(model=oracle(1.0).add(p * 1e-3, g.truth * 1e-3))
    res = fx(p * 1e-3)
    assert res.status is Status.NO_GROOVE and "metres?" in res.message
    for res in (fx(p * 1e3), fx.batch([p * 1e3])[0]):
        assert res.status is Status.TOO_FEW_POINTS and "µm?" in res.message
    assert "metres" not in fx(np.c_[np.linspace(0, 1, 640), np.zeros(640)] * 100).message


def test_bead_sagitta_of_a_major_arc_is_its_bulge():
    """A bead circle of r = 1.5 mm through P2 and P4 1.1 mm below its centre: P3 (the arc's
    midpoint on the bead's side) bulges r + 1.1 = 2.6 mm over the chord, not the minor arc's
    r - 1.1 = 0.4 mm, and that is what the sagitta limit (2.5 mm) must see."""
    from types import SimpleNamespace

    from weldgroove.extract import _bead_sagitta
    from weldgroove.grooves import get_groove

    g = get_groove("tjoint")
    r, c = 1.5, np.array([0.0, 250.0])
    half = np.sqrt(r**2 - 1.1**2)
    p2, p4 = c + np.array([-half, 1.1]), c + np.array([half, 1.1])
    models = np.full((4, 5), -1.0)
    models[g.segment_names.index("bead")] = [1.0, c[0], c[1], r, 0.0]
    # the major arc (bulging towards the sensor, -z), then the minor one
    for p3, want in ((c + np.array([0, -r]), 2.6), (c + np.array([0, r]), 0.4)):
        pts = np.array([[-10.0, 240.0], p2, p3, p4, [10.0, 240.0]])
        corr = SimpleNamespace(models=models, apex=False, points=pts)
        assert abs(_bead_sagitta(corr, g)) == pytest.approx(want, abs=1e-9)


def test_cli_says_when_a_scan_reads_better_mirrored(tmp_path, groove):
    """A scan from a scanner mounted the other way round (brace on +x) is not ok anywhere; the
    summary says that read mirrored it would be, and with --mirror it is."""
    from typer.testing import CliRunner

    from weldgroove.cli import app

    _, p = groove
    rng = np.random.default_rng(0)
    scans = []
    for _ in range(12):
        q = p[::-1].copy()
        q[:, 0] *= -1.0
        q[:, 1] += rng.normal(0.0, 0.01, len(q))
        scans.append(q)
    src = tmp_path / "mirrored.npy"
    np.save(src, np.array(scans))
    r = CliRunner().invoke(app, ["extract", str(src), "--out", str(tmp_path / "f.csv")])
    said = " ".join(r.output.split())
    assert r.exit_code == 0 and "0 of 12 profiles are ok" in said and "with --mirror" in said, said
    r = CliRunner().invoke(
        app, ["extract", str(src), "--out", str(tmp_path / "g.csv"), "--mirror", "--no-progress"]
    )
    rows = (tmp_path / "g.csv").read_text().splitlines()[1:]
    assert r.exit_code == 0 and sum(row.split(",")[1] == "ok" for row in rows) >= 10
    assert "with --mirror" not in r.output


def test_cli_messages_keep_long_paths_and_brackets_whole(tmp_path, groove):
    """The one-line messages name input and output as given: a long path is not wrapped across
    lines and brackets in it are not read as markup (rich dropped '[x]' from such a path)."""
    from typer.testing import CliRunner

    from weldgroove.cli import app

    _, p = groove
    where = tmp_path / ("a-rather-long-folder-name-for-scans-of-the-night-shift " * 2).strip()
    where = where / "run [x]"
    where.mkdir(parents=True)
    src = where / "scan [2].npy"
    np.save(src, np.array([p, p]))
    out = where / "features [2].csv"
    r = CliRunner().invoke(app, ["extract", str(src), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    lines = r.stderr.splitlines()
    assert f"2 profiles from {src} (npy, mm) → {out} in" in lines[0], lines[0]
    assert out.is_file()
