"""Robustness: injected ghost runs and spikes, the noise mask, and the conventional comparator."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.baselines import RansacExtractor
from weldgroove.baselines.synthetic import (
    add_roughness,
    corrupt,
    inject_ghost,
    inject_spikes,
    random_groove,
    tjoint_groove,
    vgroove,
)
from weldgroove.features import Status

GROOVES = {
    "tjoint": ("tjoint", tjoint_groove()),
    "tjoint curved": ("tjoint", tjoint_groove(leg_radius=300.0, tilt=5)),
    "vgroove": ("vgroove", vgroove()),
}


def _ghost_cases():
    """A 24-column ghost 2 mm behind the middle of every long edge, plus 5 spikes and roughness."""
    for name, (gt, g) in GROOVES.items():
        prof, lab = g.scan_labelled()
        for e in np.unique(lab[lab >= 0]):
            cols = np.flatnonzero(lab == e)
            if len(cols) < 60:
                continue
            mid = int(cols[len(cols) // 2])
            bad, ghost = inject_ghost(prof, (mid - 12, mid + 12), offset=2.0, slope=0.2)
            bad, spikes = inject_spikes(bad, 5, np.random.default_rng(1))
            bad = add_roughness(bad, 0.02, np.random.default_rng(2))
            yield pytest.param(gt, g, bad, ghost, spikes, id=f"{name}-edge{e}")


@pytest.mark.parametrize(("gt", "groove", "profile", "ghost", "spikes"), list(_ghost_cases()))
def test_ghost_and_spikes_removed(gt, groove, profile, ghost, spikes):
    res = RansacExtractor(gt)(profile)
    assert res.status is Status.OK, res.message
    err = np.linalg.norm(res.points - groove.points, axis=1)
    assert err.max() < 0.1, err  # stated tolerance with σ = 0.02 mm roughness
    assert res.noise_mask[ghost].all()
    assert res.noise_mask[spikes].all()
    # few true points flagged besides the 24 ghost and 5 spike columns
    assert res.n_noise <= len(ghost) + len(spikes) + 3


def test_noise_types_listed_per_profile():
    gt, g = GROOVES["tjoint"]
    prof, lab = g.scan_labelled()
    cols = np.flatnonzero(lab == 0)
    mid = int(cols[len(cols) // 2])
    bad, ghost = inject_ghost(prof, (mid - 12, mid + 12), offset=2.0, slope=0.2)
    bad, spikes = inject_spikes(bad, 3, np.random.default_rng(4), height=(3, 4))
    r = RansacExtractor(gt).fit(bad)
    assert set(r.noise) == {"spike", "ghost", "outlier"}
    assert set(spikes) <= set(r.noise["spike"])
    assert set(ghost) <= set(r.noise["ghost"]) | set(r.noise["outlier"])
    assert np.array_equal(
        np.flatnonzero(r.features.noise_mask), np.unique(np.concatenate(list(r.noise.values())))
    )


def _random_corrupted(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for k in range(n):
        gt = ("tjoint", "vgroove")[k % 2]
        g = random_groove(gt, rng)
        prof, lab = g.scan_labelled()
        bad, injected = corrupt(prof, lab, rng, sigma=0.02, ghosts=1, spikes=6)
        yield gt, g, bad, injected


def test_full_method_beats_conventional_on_ghosts():
    """On 16 random corrupted grooves (one ghost over 40 % of a random edge, 6 spikes, σ = 0.02 mm)
    the full method places the inner corners within 0.2 mm far more often than the conventional
    comparator, and never reports ``ok`` with an inner corner off by more than 0.5 mm.

    Measured (seed 11): within 0.2 mm full 15/16, conventional 0/16; "ok" but off by more than
    0.5 mm: full 0, conventional 6.
    """
    good = {False: 0, True: 0}
    silent = {False: 0, True: 0}
    for gt, g, bad, _ in _random_corrupted(16, seed=11):
        for conv in (False, True):
            res = RansacExtractor(gt, conventional=conv)(bad)
            e = np.linalg.norm(res.points - g.points, axis=1)[[1, 3]]
            e = np.where(np.isnan(e), np.inf, e)
            good[conv] += bool((e < 0.2).all())
            silent[conv] += bool(res.status is Status.OK and (e > 0.5).any())
    assert good[False] >= 13
    assert good[True] <= 3
    assert silent[False] == 0
    assert silent[True] >= 3
