"""Stripe extraction on synthetic images with a known centre line (no bpy needed)."""

from __future__ import annotations

import numpy as np
import pytest

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.blender.camera import scanner_camera
from weldgroove.simulate.profile2d import scan_polyline
from weldgroove.stripe import (
    StripeParams,
    extract_stripe,
    grey_gravity,
    lookup_positions,
    points_to_profile,
    triangulate,
    world_to_sensor,
)


def gaussian_stripe(
    h: int, w: int, centre: np.ndarray, sigma: float, peak: float, rng: np.random.Generator | None
) -> np.ndarray:
    """BGR uint8 image of a red Gaussian stripe with the given centre row per column."""
    rows = np.arange(h, dtype=float)[:, None]
    red = peak * np.exp(-0.5 * ((rows - centre[None, :]) / sigma) ** 2)
    if rng is not None:
        red = red + rng.normal(0.0, 1.0, red.shape)
    img = np.zeros((h, w, 3), np.uint8)
    img[..., 2] = np.clip(np.round(red), 0, 255).astype(np.uint8)
    img[..., 1] = np.clip(np.round(0.05 * red), 0, 255).astype(np.uint8)
    return img


def test_subpixel_centre_of_a_gaussian_stripe() -> None:
    h, w = 120, 200
    j = np.arange(w)
    centre = 60.3 + 8.0 * np.sin(j / 15.0) + 0.37 * np.cos(j / 3.0)
    img = gaussian_stripe(h, w, centre, sigma=1.5, peak=200.0, rng=np.random.default_rng(0))
    rows, weight = extract_stripe(img)
    err = np.abs(rows - centre)
    assert np.all(np.isfinite(rows))
    assert np.all(weight > 0)
    # measured: median 0.012 px, p95 0.035 px, max 0.050 px (noise σ = 1 grey level)
    assert np.median(err) < 0.02  # px
    assert err.max() < 0.08  # px


def test_ghost_glow_apart_from_the_stripe_is_ignored_in_peak_mode() -> None:
    h, w = 100, 50
    centre = np.full(w, 30.25)
    img = gaussian_stripe(h, w, centre, sigma=1.5, peak=220.0, rng=None)
    glow = gaussian_stripe(h, w, np.full(w, 70.0), sigma=2.0, peak=120.0, rng=None)
    img = np.maximum(img, glow)
    peak, _ = extract_stripe(img, StripeParams(mode="peak"))
    every, _ = extract_stripe(img, StripeParams(mode="all"))
    assert np.abs(peak - 30.25).max() < 0.01
    assert np.all(every > 40.0)  # the plain centre of mass is pulled towards the glow


def test_thin_stripe_survives_the_default_morphology_but_not_a_5px_opening() -> None:
    h, w = 60, 40
    img = np.zeros((h, w, 3), np.uint8)
    img[29:32, :, 2] = 230  # 3 px thick
    thin_ok, _ = extract_stripe(img, StripeParams(median_ksize=3))
    erased, _ = extract_stripe(img, StripeParams(median_ksize=3, open_ksize=5))
    assert np.allclose(thin_ok, 30.0)
    assert np.all(np.isnan(erased))


def test_grey_ambient_light_is_masked_out() -> None:
    h, w = 80, 30
    img = gaussian_stripe(h, w, np.full(w, 40.0), sigma=1.5, peak=200.0, rng=None)
    img[50:60] = np.maximum(img[50:60], 150)  # bright grey patch (unsaturated colour)
    rows, _ = extract_stripe(img, StripeParams(mode="all"))
    assert np.abs(rows - 40.0).max() < 0.01


def test_grayscale_ideal_image_skips_the_colour_pipeline() -> None:
    h, w = 50, 20
    rows = np.arange(h, dtype=float)[:, None]
    gray = (180 * np.exp(-0.5 * ((rows - 22.6) / 1.2) ** 2)).astype(np.uint8)
    gray = np.repeat(gray, w, axis=1)
    c, _ = extract_stripe(gray)
    assert np.abs(c - 22.6).max() < 0.02


def test_empty_columns_are_nan() -> None:
    g = np.zeros((10, 4))
    g[4:6, 1] = 100
    rows, weight = grey_gravity(g)
    assert np.isnan(rows[[0, 2, 3]]).all()
    assert rows[1] == pytest.approx(4.5)
    assert weight[0] == 0


def test_position_lookup_interpolates_rows_and_respects_depth_edges() -> None:
    h, w = 6, 3
    pos = np.zeros((h, w, 3))
    pos[..., 0] = np.arange(w)[None, :]
    pos[..., 2] = 100.0 + 0.5 * np.arange(h)[:, None]
    pos[4:, 2, 2] += 50.0  # a depth edge between rows 3 and 4 in column 2
    rows = np.array([2.25, 4.0, 3.3])
    p = lookup_positions(pos, rows, max_step=1.0)
    assert p[0, 2] == pytest.approx(101.125)
    assert p[1, 2] == pytest.approx(102.0)
    assert p[2, 2] == pytest.approx(101.5)  # nearest row (3), not a blend across the edge
    valid = np.ones((h, w), bool)
    valid[:, 1] = False
    p = lookup_positions(pos, rows, valid=valid)
    assert np.isnan(p[1]).all()


def test_world_to_sensor_inverts_the_pose() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    T = np.eye(4)
    T[:3, :3] = q * np.sign(np.linalg.det(q))
    T[:3, 3] = a
    ps = rng.normal(size=(5, 3))
    pw = ps @ T[:3, :3].T + T[:3, 3]
    assert np.allclose(world_to_sensor(pw, T), ps)


def test_triangulation_inverts_the_projection_of_laser_plane_points() -> None:
    spec = ScannerSpec()
    cam = scanner_camera(spec, 640, 480)
    x = np.linspace(-40, 40, 640)
    z = 250.0 + 10 * np.sin(x / 7)
    uv = cam.project(np.stack([x, np.zeros_like(x), z], axis=1))
    # columns of the triangulated rays are the integer image columns: compare in the plane
    cols = np.arange(cam.width, dtype=float)
    rows = np.interp(cols, uv[:, 0], uv[:, 1], left=np.nan, right=np.nan)
    p = triangulate(rows, cam)
    ok = np.isfinite(p[:, 0])
    assert ok.sum() > 400
    z_true = 250.0 + 10 * np.sin(p[ok, 0] / 7)
    assert np.abs(p[ok, 2] - z_true).max() < 0.05  # linear interpolation of the rows, mm
    assert np.all(p[ok, 1] == 0)


def test_points_to_profile_is_exact_on_a_polyline() -> None:
    spec = ScannerSpec()
    poly = np.array([[-60.0, 240.0], [-8.0, 240.0], [0.0, 252.0], [8.0, 240.0], [60.0, 240.0]])
    ideal, _ = scan_polyline(poly, spec)
    # image-like sampling: 160 points along the polyline, every vertex included
    t = np.concatenate([np.linspace(0, 1, 40, endpoint=False) + i for i in range(4)] + [[4.0]])
    i = np.minimum(t.astype(int), 3)
    pts = poly[i] + (t - i)[:, None] * (poly[i + 1] - poly[i])
    prof = points_to_profile(pts, spec, max_gap=2.0)
    both = np.isfinite(ideal[:, 0]) & np.isfinite(prof[:, 0])
    assert both.sum() == np.isfinite(ideal[:, 0]).sum()
    assert np.abs(prof[both] - ideal[both]).max() < 1e-9


def test_points_to_profile_keeps_the_brighter_of_two_overlapping_segments() -> None:
    spec = ScannerSpec()
    x = np.linspace(-5, 5, 41)
    near = np.stack([x, np.full_like(x, 240.0)], axis=1)
    far = np.stack([1.2 * x, np.full_like(x, 260.0)], axis=1)
    pts = np.concatenate([near, [[np.nan, np.nan]], far])
    w = np.concatenate([np.full(41, 1.0), [0.0], np.full(41, 5.0)])
    prof = points_to_profile(pts, spec, weight=w)
    ok = np.isfinite(prof[:, 1])
    assert ok.any()
    assert np.allclose(prof[ok, 1], 260.0)


def test_blender_pngs_are_read_without_libpng_warnings(tmp_path, capfd) -> None:
    """Blender writes two eXIf chunks into its PNGs; reading them must not print libpng's
    "eXIf: duplicate" twice a frame, and the pixels are the same."""
    import zlib

    import cv2

    from weldgroove.simulate.blender.frames import _imread

    img = (np.arange(24 * 32 * 3) % 251).astype(np.uint8).reshape(24, 32, 3)
    png = cv2.imencode(".png", img)[1].tobytes()
    body = b"MM\x00*\x00\x00\x00\x08\x00\x00\x00\x00"  # an empty big-endian TIFF header
    chunk = len(body).to_bytes(4, "big") + b"eXIf" + body
    chunk += zlib.crc32(b"eXIf" + body).to_bytes(4, "big")
    ihdr_end = 8 + 12 + 13
    doubled = png[:ihdr_end] + chunk + png[ihdr_end:-12] + chunk + png[-12:]
    path = tmp_path / "frame_render.png"
    path.write_bytes(doubled)
    capfd.readouterr()
    np.testing.assert_array_equal(_imread(path, cv2.IMREAD_COLOR), img)
    assert "libpng" not in capfd.readouterr().err


def test_a_stripe_cut_off_by_the_image_border_is_not_measured() -> None:
    rows = np.arange(40.0)[:, None]
    centres = np.array([0.3, 1.0, 20.0, 38.8])  # the first two and the last run off the image
    gray = 200.0 * np.exp(-0.5 * ((rows - centres[None, :]) / 1.5) ** 2)
    got, weight = grey_gravity(gray)
    assert np.isnan(got[[0, 1, 3]]).all() and (weight[[0, 1, 3]] == 0).all()
    assert got[2] == pytest.approx(20.0, abs=0.01)
