"""Speed of the Table I network: batch-1 latency and batched throughput, onnxruntime and torch.

Measures, on one intra-op thread unless ``--threads`` says otherwise:

- onnxruntime, batch 1: the network alone (``run_encoded``) and the full ``predict`` (encoding +
  network + decoding), median and p99 over ``--repeats`` runs after a warm-up;
- torch eager, batch 1 (``torch.set_num_threads``), the network alone, if torch is installed;
- onnxruntime and torch, batch 256: profiles per second (network alone, and full ``predict`` for
  onnxruntime);
- the numpy input encoding alone at batch 1.

Usage::

    python benchmarks/bench_model.py                       # shipped tjoint-v1
    python benchmarks/bench_model.py --model path/to/NAME.onnx --json
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable

import numpy as np


def _times(fn: Callable[[], object], repeats: int, warmup: int) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


def _latency(t: np.ndarray) -> dict[str, float]:
    return {"median_ms": float(np.median(t) * 1e3), "p99_ms": float(np.percentile(t, 99) * 1e3)}


def _profiles(n: int, m: int, rng: np.random.Generator) -> np.ndarray:
    """Plausible groove-like profiles with a few gaps (speed does not depend on the content much)."""
    x = np.linspace(-50, 50, m)
    z = 250 + np.clip(10 - np.abs(x), 0, None) + rng.normal(0, 0.05, (n, m))
    p = np.stack([np.broadcast_to(x, (n, m)), z], axis=2).copy()
    p[:, 300:320] = np.nan
    return p


def run(model_name: str, threads: int, repeats: int, batch: int, m: int) -> dict[str, object]:
    from weldgroove.model.encoding import encode
    from weldgroove.model.runtime import OnnxGrooveModel

    rng = np.random.default_rng(0)
    model = OnnxGrooveModel.load(model_name, intra_op_threads=threads, warmup=50)
    one = _profiles(1, m, rng)
    many = _profiles(batch, m, rng)
    x1, _ = encode(one, model.encoding)
    xb, _ = encode(many, model.encoding)
    res: dict[str, object] = {
        "model": model.card.name,
        "threads": threads,
        "points": m,
        "batch": batch,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
    }
    res["ort_b1_network"] = _latency(_times(lambda: model.run_encoded(x1), repeats, 50))
    res["ort_b1_predict"] = _latency(_times(lambda: model.predict(one), repeats, 50))
    res["encode_b1"] = _latency(_times(lambda: encode(one, model.encoding), repeats, 50))
    nb = max(20, repeats // 100)
    tb = _times(lambda: model.run_encoded(xb), nb, 3)
    res["ort_batch_network_profiles_per_s"] = float(batch / np.median(tb))
    tp = _times(lambda: model.predict(many), nb, 3)
    res["ort_batch_predict_profiles_per_s"] = float(batch / np.median(tp))
    try:
        import torch

        from weldgroove.model.network import GrooveCNN
    except ImportError:
        res["torch"] = None
        return res
    torch.set_num_threads(threads)
    net = GrooveCNN(num_points=len(model.point_names)).eval()
    t1 = torch.from_numpy(x1)
    tbx = torch.from_numpy(xb)
    with torch.inference_mode():
        res["torch_b1_network"] = _latency(_times(lambda: net(t1), repeats, 50))
        tt = _times(lambda: net(tbx), nb, 3)
    res["torch_batch_network_profiles_per_s"] = float(batch / np.median(tt))
    res["torch"] = str(torch.__version__)
    return res


def table(res: dict[str, object]) -> str:
    def lat(key: str) -> str:
        v = res.get(key)
        return (
            f"{v['median_ms']:8.4f} {v['p99_ms']:8.4f}"
            if isinstance(v, dict)
            else "       –        –"
        )

    def thr(key: str) -> str:
        v = res.get(key)
        return f"{v:12,.0f}" if isinstance(v, float) else "           –"

    lines = [
        f"model {res['model']}, {res['threads']} thread(s), {res['points']} points, "
        f"batch {res['batch']}, {res['machine']}, Python {res['python']}",
        f"{'what':<34}{'median ms':>9} {'p99 ms':>8}",
        f"{'onnxruntime batch 1, network':<34}{lat('ort_b1_network')}",
        f"{'onnxruntime batch 1, predict':<34}{lat('ort_b1_predict')}",
        f"{'numpy encoding batch 1':<34}{lat('encode_b1')}",
        f"{'torch eager batch 1, network':<34}{lat('torch_b1_network')}",
        f"{'what':<34}{'profiles/s':>18}",
        f"{'onnxruntime batch, network':<34}      {thr('ort_batch_network_profiles_per_s')}",
        f"{'onnxruntime batch, predict':<34}      {thr('ort_batch_predict_profiles_per_s')}",
        f"{'torch eager batch, network':<34}      {thr('torch_batch_network_profiles_per_s')}",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="tjoint-v1", help="shipped name or path to NAME.onnx")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--points", type=int, default=640)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    a = ap.parse_args()
    res = run(a.model, a.threads, a.repeats, a.batch, a.points)
    print(json.dumps(res, indent=2) if a.json else table(res))


if __name__ == "__main__":
    main()
