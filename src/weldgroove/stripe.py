"""Laser stripe extraction: camera image → stripe centre per column → sensor-frame points → profile.

This is what a laser line scanner does inside, written for anyone with raw camera images (the
Blender backend uses it on its renders). The steps follow the paper (III-A2):

1. ``stripe_intensity``: median filter, HSV, red mask (two hue bands), closing then opening of
   the mask, grayscale of the masked image (the weights come from the unfiltered image).
2. ``grey_gravity``: the intensity-weighted centre of the stripe in each column, sub-pixel
   (``tjoint_geometry.md`` §9). ``mode="peak"`` keeps only the run of bright rows around the
   column's maximum, like a scanner set to report the strongest reflection; ``mode="all"`` weighs
   every row above the threshold (the paper's plain grey-gravity).
3. Pixels → points, two ways:

   - ``lookup_positions`` reads the world position under each centre from a Position pass (the
     paper's EXR), interpolated linearly between the two rows around the sub-pixel centre;
     ``world_to_sensor`` then maps it through the pose. This gives the position of the *surface*
     the camera sees: a reflection seen in a glossy wall lands on that wall.
   - ``triangulate`` intersects the camera ray through the centre with the laser plane (sensor
     y = 0), as a real sensor does: a reflection then lands behind the wall (a ghost).

4. ``points_to_profile``: image-column points → the scanner's M columns, by intersecting each
   column's laser ray with the polyline through neighbouring image points (exact on flat surfaces).

Pixel convention: row ``i`` and column ``j`` index the pixel whose centre is at continuous image
coordinates ``(u, v) = (j, i)``; a sub-pixel centre row ``r`` lies between rows ``floor(r)`` and
``floor(r) + 1``. Images are top-down (row 0 at the top), as OpenCV and EXR files store them.

Measured accuracy (``tests/blender/test_stripe.py``): on a synthetic red Gaussian stripe
(σ = 1.5 px, peak 200/255, 8-bit, Gaussian noise of 1 grey level, a centre line curving by up to
0.6 px per column), the full pipeline (default ``StripeParams``) recovers the centre with a median
error of 0.012 px, p95 0.035 px and max 0.050 px.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from .sensor import ScannerSpec

__all__ = [
    "PinholeCamera",
    "StripeParams",
    "extract_stripe",
    "grey_gravity",
    "lookup_positions",
    "pixels_to_sensor",
    "points_to_profile",
    "red_mask",
    "stripe_intensity",
    "triangulate",
    "world_to_sensor",
]


@dataclass(frozen=True)
class StripeParams:
    """Parameters of the stripe extraction.

    Parameters
    ----------
    median_ksize : int
        Aperture of the median filter applied before the colour mask, px (odd; 1 = none).
        rendering.md warns that a 5 px median erases thin stripes; with the default mask
        (closing 5 × 5, opening 3 × 3) a flat stripe of 3 px survives, 1–2 px do not.
    hue_bands : tuple of (int, int)
        OpenCV hue ranges (0–180) that count as red; red wraps around 0.
    s_min, v_min : int
        Minimum saturation and value (0–255) of a red pixel.
    close_ksize, open_ksize : int
        Square structuring elements of the closing, then the opening, of the mask, px (1 = none).
        Keep the opening at 3 px: 5 px removes stripes under ≈ 5 px (rendering.md §4).
    threshold : float
        Grey level (0–255 scale of the grayscale image) below which a pixel does not count; the
        threshold is subtracted from the weights, so the centre does not jump when a faint pixel
        crosses it. Keep it ≥ ``v_min``: the mask then cuts where the weights are already zero
        (a mask cut above the threshold biases the centre towards the brighter tail).
    mode : {"peak", "all"}
        ``"peak"``: only the contiguous run of rows above ``threshold`` that holds the column's
        maximum; ``"all"``: every row above ``threshold``.
    min_pixels : int
        Fewest rows above the threshold for a column to count as valid.
    """

    median_ksize: int = 5
    hue_bands: tuple[tuple[int, int], ...] = ((0, 12), (168, 180))
    s_min: int = 90
    v_min: int = 20
    close_ksize: int = 5
    open_ksize: int = 3
    threshold: float = 20.0
    mode: Literal["peak", "all"] = "peak"
    min_pixels: int = 1

    def __post_init__(self) -> None:
        for name in ("median_ksize", "close_ksize", "open_ksize"):
            k = getattr(self, name)
            if k < 1 or k % 2 == 0:
                raise ValueError(f"StripeParams.{name} must be a positive odd integer, got {k}")
        if self.mode not in ("peak", "all"):
            raise ValueError(f"StripeParams.mode must be 'peak' or 'all', got {self.mode!r}")


def _as_bgr8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"expected a BGR image of shape (H, W, 3), got shape {img.shape}")
    img = img[..., :3]
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img)
    if img.dtype == np.uint16:
        return np.ascontiguousarray((img >> 8).astype(np.uint8))
    if np.issubdtype(img.dtype, np.floating):
        return np.ascontiguousarray(np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8))
    raise ValueError(f"unsupported image dtype {img.dtype}")


def red_mask(image_bgr: np.ndarray, params: StripeParams | None = None) -> np.ndarray:
    """Binary mask of the red laser stripe.

    Parameters
    ----------
    image_bgr : ndarray, shape (H, W, 3)
        Camera image, BGR, uint8 (uint16 and float in [0, 1] are converted).
    params : StripeParams, optional

    Returns
    -------
    mask : ndarray of uint8, shape (H, W)
        255 on the stripe, 0 elsewhere, after the median filter (on BGR), the
        hue/saturation/value test, the closing and the opening.
    """
    p = params or StripeParams()
    img = _as_bgr8(image_bgr)
    # The median runs on BGR, before the HSV conversion: a per-channel median of hue values mixes
    # red's 179 and 0 (hue wraps round at red) with the background's hue and drops the stripe.
    if p.median_ksize > 1:
        img = cv2.medianBlur(img, p.median_ksize)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    mask = np.zeros(img.shape[:2], np.uint8)
    for lo, hi in p.hue_bands:
        band = cv2.inRange(
            hsv,
            np.array([lo, p.s_min, p.v_min], np.uint8),
            np.array([min(hi, 180), 255, 255], np.uint8),
        )
        mask = cv2.bitwise_or(mask, band)
    if p.close_ksize > 1:
        k = np.ones((p.close_ksize, p.close_ksize), np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    if p.open_ksize > 1:
        k = np.ones((p.open_ksize, p.open_ksize), np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
    return mask


def stripe_intensity(image: np.ndarray, params: StripeParams | None = None) -> np.ndarray:
    """Grayscale stripe intensity with everything that is not red zeroed out.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3) or (H, W)
        A BGR camera image, or an already grayscale ideal image (the paper's ideal images hold
        only the laser line), brought to the 0–255 scale as is: uint8 unchanged, uint16 / 257,
        float (on a 0–1 scale) × 255.
    params : StripeParams, optional

    Returns
    -------
    gray : ndarray of float32, shape (H, W)
        Intensity on the 0–255 scale.
    """
    img = np.asarray(image)
    if img.ndim == 2:
        if img.dtype == np.uint8:
            return img.astype(np.float32)
        if img.dtype == np.uint16:
            return img.astype(np.float32) / 257.0
        return (img.astype(np.float32) * 255.0).astype(np.float32)
    bgr = _as_bgr8(img)
    mask = red_mask(bgr, params)
    masked = cv2.bitwise_and(bgr, bgr, mask=mask)
    # The stripe is red: the red channel carries the signal. OpenCV's grayscale weighs it by 0.299,
    # so a saturated stripe tops out at 76; rescale to 0–255 to keep ``threshold`` meaningful.
    gray = cv2.cvtColor(masked, cv2.COLOR_BGR2GRAY).astype(np.float32)
    return gray / 0.299


def grey_gravity(
    gray: np.ndarray, params: StripeParams | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel stripe centre in every column by the grey-gravity (centre of mass) method.

    Parameters
    ----------
    gray : ndarray, shape (H, W)
        Stripe intensity, 0–255 scale (``stripe_intensity``).
    params : StripeParams, optional
        ``threshold``, ``mode`` and ``min_pixels`` are used.

    Returns
    -------
    rows : ndarray of float64, shape (W,)
        Centre row per column (pixel-index units, see the module docstring); NaN where the column
        holds no stripe, or one cut off by the image's first or last row.
    weight : ndarray of float64, shape (W,)
        Sum of the weights (intensity − threshold) of the rows used, the column's "moment 0";
        0 where invalid.
    """
    p = params or StripeParams()
    g = np.asarray(gray, np.float64)
    if g.ndim != 2:
        raise ValueError(f"expected a 2D intensity image, got shape {g.shape}")
    h, w = g.shape
    wts = np.clip(g - p.threshold, 0.0, None)
    above = wts > 0
    if p.mode == "peak":
        # Label runs of consecutive rows above the threshold in each column, keep the run that
        # holds the column's maximum.
        starts = above & ~np.vstack([np.zeros((1, w), bool), above[:-1]])
        run_id = np.cumsum(starts, axis=0)
        peak = np.argmax(wts, axis=0)
        peak_run = run_id[peak, np.arange(w)]
        above &= run_id == peak_run[None, :]
        wts = np.where(above, wts, 0.0)
    m0 = wts.sum(axis=0)
    m1 = (wts * np.arange(h, dtype=np.float64)[:, None]).sum(axis=0)
    count = above.sum(axis=0)
    # A stripe that runs off the image (a used row on its first or last row) has lost part of
    # its profile, and its centre is pulled inwards: no measurement rather than a biased one.
    ok = (m0 > 0) & (count >= p.min_pixels) & ~(above[0] | above[-1])
    rows = np.full(w, np.nan)
    rows[ok] = m1[ok] / m0[ok]
    return rows, np.where(ok, m0, 0.0)


def extract_stripe(
    image: np.ndarray, params: StripeParams | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Stripe centre row per image column: ``stripe_intensity`` then ``grey_gravity``.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3) or (H, W)
        BGR camera image, or a grayscale ideal image.
    params : StripeParams, optional

    Returns
    -------
    rows : ndarray of float64, shape (W,)
        Sub-pixel centre row per column, NaN where there is no stripe.
    weight : ndarray of float64, shape (W,)
        Moment 0 per column (0 where invalid).

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((40, 8, 3), np.uint8)
    >>> img[19:22, :, 2] = 200  # a red line on rows 19–21
    >>> rows, _ = extract_stripe(img, StripeParams(median_ksize=1))
    >>> float(rows[4])
    20.0
    """
    return grey_gravity(stripe_intensity(image, params), params)


def lookup_positions(
    position: np.ndarray,
    rows: np.ndarray,
    valid: np.ndarray | None = None,
    max_step: float = 1.0,
) -> np.ndarray:
    """World positions under sub-pixel stripe centres, from a Position pass.

    Parameters
    ----------
    position : ndarray, shape (H, W, 3)
        World position of the surface seen in each pixel, mm.
    rows : ndarray, shape (W,)
        Sub-pixel centre row per column, NaN for none.
    valid : ndarray of bool, shape (H, W), optional
        Pixels that see a surface (default: all finite positions).
    max_step : float
        Largest distance between the two rows' positions that is still interpolated, mm; across a
        larger jump (a depth edge) the nearer row's position is taken instead.

    Returns
    -------
    points : ndarray of float64, shape (W, 3)
        World points, NaN where the row is NaN or the pixel sees nothing.
    """
    pos = np.asarray(position, np.float64)
    h, w = pos.shape[:2]
    r = np.asarray(rows, np.float64)
    if r.shape != (w,):
        raise ValueError(f"rows must have shape ({w},), got {r.shape}")
    ok_pix = np.all(np.isfinite(pos), axis=2)
    if valid is not None:
        ok_pix &= np.asarray(valid, bool)
    out = np.full((w, 3), np.nan)
    cols = np.nonzero(np.isfinite(r) & (r >= 0) & (r <= h - 1))[0]
    if cols.size == 0:
        return out
    rr = r[cols]
    i0 = np.clip(np.floor(rr).astype(np.intp), 0, h - 1)
    i1 = np.clip(i0 + 1, 0, h - 1)
    t = (rr - i0)[:, None]
    p0, p1 = pos[i0, cols], pos[i1, cols]
    ok0, ok1 = ok_pix[i0, cols], ok_pix[i1, cols]
    both = ok0 & ok1 & (np.linalg.norm(p1 - p0, axis=1) <= max_step)
    nearest_is_1 = t[:, 0] >= 0.5
    near = np.where(nearest_is_1[:, None], p1, p0)
    near_ok = np.where(nearest_is_1, ok1, ok0)
    res = np.where(both[:, None], (1 - t) * p0 + t * p1, near)
    res[~(both | near_ok)] = np.nan
    out[cols] = res
    return out


def world_to_sensor(points_world: np.ndarray, T_world_sensor: np.ndarray) -> np.ndarray:
    """Map world points into the sensor frame.

    Parameters
    ----------
    points_world : ndarray, shape (N, 3)
        mm; NaN rows stay NaN.
    T_world_sensor : ndarray, shape (4, 4)
        Pose of the sensor in the world.

    Returns
    -------
    ndarray, shape (N, 3)
        [x, y, z] in the sensor frame, mm. y is the distance from the laser plane: zero for a lit
        point seen directly, non-zero for a surface seen in a reflection.
    """
    T = np.asarray(T_world_sensor, np.float64)
    R, t = T[:3, :3], T[:3, 3]
    return (np.asarray(points_world, np.float64) - t) @ R


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera in the sensor frame.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
        Intrinsics in pixel-index units: pixel (row i, column j) has its centre at
        ``K @ [X/Z, Y/Z, 1] = [j, i, 1]`` for a camera-frame point (x right, y down, z forward).
    R : ndarray, shape (3, 3)
        Rotation camera → sensor frame: its columns are the camera's x, y, z axes in the sensor
        frame.
    center : ndarray, shape (3,)
        Projection centre in the sensor frame, mm.
    width, height : int
        Image size, px.
    """

    K: np.ndarray = field(repr=False)
    R: np.ndarray = field(repr=False)
    center: np.ndarray
    width: int
    height: int

    def project(self, points_sensor: np.ndarray) -> np.ndarray:
        """Pixel coordinates [u, v] = [column, row] of sensor-frame points, shape (N, 2)."""
        pc = (np.asarray(points_sensor, np.float64) - self.center) @ self.R
        uvw = pc @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit directions in the sensor frame of the rays through pixel coordinates (u, v)."""
        uv1 = np.stack([np.asarray(u, float), np.asarray(v, float), np.ones(np.shape(u))], axis=-1)
        d = np.linalg.solve(self.K, uv1.reshape(-1, 3).T).T @ self.R.T
        return (d / np.linalg.norm(d, axis=1, keepdims=True)).reshape(*np.shape(u), 3)


def triangulate(rows: np.ndarray, camera: PinholeCamera) -> np.ndarray:
    """Intersect the camera rays through the stripe centres with the laser plane (sensor y = 0).

    Parameters
    ----------
    rows : ndarray, shape (W,)
        Sub-pixel centre row per image column, NaN for none.
    camera : PinholeCamera

    Returns
    -------
    ndarray, shape (W, 3)
        Sensor-frame points [x, 0, z], mm; NaN where there is no centre or the ray is parallel to
        the plane.
    """
    r = np.asarray(rows, np.float64)
    cols = np.arange(r.size, dtype=np.float64)
    out = np.full((r.size, 3), np.nan)
    ok = np.isfinite(r)
    if not ok.any():
        return out
    d = camera.rays(cols[ok], r[ok])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -camera.center[1] / d[:, 1]
    p = camera.center + s[:, None] * d
    p[~(np.isfinite(s) & (s > 0))] = np.nan
    p[:, 1] = np.where(np.isfinite(p[:, 1]), 0.0, np.nan)
    out[ok] = p
    return out


def pixels_to_sensor(
    rows: np.ndarray,
    position: np.ndarray,
    T_world_sensor: np.ndarray,
    valid: np.ndarray | None = None,
    max_step: float = 1.0,
) -> np.ndarray:
    """Stripe centres → sensor-frame points through a Position pass (the paper's route).

    ``lookup_positions`` followed by ``world_to_sensor``.

    Parameters
    ----------
    rows : ndarray, shape (W,)
        Sub-pixel centre row per column.
    position : ndarray, shape (H, W, 3)
        World position pass, mm.
    T_world_sensor : ndarray, shape (4, 4)
    valid : ndarray of bool, shape (H, W), optional
        Pixels that see a surface.
    max_step : float
        See ``lookup_positions``, mm.

    Returns
    -------
    ndarray, shape (W, 3)
        Sensor-frame [x, y, z], mm, NaN for none. Keep x and z for the profile; |y| tells how far
        the seen surface is from the laser plane.
    """
    return world_to_sensor(lookup_positions(position, rows, valid, max_step), T_world_sensor)


def points_to_profile(
    points: np.ndarray,
    spec: ScannerSpec | None = None,
    weight: np.ndarray | None = None,
    max_gap: float = 2.0,
) -> np.ndarray:
    """Resample image-column points onto the scanner's columns.

    Neighbouring image columns that are both valid and at most ``max_gap`` apart form a segment;
    each scanner column's laser ray is intersected with those segments. Where several segments
    cross one ray (a ghost in front of the true surface, say), the brighter one wins, as with a
    sensor reporting the strongest reflection.

    Parameters
    ----------
    points : ndarray, shape (W, 2) or (W, 3)
        Sensor-frame [x, z] (or [x, y, z]; y is ignored) per image column, in image column order,
        NaN for none, mm.
    spec : ScannerSpec, optional
        The scanner whose columns to sample (default scanCONTROL 2610-100).
    weight : ndarray, shape (W,), optional
        Stripe intensity per image column (``grey_gravity``'s moment 0); default all equal.
    max_gap : float
        Longest segment between neighbouring image points that is bridged, mm.

    Returns
    -------
    profile : ndarray of float64, shape (M, 2)
        [x, z] per scanner column, NaN where no segment crosses the column's ray or the point is
        outside the field of view. Not quantised (see ``ScannerSpec.quantise``).
    """
    spec = spec or ScannerSpec()
    pts = np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (W, 2) or (W, 3), got {pts.shape}")
    xz = pts[:, [0, -1]]
    wgt = np.ones(len(xz)) if weight is None else np.asarray(weight, np.float64)
    m = spec.n_points
    profile = np.full((m, 2), np.nan)
    a, b = xz[:-1], xz[1:]
    seg_ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    seg_ok &= np.linalg.norm(b - a, axis=1) <= max_gap
    if not seg_ok.any():
        return profile
    a, b = a[seg_ok], b[seg_ok]
    sw = 0.5 * (wgt[:-1][seg_ok] + wgt[1:][seg_ok])
    ca = spec.column_of(a[:, 0], a[:, 1])
    cb = spec.column_of(b[:, 0], b[:, 1])
    lo = np.ceil(np.minimum(ca, cb) - 1e-9).astype(np.int64)
    hi = np.floor(np.maximum(ca, cb) + 1e-9).astype(np.int64)
    lo = np.clip(lo, 0, m)
    hi = np.clip(hi, -1, m - 1)
    n = np.maximum(hi - lo + 1, 0)
    if n.sum() == 0:
        return profile
    seg = np.repeat(np.arange(len(a)), n)
    k = lo[seg] + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    ang = spec.column_angles[k]
    d = np.stack([np.sin(ang), np.cos(ang)], axis=1)
    o = np.array([0.0, spec.fan_origin_z])
    pa, e = a[seg], b[seg] - a[seg]

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    with np.errstate(divide="ignore", invalid="ignore"):
        t = -cross(d, pa - o) / cross(d, e)
    hit = pa + np.clip(t, 0.0, 1.0)[:, None] * e
    good = np.isfinite(t) & (t > -1e-6) & (t < 1 + 1e-6)
    k, hit, sw = k[good], hit[good], sw[seg[good]]
    # strongest segment per column: sort by (column, -weight) and keep the first of each column
    order = np.lexsort((-sw, k))
    k, hit = k[order], hit[order]
    first = np.ones(len(k), bool)
    first[1:] = k[1:] != k[:-1]
    profile[k[first]] = hit[first]
    outside = ~spec.in_field(profile[:, 0], profile[:, 1])
    profile[outside] = np.nan
    return profile
