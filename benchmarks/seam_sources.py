"""Why ``weldgroove seam`` fits the ``low_confidence`` profiles too (README, "Limits").

    python benchmarks/seam_sources.py results/demo/joint_scan.h5

Extracts every profile of a joint scan with the shipped model (network + correction) and prints,
for the ``ok`` and the ``low_confidence`` profiles, how far their root centre (P3, the point the
seam path follows) lies from the truth, and how far the leg edge P5 lies from the brace edge P1
(P5 is carried along the brace wall's fitted line, so its error grows with that distance).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="dataset (HDF5 schema v1) of one joint scan, with true points")
    ap.add_argument("--model", default="tjoint-v1", help="shipped model (default tjoint-v1)")
    args = ap.parse_args(argv)

    from weldgroove import FeatureExtractor
    from weldgroove.io.dataset import DatasetError, load_dataset

    try:
        ds = load_dataset(args.data)
    except DatasetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    fx = FeatureExtractor.pretrained(args.model)
    res = fx.batch(np.asarray(ds.profiles, dtype=np.float64))
    pts = np.array([r.points for r in res])
    truth = np.asarray(ds.features, dtype=np.float64)
    status = np.array([r.status.value for r in res])
    p3 = np.linalg.norm(pts[:, 2] - truth[:, 2], axis=1)
    reach = np.linalg.norm(pts[:, 4] - pts[:, 0], axis=1)
    print(f"{args.data}: {len(res)} profiles")
    for s in ("ok", "low_confidence"):
        m = status == s
        if m.any():
            print(
                f"{s:15s} {int(m.sum()):4d} profiles: root centre P3 error median "
                f"{np.median(p3[m]):.3f} mm, p95 {np.percentile(p3[m], 95):.3f} mm; "
                f"|P1-P5| up to {reach[m].max():.0f} mm"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
