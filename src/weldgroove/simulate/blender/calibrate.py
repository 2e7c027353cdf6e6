"""Calibrate the fast backend against Blender: same scenes, same poses, compare the statistics.

Two steps, so that the slow one can run in the background and be resumed::

    python -m weldgroove.simulate.blender.calibrate render --n 240 --out DIR \\
        --samples 8 --resolution 640x480 --workers 2 --seed 0
    python -m weldgroove.simulate.blender.calibrate compare DIR [--figure docs/figures/calibration.png]
    python -m weldgroove.simulate.blender.calibrate reextract DIR --mode all   # plain grey-gravity
    python -m weldgroove.simulate.blender.calibrate export DIR   # datasets for `weldgroove evaluate`

``render`` samples scenes and poses (``render.sample_plans``), renders them and stores each frame's
profiles in ``DIR/frames/`` as soon as it is done (a rerun skips finished frames); the plans are in
``DIR/plans.json``. ``compare`` rebuilds every scene, runs the fast backend
(``weldgroove.simulate.noise.render_profiles``) on the same poses and compares, against the
ray-cast ideal of the same mesh:

- invalid fraction: NaN columns among those where the ideal profile is valid;
- ghost fraction: valid points farther than ``ghost_mm`` from the ideal profile (any reflection
  artefact: ghosts, spikes, glow-displaced centres);
- stripe-centre error: median |error| of the other (non-ghost) points, per surface, mm;
- bias near corners: the median signed error, along the ideal profile's normal, of the points
  within ``corner_mm`` of each ground-truth feature point, mm.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ...sensor import ScannerSpec
from .job import RenderSettings

__all__ = [
    "compare",
    "export",
    "frame_stats",
    "load_frames",
    "main",
    "reextract",
    "render",
    "render_figure",
]


def _plans_to_json(plans) -> list[dict]:
    return [
        {
            "index": p.index,
            "joint": asdict(p.joint),
            "prep": asdict(p.prep),
            "phi_center": p.phi_center,
            "poses": np.asarray(p.poses).tolist(),
            "meta": {k: np.asarray(v).tolist() for k, v in p.meta.items()},
            "seed": p.seed,
            "half_length": p.half_length,
        }
        for p in plans
    ]


def _plans_from_json(items: list[dict]):
    from ...geometry.tjoint import GroovePrep, TJointSpec
    from .render import ScenePlan

    return [
        ScenePlan(
            index=d["index"],
            joint=TJointSpec(**d["joint"]),
            prep=GroovePrep(**d["prep"]),
            phi_center=d["phi_center"],
            poses=np.array(d["poses"]),
            meta={k: np.array(v) for k, v in d["meta"].items()},
            seed=d["seed"],
            half_length=d["half_length"],
        )
        for d in items
    ]


def render(
    n: int,
    out: Path,
    samples: int,
    width: int,
    height: int,
    workers: int,
    seed: int,
    threads: int,
    nice: int = 10,
) -> None:
    """Render ``n`` poses into ``out`` (resumable; see the module docstring)."""
    from .render import render_plans, sample_plans

    spec = ScannerSpec()
    out.mkdir(parents=True, exist_ok=True)
    (out / "frames").mkdir(exist_ok=True)
    plans_path = out / "plans.json"
    settings = RenderSettings(width=width, height=height, samples=samples, threads=threads)
    from .camera import scanner_camera

    cam = scanner_camera(spec, width, height)
    camera = {"K": cam.K.tolist(), "R": cam.R.tolist(), "center": cam.center.tolist()}
    run = {"n": n, "seed": seed, "width": width, "height": height, "samples": samples}
    run_path = out / "run.json"
    if plans_path.exists():
        # Resuming: only the run that made the folder (frames of two cameras would be mixed).
        had = json.loads(run_path.read_text()) if run_path.exists() else None
        if had is not None and had != run:
            raise SystemExit(
                f"{out} holds a run with {had}; resume it with those arguments or use another folder"
            )
        plans = _plans_from_json(json.loads(plans_path.read_text()))
    else:
        plans = sample_plans(n, np.random.default_rng(seed), spec)
        plans_path.write_text(json.dumps(_plans_to_json(plans)))
    run_path.write_text(json.dumps(run))
    (out / "settings.json").write_text(json.dumps({**asdict(settings), "camera": camera}))
    todo = []
    for p in plans:
        done = all(
            (out / "frames" / f"s{p.index:05d}_p{j:02d}.npz").exists() for j in range(len(p.poses))
        )
        if not done:
            todo.append(p)
    n_todo = sum(len(p.poses) for p in todo)
    print(
        f"{len(plans)} scenes, {n_todo} frames to render at {width}x{height}, {samples} spp",
        flush=True,
    )
    t0 = time.time()
    k = 0
    for fr in render_plans(
        todo, spec, settings, workers, out / "work", keep_images=True, nice=nice
    ):
        k += 1
        name = f"s{fr.plan.index:05d}_p{fr.pose_index:02d}"
        if fr.profiles is None:
            print(f"[{k}/{n_todo}] {name} FAILED: {fr.error}", flush=True)
            continue
        pr = fr.profiles
        np.savez(
            out / "frames" / f"{name}.npz",
            profile=pr.profile,
            profile_tri=pr.profile_tri,
            ideal=pr.ideal,
            rows=pr.rows,
            rows_ideal=pr.rows_ideal,
            weight=pr.weight,
            offplane=pr.offplane,
            saturated=pr.saturated,
            ground_truth=fr.ground_truth,
            pose=fr.plan.poses[fr.pose_index],
            timings=json.dumps(fr.timings),
        )
        el = time.time() - t0
        print(
            f"[{k}/{n_todo}] {name} render {fr.timings.get('render_s', 0):.1f}s ideal "
            f"{fr.timings.get('ideal_s', 0):.1f}s elapsed {el / 60:.1f} min, "
            f"eta {el / k * (n_todo - k) / 60:.1f} min",
            flush=True,
        )


def reextract(out: Path, mode: str = "all") -> int:
    """Extract the kept images again with ``StripeParams(mode=mode)``; store the profiles as
    ``profile_<mode>`` and ``profile_tri_<mode>`` in each frame file. Returns the frames updated."""
    from ...stripe import PinholeCamera, StripeParams
    from .camera import scanner_camera
    from .frames import profiles_from_files

    spec = ScannerSpec()
    st = json.loads((out / "settings.json").read_text())
    cam = scanner_camera(spec, st["width"], st["height"])
    if "camera" in st:  # the camera the frames were rendered with
        c = st["camera"]
        cam = PinholeCamera(
            np.array(c["K"]), np.array(c["R"]), np.array(c["center"]), st["width"], st["height"]
        )
    n = 0
    for f in sorted((out / "frames").glob("s*_p*.npz")):
        with np.load(f) as z:
            data = {k: z[k] for k in z.files}
        prefix = out / "work" / f.stem
        if not Path(str(prefix) + ".exr").exists():
            continue
        fp = profiles_from_files(prefix, data["pose"], spec, cam, StripeParams(mode=mode))
        data[f"profile_{mode}"] = fp.profile
        data[f"profile_tri_{mode}"] = fp.profile_tri
        np.savez(f, **data)
        n += 1
    return n


def load_frames(out: Path) -> tuple[list, dict[tuple[int, int], dict]]:
    """The plans and the stored frames of a calibration directory."""
    plans = _plans_from_json(json.loads((out / "plans.json").read_text()))
    frames = {}
    for f in sorted((out / "frames").glob("s*_p*.npz")):
        s, p = f.stem[1:].split("_p")
        with np.load(f) as z:
            frames[(int(s), int(p))] = {k: z[k] for k in z.files}
    return plans, frames


def _scene_of(out: Path, plan):
    """The plan's scene, with the exact mesh that was rendered when its job file is still there."""
    from dataclasses import replace

    from .render import build_plan_scene

    scene = build_plan_scene(plan)
    job = out / "work" / f"scene_{plan.index:05d}.npz"
    if job.exists():
        with np.load(job) as z:
            scene = replace(
                scene,
                vertices=z["vertices"].astype(np.float64),
                faces=z["faces"].astype(np.int64),
                face_surface=z["face_surface"].astype(np.int64),
                face_lay=z["lay"].astype(np.float64),
            )
    return scene


def _normals(ideal: np.ndarray) -> np.ndarray:
    """Unit normals (M, 2) of a profile polyline by central differences (NaN at gaps)."""
    d = np.gradient(ideal, axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def frame_stats(
    raw: np.ndarray,
    ideal: np.ndarray,
    surface: np.ndarray,
    gt: np.ndarray,
    n_surfaces: int,
    ghost_mm: float = 0.5,
    corner_mm: float = 1.0,
    far_mm: float = 2.0,
) -> dict[str, np.ndarray]:
    """Per-frame comparison of a raw profile with the ray-cast ideal.

    Parameters
    ----------
    raw, ideal : ndarray, shape (M, 2)
    surface : ndarray of int, shape (M,)
        Surface id of each column's ideal hit (−1 for none).
    gt : ndarray, shape (K, 2)
        Ground-truth feature points.
    n_surfaces : int
    ghost_mm, corner_mm, far_mm : float
        Thresholds, mm: a valid point farther than ``ghost_mm`` from the ideal is a ghost (``far``
        beyond ``far_mm``: mirror ghosts and spikes rather than glow-shifted centres); the corner
        bias uses the points within ``corner_mm`` of a feature point.

    Returns
    -------
    dict
        ``n_ideal``, ``n_invalid``, ``n_ghost``, ``n_far``, ``n_valid``, ``abs_err`` per surface
        (list of arrays of the non-ghost |error|), ``off_surface`` / ``valid_surface`` (ghost and
        valid counts per surface), ``corner_err`` (K arrays of signed normal errors, + = away from
        the sensor).
    """
    ok_i = np.all(np.isfinite(ideal), axis=1)
    ok_r = np.all(np.isfinite(raw), axis=1)
    err = np.linalg.norm(raw - ideal, axis=1)
    both = ok_i & ok_r
    ghost = both & (err > ghost_mm)
    good = both & ~ghost
    n = _normals(ideal)
    signed = np.sum((raw - ideal) * n, axis=1)
    abs_err = [err[good & (surface == s)] for s in range(n_surfaces)]
    off_surf = [int((ghost & (surface == s)).sum()) for s in range(n_surfaces)]
    valid_surf = [int((both & (surface == s)).sum()) for s in range(n_surfaces)]
    corner = []
    for g in gt:
        if not np.all(np.isfinite(g)):
            corner.append(np.zeros(0))
            continue
        near = good & (np.linalg.norm(ideal - g, axis=1) < corner_mm) & np.isfinite(signed)
        corner.append(signed[near])
    return {
        "n_ideal": int(ok_i.sum()),
        "n_invalid": int((ok_i & ~ok_r).sum()),
        "n_ghost": int(ghost.sum()),
        "n_far": int((both & (err > far_mm)).sum()),
        "n_valid": int(both.sum()),
        "abs_err": abs_err,
        "off_surface": off_surf,
        "valid_surface": valid_surf,
        "corner_err": corner,
    }


def _aggregate(stats: list[dict], n_surfaces: int, k: int) -> dict:
    n_ideal = sum(s["n_ideal"] for s in stats)
    n_valid = sum(s["n_valid"] for s in stats)
    surf = [np.concatenate([s["abs_err"][i] for s in stats]) for i in range(n_surfaces)]
    corner = [np.concatenate([s["corner_err"][i] for s in stats]) for i in range(k)]
    ghost_frames = np.mean([s["n_ghost"] > 0 for s in stats])
    return {
        "invalid_fraction": sum(s["n_invalid"] for s in stats) / max(n_ideal, 1),
        "ghost_fraction": sum(s["n_ghost"] for s in stats) / max(n_valid, 1),
        "far_fraction": sum(s["n_far"] for s in stats) / max(n_valid, 1),
        "frames_with_ghosts": float(ghost_frames),
        "off_by_surface": [
            sum(s["off_surface"][i] for s in stats)
            / max(sum(s["valid_surface"][i] for s in stats), 1)
            for i in range(n_surfaces)
        ],
        "median_abs_err": [float(np.median(a)) if a.size else float("nan") for a in surf],
        "p95_abs_err": [float(np.percentile(a, 95)) if a.size else float("nan") for a in surf],
        "corner_bias": [float(np.median(c)) if c.size else float("nan") for c in corner],
        "corner_n": [int(c.size) for c in corner],
    }


def compare(out: Path, configs: dict[str, dict] | None = None, seed: int = 0) -> dict:
    """Compare the Blender frames in ``out`` with the fast backend on the same poses.

    Parameters
    ----------
    out : Path
        Calibration directory (after ``render``).
    configs : dict of str to dict, optional
        Fast-backend variants to evaluate: name → ``ReflectionConfig`` overrides (default: only
        the defaults, as ``"fast"``).
    seed : int
        Seed of the fast backend's noise.

    Returns
    -------
    dict
        ``{"surfaces": names, "points": names, "n_frames": N, "rows": {name: aggregate}}`` with a
        row per Blender route (``blender_exr``, ``blender_tri``, ``blender_ideal``) and per fast
        variant; also ``per_frame`` raw data for the figure.
    """
    from ..noise import ReflectionConfig, render_profiles
    from ..raycast import SceneCaster, cast_fan, ideal_profiles

    spec = ScannerSpec()
    configs = configs or {"fast": {}}
    plans, frames = load_frames(out)
    rng = np.random.default_rng(seed)
    rows: dict[str, list[dict]] = {
        "blender_exr": [],
        "blender_tri": [],
        "blender_ideal": [],
        **{k: [] for k in configs},
    }
    examples = []
    surfaces = None
    for plan in plans:
        idx = [j for j in range(len(plan.poses)) if (plan.index, j) in frames]
        if not idx:
            continue
        scene = _scene_of(out, plan)
        surfaces = scene.surface_names
        caster = SceneCaster(scene)
        T = plan.poses[idx]
        hits = cast_fan(caster, spec, T)
        ideal = ideal_profiles(hits)
        fast = {
            name: render_profiles(caster, spec, T, ReflectionConfig(**over), rng).raw
            for name, over in configs.items()
        }
        for a, j in enumerate(idx):
            fr = frames[(plan.index, j)]
            gt = fr["ground_truth"]
            surf = hits.surface[a]
            ns = len(surfaces)
            rows["blender_exr"].append(frame_stats(fr["profile"], ideal[a], surf, gt, ns))
            rows["blender_tri"].append(frame_stats(fr["profile_tri"], ideal[a], surf, gt, ns))
            rows["blender_ideal"].append(frame_stats(fr["ideal"], ideal[a], surf, gt, ns))
            for key in ("profile_all", "profile_tri_all"):
                if key in fr:
                    name = "blender_exr_all" if key == "profile_all" else "blender_tri_all"
                    rows.setdefault(name, []).append(frame_stats(fr[key], ideal[a], surf, gt, ns))
            for name in configs:
                rows[name].append(frame_stats(fast[name][a], ideal[a], surf, gt, ns))
            if len(examples) < 6:
                examples.append(
                    {
                        "ideal": ideal[a],
                        "exr": fr["profile"],
                        "tri": fr["profile_tri"],
                        "fast": fast[next(iter(configs))][a],
                        "gt": gt,
                        "name": f"s{plan.index:05d}_p{j:02d}",
                    }
                )
    k = 5
    agg = {name: _aggregate(st, len(surfaces or ()), k) for name, st in rows.items() if st}
    return {
        "surfaces": list(surfaces or ()),
        "n_frames": len(rows["blender_exr"]),
        "rows": agg,
        "examples": examples,
    }


def export(out: Path, seed: int = 0, fast_variants: dict[str, dict] | None = None) -> list[Path]:
    """Write the calibration frames as dataset files (schema v1) for ``weldgroove evaluate``.

    ``DIR/blender_exr.h5`` (the paper's route), ``DIR/blender_tri.h5`` (triangulated) and
    ``DIR/fast.h5`` (the fast backend's default model on the same poses and scenes). All three hold
    the same poses, ground truth and meta; ``ideal`` is the Blender ideal-image profile for the
    Blender files and the ray-cast ideal for the fast one; ``features_derivative`` are the
    second-derivative labels of each file's ``ideal``. ``fast_variants`` (name → ReflectionConfig
    overrides) add ``DIR/fast_<name>.h5`` files.
    """
    from ... import __version__
    from ...grooves import get_groove
    from ...io.dataset import DatasetWriter
    from ...labels import derivative_corners
    from ..noise import ReflectionConfig, render_profiles
    from ..raycast import SceneCaster

    spec = ScannerSpec()
    plans, frames = load_frames(out)
    rng = np.random.default_rng(seed)
    variants = {"fast": {}, **{f"fast_{k}": v for k, v in (fast_variants or {}).items()}}
    cols: dict[str, list] = {
        k: [] for k in ("exr", "tri", "bl_ideal", "fast_ideal", "gt", "pose", *variants)
    }
    meta: dict[str, list] = {}
    for plan in plans:
        idx = [j for j in range(len(plan.poses)) if (plan.index, j) in frames]
        if not idx:
            continue
        scene = _scene_of(out, plan)
        caster = SceneCaster(scene)
        sims = {
            name: render_profiles(caster, spec, plan.poses[idx], ReflectionConfig(**over), rng)
            for name, over in variants.items()
        }
        for a, j in enumerate(idx):
            fr = frames[(plan.index, j)]
            cols["exr"].append(fr["profile"])
            cols["tri"].append(fr["profile_tri"])
            cols["bl_ideal"].append(fr["ideal"])
            for name, sim in sims.items():
                cols[name].append(sim.raw[a])
            cols["fast_ideal"].append(sims["fast"].ideal[a])
            cols["gt"].append(fr["ground_truth"])
            cols["pose"].append(plan.poses[j])
            for k, v in plan.meta.items():
                meta.setdefault(k, []).append(v[j])
            meta.setdefault("joint_id", []).append(plan.index)
            meta.setdefault("seed", []).append(plan.seed + 7919 * j)
    groove = get_groove("tjoint")
    settings = json.loads((out / "settings.json").read_text())
    written = []
    routes = [
        ("blender_exr", "exr", "bl_ideal", "blender"),
        ("blender_tri", "tri", "bl_ideal", "blender"),
    ]
    routes += [(name, name, "fast_ideal", "raycast") for name in variants]
    for name, raw_key, ideal_key, backend in routes:
        ideal = np.stack(cols[ideal_key])
        m = {k: np.asarray(v) for k, v in meta.items()}
        m["backend"] = np.array([backend] * len(ideal))
        cfg = {
            "calibration_dir": str(out),
            "route": name,
            "render": settings,
            "version": __version__,
        }
        path = out / f"{name}.h5"
        with DatasetWriter(path, "tjoint", groove.point_names, spec, cfg) as w:
            w.append(
                profiles=np.stack(cols[raw_key]),
                ideal=ideal,
                features=np.stack(cols["gt"]),
                features_derivative=np.stack([derivative_corners(p, "tjoint") for p in ideal]),
                pose=np.stack(cols["pose"]),
                meta=m,
            )
        written.append(path)
    return written


def _table(res: dict, point_names: tuple[str, ...]) -> str:
    surf = res["surfaces"]
    head = (
        "| profiles | invalid | off > 0.5 mm | off > 2 mm | frames w/ off pts | "
        + " | ".join(f"median err {s}" for s in surf)
        + " | "
        + " | ".join(f"bias {p}" for p in point_names)
        + " |"
    )
    lines = [head, "|" + "---|" * (5 + len(surf) + len(point_names))]
    for name, r in res["rows"].items():
        lines.append(
            f"| {name} | {100 * r['invalid_fraction']:.1f} % | {100 * r['ghost_fraction']:.2f} % | "
            f"{100 * r['far_fraction']:.2f} % | "
            f"{100 * r['frames_with_ghosts']:.0f} % | "
            + " | ".join(f"{v:.3f}" for v in r["median_abs_err"])
            + " | "
            + " | ".join(f"{v:+.3f}" for v in r["corner_bias"])
            + " |"
        )
    return "\n".join(lines)


def _figure(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex = res["examples"][:3]
    rows = res["rows"]
    fig, axes = plt.subplots(2, max(len(ex), 2), figsize=(4.2 * max(len(ex), 2), 7.5))
    for ax, e in zip(axes[0], ex, strict=False):
        ax.plot(
            e["ideal"][:, 0], e["ideal"][:, 1], "-", color="0.6", lw=2.5, label="ray-cast ideal"
        )
        ax.plot(
            e["fast"][:, 0], e["fast"][:, 1], ".", ms=2.5, color="tab:blue", label="fast backend"
        )
        ax.plot(
            e["tri"][:, 0],
            e["tri"][:, 1],
            ".",
            ms=2.5,
            color="tab:red",
            label="Blender, triangulated",
        )
        ax.plot(e["exr"][:, 0], e["exr"][:, 1], ".", ms=1.5, color="k", label="Blender, EXR")
        ax.plot(e["gt"][:, 0], e["gt"][:, 1], "x", color="tab:green", ms=7, label="ground truth")
        g = e["gt"][np.all(np.isfinite(e["gt"]), axis=1)]
        if len(g):
            c = g.mean(axis=0)
            ax.set_xlim(c[0] - 20, c[0] + 20)
            ax.set_ylim(c[1] + 15, c[1] - 15)
        ax.set_aspect("equal")
        ax.set_title(e["name"], fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
    axes[0][0].legend(fontsize=7, loc="lower left")
    # the bars: the Blender routes and the fast-backend variants, not the re-extractions
    names = [n for n in rows if not n.endswith("_all") and n != "blender_ideal"]
    x = np.arange(len(names))
    ax = axes[1][0]
    ax.bar(x - 0.2, [100 * rows[n]["invalid_fraction"] for n in names], 0.4, label="invalid %")
    ax.bar(x + 0.2, [100 * rows[n]["ghost_fraction"] for n in names], 0.4, label="off > 0.5 mm %")
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.legend(fontsize=8)
    ax.set_title(f"{res['n_frames']} poses, same scenes", fontsize=9)
    ax = axes[1][1]
    surf = res["surfaces"]
    w = 0.8 / len(names)
    for i, n in enumerate(names):
        ax.bar(np.arange(len(surf)) + i * w, rows[n]["median_abs_err"], w, label=n)
    ax.set_xticks(np.arange(len(surf)) + 0.4 - w / 2, surf, fontsize=8)
    ax.set_ylabel("median |error| of the other points (mm)")
    ax.legend(fontsize=7)
    if len(axes[1]) > 2:
        ax = axes[1][2]
        for i, n in enumerate(names):
            ax.bar(
                np.arange(len(surf)) + i * w,
                [100 * v for v in rows[n]["off_by_surface"]],
                w,
                label=n,
            )
        ax.set_xticks(np.arange(len(surf)) + 0.4 - w / 2, surf, fontsize=8)
        ax.set_ylabel("points off > 0.5 mm (%)")
        ax.legend(fontsize=7)
    for ax in axes[1][3:]:
        ax.axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def render_figure(out: Path, name: str, path: Path) -> None:
    """One calibration frame: the photoreal render, a close-up with both stripe centres, the ideal.

    Parameters
    ----------
    out : Path
        Calibration directory (the frame's images must have been kept, as ``render`` does).
    name : str
        Frame name, ``s<scene>_p<pose>``.
    path : Path
        PNG to write.
    """
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prefix = out / "work" / name
    img = cv2.imread(str(prefix) + "_render.png", cv2.IMREAD_COLOR)
    ideal = cv2.imread(str(prefix) + "_ideal.png", cv2.IMREAD_UNCHANGED)
    if img is None or ideal is None:
        raise FileNotFoundError(f"{prefix}_render.png / _ideal.png: not found (images not kept?)")
    with np.load(out / "frames" / f"{name}.npz") as z:
        rows, rows_i = z["rows"], z["rows_ideal"]
    ok = np.isfinite(rows_i)
    cols = np.nonzero(ok)[0]
    # close-up around the groove: the columns where the two centres differ most
    diff = np.nan_to_num(np.abs(rows - rows_i), nan=0.0)
    c0 = int(np.argmax(np.convolve(diff, np.ones(41), "same")))
    c0 = int(np.clip(c0, 60, img.shape[1] - 60))
    r0 = int(np.nanmedian(rows_i[max(c0 - 40, 0) : c0 + 40]))
    r0 = int(np.clip(r0, 45, img.shape[0] - 45))
    fig, ax = plt.subplots(
        1, 3, figsize=(13, 3.6), gridspec_kw={"width_ratios": [1.33, 1.33, 1.33]}
    )
    ax[0].imshow(img[..., ::-1])
    ax[0].add_patch(plt.Rectangle((c0 - 60, r0 - 45), 120, 90, fill=False, ec="w", lw=0.8))
    ax[0].set_title("photoreal render (16 spp)", fontsize=9)
    crop = img[r0 - 45 : r0 + 45, c0 - 60 : c0 + 60, ::-1]
    ax[1].imshow(crop, extent=(c0 - 60.5, c0 + 59.5, r0 + 44.5, r0 - 45.5))
    ax[1].plot(cols, rows_i[cols], "-", color="yellow", lw=0.8, label="ideal image centre")
    ax[1].plot(
        np.arange(len(rows)), rows, ".", color="cyan", ms=1.5, label="render centre (peak GGM)"
    )
    ax[1].set_xlim(c0 - 60.5, c0 + 59.5)
    ax[1].set_ylim(r0 + 44.5, r0 - 45.5)
    ax[1].legend(fontsize=7, loc="lower right")
    ax[1].set_title("close-up: bead and bevel, inter-reflection glow", fontsize=9)
    ax[2].imshow(ideal, cmap="gray")
    ax[2].set_title("ideal render (white diffuse, no ambient, direct light)", fontsize=9)
    for a in ax:
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(name, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m weldgroove.simulate.blender.calibrate")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render", help="render the calibration poses (resumable)")
    r.add_argument("--n", type=int, default=240)
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--samples", type=int, default=16)
    r.add_argument("--resolution", default="640x480")
    r.add_argument("--workers", type=int, default=2)
    r.add_argument("--threads", type=int, default=1, help="Cycles threads per worker")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--nice", type=int, default=10)
    c = sub.add_parser("compare", help="compare with the fast backend")
    c.add_argument("out", type=Path)
    c.add_argument("--figure", type=Path, default=None)
    c.add_argument("--render-figure", type=Path, default=None, help="PNG of one frame's images")
    c.add_argument("--frame", default="s00000_p01", help="frame of --render-figure")
    c.add_argument("--json", type=Path, default=None)
    c.add_argument(
        "--variant",
        action="append",
        default=[],
        help="fast-backend variant: NAME=JSON overrides, e.g. glossy='{\"ghost_gain\": 2.0}'",
    )
    c.add_argument("--seed", type=int, default=0)
    x = sub.add_parser("reextract", help="extract the kept images again with another GGM mode")
    x.add_argument("out", type=Path)
    x.add_argument("--mode", choices=("all", "peak"), default="all")
    e = sub.add_parser("export", help="write the frames as dataset files for weldgroove evaluate")
    e.add_argument("out", type=Path)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--variant", action="append", default=[], help="NAME=JSON: also fast_NAME.h5")
    a = ap.parse_args(argv)
    if a.cmd == "reextract":
        print(f"{reextract(a.out, a.mode)} frames re-extracted with mode={a.mode}")
        return 0
    if a.cmd == "export":
        variants = {}
        for v in a.variant:
            name, _, js = v.partition("=")
            variants[name] = json.loads(js)
        for p in export(a.out, a.seed, variants):
            print(p)
        return 0
    if a.cmd == "render":
        w, h = (int(v) for v in a.resolution.lower().split("x"))
        render(a.n, a.out, a.samples, w, h, a.workers, a.seed, a.threads, a.nice)
        return 0
    configs = {"fast": {}}
    for v in a.variant:
        name, _, js = v.partition("=")
        configs[name] = json.loads(js)
    res = compare(a.out, configs, a.seed)
    from ...grooves import get_groove

    print(_table(res, get_groove("tjoint").point_names))
    print("\noff > 0.5 mm by surface (" + ", ".join(res["surfaces"]) + "):")
    for name, r in res["rows"].items():
        print(f"  {name}: " + ", ".join(f"{100 * v:.2f} %" for v in r["off_by_surface"]))
    if a.figure:
        _figure(res, a.figure)
    if a.render_figure:
        render_figure(a.out, a.frame, a.render_figure)
    if a.json:
        a.json.write_text(json.dumps({k: v for k, v in res.items() if k != "examples"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
