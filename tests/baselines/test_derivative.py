"""The second-derivative baseline behind the common interface."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.baselines import DerivativeExtractor, DerivativeParams, RansacExtractor
from weldgroove.baselines.synthetic import (
    add_roughness,
    corrupt,
    random_groove,
    tjoint_groove,
    vgroove,
)
from weldgroove.features import GrooveFeatures, Status


@pytest.mark.parametrize(
    ("gt", "groove"),
    [("tjoint", tjoint_groove()), ("vgroove", vgroove()), ("vgroove", vgroove(tilt=6))],
    ids=["tjoint", "vgroove", "vgroove-tilted"],
)
def test_clean_profiles(gt, groove):
    """On exact profiles the detector is within its smoothing bias (0.15 mm here)."""
    res = DerivativeExtractor(gt)(groove.scan())
    assert res.status is Status.OK, res.message
    assert res.method == "derivative"
    err = np.linalg.norm(res.points - groove.points, axis=1)
    assert err.max() < 0.15, err
    assert res.noise_mask.shape == (640,) and not res.noise_mask.any()
    assert res.rms_mm < 0.05


def test_naive_on_raw_profiles():
    """16 random grooves: with roughness only (σ = 0.02 mm) the detector's worst inner corner is
    about 2.5 times RANSAC's (measured medians 0.066 vs 0.025 mm); with a ghost and 6 spikes per
    profile it places both inner corners within 0.2 mm in 3 of 16 profiles, RANSAC in 15."""
    worst = {"derivative": [], "ransac": []}
    good = {"derivative": 0, "ransac": 0}
    for seed, noisy in ((12, False), (11, True)):
        rng = np.random.default_rng(seed)
        for k in range(16):
            gt = ("tjoint", "vgroove")[k % 2]
            g = random_groove(gt, rng)
            prof, lab = g.scan_labelled()
            if noisy:
                bad, _ = corrupt(prof, lab, rng, sigma=0.02, ghosts=1, spikes=6)
            else:
                bad, _ = corrupt(prof, lab, rng, sigma=0.02, ghosts=0, spikes=0)
            for name, ex in (
                ("derivative", DerivativeExtractor(gt)),
                ("ransac", RansacExtractor(gt)),
            ):
                e = np.linalg.norm(ex(bad).points - g.points, axis=1)[[1, 3]]
                e = np.where(np.isnan(e), np.inf, e)
                if noisy:
                    good[name] += bool((e < 0.2).all())
                else:
                    worst[name].append(e.max())
    med = {k: float(np.median(v)) for k, v in worst.items()}
    assert med["ransac"] < 0.04
    assert med["derivative"] > 1.5 * med["ransac"]
    assert good["ransac"] >= 13
    assert good["derivative"] <= 6


@pytest.mark.parametrize(
    ("profile", "status"),
    [
        (np.zeros((0, 2)), Status.INVALID_INPUT),
        (np.full((640, 2), np.nan), Status.INVALID_INPUT),
        (np.zeros((640, 3)), Status.INVALID_INPUT),
        (np.array([[0.0, 250.0]]), Status.TOO_FEW_POINTS),
        (np.column_stack([np.linspace(-50, 50, 640), np.full(640, 250.0)]), Status.NO_GROOVE),
    ],
    ids=["empty", "all-nan", "wrong-shape", "single-point", "flat-plate"],
)
def test_statuses(profile, status):
    res = DerivativeExtractor("tjoint")(profile)
    assert isinstance(res, GrooveFeatures)
    assert res.status is status, res.message
    assert np.isnan(res.points).all()


def test_batch_and_determinism():
    g = tjoint_groove(tilt=-4)
    prof = add_roughness(g.scan(), 0.02, np.random.default_rng(1))
    ex = DerivativeExtractor("tjoint")
    out = ex.batch(np.stack([prof, prof]))
    np.testing.assert_array_equal(out[0].points, out[1].points)
    # batch = single call = a fresh extractor's call, and the corners are right (measured
    # 0.094 mm worst on this groove with 0.02 mm roughness).
    np.testing.assert_array_equal(out[0].points, ex(prof).points)
    np.testing.assert_array_equal(out[0].points, DerivativeExtractor("tjoint")(prof).points)
    assert np.hypot(*(out[0].points - g.points).T).max() < 0.15
    assert "corners" in out[0].timings_ms


def test_params_validation():
    with pytest.raises(ValueError, match="spacing"):
        DerivativeParams(spacing=0.0)
