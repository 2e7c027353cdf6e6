"""Turn one rendered scanner step (render, ideal image, position EXR) into profiles.

Pure numpy / OpenCV / OpenEXR (no bpy): this runs in the main process on a worker's output files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ...sensor import ScannerSpec
from ...stripe import (
    PinholeCamera,
    StripeParams,
    extract_stripe,
    lookup_positions,
    points_to_profile,
    stripe_intensity,
    triangulate,
    world_to_sensor,
)
from .exr import read_position_exr

__all__ = ["FrameProfiles", "profiles_from_files"]


@dataclass(frozen=True)
class FrameProfiles:
    """The profiles of one rendered scanner step.

    Attributes
    ----------
    profile : ndarray, shape (M, 2)
        From the rendered image through the Position pass (the paper's route), quantised, NaN =
        invalid.
    profile_tri : ndarray, shape (M, 2)
        From the rendered image by triangulation (camera ray ∩ laser plane, what a real sensor
        reports: a reflection becomes a ghost behind the mirroring wall), quantised.
    ideal : ndarray, shape (M, 2)
        From the ideal image through the Position pass, not quantised.
    rows, rows_ideal : ndarray, shape (W,)
        Sub-pixel stripe centre per image column in the render and in the ideal image.
    weight : ndarray, shape (W,)
        Stripe moment 0 per image column of the render.
    offplane : ndarray, shape (W,)
        |y| in the sensor frame of the surface point under each render centre, mm: 0 for a lit
        point seen directly, large for a reflection.
    saturated : float
        Fraction of the render's stripe pixels with the red channel at 255.
    """

    profile: np.ndarray = field(repr=False)
    profile_tri: np.ndarray = field(repr=False)
    ideal: np.ndarray = field(repr=False)
    rows: np.ndarray = field(repr=False)
    rows_ideal: np.ndarray = field(repr=False)
    weight: np.ndarray = field(repr=False)
    offplane: np.ndarray = field(repr=False)
    saturated: float


def _png_without_exif(data: bytes) -> bytes:
    """The PNG ``data`` without its eXIf chunks: Blender writes two, and libpng warns about the
    second on every read ("eXIf: duplicate", twice a frame on stderr). Pixels are untouched."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return data
    out, i = [data[:8]], 8
    while i + 8 <= len(data):
        n = int.from_bytes(data[i : i + 4], "big")
        end = i + 12 + n
        if data[i + 4 : i + 8] != b"eXIf":
            out.append(data[i:end])
        i = end
    return b"".join(out)


def _imread(path: Path, flags: int) -> np.ndarray:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FileNotFoundError(f"{path}: cannot read the image ({exc.strerror or exc})") from None
    img = cv2.imdecode(np.frombuffer(_png_without_exif(data), np.uint8), flags)
    if img is None:
        raise FileNotFoundError(f"{path}: cannot read the image")
    return img


def profiles_from_files(
    prefix: str | Path,
    T_world_sensor: np.ndarray,
    spec: ScannerSpec,
    camera: PinholeCamera,
    params: StripeParams | None = None,
    max_gap: float = 2.0,
) -> FrameProfiles:
    """Extract the profiles of one scanner step from ``{prefix}_render.png``, ``_ideal.png``, ``.exr``.

    Parameters
    ----------
    prefix : str or Path
        The worker's output prefix.
    T_world_sensor : ndarray, shape (4, 4)
    spec : ScannerSpec
    camera : PinholeCamera
        The scanner camera the frame was rendered with (``camera.scanner_camera``).
    params : StripeParams, optional
        Stripe extraction of the render (the ideal image uses the same threshold and mode).
    max_gap : float
        Longest gap between neighbouring image points that ``points_to_profile`` bridges, mm.

    Returns
    -------
    FrameProfiles
    """
    prefix = Path(prefix)
    p = params or StripeParams()
    render = _imread(prefix.with_name(prefix.name + "_render.png"), cv2.IMREAD_COLOR)
    ideal = _imread(prefix.with_name(prefix.name + "_ideal.png"), cv2.IMREAD_UNCHANGED)
    if ideal.ndim == 3:
        ideal = ideal[..., 0]
    pp = read_position_exr(prefix.with_name(prefix.name + ".exr"))
    rows, weight = extract_stripe(render, p)
    rows_i, weight_i = extract_stripe(ideal, p)
    pw = lookup_positions(pp.position, rows, pp.valid)
    ps = world_to_sensor(pw, T_world_sensor)
    pw_i = lookup_positions(pp.position, rows_i, pp.valid)
    ps_i = world_to_sensor(pw_i, T_world_sensor)
    prof = spec.quantise(points_to_profile(ps, spec, weight, max_gap))
    prof_tri = spec.quantise(points_to_profile(triangulate(rows, camera), spec, weight, max_gap))
    prof_i = points_to_profile(ps_i, spec, weight_i, max_gap)
    # The stripe's pixels are those the extraction weighs (red, above the threshold), not every
    # pixel of a stripe column (the lit background there counted too).
    on_stripe = stripe_intensity(render, p) > p.threshold
    n_stripe = max(int(np.count_nonzero(on_stripe)), 1)
    sat = float(np.count_nonzero(on_stripe & (render[..., 2] >= 255))) / n_stripe
    return FrameProfiles(
        profile=prof,
        profile_tri=prof_tri,
        ideal=prof_i,
        rows=rows,
        rows_ideal=rows_i,
        weight=weight,
        offplane=np.abs(ps[:, 1]),
        saturated=sat,
    )
