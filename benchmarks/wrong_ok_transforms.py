"""Wrong answers reported ``ok`` on profiles a cell could see but the simulator does not make.

Every profile of a dataset is transformed — a dropout over a corner, a crop of the view, a
rotation, a scaling, resampling to another column count — together with its truth where the
change is geometric, and extracted one at a time; the table counts the ``ok`` results and those
more than 2 mm and 1 mm off (largest point error against the transformed truth), and the ``ok``
profiles' inner-corner mean. The status rules of 2026-12-13 (docs/extractor.md, "Measured") were
priced with it on the tuning sets (T-joint seeds 77 and 91, V-groove seed 78).

Usage:
    python benchmarks/wrong_ok_transforms.py DATA.h5 [--model tjoint-v1] [--only NAME ...]
        [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable

import numpy as np

from weldgroove import FeatureExtractor
from weldgroove.features import Status
from weldgroove.io.dataset import load_dataset

Transform = Callable[[np.ndarray, np.ndarray, np.random.Generator], tuple[np.ndarray, np.ndarray]]


def _rotate(a: np.ndarray, deg: float, c: np.ndarray) -> np.ndarray:
    t = np.radians(deg)
    r = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return (a - c) @ r.T + c


def resample_columns(p: np.ndarray, m: int) -> np.ndarray:
    """x and z interpolated over the column index to ``m`` columns (NaN where a neighbour is)."""
    t = np.linspace(0, len(p) - 1, m)
    i0 = np.floor(t).astype(int)
    i1 = np.minimum(i0 + 1, len(p) - 1)
    w = (t - i0)[:, None]
    return (1 - w) * p[i0] + w * p[i1]


def _identity(p, f, rng):
    return p, f


def _rotation(deg: float) -> Transform:
    def t(p, f, rng):
        d = deg * rng.choice([-1, 1])
        c = np.nanmean(p, axis=0)
        return _rotate(p, d, c), _rotate(f, d, c)

    return t


def _scaling(s: float) -> Transform:
    def t(p, f, rng):
        c = np.nanmean(p, axis=0)
        return (p - c) * s + c, (f - c) * s + c

    return t


def _crop(frac: float, side: str) -> Transform:
    def t(p, f, rng):
        q = p.copy()
        k = int(frac * len(q))
        if side == "left":
            q[:k] = np.nan
        else:
            q[len(q) - k :] = np.nan
        return q, f

    return t


def _dropout(radius: float, corner: int | None = None) -> Transform:
    def t(p, f, rng):
        k = int(rng.integers(0, len(f))) if corner is None else corner
        q = p.copy()
        q[np.hypot(*(q - f[k]).T) < radius] = np.nan
        return q, f

    return t


def _resample(m: int) -> Transform:
    def t(p, f, rng):
        return resample_columns(p, m), f

    return t


TRANSFORMS: dict[str, Transform] = {
    "identity": _identity,
    "dropout_corner_r2.0": _dropout(2.0),
    "dropout_P2_r2.0": _dropout(2.0, 1),
    "dropout_P3_r2.0": _dropout(2.0, 2),
    "dropout_P4_r2.0": _dropout(2.0, 3),
    "crop_left_20pct": _crop(0.2, "left"),
    "crop_right_20pct": _crop(0.2, "right"),
    "rotate_10deg": _rotation(10.0),
    "scale_0.9": _scaling(0.9),
    "scale_1.1": _scaling(1.1),
    "resample_1280": _resample(1280),
}


def run(data: str, model: str, names: list[str]) -> dict[str, dict]:
    ds = load_dataset(data)
    fx = FeatureExtractor.pretrained(model)
    profiles = np.asarray(ds.profiles, float)
    truth = np.asarray(ds.features, float)
    out = {}
    for name in names:
        transform = TRANSFORMS[name]
        rng = np.random.default_rng(sum(map(ord, name)))  # the same draws for every run
        ok, worst, inner = [], [], []
        for p0, t0 in zip(profiles, truth, strict=True):
            q, g = transform(p0, t0, rng)
            r = fx(q)
            d = np.hypot(*(r.points - g).T)
            ok.append(r.status is Status.OK)
            worst.append(np.nanmax(d) if np.isfinite(d).any() else np.inf)
            inner.append(d[list(fx.groove.inner)].mean())
        ok_a, worst_a, inner_a = np.array(ok), np.array(worst), np.array(inner)
        out[name] = {
            "n": len(ok_a),
            "ok": int(ok_a.sum()),
            "ok_over_2mm": int((ok_a & (worst_a > 2)).sum()),
            "ok_over_1mm": int((ok_a & (worst_a > 1)).sum()),
            "ok_inner_mean_mm": float(inner_a[ok_a].mean()) if ok_a.any() else None,
        }
        row = out[name]
        print(
            f"{name:20s} ok {row['ok']:5d} of {row['n']}  > 2 mm {row['ok_over_2mm']:3d}  "
            f"> 1 mm {row['ok_over_1mm']:3d}  ok inner mean "
            + ("–" if row["ok_inner_mean_mm"] is None else f"{row['ok_inner_mean_mm']:.3f} mm"),
            flush=True,
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="dataset file with ground truth (HDF5, schema v1)")
    ap.add_argument("--model", default=None, help="model (default: the groove type's -v1)")
    ap.add_argument("--only", nargs="+", choices=list(TRANSFORMS), help="these transformations")
    ap.add_argument("--json", help="write the table as JSON")
    a = ap.parse_args()
    model = a.model or f"{load_dataset(a.data, [0]).groove_type}-v1"
    res = run(a.data, model, a.only or list(TRANSFORMS))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"data": a.data, "model": model, "transforms": res}, fh, indent=1)


if __name__ == "__main__":
    main()
