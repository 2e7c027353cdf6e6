"""Honest statuses on bad input, determinism, batch, and the parameter set."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.baselines import RansacExtractor, RansacParams
from weldgroove.baselines.ransac import REFERENCE_SPACING
from weldgroove.baselines.synthetic import corrupt, random_groove, tjoint_groove, vgroove
from weldgroove.features import GrooveFeatures, Status
from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.profile2d import scan_polyline

METHODS = [dict(), dict(conventional=True)]
IDS = ["ransac", "ransac-conventional"]


def _flat(tilt_deg: float = 3.0) -> np.ndarray:
    t = np.tan(np.radians(tilt_deg))
    return scan_polyline(np.array([[-60.0, 250 - 60 * t], [60.0, 250 + 60 * t]]))[0]


BAD_INPUTS = {
    "empty": (np.zeros((0, 2)), Status.INVALID_INPUT),
    "all NaN": (np.full((640, 2), np.nan), Status.INVALID_INPUT),
    "all inf": (np.full((640, 2), np.inf), Status.INVALID_INPUT),
    "wrong shape (640, 3)": (np.zeros((640, 3)), Status.INVALID_INPUT),
    "1-D": (np.zeros(640), Status.INVALID_INPUT),
    "strings": (np.array([["a", "b"]] * 640), Status.INVALID_INPUT),
    "ragged list": ([[1.0, 2.0], [3.0]], Status.INVALID_INPUT),
    "None": (None, Status.INVALID_INPUT),
    "single point": (np.array([[0.0, 250.0]]), Status.TOO_FEW_POINTS),
    "one valid of 640": (
        np.vstack([[[0.0, 250.0]], np.full((639, 2), np.nan)]),
        Status.TOO_FEW_POINTS,
    ),
    "flat plate": (_flat(), Status.NO_GROOVE),
}


@pytest.mark.parametrize("kw", METHODS, ids=IDS)
@pytest.mark.parametrize(("profile", "status"), BAD_INPUTS.values(), ids=BAD_INPUTS.keys())
def test_status_on_bad_input(profile, status, kw):
    res = RansacExtractor("tjoint", **kw)(profile)
    assert isinstance(res, GrooveFeatures)
    assert res.status is status, res.message
    assert res.points.shape == (5, 2)
    assert np.isnan(res.points).all()
    assert res.message
    assert "total" in res.timings_ms


def test_noise_mask_has_input_length():
    res = RansacExtractor("vgroove")(_flat())
    assert res.noise_mask.shape == (640,)
    g = vgroove()
    assert RansacExtractor("vgroove")(g.scan()).noise_mask.shape == (640,)


def test_profile_that_misses_the_groove():
    """Only the leg surface in view (the scan slid off the groove): no groove."""
    g = tjoint_groove()
    prof = g.scan()
    prof[prof[:, 0] < g.points[3, 0] + 1.0] = np.nan
    res = RansacExtractor("tjoint")(prof)
    assert res.status is Status.NO_GROOVE, res.message


def test_half_groove_is_not_ok():
    """The V-groove's right plate out of view: P4 and P5 cannot be trusted."""
    g = vgroove()
    prof = g.scan()
    prof[prof[:, 0] > g.points[2, 0] + 0.5] = np.nan
    res = RansacExtractor("vgroove")(prof)
    assert res.status in (Status.NO_GROOVE, Status.LOW_CONFIDENCE)


def test_tjoint_without_wall_is_low_confidence():
    g = tjoint_groove()
    prof = g.scan()
    prof[prof[:, 0] < g.points[0, 0] + 0.5] = np.nan  # brace wall out of view
    res = RansacExtractor("tjoint")(prof)
    assert res.status is Status.LOW_CONFIDENCE
    assert np.isnan(res.points[[0, 4]]).all()
    err = np.linalg.norm(res.points[[1, 3]] - g.points[[1, 3]], axis=1)
    assert err.max() < 0.05


def test_dropouts_do_not_split_a_wall():
    """A 2 mm dropout in the leg and one in the bevel: merging rejoins them."""
    g = tjoint_groove()
    prof = g.scan()
    x = prof[:, 0]
    prof[(x > g.points[4, 0] + 1) & (x < g.points[4, 0] + 3)] = np.nan
    mid = 0.5 * (g.points[0, 0] + g.points[1, 0])
    prof[(x > mid - 0.3) & (x < mid + 0.3)] = np.nan
    res = RansacExtractor("tjoint")(prof)
    assert res.status is Status.OK, res.message
    assert np.linalg.norm(res.points - g.points, axis=1).max() < 0.05


@pytest.mark.parametrize("kw", METHODS, ids=IDS)
def test_deterministic_for_a_seed(kw):
    rng = np.random.default_rng(3)
    g = random_groove("tjoint", rng)
    prof, lab = g.scan_labelled()
    bad, _ = corrupt(prof, lab, rng)
    a = RansacExtractor("tjoint", seed=7, **kw)
    b = RansacExtractor("tjoint", seed=7, **kw)
    r1, r2, r3 = a(bad), b(bad), a(bad)
    for r in (r2, r3):
        np.testing.assert_array_equal(r.points, r1.points)
        np.testing.assert_array_equal(r.noise_mask, r1.noise_mask)
        assert r.status is r1.status


def test_other_seeds_agree_on_clean_data():
    g = tjoint_groove(tilt=3)
    prof = g.scan()
    pts = [RansacExtractor("tjoint", seed=s)(prof).points for s in range(5)]
    for p in pts:
        assert np.linalg.norm(p - g.points, axis=1).max() <= 0.05


def test_batch_matches_calls_and_survives_bad_rows():
    g1, g2 = tjoint_groove(), tjoint_groove(tilt=5)
    stack = np.stack([g1.scan(), np.full((640, 2), np.nan), g2.scan()])
    ex = RansacExtractor("tjoint")
    out = ex.batch(stack)
    assert [r.status for r in out] == [Status.OK, Status.INVALID_INPUT, Status.OK]
    np.testing.assert_array_equal(out[2].points, ex(stack[2]).points)
    assert out[0].method == "ransac"
    assert set(out[0].timings_ms) >= {"prefilter", "ransac", "template", "refine", "total"}


def test_conventional_clean_tjoint():
    """The comparator is exact enough on a clean T-joint with a straight leg (its corner points
    are biased only by the few points near each corner that the first line took)."""
    g = tjoint_groove()
    res = RansacExtractor("tjoint", conventional=True)(g.scan())
    assert res.status is Status.OK
    assert res.method == "ransac-conventional"
    assert np.linalg.norm(res.points - g.points, axis=1).max() < 0.2


def test_params_defaults_and_scaling():
    p = RansacParams()
    assert (p.tau_in, p.g_gap, p.n_min, p.w_c, p.g_c, p.n_iter, p.n_iter_max) == (
        0.15,
        1.0,
        15,
        3.0,
        0.3,
        200,
        500,
    )
    q = RansacParams.for_spacing(2 * REFERENCE_SPACING)
    assert q.g_gap == pytest.approx(2.0) and q.w_c == pytest.approx(6.0)
    assert q.tau_in == p.tau_in  # noise-bound, not spacing-bound
    assert RansacParams.for_spec(ScannerSpec()) == p
    with pytest.raises(ValueError, match="tau_in"):
        RansacParams(tau_in=-1.0)
    with pytest.raises(ValueError, match="n_iter"):
        RansacParams(n_iter=600)
    with pytest.raises(ValueError, match="unknown groove type"):
        RansacExtractor("butt")


def test_mirror_option():
    """A scanner mounted the other way round: brace on +x. With ``mirror=True`` the points come
    out in the input's frame and the noise mask in its columns."""
    from weldgroove.baselines import DerivativeExtractor
    from weldgroove.baselines.synthetic import inject_spikes

    g = tjoint_groove(tilt=3)
    flip = np.array([-1.0, 1.0])
    prof = g.scan()[::-1] * flip
    prof, spikes = inject_spikes(prof, 3, np.random.default_rng(0), height=(3, 4))
    truth = g.points * flip
    r = RansacExtractor("tjoint", mirror=True).fit(prof)
    assert r.features.status is Status.OK, r.features.message
    assert np.linalg.norm(r.features.points - truth, axis=1).max() <= 0.05
    assert r.features.noise_mask[spikes].all()
    assert set(spikes) <= set(r.noise["spike"])
    d = DerivativeExtractor("tjoint", mirror=True)(g.scan()[::-1] * flip)
    assert np.linalg.norm(d.points - truth, axis=1).max() < 0.15
    assert RansacExtractor("tjoint", mirror=True)(None).status is Status.INVALID_INPUT
    # The CLI builds its extractors with make_extractor, which must pass the flag on.
    from weldgroove.extract import make_extractor

    for method in ("ransac", "ransac-conventional", "derivative"):
        fx = make_extractor(method, groove_type="tjoint", mirror=True)
        assert fx.mirror, method
    res = make_extractor("ransac", groove_type="tjoint", mirror=True)(prof)
    np.testing.assert_allclose(res.points, r.features.points)
