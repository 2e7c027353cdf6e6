"""What resampling z onto a uniform x grid does to the extractor (README, "Using it").

    python benchmarks/resample_check.py results/demo/joint_scan.h5 [--pitch 0.12]

Some scanner software exports profiles as z on a uniform x grid centred on the optical axis
instead of the scanner's own columns. This script makes such a file from a dataset: each
profile's valid points are interpolated linearly onto the grid (a grid point between two points
farther apart than three median point spacings, a dropout, stays invalid), written as a wide CSV,
read back with ``read_profiles(..., x_pitch=pitch)`` as ``weldgroove extract --x-pitch`` would,
and extracted with the shipped model. It prints the statuses and inner-corner errors against the
dataset's truth for the original profiles and the resampled ones.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np


def resample(profile: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """z of one (M, 2) profile on the x ``grid`` (NaN outside its valid runs)."""
    ok = np.isfinite(profile).all(axis=1)
    p = profile[ok]
    p = p[np.argsort(p[:, 0], kind="stable")]
    z = np.full(len(grid), np.nan)
    if len(p) < 2:
        return z
    step = np.diff(p[:, 0])
    gap = 3.0 * float(np.median(step[step > 0])) if np.any(step > 0) else 0.0
    j = np.searchsorted(p[:, 0], grid)
    inside = (j > 0) & (j < len(p))
    jj = np.clip(j, 1, len(p) - 1)
    x0, x1 = p[jj - 1, 0], p[jj, 0]
    inside &= (x1 - x0) <= gap
    t = np.divide(grid - x0, x1 - x0, out=np.zeros(len(grid)), where=x1 > x0)
    z[inside] = (p[jj - 1, 1] + t * (p[jj, 1] - p[jj - 1, 1]))[inside]
    return z


def _summary(name: str, results, truth: np.ndarray, inner) -> str:
    pts = np.array([r.points for r in results])
    err = np.linalg.norm(pts - truth, axis=2)[:, list(inner)]
    st = np.array([r.status.value for r in results])
    ok = st == "ok"
    counts = ", ".join(f"{s} {int((st == s).sum())}" for s in dict.fromkeys(st))
    wrong = int((ok & (np.nanmax(np.linalg.norm(pts - truth, axis=2), axis=1) > 2.0)).sum())
    return (
        f"{name}: {100 * ok.mean():.1f} % ok ({counts}); inner mean {np.nanmean(err):.3f} mm, "
        f"on the ok ones {np.nanmean(err[ok]) if ok.any() else float('nan'):.3f} mm; "
        f"wrong ok {wrong}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="dataset (HDF5 schema v1) with true feature points")
    ap.add_argument("--pitch", type=float, default=0.12, help="grid pitch, mm (default 0.12)")
    ap.add_argument("--model", default="tjoint-v1", help="shipped model (default tjoint-v1)")
    args = ap.parse_args(argv)
    if not args.pitch > 0:
        print(f"error: --pitch must be positive, got {args.pitch}", file=sys.stderr)
        return 2

    from weldgroove import FeatureExtractor
    from weldgroove.grooves import get_groove
    from weldgroove.io.dataset import DatasetError, load_dataset
    from weldgroove.io.profiles import read_profiles

    try:
        ds = load_dataset(args.data)
    except DatasetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    truth = np.asarray(ds.features, dtype=np.float64)
    profiles = np.asarray(ds.profiles, dtype=np.float64)
    half = int(np.ceil(np.nanmax(np.abs(profiles[..., 0])) / args.pitch))
    grid = np.arange(-half, half + 1) * args.pitch
    z = np.array([resample(p, grid) for p in profiles])
    fx = FeatureExtractor.pretrained(args.model)
    inner = get_groove(ds.groove_type).inner
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "resampled.csv"
        np.savetxt(f, z, delimiter=",", fmt="%.4f")  # NaN is written as "nan": an invalid point
        ps = read_profiles(f, x_pitch=args.pitch)
    print(
        f"{args.data}: {len(profiles)} profiles of {profiles.shape[1]} columns; resampled onto "
        f"{len(grid)} x values {args.pitch} mm apart"
    )
    print(_summary("scanner columns", fx.batch(profiles), truth, inner))
    print(_summary(f"resampled {args.pitch} mm", fx.batch(ps.profiles), truth, inner))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
