import numpy as np
import pytest

from weldgroove.fit import (
    fit_circle,
    fit_line,
    intersect_line_circle,
    intersect_lines,
    point_segment_distance,
)


def test_line_fit_recovers_direction_and_rms():
    rng = np.random.default_rng(0)
    s = np.linspace(-10, 10, 200)
    pts = np.c_[s, 0.5 * s + 3] + rng.normal(0, 0.01, (200, 2)) * [0, 1]
    ln = fit_line(pts)
    assert np.isclose(ln.u[1] / ln.u[0], 0.5, atol=1e-3)
    assert ln.n[1] > 0
    assert 0.005 < ln.rms < 0.015


def test_intersections():
    a = fit_line(np.array([[0.0, 0.0], [1.0, 1.0]]))
    b = fit_line(np.array([[0.0, 2.0], [2.0, 0.0]]))
    assert np.allclose(intersect_lines(a, b), [1.0, 1.0])
    assert intersect_lines(a, a, min_sin=0.01) is None
    c = fit_circle(np.c_[5 * np.cos(np.linspace(0, 3, 50)), 5 * np.sin(np.linspace(0, 3, 50)) + 1])
    assert np.isclose(c.r, 5.0) and np.allclose(c.c, [0, 1])
    p = intersect_line_circle(fit_line(np.array([[-10.0, 1.0], [10.0, 1.0]])), c, near=[4, 1])
    assert np.allclose(p, [5, 1])


def test_circle_rejects_collinear_and_segment_distance():
    with pytest.raises(ValueError):
        fit_circle(np.c_[np.arange(5.0), np.zeros(5)])
    d = point_segment_distance(
        np.array([[-1.0, 0], [0.5, 2], [3, 0]]), np.array([0.0, 0]), np.array([1.0, 0])
    )
    assert np.allclose(d, [1, 2, 2])
