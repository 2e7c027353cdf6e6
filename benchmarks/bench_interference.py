"""How much the network call and the correction slow each other down inside ``fx(profile)``.

    python benchmarks/bench_interference.py --data data/tjoint-test.h5 --n 600

Times (thread CPU time, so a descheduled thread does not count; min over alternating rounds of
the per-round medians, µs per profile, batch 1, one thread):

- ``fx``: the whole extractor; ``fx_lookup``: the same with the network replaced by a lookup of
  its outputs; ``network``, ``correction``: each alone, back to back;
- ``rest_after_*``: the profile's work after the network (correction, status, result object)
  right after nothing, after an onnxruntime run, after the encoding, after summing a 1 or 2 MB
  array (a cache sweep of known size);
- ``network_after_*``: the network call after nothing, after the rest, after a 1 or 2 MB sweep.

docs/extractor.md ("Where the interference comes from") quotes one run.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True, help="dataset (.h5) of profiles")
    ap.add_argument("--model", default="tjoint-v1")
    ap.add_argument("--n", type=int, default=600, help="profiles")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()

    from weldgroove import FeatureExtractor
    from weldgroove.correct import correct_corners
    from weldgroove.io.dataset import load_dataset
    from weldgroove.model.encoding import encode

    ds = load_dataset(args.data, indices=np.arange(args.n))
    profiles = [np.ascontiguousarray(p, dtype=np.float64) for p in ds.profiles]
    fx = FeatureExtractor.pretrained(args.model)
    net = fx.model
    init = [net.predict(p[None])[0] for p in profiles]
    enc = [encode(p[None], net.encoding)[0] for p in profiles]

    class Lookup:
        groove_type = net.groove_type
        point_names = net.point_names

        def __init__(self) -> None:
            self.i = 0

        def predict(self, _profiles: np.ndarray) -> np.ndarray:
            out = init[self.i % len(init)][None]
            self.i += 1
            return out

    fl = FeatureExtractor(model=Lookup())
    groove, prm = fx.groove, fx.params
    sweeps = {mb: np.ones(int(mb * 2**20) // 8) for mb in (1, 2)}
    clock = time.thread_time_ns

    def rest(i: int) -> object:
        return fx._finish(profiles[i], init[i], 600, 0.0, 0.0, None)

    def network(i: int) -> object:
        return net.predict(profiles[i][None])

    def timed(f, before=None) -> float:
        ts = []
        for i in range(len(profiles)):
            if before is not None:
                before(i)
            t = clock()
            f(i)
            ts.append(clock() - t)
        return float(np.median(ts)) / 1e3

    cases = {
        "fx": lambda: timed(lambda i: fx(profiles[i])),
        "fx_lookup": lambda: (setattr(fl.model, "i", 0), timed(lambda i: fl(profiles[i])))[1],
        "network": lambda: timed(network),
        "correction": lambda: timed(
            lambda i: correct_corners(profiles[i], init[i], groove, prm.correction)
        ),
        "rest_after_nothing": lambda: timed(rest),
        "rest_after_network": lambda: timed(rest, lambda i: net.run_encoded(enc[i])),
        "rest_after_encoding": lambda: timed(
            rest, lambda i: encode(profiles[i][None], net.encoding)
        ),
        "rest_after_1MB": lambda: timed(rest, lambda i: sweeps[1].sum()),
        "rest_after_2MB": lambda: timed(rest, lambda i: sweeps[2].sum()),
        "network_after_nothing": lambda: timed(network),
        "network_after_rest": lambda: timed(network, rest),
        "network_after_1MB": lambda: timed(network, lambda i: sweeps[1].sum()),
        "network_after_2MB": lambda: timed(network, lambda i: sweeps[2].sum()),
    }
    for i in range(20):
        fx(profiles[i])
    runs: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.rounds):
        for k, f in cases.items():
            runs[k].append(f())
    out = {
        k: {"min_us": round(min(v), 1), "median_us": round(float(np.median(v)), 1)}
        for k, v in runs.items()
    }
    for k, v in out.items():
        print(f"{k:24s} {v['min_us']:7.1f} µs (median of rounds {v['median_us']:.1f})")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
