import numpy as np

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.profile2d import scan_polyline


def test_default_field_matches_datasheet_widths():
    s = ScannerSpec()
    for z, w in ((s.z_near, s.width_near), (s.z_far, s.width_far)):
        half = np.tan(s.fan_half_angle) * (z - s.fan_origin_z)
        assert np.isclose(2 * half, w)
    assert 0.14 < s.point_spacing() < 0.18
    # camera baseline gives the triangulation angle at midrange
    c = s.camera_center
    assert np.isclose(np.degrees(np.arctan2(c[1], s.z_mid - c[2])), s.triangulation_angle)


def test_flat_plate_profile_is_exact_and_quantised():
    s = ScannerSpec()
    p, _lab = scan_polyline(np.array([[-100.0, 250.0], [100.0, 250.0]]), s)
    assert p.shape == (640, 2) and not np.isnan(p).any()
    assert np.allclose(p[:, 1], 250.0)
    q = s.quantise(p + 0.0012)
    assert np.allclose(q[:, 1], 250.0) and np.all(
        np.abs(q - p - 0.0012) <= s.quantisation / 2 + 1e-9
    )
    cols = s.column_of(p[:, 0], p[:, 1])
    assert np.allclose(cols, np.arange(640), atol=1e-6)


def test_out_of_range_is_nan():
    p, lab = scan_polyline(np.array([[-100.0, 400.0], [100.0, 400.0]]))
    assert np.isnan(p).all() and (lab == -1).all()
