"""Blender backend speed: seconds per frame (photoreal + ideal render) and stripe extraction time.

    python benchmarks/bench_render.py                       # T-joint, 640x480, 16 spp, 5 frames
    python benchmarks/bench_render.py --scene prism         # the V-groove prism of the tests
    python benchmarks/bench_render.py --frames 3 --samples 4 --resolution 160x120

Renders T-joint poses of the simulator's ``test`` distribution (the scenes of ``weldgroove render``)
or the V-groove prism (``simulate/blender/prism.py``), then times ``weldgroove.stripe.extract_stripe``
and the whole files → profiles step on the rendered images.
Needs the ``blender`` extra. Prints medians; compare numbers only from the same machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.blender.camera import scanner_camera
from weldgroove.simulate.blender.frames import profiles_from_files
from weldgroove.simulate.blender.job import RenderSettings, make_job
from weldgroove.simulate.blender.looks import sample_look_for_materials, sample_scene_look
from weldgroove.simulate.blender.pool import Frame, WorkerPool
from weldgroove.simulate.blender.prism import looking_down, vgroove_prism
from weldgroove.stripe import extract_stripe


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--resolution", default="640x480")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument(
        "--threads", type=int, default=0, help="Cycles threads per worker (0: cores / workers)"
    )
    ap.add_argument("--stripe-runs", type=int, default=200)
    ap.add_argument("--scene", choices=("tjoint", "prism"), default="tjoint")
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.lower().split("x"))
    threads = args.threads or max(1, (os.cpu_count() or 1) // args.workers)
    cv2.setNumThreads(1)

    spec = ScannerSpec()
    rs = RenderSettings(width=w, height=h, samples=args.samples, threads=threads)
    cam = scanner_camera(spec, w, h)
    with tempfile.TemporaryDirectory() as tmp:
        if args.scene == "prism":
            prism = vgroove_prism()
            look = sample_scene_look(prism.surface_kinds, np.random.default_rng(0), seed=0)
            job = make_job(
                prism.vertices, prism.faces, prism.face_surface, prism.lay, look, spec, rs
            )
            scene = str(job.save(Path(tmp) / "scene.npz"))
            poses = [looking_down(y=float(y)) for y in np.linspace(-20, 20, args.frames)]
            frames = [Frame(i, scene, T, f"{tmp}/f{i:03d}", i) for i, T in enumerate(poses)]
        else:
            from weldgroove.simulate.blender.render import build_plan_scene, plans_from_config
            from weldgroove.simulate.config import load_config

            plan = plans_from_config(
                load_config("test", overrides={"poses_per_scene": args.frames}), args.frames, 0
            )[0]
            sc = build_plan_scene(plan)
            look = sample_look_for_materials(
                sc.surface_names, sc.materials, np.random.default_rng(0)
            )
            job = make_job(sc.vertices, sc.faces, sc.face_surface, sc.face_lay, look, spec, rs)
            scene = str(job.save(Path(tmp) / "scene.npz"))
            frames = [Frame(i, scene, T, f"{tmp}/f{i:03d}", i) for i, T in enumerate(plan.poses)]
        t0 = time.perf_counter()
        with WorkerPool(args.workers, Path(tmp) / "logs") as pool:
            res = sorted(pool.render(frames), key=lambda r: r.frame.index)
        total = time.perf_counter() - t0
        bad = [r for r in res if not r.ok]
        if bad:
            raise SystemExit(f"{len(bad)} frames failed: {bad[0].error}")
        # the first frame of a worker also builds the scene and starts Cycles: report warm frames
        warm = res[args.workers :] or res
        rend = [r.timings["render_s"] for r in warm]
        ideal = [r.timings["ideal_s"] for r in warm]
        wall = [r.timings["wall_s"] for r in warm]
        img = cv2.imread(f"{tmp}/f000_render.png", cv2.IMREAD_COLOR)
        ts = []
        for _ in range(args.stripe_runs):
            t = time.perf_counter()
            extract_stripe(img)
            ts.append(time.perf_counter() - t)
        tp = []
        for r in res:
            t = time.perf_counter()
            profiles_from_files(r.frame.prefix, r.frame.pose, spec, cam)
            tp.append(time.perf_counter() - t)

    print(
        f"Blender, {args.scene} scene, {w}x{h}, {args.samples} spp, ideal {rs.ideal_samples} spp, {args.workers} worker(s) x {threads} Cycles threads, {args.frames} frames"
    )
    print(f"  photoreal render   median {statistics.median(rend):6.2f} s/frame")
    print(f"  ideal render       median {statistics.median(ideal):6.2f} s/frame")
    print(
        f"  frame in worker    median {statistics.median(wall):6.2f} s/frame (render + ideal + file writes)"
    )
    print(
        f"  throughput         {total / args.frames:6.2f} s/frame over the run, first-frame start-up included"
    )
    print(
        f"  extract_stripe     median {1e3 * statistics.median(ts):6.2f} ms/image ({args.stripe_runs} runs, 1 OpenCV thread)"
    )
    print(
        f"  files -> profiles  median {1e3 * statistics.median(tp):6.2f} ms/frame (PNG+EXR read, 2 stripes, lookup, resampling)"
    )


if __name__ == "__main__":
    main()
