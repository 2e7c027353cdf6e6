"""Input encoding: shapes, exact inverse, invariance to standoff and lateral offset, NaNs."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.model.encoding import EncodingConfig, decode, encode, encode_points


def test_shapes_and_channels(grooves):
    profiles, _ = grooves
    x, frames = encode(profiles[:8])
    assert x.shape == (8, 3, 128) and x.dtype == np.float32
    assert frames.centre.shape == (8, 2) and frames.ok.all()
    # Validity is the fraction of valid columns per bin, in 1/5 steps for 640 points; these clean
    # scans miss only a few columns at the ends of the field.
    np.testing.assert_allclose(x[:, 2] * 5, np.round(x[:, 2] * 5), atol=1e-6)
    assert x[:, 2].min() >= 0 and x[:, 2].max() == 1 and x[:, 2].mean() > 0.99


def test_single_profile_gives_a_batch_of_one(grooves):
    x, frames = encode(grooves[0][0])
    assert x.shape == (1, 3, 128) and len(frames) == 1


def test_decode_is_the_exact_inverse_of_encode_points(grooves):
    profiles, labels = grooves
    _, frames = encode(profiles)
    y = encode_points(labels, frames)
    back = decode(y, frames)
    np.testing.assert_allclose(back, labels, atol=1e-9, rtol=0)


@pytest.mark.parametrize("offset", [(0.0, 60.0), (-25.0, -40.0), (13.7, 0.0)])
def test_translation_of_the_profile_does_not_change_the_input(grooves, offset):
    profiles, labels = grooves
    p = profiles[:20].astype(np.float64)
    x0, f0 = encode(p)
    x1, f1 = encode(p + np.array(offset))
    # Same input up to float32 rounding of the centred coordinates (|x| < 5 → 1e-6).
    np.testing.assert_allclose(x1, x0, atol=2e-6, rtol=0)
    np.testing.assert_allclose(f1.centre - f0.centre, np.tile(offset, (20, 1)), atol=1e-9)
    # So the same network output decodes to points moved by the same offset.
    y = encode_points(labels[:20].astype(np.float64), f0)
    np.testing.assert_allclose(decode(y, f1), labels[:20] + np.array(offset), atol=1e-9)


def test_centre_is_the_median_of_valid_points():
    rng = np.random.default_rng(3)
    p = np.stack([np.linspace(-50, 50, 640), 250 + rng.normal(0, 1, 640)], axis=1)
    p[100:300] = np.nan
    p[50, 1] = np.nan  # one coordinate NaN invalidates the point
    _, frames = encode(p)
    valid = ~np.isnan(p).any(axis=1)
    np.testing.assert_allclose(frames.centre[0], np.median(p[valid], axis=0), atol=1e-12)


def test_gaps_are_interpolated_and_flagged():
    x_mm = np.linspace(-50, 50, 640)
    p = np.stack([x_mm, 250 + 0.2 * x_mm], axis=1)
    p[200:300] = np.nan  # columns 200..299 = bins 40..59 all empty
    x, frames = encode(p)
    valid_bins = x[0, 2]
    assert np.all(valid_bins[40:60] == 0) and np.all(valid_bins[:40] == 1)
    assert np.all(valid_bins[60:] == 1)
    # The gap's x and z lie on the straight line between its neighbours (a line in, a line out).
    xs, zs = x[0, 0] * frames.scale, x[0, 1] * frames.scale
    cx, cz = frames.centre[0]
    np.testing.assert_allclose(zs[40:60], 250 + 0.2 * (xs[40:60] + cx) - cz, atol=1e-4)
    assert np.all(np.diff(xs[39:61]) > 0)


def test_bin_means_for_other_point_counts():
    for m in (640, 1024, 1280, 2048, 1000):
        x_mm = np.linspace(-40, 40, m)
        p = np.stack([x_mm, 250 + 0.01 * x_mm**2], axis=1)
        x, frames = encode(p)
        cols = (np.arange(m) * 128) // m
        want = np.array([x_mm[cols == b].mean() for b in range(128)]) - frames.centre[0, 0]
        np.testing.assert_allclose(x[0, 0] * frames.scale, want, atol=1e-4)
        assert np.all(x[0, 2] == 1)


def test_too_few_valid_points_give_nan_rows_not_an_exception():
    cfg = EncodingConfig()
    p = np.full((3, 640, 2), np.nan)
    p[1, :40] = [0.0, 250.0]  # 8 bins: fewer than min_valid_bins = 16
    p[2] = np.stack([np.linspace(-50, 50, 640), np.full(640, 250.0)], axis=1)
    x, frames = encode(p, cfg)
    assert frames.ok.tolist() == [False, False, True]
    assert np.all(x[:2] == 0)
    out = decode(np.zeros((3, 10)), frames)
    assert np.isnan(out[:2]).all() and np.isfinite(out[2]).all()


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match=r"\(M, 2\) or \(N, M, 2\)"):
        encode(np.zeros((640, 3)))
    with pytest.raises(ValueError, match="at least 128 points"):
        encode(np.zeros((100, 2)))


def test_config_round_trips_through_a_dict():
    cfg = EncodingConfig(scale_mm=12.5, min_valid_bins=20)
    assert EncodingConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="scale_mm"):
        EncodingConfig(scale_mm=0)


def test_gap_filling_is_the_same_for_one_profile_and_for_a_batch(grooves):
    rng = np.random.default_rng(11)
    p = grooves[0][:12].astype(np.float64)
    for i in range(12):
        a, b = sorted(rng.integers(0, 640, 2))
        p[i, a:b] = np.nan
    p[3, :200] = np.nan  # an empty start, nearest value held
    batch, _ = encode(p)
    single = np.concatenate([encode(q)[0] for q in p])
    np.testing.assert_allclose(single, batch, atol=1e-6, rtol=0)


def test_infinite_coordinates_are_invalid_points():
    # +Inf is a scanner's "no reflection" in some exports: an invalid point, not a valid one
    # that turns the network's input (and output) into NaN.
    x = np.linspace(-40.0, 40.0, 640)
    p = np.c_[x, 250.0 + 0.1 * np.abs(x)][None]
    q = p.copy()
    q[0, 100:140, 1] = np.inf
    r = p.copy()
    r[0, 100:140] = np.nan
    a, fa = encode(q, EncodingConfig())
    b, _ = encode(r, EncodingConfig())
    assert np.isfinite(a).all() and fa.ok.all()
    np.testing.assert_array_equal(a, b)
