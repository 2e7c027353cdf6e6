"""Photoreal datasets: sample T-joint scenes and scan poses, render them in Blender, extract profiles.

The scenes are the simulator's (``weldgroove.simulate.scene.build_tjoint_scene``, the same mesh the
fast backend casts rays on) and so are the poses (``weldgroove.simulate.plan.tjoint_poses``) and
the ground truth (``ground_truth``). Only the appearance and the image formation differ.

Two ways to choose scenes:

- ``plans_from_config``: exactly the scenes, materials and poses of ``weldgroove simulate`` for the
  same generator config, seed and N (what ``weldgroove render`` uses), so a Blender file and a
  fast-backend file can be compared row by row;
- ``sample_plans``: the calibration set's own, smaller joints (``CALIBRATION_RANGES``), with the
  simulator's default materials and pose jitter.

Calibration joint ranges, drawn per scene (uniform; mm and degrees):

==================  ===============  ==================  ===============
leg radius R        300–700          brace/leg ratio β    0.35–0.85
brace angle θ       50–90            brace wall t_b       10–25 (< r/2)
root gap            1.5–4            root face            0.5–2
bead width          3–10             bead convexity       −0.3–1.2
toe radius          0.3–1.2          bevel waviness       0.1–0.5 (amplitude)
patch centre φ      0–360
==================  ===============  ==================  ===============

Each scene is a ±``half_length`` patch of the seam scanned at ``poses_per_scene`` positions spread
over its middle, with the simulator's default pose jitter.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Container, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...sensor import ScannerSpec
from ...stripe import StripeParams
from .camera import scanner_camera
from .frames import FrameProfiles, profiles_from_files
from .job import RenderSettings, make_job
from .looks import sample_look_for_materials
from .pool import Frame, FrameResult, WorkerPool

GHOST_MM = 0.5
"""A rendered point farther than this from the ideal image's profile is counted in ``n_ghost``."""

__all__ = [
    "CALIBRATION_RANGES",
    "RenderedFrame",
    "ScenePlan",
    "build_plan_scene",
    "plans_from_config",
    "render_plans",
    "sample_plans",
    "write_dataset",
]


@dataclass(frozen=True)
class ScenePlan:
    """One scene and the poses to scan it from.

    Attributes
    ----------
    index : int
    joint : TJointSpec
    prep : GroovePrep
    phi_center : float
        Centre of the meshed patch, degrees.
    poses : ndarray, shape (P, 4, 4)
        T_world_sensor.
    meta : dict of str to ndarray (P,)
        The plan's per-pose metadata (``phi_deg``, ``psi_deg``, ``section``, ``root_width``,
        ``groove_angle``, jitter values).
    seed : int
        Seeds the scene's appearance and the frames' Cycles seeds.
    half_length : float
        Half length of the meshed patch along the seam, mm.
    seam_step : float
        Section spacing of the mesh along the seam, mm.
    materials : dict of str to Material, optional
        Per-surface materials (default the simulator's ``DEFAULT_MATERIALS``).
    joint_id : int, optional
        The joint's id in the dataset (default ``index``).
    """

    index: int
    joint: object
    prep: object
    phi_center: float
    poses: np.ndarray = field(repr=False)
    meta: dict = field(repr=False)
    seed: int
    half_length: float = 40.0
    seam_step: float = 1.0
    materials: dict | None = field(default=None, repr=False)
    joint_id: int | None = None


def _sample_joint(rng: np.random.Generator):
    from ...geometry.tjoint import GroovePrep, TJointSpec

    R = rng.uniform(300.0, 700.0)
    r = R * rng.uniform(0.35, 0.85)
    joint = TJointSpec(
        R=R, r=r, theta=rng.uniform(50.0, 90.0), t_b=min(rng.uniform(10.0, 25.0), 0.45 * r)
    )
    prep = GroovePrep(
        root_gap=rng.uniform(1.5, 4.0),
        root_face=rng.uniform(0.5, 2.0),
        bead_width=rng.uniform(3.0, 10.0),
        bead_convexity=rng.uniform(-0.3, 1.2),
        toe_radius=rng.uniform(0.3, 1.2),
        waviness_amplitude=rng.uniform(0.1, 0.5),
        waviness_phase=rng.uniform(0.0, 360.0),
    )
    return joint, prep


def sample_plans(
    n_frames: int,
    rng: np.random.Generator,
    spec: ScannerSpec,
    poses_per_scene: int = 6,
    half_length: float = 40.0,
    jitter: object | None = None,
    max_tries: int = 20,
) -> list[ScenePlan]:
    """Draw scenes and poses for ``n_frames`` frames.

    Parameters
    ----------
    n_frames : int
        Total number of poses.
    rng : numpy.random.Generator
    spec : ScannerSpec
    poses_per_scene : int
        Poses per scene (the last scene may have fewer).
    half_length : float
        Half length of each meshed patch along the seam, mm; the poses lie within its middle
        half, so the laser line (≤ 6° of tilt over a 40 mm patch edge) stays on the mesh.
    jitter : PoseJitter, optional
        Pose jitter (default the simulator's ``PoseJitter()``).
    max_tries : int
        Joints drawn per scene before giving up when the geometry rejects them.

    Returns
    -------
    list of ScenePlan
    """
    from ...geometry.tjoint import saddle_point
    from ..plan import PoseJitter, tjoint_poses

    jit = jitter if jitter is not None else PoseJitter()
    plans: list[ScenePlan] = []
    left = n_frames
    while left > 0:
        p = min(poses_per_scene, left)
        errors = []
        for _ in range(max_tries):
            joint, prep = _sample_joint(rng)
            phi_c = float(rng.uniform(0.0, 360.0))
            # spread the poses over the middle half of the patch (in seam arc length)
            dphi = np.degrees(0.5 * half_length / max(joint.r, 1.0))
            phi = phi_c + np.linspace(-dphi, dphi, p) if p > 1 else np.array([phi_c])
            try:
                T, meta = tjoint_poses(joint, prep, phi, spec, jitter=jit, rng=rng)
            except ValueError as exc:
                errors.append(str(exc))
                continue
            if not np.all(np.isfinite(T)) or not np.all(np.isfinite(saddle_point(joint, phi))):
                errors.append("non-finite pose")
                continue
            break
        else:
            raise RuntimeError(f"no valid joint in {max_tries} draws; last errors: {errors[-3:]}")
        plans.append(
            ScenePlan(
                index=len(plans),
                joint=joint,
                prep=prep,
                phi_center=phi_c,
                poses=T,
                meta=meta,
                seed=int(rng.integers(0, 2**31 - 1)),
                half_length=half_length,
            )
        )
        left -= p
    return plans


def build_plan_scene(plan: ScenePlan):
    """The simulator's mesh of a plan's joint patch (``build_tjoint_scene``)."""
    from ..scene import build_tjoint_scene

    return build_tjoint_scene(
        plan.joint,
        plan.prep,
        plan.phi_center,
        half_length=plan.half_length,
        seam_step=plan.seam_step,
        materials=plan.materials,
    )


def plans_from_config(config, n: int, seed: int, scan: str | None = None) -> list[ScenePlan]:
    """The scenes and poses that ``weldgroove simulate`` makes for the same config, seed and N.

    Row i of a Blender dataset made from these plans has the pose, joint, materials and ground
    truth of row i of ``weldgroove.simulate.generate.generate_dataset(config, …, n, seed, scan=…)``:
    both take each scene from ``generate.draw_scene`` (``tests/blender/test_render_plans.py``
    checks the rows against ``generate.render_scene``).

    Parameters
    ----------
    config : GeneratorConfig
        ``groove`` must be ``"tjoint"``.
    n : int
        Rows.
    seed : int
    scan : {None, "full", "sector"}
        Random scenes, or a scan plan of one whole joint (as ``weldgroove simulate --scan``).

    Returns
    -------
    list of ScenePlan
    """
    from ..generate import draw_scene, make_plan

    if config.groove != "tjoint":
        raise ValueError(f"the Blender backend renders T-joints, got groove {config.groove!r}")
    plan = make_plan(config, n, scan, seed)
    plans = []
    for k in range(plan.n_scenes):
        d, _ = draw_scene(config, seed, plan, k)
        rows = int(d.rows)
        plans.append(
            ScenePlan(
                index=k,
                joint=d.joint,
                prep=d.prep,
                phi_center=float(d.phi_center),
                poses=np.asarray(d.poses)[:rows],
                meta={key: np.asarray(v)[:rows] for key, v in d.meta.items()},
                seed=int(np.random.SeedSequence([seed, k, 6]).generate_state(1)[0] & 0x7FFFFFFF),
                half_length=float(d.half_length),
                seam_step=float(d.seam_step),
                materials=d.materials,
                joint_id=int(d.joint_id),
            )
        )
    return plans


@dataclass(frozen=True)
class RenderedFrame:
    """One rendered and extracted pose.

    Attributes
    ----------
    plan : ScenePlan
    pose_index : int
        Index into ``plan.poses``.
    profiles : FrameProfiles or None
        None when the frame failed (see ``error``).
    ground_truth : ndarray, shape (K, 2)
        Geometric feature points, sensor frame, mm.
    timings : dict of str to float
        Worker timings, s.
    error : str
    prefix : str
        Path prefix of the frame's images (deleted unless kept).
    """

    plan: ScenePlan
    pose_index: int
    profiles: FrameProfiles | None
    ground_truth: np.ndarray
    timings: dict[str, float]
    error: str
    prefix: str


def render_plans(
    plans: list[ScenePlan],
    spec: ScannerSpec,
    settings: RenderSettings,
    workers: int,
    workdir: str | Path,
    keep_images: bool = False,
    stripe: StripeParams | None = None,
    nice: int = 0,
    on_result: Callable[[FrameResult], None] | None = None,
    skip: Container[tuple[int, int]] = (),
) -> Iterator[RenderedFrame]:
    """Render every pose of every plan and extract its profiles, in completion order.

    Parameters
    ----------
    plans : list of ScenePlan
    spec : ScannerSpec
    settings : RenderSettings
    workers : int
        Blender worker processes.
    workdir : str or Path
        Scene files and images go here (``scene_<k>.npz``, ``s<k>_p<j>_render.png`` …).
    keep_images : bool
        Keep the PNG and EXR files (else each frame's files are deleted once extracted).
    stripe : StripeParams, optional
    nice : int
        Niceness increment of the workers.
    on_result : callable, optional
        Called with each worker result (progress reporting).
    skip : container of (int, int)
        ``(plan.index, pose index)`` of frames not to render (done by an earlier run).

    Yields
    ------
    RenderedFrame
    """
    from ..scene import ground_truth

    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    cam = scanner_camera(spec, settings.width, settings.height)
    frames: list[Frame] = []
    by_index: dict[int, tuple[ScenePlan, int, np.ndarray]] = {}
    for plan in plans:
        todo = [j for j in range(len(plan.poses)) if (plan.index, j) not in skip]
        if not todo:
            continue
        scene = build_plan_scene(plan)
        look = sample_look_for_materials(
            scene.surface_names, scene.materials, np.random.default_rng(plan.seed), seed=plan.seed
        )
        job = make_job(
            scene.vertices, scene.faces, scene.face_surface, scene.face_lay, look, spec, settings
        )
        path = str(job.save(workdir / f"scene_{plan.index:05d}.npz"))
        gts = ground_truth(scene, plan.poses)
        for j in todo:
            T = plan.poses[j]
            k = len(frames)
            frames.append(
                Frame(
                    k, path, T, str(workdir / f"s{plan.index:05d}_p{j:02d}"), plan.seed + 7919 * j
                )
            )
            by_index[k] = (plan, j, gts[j])
    with WorkerPool(workers, workdir / "logs", nice=nice) as pool:
        for res in pool.render(frames, on_result):
            plan, j, gt = by_index[res.frame.index]
            prof, err = None, res.error
            if res.ok:
                try:
                    prof = profiles_from_files(res.frame.prefix, res.frame.pose, spec, cam, stripe)
                except (OSError, ValueError, RuntimeError) as exc:  # OpenEXR: RuntimeError
                    err = f"extraction failed: {exc}"
            if not keep_images:
                for suffix in ("_render.png", "_ideal.png", ".exr"):
                    Path(res.frame.prefix + suffix).unlink(missing_ok=True)
            yield RenderedFrame(plan, j, prof, gt, res.timings, err, res.frame.prefix)
    if not keep_images:
        for plan in plans:
            (workdir / f"scene_{plan.index:05d}.npz").unlink(missing_ok=True)
        shutil.rmtree(workdir / "logs", ignore_errors=True)


CALIBRATION_RANGES = {
    "leg_radius": (300.0, 700.0),
    "beta": (0.35, 0.85),
    "theta": (50.0, 90.0),
    "brace_wall": (10.0, 25.0),
    "root_gap": (1.5, 4.0),
    "root_face": (0.5, 2.0),
    "bead_width": (3.0, 10.0),
    "bead_convexity": (-0.3, 1.2),
    "toe_radius": (0.3, 1.2),
    "waviness_amplitude": (0.1, 0.5),
    "phi_center": (0.0, 360.0),
}
"""The joint ranges of ``sample_plans`` (the calibration set), as in the module docstring."""


def write_dataset(
    path: str | Path,
    n: int,
    config,
    settings: RenderSettings,
    workers: int,
    seed: int,
    points: str = "exr",
    keep_images: str | Path | None = None,
    on_frame: Callable[[RenderedFrame], None] | None = None,
    scan: str | None = None,
    overwrite_parts: bool = False,
    on_resume: Callable[[int], None] | None = None,
) -> dict[str, int]:
    """Render ``n`` poses and write them as a dataset file (schema v1, backend ``blender``).

    Each finished frame is kept in ``PATH.parts/`` until the file is written, so a run that is
    interrupted or crashes resumes where it stopped when started again with the same arguments
    (the worker threads may differ); the folder is removed once the file is complete.

    Parameters
    ----------
    path : str or Path
        Output ``.h5``.
    n : int
        Number of poses.
    config : GeneratorConfig
        The simulator's generator config (``weldgroove.simulate.config.load_config``): the same
        scenes and poses as ``weldgroove simulate`` with this config and seed (``plans_from_config``).
    settings : RenderSettings
    workers : int
        Blender worker processes.
    seed : int
    points : {"exr", "triangulate"}
        Which raw profile goes into ``profiles``: the paper's Position-pass lookup, or the
        camera-ray ∩ laser-plane triangulation of a real sensor.
    keep_images : str or Path, optional
        Keep every frame's ``_render.png``, ``_ideal.png`` and ``.exr`` here.
    on_frame : callable, optional
        Called with every finished frame (progress).
    scan : {None, "full", "sector"}
        Random scenes, or a scan plan of one whole joint (as ``weldgroove simulate --scan``).
    overwrite_parts : bool
        Discard a ``PATH.parts/`` folder of a render with other arguments (else it is an error).
    on_resume : callable, optional
        Called once with the number of frames an earlier run finished (before rendering).

    Returns
    -------
    dict
        ``{"written": …, "failed": …, "resumed": …}``. Failed frames are left out of the file
        (and rendered again by a resumed run); ``resumed``: frames an earlier run had finished.

    Notes
    -----
    ``ideal`` is the profile of the ideal image (the paper's), ``features`` the geometric ground
    truth of the simulator's feature curves, ``features_derivative`` the second-derivative labels
    of ``ideal`` (``weldgroove.labels.derivative_corners``).
    """
    import tempfile

    from ... import __version__
    from ...grooves import get_groove
    from ...io.dataset import DatasetWriter
    from ...labels import derivative_corners
    from ..generate import scanner_from

    if points not in ("exr", "triangulate"):
        raise ValueError(f"points must be 'exr' or 'triangulate', got {points!r}")
    groove = get_groove("tjoint")
    spec = scanner_from(config)
    plans = plans_from_config(config, n, seed, scan)
    file_config = {
        # the scenes' config; the frames were rendered by Blender, not the ray caster it names
        "generator": {**config.to_json_dict(), "backend": "blender"},
        "seed": int(seed),
        "n": int(n),
        "mode": "random" if scan is None else "scan",
        "backend": "blender",
        "points": points,
        "render": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "stripe": {k: getattr(StripeParams(), k) for k in StripeParams.__dataclass_fields__},
        "version": __version__,
    }
    parts = _Parts(Path(path), file_config, overwrite_parts)
    resumed = len(parts.done)
    if on_resume is not None:
        on_resume(resumed)
    failed = 0
    with tempfile.TemporaryDirectory(prefix="weldgroove-render-") as tmp:
        work = Path(keep_images) if keep_images is not None else Path(tmp)
        for fr in render_plans(
            plans, spec, settings, workers, work, keep_images is not None, skip=parts.done
        ):
            if fr.profiles is None:
                failed += 1
            else:
                parts.save(fr)
            if on_frame is not None:
                on_frame(fr)
    done = [(plan, j, parts.load(plan.index, j)) for plan in plans for j in range(len(plan.poses))]
    done = [(plan, j, d) for plan, j, d in done if d is not None]
    if not done:
        raise RuntimeError(f"all {n} frames failed to render")
    raw = np.stack([d["profile" if points == "exr" else "profile_tri"] for _, _, d in done])
    ideal = np.stack([d["ideal"] for _, _, d in done])
    labels = np.stack([derivative_corners(p, "tjoint") for p in ideal])
    meta: dict[str, np.ndarray] = {}
    for key in done[0][0].meta:
        meta[key] = np.array([plan.meta[key][j] for plan, j, _ in done])
    meta["joint_id"] = np.array(
        [plan.index if plan.joint_id is None else plan.joint_id for plan, _, _ in done], np.int64
    )
    meta["scene"] = np.array([plan.index for plan, _, _ in done], np.int64)
    meta["pose_index"] = np.array([j for _, j, _ in done], np.int64)
    meta["seed"] = np.full(len(done), seed, np.int64)
    meta["backend"] = np.array(["blender"] * len(done))
    meta["saturated"] = np.array([float(d["saturated"]) for _, _, d in done], np.float32)
    # The renderer cannot tell a mirror ghost from a bounce or a spike: every valid point farther
    # than GHOST_MM from the ideal image's profile counts (calibrate.frame_stats's threshold).
    off = np.linalg.norm(raw - ideal, axis=2)
    meta["n_ghost"] = np.sum(np.isfinite(off) & (off > GHOST_MM), axis=1).astype(np.int64)
    for key in ("R", "r", "theta", "t_b"):
        meta[key] = np.array([getattr(plan.joint, key) for plan, _, _ in done], float)
    with DatasetWriter(path, "tjoint", groove.point_names, spec, file_config) as w:
        w.append(
            profiles=raw,
            ideal=ideal,
            features=np.stack([d["ground_truth"] for _, _, d in done]),
            features_derivative=labels,
            pose=np.stack([plan.poses[j] for plan, j, _ in done]),
            meta=meta,
        )
    parts.remove()
    return {"written": len(done), "failed": failed, "resumed": resumed}


class _Parts:
    """The finished frames of a render in progress, one ``.npz`` each in ``PATH.parts/``, with a
    manifest naming the arguments they were made with (all but the worker threads)."""

    def __init__(self, path: Path, file_config: dict, overwrite: bool) -> None:
        import hashlib
        import json

        self.dir = path.with_name(path.name + ".parts")
        args = {**file_config, "render": {**file_config["render"], "threads": None}}
        key = hashlib.sha256(json.dumps(args, sort_keys=True, default=str).encode()).hexdigest()
        manifest = self.dir / "manifest.json"
        if self.dir.exists():
            try:
                have = json.loads(manifest.read_text())["fingerprint"]
            except (OSError, ValueError, KeyError):
                have = None
            if have != key:
                if not overwrite:
                    raise ValueError(
                        f"{self.dir} holds frames of a render with other arguments; run that "
                        "command again to finish it, or pass --overwrite to discard them"
                    )
                shutil.rmtree(self.dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = manifest.with_suffix(".tmp")
        tmp.write_text(json.dumps({"fingerprint": key}))
        tmp.replace(manifest)
        self.done: set[tuple[int, int]] = set()
        for f in self.dir.glob("s*_p*.npz"):
            if f.name.endswith(".tmp.npz"):  # a save cut short
                f.unlink(missing_ok=True)
                continue
            i, j = f.stem[1:].split("_p")
            self.done.add((int(i), int(j)))

    def _file(self, i: int, j: int) -> Path:
        return self.dir / f"s{i:05d}_p{j:02d}.npz"

    def save(self, fr: RenderedFrame) -> None:
        """Keep one finished frame (written whole, then renamed)."""
        pr = fr.profiles
        assert pr is not None
        f = self._file(fr.plan.index, fr.pose_index)
        tmp = f.with_name(f.stem + ".tmp.npz")
        np.savez(
            tmp,
            profile=pr.profile,
            profile_tri=pr.profile_tri,
            ideal=pr.ideal,
            saturated=pr.saturated,
            ground_truth=fr.ground_truth,
        )
        tmp.replace(f)
        self.done.add((fr.plan.index, fr.pose_index))

    def load(self, i: int, j: int) -> dict[str, np.ndarray] | None:
        f = self._file(i, j)
        if (i, j) not in self.done or not f.exists():
            return None
        with np.load(f) as d:
            return {k: d[k] for k in d.files}

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
