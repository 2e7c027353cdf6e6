"""Known geometry in, known corners out: clean piecewise-linear grooves scanned exactly."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.baselines import RansacExtractor
from weldgroove.baselines.synthetic import tjoint_groove, vgroove
from weldgroove.features import Status

TOL = 0.05  # mm, the accuracy requirement on clean data

TJOINTS = {
    "straight leg": dict(),
    "straight leg, tilted, offset": dict(psi=115, groove_angle=55, tilt=-7, offset=(12, 220)),
    "curved leg R=300": dict(leg_radius=300.0, tilt=6),
    "curved leg R=400, wide root": dict(leg_radius=400.0, root_width=8.0, psi=95, offset=(-8, 280)),
    "steep wall": dict(psi=90, groove_angle=40, root_width=3.0, tilt=8),
}
VGROOVES = {
    "root bead": dict(),
    "root bead, tilted, offset": dict(root_width=6.0, tilt=9, offset=(-10, 280)),
    "open V": dict(root_width=0.0),
    "open V tilted": dict(root_width=0.0, bevel_angle=25, tilt=-10, offset=(5, 210)),
    "narrow root (case A)": dict(root_width=2.0, tilt=-5),
}


@pytest.mark.parametrize("kw", TJOINTS.values(), ids=TJOINTS.keys())
def test_tjoint_corners_exact(kw):
    g = tjoint_groove(**kw)
    res = RansacExtractor("tjoint")(g.scan())
    assert res.status is Status.OK, res.message
    err = np.linalg.norm(res.points - g.points, axis=1)
    assert err.max() <= TOL, err
    assert res.n_noise == 0
    assert res.rms_mm < 0.01
    assert res.method == "ransac"


@pytest.mark.parametrize("kw", VGROOVES.values(), ids=VGROOVES.keys())
def test_vgroove_corners_exact(kw):
    g = vgroove(**kw)
    res = RansacExtractor("vgroove")(g.scan())
    assert res.status is Status.OK, res.message
    err = np.linalg.norm(res.points - g.points, axis=1)
    assert err.max() <= TOL, err
    assert res.n_noise == 0


def test_root_cases_are_reported():
    ex = RansacExtractor("vgroove")
    assert ex.fit(vgroove().scan()).root_case == "segment"
    assert ex.fit(vgroove(root_width=0.0).scan()).root_case == "absent"
    assert ex.fit(vgroove(root_width=2.0).scan()).root_case == "A"


def test_curved_leg_is_chained_or_fitted_as_circle():
    """A leg of radius 150 mm sags ≈ 0.75 mm over 30 mm: more than τ_in, so RANSAC splits it; the
    corners on the leg still come out exact from the local tangent."""
    g = tjoint_groove(leg_radius=150.0)
    r = RansacExtractor("tjoint").fit(g.scan())
    assert r.features.status is Status.OK, r.features.message
    assert len(r.slots["leg"]) >= 2
    err = np.linalg.norm(r.features.points - g.points, axis=1)
    assert err.max() <= TOL, err


def test_rough_profile_accuracy():
    """σ = 0.02 mm of z noise (ground steel): inner corners within 0.1 mm on these cases."""
    rng = np.random.default_rng(5)
    for g, gt in ((tjoint_groove(tilt=4), "tjoint"), (vgroove(tilt=-3), "vgroove")):
        prof = g.scan()
        prof[:, 1] += rng.normal(0, 0.02, len(prof))
        res = RansacExtractor(gt)(prof)
        assert res.status is Status.OK, res.message
        err = np.linalg.norm(res.points - g.points, axis=1)
        assert err[[1, 3]].max() < 0.1, err
        assert err.max() < 0.15, err
        assert 0.01 < res.rms_mm < 0.03


def test_mirrored_scanner_is_not_a_tjoint():
    """Brace on +x (scanner mounted the other way round) does not match the template silently."""
    g = tjoint_groove()
    prof = g.scan()[::-1] * [-1.0, 1.0]
    res = RansacExtractor("tjoint")(prof)
    err = np.linalg.norm(res.points - g.points * [-1.0, 1.0], axis=1)
    assert res.status is not Status.OK or err.max() > 1.0
