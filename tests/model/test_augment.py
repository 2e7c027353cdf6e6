"""Augmentation: seeded, labels moved with the points, each transform doing what it says."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from weldgroove.model.augment import NO_AUGMENT, AugmentConfig, apply_affine, augment


def _nan_equal(a, b):
    return np.array_equal(np.isnan(a), np.isnan(b)) and np.allclose(
        np.nan_to_num(a), np.nan_to_num(b), atol=0
    )


def test_same_seed_same_batch_other_seed_other_batch(grooves):
    p, lab = grooves[0][:32], grooves[1][:32]
    a = augment(p, lab, np.random.default_rng(5))
    b = augment(p, lab, np.random.default_rng(5))
    c = augment(p, lab, np.random.default_rng(6))
    assert _nan_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not _nan_equal(a[0], c[0])


def test_inputs_are_not_modified(grooves):
    p, lab = grooves[0][:8].copy(), grooves[1][:8].copy()
    augment(p, lab, np.random.default_rng(0))
    assert _nan_equal(p, grooves[0][:8]) and np.array_equal(lab, grooves[1][:8])


def test_no_augment_is_the_identity(grooves):
    p, lab = grooves[0][:8], grooves[1][:8]
    q, m = augment(p, lab, np.random.default_rng(0), NO_AUGMENT)
    assert _nan_equal(q, p) and np.array_equal(m, lab)


def test_affine_moves_labels_with_the_points(grooves):
    """With only the affine on, every label keeps its place on the transformed polyline: the
    clean scans' bottom corner P3 lies between its neighbouring points in the same way."""
    cfg = replace(NO_AUGMENT, p_affine=1.0, rotation_deg=20.0, scale=0.2, shear=0.2)
    p, lab = grooves[0][:16].astype(np.float64), grooves[1][:16].astype(np.float64)
    q, m = augment(p, lab, np.random.default_rng(1), cfg)
    # Recover each profile's affine map from three of its points and check that it maps the labels.
    for i in range(16):
        idx = np.flatnonzero(~np.isnan(p[i, :, 0]))[[10, 300, 600]]
        src = np.c_[p[i, idx], np.ones(3)]
        coef = np.linalg.solve(src, q[i, idx])  # (3, 2): [A^T; t]
        want = np.c_[lab[i], np.ones(5)] @ coef
        np.testing.assert_allclose(m[i], want, atol=1e-6)
        assert not np.allclose(m[i], lab[i], atol=1e-3)


def test_apply_affine_uses_the_same_transform_for_points_and_labels():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(4, 50, 2))
    lab = pts[:, [3, 17, 40]]  # labels that are points of the profile
    mats = rng.normal(size=(4, 2, 2))
    off = rng.normal(size=(4, 2))
    q, m = apply_affine(pts, lab, mats, off)
    np.testing.assert_allclose(m, q[:, [3, 17, 40]], atol=1e-12)


def test_gaps_and_cut_only_invalidate(grooves):
    cfg = replace(NO_AUGMENT, p_gaps=1.0, p_dropout=1.0, p_cut=1.0)
    p, lab = grooves[0][:64], grooves[1][:64]
    q, m = augment(p, lab, np.random.default_rng(2), cfg)
    assert np.array_equal(m, lab)
    keep = ~np.isnan(q[..., 0])
    np.testing.assert_array_equal(q[keep], p[keep])
    assert np.isnan(q[..., 0]).sum() > np.isnan(p[..., 0]).sum() + 64 * 10


def test_cut_stops_short_of_the_outermost_labels(grooves):
    cfg = replace(NO_AUGMENT, p_cut=1.0, cut_margin_mm=3.0)
    p, lab = grooves[0][:200], grooves[1][:200]
    q, _ = augment(p, lab, np.random.default_rng(3), cfg)
    lo = lab[..., 0].min(axis=1) - 3.0
    hi = lab[..., 0].max(axis=1) + 3.0
    inside = (p[..., 0] >= lo[:, None]) & (p[..., 0] <= hi[:, None])
    assert not np.isnan(q[..., 0][inside & ~np.isnan(p[..., 0])]).any()
    assert np.isnan(q[..., 0]).sum() > np.isnan(p[..., 0]).sum()


def test_cut_is_not_led_past_a_label_by_a_point_to_the_side(grooves):
    # A mirror ghost sits among the groove's points with x a few mm lower: with it beyond the
    # margin, the cut used to run on to the last such column, past P1.
    cfg = replace(NO_AUGMENT, p_cut=1.0, cut_margin_mm=3.0)
    p, lab = grooves[0][:50].copy(), grooves[1][:50]
    for i in range(50):
        near = np.flatnonzero(np.abs(p[i, :, 0] - lab[i, 0, 0]) < 0.5)[0]  # P1's column
        p[i, near + 150, 0] = lab[i, 0, 0] - 10.0  # a point 10 mm to the side, past P1
    q, _ = augment(p, lab, np.random.default_rng(3), cfg)
    for i in range(50):
        d = np.hypot(*(q[i] - lab[i, 0]).T)
        assert np.nanmin(d) < 0.5, i  # P1 keeps its own points


def test_a_ghost_is_a_ghost_when_its_first_column_is_invalid(grooves):
    cfg = replace(NO_AUGMENT, p_ghosts=1.0, ghost_segments=1)
    p, lab = grooves[0][:64].copy(), grooves[1][:64]
    p[:, ::7] = np.nan  # every 7th column invalid: many segments start on one
    q, _ = augment(p, lab, np.random.default_rng(8), cfg)
    # A ghost shifts its segment's points; it never invalidates them (it used to make a whole
    # segment NaN, a gap, when the tilt's pivot column was NaN).
    np.testing.assert_array_equal(np.isnan(q[..., 0]), np.isnan(p[..., 0]))
    assert not np.isnan(q[..., 1][~np.isnan(p[..., 1])]).any()
    assert (np.nanmax(np.abs(q[..., 1] - p[..., 1]), axis=1) >= 1.0).all()


def test_noise_ghosts_and_spikes_move_z_only(grooves):
    cfg = replace(NO_AUGMENT, p_noise=1.0, p_ghosts=1.0, p_spikes=1.0, p_jitter=1.0)
    p, lab = grooves[0][:64], grooves[1][:64]
    q, m = augment(p, lab, np.random.default_rng(4), cfg)
    assert np.array_equal(m, lab)
    np.testing.assert_array_equal(q[..., 0], p[..., 0])
    dz = np.abs(q[..., 1] - p[..., 1])
    # Spikes (≥ 1 mm, one to spikes_max per profile) and ghosts (offset ≥ 1 mm) on every profile.
    assert np.all(np.nanmax(dz, axis=1) >= 1.0)


@pytest.mark.parametrize("m", [1024, 2048])
def test_other_point_counts(make_grooves, m):
    p, lab = make_grooves(4, np.random.default_rng(0), m=m)
    q, _ = augment(p, lab, np.random.default_rng(0), AugmentConfig())
    assert q.shape == (4, m, 2)
    # The affine moves points and labels alike at any point count (as at 640 above).
    cfg = replace(NO_AUGMENT, p_affine=1.0, rotation_deg=20.0, scale=0.2, shear=0.2)
    q, moved = augment(p.astype(np.float64), lab.astype(np.float64), np.random.default_rng(1), cfg)
    for i in range(4):
        valid = np.flatnonzero(~np.isnan(p[i, :, 0]))
        idx = valid[[10, len(valid) // 2, len(valid) - 10]]
        coef = np.linalg.solve(np.c_[p[i, idx], np.ones(3)], q[i, idx])
        np.testing.assert_allclose(moved[i], np.c_[lab[i], np.ones(5)] @ coef, atol=1e-6)
        assert not np.allclose(moved[i], lab[i], atol=1e-3)


def test_config_round_trips_through_a_dict():
    cfg = AugmentConfig(p_ghosts=0.1, noise_mm=(0.1, 0.2))
    assert AugmentConfig.from_dict(cfg.to_dict()) == cfg
