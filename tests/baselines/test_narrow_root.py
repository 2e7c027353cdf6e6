"""Narrow roots (reference §3.6 case B) and root passes isolated by dropouts (§3.3 pre-filter)."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.baselines import RansacExtractor
from weldgroove.baselines.ransac import RansacParams, detached_clusters
from weldgroove.baselines.synthetic import tjoint_groove, vgroove
from weldgroove.features import Status


def _errors(res, truth):
    return np.linalg.norm(res.points - truth, axis=1)


@pytest.mark.parametrize(("width", "angle"), [(3.0, 6.0), (2.0, 9.0)])
def test_case_b_bead_along_the_leg_is_corrected(width, angle):
    # The bead runs at 6° / 9° to the leg, so the leg's RANSAC line swallows the bead points that
    # lie within τ_in of it and only 3 / 2 points are left between the sides: case B. The walk
    # alone put P4 where the profile leaves the leg by τ_in, τ_in / tan(angle) = 1.43 / 0.95 mm
    # too far in (measured 1.49 / 0.92 mm off, status ok). With a root line through the points
    # off both sides and corner correction the corners are exact.
    g = tjoint_groove(root_width=width, root_gap=0.1, fill=0.3)
    p2, p4 = g.points[1], g.points[3]
    i4 = int(np.argmin(np.linalg.norm(g.vertices - p4, axis=1)))
    leg, bead = g.vertices[i4 + 1] - p4, p4 - p2
    cos = abs(leg @ bead) / np.linalg.norm(leg) / np.linalg.norm(bead)
    assert np.degrees(np.arccos(cos)) == pytest.approx(angle, abs=0.1)
    full = RansacExtractor("tjoint").fit(g.scan())
    assert full.root_case == "B"
    assert full.features.status is Status.OK, full.features.message
    err = _errors(full.features, g.points)
    assert err[[1, 3]].max() < 0.01  # measured 0.000 mm
    assert err[[0, 4]].max() < 0.01


def test_case_b_with_roughness_is_accurate_or_not_ok():
    # The same 6° groove with σ = 0.01 mm: measured 10/10 ok, inner error 0.007–0.106 mm (before
    # the fix: ok with P4 1.5–1.9 mm off).
    g = tjoint_groove(root_width=3.0, root_gap=0.1, fill=0.3)
    errs, ok = [], []
    for seed in range(10):
        prof = g.scan().copy()
        prof[:, 1] += np.random.default_rng(seed).normal(0.0, 0.01, len(prof))
        res = RansacExtractor("tjoint")(prof)
        errs.append(_errors(res, g.points)[[1, 3]].max())
        ok.append(res.status is Status.OK)
    errs, ok = np.array(errs), np.array(ok)
    assert ok.mean() >= 0.8
    assert errs[ok].max() < 0.2


@pytest.mark.parametrize(("width", "err_walk"), [(1.2, 0.213), (1.5, 0.227)])
def test_case_b_walk_alone_is_not_ok(width, err_walk):
    # One root point left by dropouts between the bevels and one isolated toe point: a single
    # point lies off both sides, so there is no root line and the walk's corners (0.21 / 0.23 mm
    # off here) get no correction. They used to be reported ok; now low_confidence.
    g = vgroove(root_width=width)
    prof = g.scan().copy()
    x = prof[:, 0]
    root = np.flatnonzero((x > g.points[1, 0] + 0.02) & (x < g.points[3, 0] - 0.02))
    prof[np.setdiff1d(root, [root[len(root) // 2]])] = np.nan
    toe = root[0] - 1
    prof[np.arange(toe - 7, toe)] = np.nan
    full = RansacExtractor("vgroove").fit(prof)
    assert full.root_case == "B"
    assert full.features.status is Status.LOW_CONFIDENCE
    assert "corners not corrected" in full.features.message
    assert _errors(full.features, g.points)[[1, 3]].max() == pytest.approx(err_walk, abs=0.01)


def _bead_only(width: float, keep: int):
    """A V-groove whose root pass keeps only its ``keep`` central columns (dropouts on both toes)."""
    g = vgroove(root_width=width)
    prof = g.scan().copy()
    x = prof[:, 0]
    on = np.flatnonzero((x > g.points[1, 0] + 0.05) & (x < g.points[3, 0] - 0.05))
    lo = len(on) // 2 - keep // 2
    prof[np.setdiff1d(on, on[lo : lo + keep])] = np.nan
    return g, prof, on[lo : lo + keep]


@pytest.mark.parametrize("width", [3.0, 4.0, 6.0])
@pytest.mark.parametrize("keep", [5, 7])
def test_prefilter_keeps_a_root_isolated_by_dropouts(width, keep):
    # Before: these 5 / 7 straight root points went to noise["spike"] (their mean distance to a
    # line through both bevels' ends is > τ_detach) and P2, P4 landed on the V apex, `width` mm
    # off. A straight run of ≥ n_min_root points is no longer a spike.
    g, prof, _ = _bead_only(width, keep)
    full = RansacExtractor("vgroove").fit(prof)
    assert len(full.noise["spike"]) == 0
    assert full.root_case == "A"
    err = _errors(full.features, g.points)
    assert err[[1, 2, 3]].max() < 0.01  # measured 0.000 mm
    # the corners are extrapolated across the dropouts: ok only where the root windows have points
    # (measured: ok for 7 points on 3 and 4 mm roots, low_confidence otherwise)
    want_ok = keep == 7 and width <= 4.0
    assert (full.features.status is Status.OK) == want_ok, full.features.message


def test_prefilter_still_removes_spike_clusters():
    # Three or fewer points (the synthetic spike clusters are 1–3 columns) are still judged by
    # the reference's detachment test; so is a longer run that is not straight.
    _, prof, kept = _bead_only(3.0, 3)
    full = RansacExtractor("vgroove").fit(prof)
    cols = full.valid_index[detached_clusters(prof[full.valid_index], RansacParams())]
    np.testing.assert_array_equal(np.sort(full.noise["spike"]), kept)
    np.testing.assert_array_equal(cols, kept)
    # a 5-point zigzag 3 mm above a flat plate: not a straight run, removed
    x = np.linspace(-20, 20, 241)
    z = np.full_like(x, 250.0)
    pts = np.stack([x, z], axis=1)
    pts[118:123, 1] -= 3.0 + np.array([0.0, 0.4, 0.0, 0.4, 0.0])
    keep = np.ones(len(pts), bool)
    keep[[110, 111, 112, 113, 114, 115, 116, 117, 123, 124, 125, 126, 127, 128, 129]] = False
    removed = detached_clusters(pts[keep], RansacParams())
    np.testing.assert_array_equal(np.flatnonzero(keep)[removed], np.arange(118, 123))
