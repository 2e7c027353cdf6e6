"""Sequential RANSAC primitives: adaptive count, contiguity runs, segments, merging."""

from __future__ import annotations

import numpy as np

from weldgroove.baselines.segments import (
    adaptive_count,
    longest_runs,
    make_segment,
    merge_segments,
    ransac_segments,
    run_labels,
)

OPTS = dict(
    tau_in=0.15,
    gap=1.0,
    n_iter=200,
    n_iter_max=500,
    confidence=0.99,
    d_sample=1.0,
    n_min=15,
    k_max=10,
)


def test_adaptive_count():
    # N = log(0.01) / log(1 - w²)
    assert adaptive_count(0.5, 0.99, 500) == int(np.ceil(np.log(0.01) / np.log(0.75)))
    assert adaptive_count(0.05, 0.99, 500) == 500
    assert adaptive_count(1.0, 0.99, 500) == 1
    assert adaptive_count(0.0, 0.99, 500) == 500


def test_run_labels_split_on_gaps_and_bridge_single_outliers():
    x = np.arange(10) * 0.2
    pts = np.stack([x, np.zeros(10)], axis=1)
    pts[7:, 0] += 3.0  # a 3 mm gap between point 6 and 7
    index = np.array([0, 1, 2, 3, 4, 5, 6, 30, 31, 32])
    inl = np.ones((1, 10), dtype=bool)
    inl[0, 3] = False  # one outlier inside the first run is bridged
    lab = run_labels(inl, pts, index, gap=1.0)
    assert lab[0].tolist() == [1, 1, 1, 0, 1, 1, 1, 2, 2, 2]
    assert longest_runs(inl, pts, index, gap=1.0).tolist() == [6]
    # index neighbours within index_gap count as contiguous whatever the distance
    lab2 = run_labels(inl, pts, np.arange(10), gap=1.0, index_gap=1)
    assert lab2[0, 7] == lab2[0, 6]


def test_longest_runs_matches_run_labels():
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.uniform(0.1, 0.8, (200, 2)), axis=0)
    index = np.cumsum(rng.integers(1, 3, 200))
    inl = rng.random((50, 200)) < 0.4
    inl[7] = False  # a hypothesis without inliers
    lab = run_labels(inl, pts, index, gap=1.0, index_gap=2)
    want = [np.bincount(r)[1:].max() if r.any() else 0 for r in lab]
    assert longest_runs(inl, pts, index, gap=1.0, index_gap=2).tolist() == want


def test_two_collinear_pieces_are_separate_segments_then_merge():
    """Two pieces of one line 5 mm apart: contiguity keeps them apart, merging rejoins them."""
    x = np.concatenate([np.linspace(-20, -5, 90), np.linspace(0, 15, 90)])
    pts = np.stack([x, 250 + 0.1 * x], axis=1)
    idx = np.concatenate([np.arange(90), np.arange(120, 210)])
    segs = ransac_segments(pts, idx, np.random.default_rng(0), **OPTS)
    assert sorted(s.size for s in segs) == [90, 90]
    merged = merge_segments(pts, segs, theta_merge=3.0, tau_merge=0.3)
    assert len(merged) == 1 and merged[0].size == 180
    assert abs(merged[0].angle - np.degrees(np.arctan(0.1))) < 1e-9


def test_plain_ransac_joins_collinear_pieces():
    x = np.concatenate([np.linspace(-20, -5, 90), np.linspace(0, 15, 90)])
    pts = np.stack([x, 250 + 0.1 * x], axis=1)
    idx = np.concatenate([np.arange(90), np.arange(120, 210)])
    segs = ransac_segments(pts, idx, np.random.default_rng(0), contiguous=False, **OPTS)
    assert [s.size for s in segs] == [180]


def test_make_segment_extent():
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    s = make_segment(pts, np.array([3, 0, 1]))
    assert s.members.tolist() == [0, 1, 3]
    np.testing.assert_allclose(s.a, [0, 0], atol=1e-12)
    np.testing.assert_allclose(s.b, [3, 3], atol=1e-12)
    assert abs(s.angle - 45.0) < 1e-9


def test_edge_distances_match_point_segment_distance():
    from weldgroove.baselines.ransac import _edge_distances
    from weldgroove.fit import point_segment_distance

    rng = np.random.default_rng(0)
    p = rng.normal(size=(50, 2))
    a = rng.normal(size=(7, 2))
    b = rng.normal(size=(7, 2))
    b[3] = a[3]  # a degenerate edge: the distance to its point
    want = np.stack([point_segment_distance(p, a[k], b[k]) for k in range(7)], axis=1)
    np.testing.assert_allclose(_edge_distances(p, a, b), want, atol=1e-12)


def test_hypothesis_distances():
    from weldgroove.baselines.segments import hypothesis_distances

    pts = np.array([[0.0, 250.0], [1.0, 251.0], [2.0, 250.0], [0.0, 252.0]])
    d = hypothesis_distances(pts, np.array([[0, 1]]))
    np.testing.assert_allclose(d[0], [0.0, 0.0, np.sqrt(2), np.sqrt(2)], atol=1e-12)
