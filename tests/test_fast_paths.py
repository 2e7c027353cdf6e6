"""The compiled fast paths give the same results as the numpy code they replace."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from weldgroove.correct import smooth_share
from weldgroove.model.encoding import EncodingConfig, _bin_layout, encode


def _reference(p: np.ndarray, config: EncodingConfig) -> tuple[np.ndarray, np.ndarray, bool]:
    """The numpy encoding of one profile, step by step: np.add.reduceat sums, np.interp gaps."""
    valid = np.isfinite(p).all(axis=1)  # ±inf is no point (a scanner's "no reflection")
    length = config.length
    x = np.zeros((3, length), np.float32)
    if not valid.any():
        return x, np.full(2, np.nan), False
    centre = np.median(p[valid], axis=0)
    starts, cols = _bin_layout(len(p), length)
    rel = np.where(valid[:, None], p - centre, 0.0).T
    sums = np.add.reduceat(rel, starts, axis=1)
    count = np.add.reduceat(valid, starts, dtype=np.float64)
    has = count > 0
    if has.sum() < config.min_valid_bins:
        return x, np.full(2, np.nan), False
    means = sums / np.maximum(count, 1.0)
    idx = np.arange(length)
    if not has.all():
        means = np.stack([np.interp(idx, idx[has], m[has]) for m in means])
    x[:2] = means * (1.0 / config.scale_mm)
    x[2] = count / cols
    return x, centre, True


def _profiles(m: int, n: int, seed: int) -> np.ndarray:
    """Noisy profiles with gaps, scattered invalid points, half-invalid rows and empty ends."""
    rng = np.random.default_rng(seed)
    out = np.empty((n, m, 2))
    for i in range(n):
        x = np.sort(rng.uniform(-50, 50, m))
        z = 250 + rng.normal(0, 5, m) * rng.choice([1e-3, 1.0, 100.0])
        p = np.stack([x, z], axis=1)
        for _ in range(rng.integers(0, 6)):
            a, b = sorted(rng.integers(0, m, 2))
            p[a:b] = np.nan
        if i % 3 == 0:
            p[rng.random(m) < 0.3, rng.integers(0, 2)] = np.nan
        if i % 7 == 1:
            p[: m // 3] = np.nan
        out[i] = p
    out[0, 3 * m // 8 : m // 2] = np.nan  # a gap, widened by a +inf and a -inf point (invalid)
    out[0, 3 * m // 8 - 1, 1] = np.inf
    out[0, m // 2, 1] = -np.inf
    out[-1] = np.nan  # no valid point at all
    out[-2, : m - 20] = np.nan  # too few bins
    return out


@pytest.mark.parametrize("m", [128, 640, 1000, 1024, 1280, 2048, 20000])
def test_compiled_encoding_equals_numpy(m):
    cfg = EncodingConfig()
    for p in _profiles(m, 25, seed=m):
        x, frames = encode(p, cfg)
        ref_x, ref_c, ref_ok = _reference(p, cfg)
        assert frames.ok[0] == ref_ok
        np.testing.assert_array_equal(x[0], ref_x)
        np.testing.assert_array_equal(frames.centre[0], ref_c)


def test_a_batch_encodes_as_its_profiles_one_by_one():
    profiles = _profiles(640, 12, seed=3)
    batch, fb = encode(profiles)
    for i, p in enumerate(profiles):
        one, f1 = encode(p)
        np.testing.assert_array_equal(one[0], batch[i])
        np.testing.assert_array_equal(f1.centre[0], fb.centre[i])
        assert f1.ok[0] == fb.ok[i]


def test_compiled_encoding_takes_float32_strided_and_read_only_profiles():
    p = _profiles(1024, 4, seed=5)
    x64, f64 = encode(p)
    x32, f32 = encode(p.astype(np.float32))
    ref = [_reference(q, EncodingConfig()) for q in p.astype(np.float32).astype(np.float64)]
    np.testing.assert_array_equal(x32, np.stack([r[0] for r in ref]))
    np.testing.assert_array_equal(f32.ok, [r[2] for r in ref])
    wide = np.repeat(p, 2, axis=2)[:, :, ::2]  # a non-contiguous view of p
    xs, fs = encode(wide)
    np.testing.assert_array_equal(xs, x64)
    np.testing.assert_array_equal(fs.centre, f64.centre)
    ro = p.copy()
    ro.flags.writeable = False
    np.testing.assert_array_equal(encode(ro)[0], x64)


def test_smooth_share_is_the_same_for_any_memory_layout():
    p = _profiles(640, 6, seed=9)
    for q in p[:-1]:
        share = smooth_share(q)
        assert 0.0 <= share <= 1.0
        ro = q.copy()
        ro.flags.writeable = False
        assert smooth_share(ro) == share
        assert smooth_share(np.asfortranarray(q)) == share
        assert smooth_share(q.astype(np.float32)) == smooth_share(q.astype(np.float32).copy())
    assert smooth_share(p[-1]) == 1.0  # no valid point
    with pytest.raises(ValueError, match="shape"):
        smooth_share(np.zeros(10))


def test_nearest_point_search_is_the_first_of_the_nearest():
    from weldgroove.correct import _nearest

    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 4, 5, 7, 8, 9, 64, 641):
        x = np.round(rng.uniform(-3, 3, n))  # many equal distances
        z = np.round(rng.uniform(-3, 3, n))
        if n > 5:
            x[rng.integers(0, n, 3)] = np.nan
        for px, pz in ((0.0, 0.0), (0.5, -1.0), (100.0, 7.0), (np.nan, 0.0)):
            d = (x - px) ** 2 + (z - pz) ** 2
            finite = np.isfinite(d)
            want = int(np.flatnonzero(finite)[np.argmin(d[finite])]) if finite.any() else -1
            i, dist = _nearest(x, z, n, px, pz)
            assert i == want
            if want >= 0:
                assert dist == np.sqrt(d[want])
            else:
                assert dist == np.inf


@njit
def _numba_median(r, n):
    return np.median(r[:n])


@njit
def _numba_kth(r, n, k):
    return np.partition(r[:n].copy(), k)[k]


def test_order_statistics_match_numpy():
    # The kernel's copy-free order statistics against the expressions they replace (numba's
    # np.median and np.partition, which differ from numpy's only with NaNs) and numpy's.
    from weldgroove.correct import _kth_smallest, _median

    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 4, 5, 10, 11, 60, 301, 600):
        nan = rng.random(n)
        nan[n // 2] = np.nan
        for r in (
            np.abs(rng.normal(0, 0.05, n)),
            np.sort(rng.random(n)),
            np.round(rng.random(n), 1),  # ties
            np.zeros(n),
            nan,
        ):
            r = np.concatenate([r, [5.0, -5.0]])  # entries beyond n are ignored
            before = r.copy()
            m = _median(r, n)
            assert m == _numba_median(r, n) or (np.isnan(m) and np.isnan(_numba_median(r, n)))
            if not np.isnan(r[:n]).any():
                assert m == np.median(r[:n])
            for k in {0, n // 2, max(int(0.6 * n) - 1, 0), n - 1}:
                v = _kth_smallest(r, n, k)
                assert v == _numba_kth(r, n, k) or (np.isnan(v) and np.isnan(_numba_kth(r, n, k)))
                if not np.isnan(r[:n]).any():
                    assert v == np.partition(r[:n], k)[k]
            np.testing.assert_array_equal(r, before)  # left as it was


def _same(u, v) -> bool:
    """Equal values, NaN equal to NaN: arrays, floats and the dicts and tuples that hold them."""
    if isinstance(u, np.ndarray):
        return np.array_equal(u, v, equal_nan=u.dtype.kind == "f")
    if isinstance(u, dict):
        return u.keys() == v.keys() and all(_same(u[k], v[k]) for k in u)
    if isinstance(u, tuple):
        return len(u) == len(v) and all(_same(a, b) for a, b in zip(u, v, strict=True))
    if isinstance(u, float):
        return u == v or (np.isnan(u) and np.isnan(v))
    return u == v


def _same_result(a, b) -> bool:
    """Every field of two CorrectionResults equal."""
    import dataclasses

    return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))


def test_wider_retry_equals_a_fresh_correction():
    # The retry judged from the first run's path against a full rerun with the wider max_shift_mm,
    # on starts off by 2–14 mm at one corner (rejected or not, with and without a runaway corner).
    import importlib.util
    from dataclasses import replace
    from pathlib import Path

    from weldgroove.correct import (
        CorrectionParams,
        _correct,
        correct_corners,
        correct_corners_retry,
    )

    path = Path(__file__).parent / "extract" / "conftest.py"
    spec = importlib.util.spec_from_file_location("_grooves_for_retry", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(11)
    params = CorrectionParams()
    wide = replace(params, max_shift_mm=8.0)
    paths = {"none": 0, "judged": 0, "rerun": 0}
    for i in range(120):
        if i % 3:
            g = mod.tjoint_groove(
                psi=rng.uniform(90, 130), phi_g=rng.uniform(35, 60), w_r=rng.uniform(3, 10)
            )
            name = "tjoint"
        else:
            g = mod.vgroove_groove()
            name = "vgroove"
        p = g.profile.copy()
        p[:, 1] += rng.normal(0, 0.02, len(p))
        init = g.truth + rng.normal(0, 0.3, g.truth.shape)
        k = rng.integers(len(init))
        init[k] += rng.uniform(2, 14) * np.array([np.cos(a := rng.uniform(0, 6.3)), np.sin(a)])
        corr, corr2 = correct_corners_retry(p, init, name, params, wide.max_shift_mm)
        assert _same_result(corr, correct_corners(p, init, name, params))
        if corr2 is None:
            assert not (corr.rejected and corr.reason.startswith("a corner moved"))
            paths["none"] += 1
            continue
        assert _same_result(corr2, correct_corners(p, init, name, wide))
        out = _correct(p, init, name, params)[1]
        paths["rerun" if out is None or out[18] else "judged"] += 1
    assert min(paths.values()) > 0, paths
