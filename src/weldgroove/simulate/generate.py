"""Dataset generation: scenes → poses → raw/ideal profiles → labels → sharded HDF5 files.

Determinism. Rows are grouped into *scenes* (one mesh patch each, ``poses_per_scene`` poses). The
random stream of scene j is ``SeedSequence([seed, seed_salt], spawn_key=(j,))``, so row i depends
only on (config, seed, i): the same data for any number of workers, any chunking and any N (the last
scene is always rendered in full and cut). In scan-plan mode (one whole joint) the joint comes from
the stream ``spawn_key=(2**31,)`` and scene g (a stretch of ``scan.scene_span`` mm) from
``spawn_key=(g,)``.

Shards. ``FILE.h5`` is built in ``FILE.h5.parts/``: a ``manifest.json`` (config, seed, N, layout) and
``part-00000.h5`` … each written atomically (temporary name + rename) by the worker that made it.
A rerun with the same arguments skips the shards already there, so an interrupted run resumes
where it stopped; the parts are then concatenated into ``FILE.h5`` (again atomically) and removed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry.tjoint import GroovePrep, TJointSpec, _saddle_derivative
from ..geometry.vgroove import VGrooveSpec
from ..grooves import get_groove
from ..io.dataset import DatasetError, DatasetWriter, load_dataset, read_attrs
from ..labels import derivative_corners
from ..sensor import ScannerSpec
from .config import GeneratorConfig
from .materials import Material
from .noise import ReflectionConfig, render_profiles
from .plan import PoseJitter, tjoint_poses, vgroove_poses
from .raycast import SceneCaster
from .scene import build_tjoint_scene, build_vgroove_scene, ground_truth

__all__ = [
    "GenerationError",
    "Plan",
    "SceneDraw",
    "draw_scene",
    "generate_dataset",
    "make_plan",
    "render_scene",
    "scene_rng",
]

JOINT_KEY = 2**31


class GenerationError(RuntimeError):
    """Generation cannot proceed (e.g. shards from a different config are in the way)."""


def scene_rng(seed: int, salt: int, key: int) -> np.random.Generator:
    """The random stream of scene ``key`` (see the module docstring)."""
    ss = np.random.SeedSequence(
        [int(seed) & 0xFFFFFFFF, int(salt) & 0xFFFFFFFF], spawn_key=(int(key),)
    )
    return np.random.Generator(np.random.PCG64(ss))


def _u(rng: np.random.Generator, r) -> float:
    lo, hi = r
    return float(lo if hi == lo else rng.uniform(lo, hi))


def scanner_from(config: GeneratorConfig) -> ScannerSpec:
    return ScannerSpec(**config.scanner)


def sample_tjoint(rng: np.random.Generator, cfg: GeneratorConfig) -> tuple[TJointSpec, GroovePrep]:
    """Draw a T/Y joint and its groove preparation from the config's distribution."""
    d = cfg.tjoint
    R = 0.5 * _u(rng, d.leg_diameter)
    r = R * _u(rng, d.beta)
    theta = _u(rng, d.theta)
    t_b = min(_u(rng, d.brace_wall), 0.45 * r)
    e = _u(rng, d.eccentricity) * (R - r) * 0.99
    spec = TJointSpec(R=R, r=r, theta=theta, t_b=t_b, e=e)
    w = _u(rng, d.bead_width)
    wv = min(_u(rng, d.bead_width_variation), max(w - 1.5, 0.0))
    prep = GroovePrep(
        root_gap=min(_u(rng, d.root_gap), 0.5 * w),
        root_face=min(_u(rng, d.root_face), 0.5 * t_b),
        bead_width=w,
        bead_width_variation=wv,
        bead_width_harmonic=int(rng.integers(1, 4)),
        bead_width_phase=float(rng.uniform(0, 360)),
        bead_convexity=_u(rng, d.bead_convexity),
        toe_radius=_u(rng, d.toe_radius),
        min_toe_angle=_u(rng, d.min_toe_angle),
        bead_fill=_u(rng, d.bead_fill),
        groove_bias=_u(rng, d.groove_bias),
        min_wall_angle=_u(rng, d.min_wall_angle),
        waviness_amplitude=_u(rng, d.waviness_amplitude),
        waviness_wavelength=_u(rng, d.waviness_wavelength),
        waviness_seam_wavelength=_u(rng, d.waviness_seam_wavelength),
        waviness_phase=float(rng.uniform(0, 360)),
    )
    return spec, prep


def sample_vgroove(rng: np.random.Generator, cfg: GeneratorConfig) -> VGrooveSpec:
    """Draw a V-groove butt joint from the config's distribution."""
    d = cfg.vgroove
    t = _u(rng, d.thickness)
    a = _u(rng, d.bevel_angle)
    asym = _u(rng, d.bevel_asymmetry)
    b = _u(rng, d.root_gap)
    c = min(_u(rng, d.root_face), 0.4 * t)
    m = float(np.clip(_u(rng, d.misalignment), -0.5 * (t - c), 0.5 * (t - c)))
    bead = rng.random() < d.bead_probability
    return VGrooveSpec(
        t=t,
        alpha_l=float(np.clip(a - 0.5 * asym, 5, 70)),
        alpha_r=float(np.clip(a + 0.5 * asym, 5, 70)),
        b=b,
        c=c,
        m=m,
        bead_width=b + _u(rng, d.bead_width_margin) if bead else None,
        bead_convexity=_u(rng, d.bead_convexity),
        toe_radius=_u(rng, d.toe_radius),
        min_toe_angle=_u(rng, d.min_toe_angle),
    )


def _materials(rng: np.random.Generator, cfg: GeneratorConfig, names) -> dict[str, Material]:
    from .materials import DEFAULT_MATERIALS

    mj = cfg.material_jitter
    fa, fs, fr = _u(rng, mj.albedo), _u(rng, mj.specular), _u(rng, mj.roughness)
    out = {}
    for name in names:
        base = DEFAULT_MATERIALS[name]
        over = cfg.materials.get(name, {})
        if over:
            from dataclasses import replace

            try:
                base = replace(base, **over)
            except TypeError as exc:
                raise ValueError(f"materials.{name}: {exc}") from None
        out[name] = base.scaled(albedo=fa, specular=fs, roughness_across=fr, roughness_along=fr)
    return out


def scene_reflection(cfg: GeneratorConfig, rng: np.random.Generator) -> ReflectionConfig:
    """The noise model of one scene: ``cfg.reflection`` with each field of
    ``cfg.reflection_ranges`` drawn uniformly (in sorted field order; no draw when it is empty)."""
    if not cfg.reflection_ranges:
        return cfg.reflection
    update = {}
    for name in sorted(cfg.reflection_ranges):
        lo, hi = cfg.reflection_ranges[name]
        v = float(rng.uniform(lo, hi))
        update[name] = round(v) if ReflectionConfig.model_fields[name].annotation is int else v
    return ReflectionConfig.model_validate({**cfg.reflection.model_dump(), **update})


def _jitter(j) -> PoseJitter:
    return PoseJitter(j.standoff, j.tilt, j.roll, j.yaw, j.lateral)


@dataclass(frozen=True)
class Plan:
    """Rows of a dataset grouped into scenes: scene k makes rows ``starts[k]`` … ``starts[k+1]-1``.

    ``phi`` holds the pose angles of a scan plan (None for random scenes).
    """

    mode: str
    n: int
    starts: np.ndarray
    phi: np.ndarray | None = None

    @property
    def n_scenes(self) -> int:
        return len(self.starts) - 1


def make_plan(config: GeneratorConfig, n: int, scan: str | None = None, seed: int = 0) -> Plan:
    """Group N rows into scenes: random scenes, or one whole joint (``scan`` = ``full``/``sector``)."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    if scan is None:
        pps = config.poses_per_scene
        k = int(np.ceil(n / pps))
        starts = np.minimum(np.arange(k + 1) * pps, n)
        return Plan("random", n, starts)
    if config.groove != "tjoint":
        raise ValueError("scan plans are defined for the tjoint groove")
    s = config.scan
    a, b = (0.0, 360.0) if scan == "full" else (s.phi_start, s.phi_end)
    if scan not in ("full", "sector"):
        raise ValueError(f"scan must be 'full' or 'sector', got {scan!r}")
    if not (np.isfinite(a) and np.isfinite(b) and 0 < abs(b - a) <= 360):
        raise ValueError(
            f"a sector from phi {a:g} to {b:g} degrees: the two must differ by more than 0 and at "
            "most 360 (below the start it is scanned backwards; across 0 give e.g. -10 to 10)"
        )
    endpoint = scan != "full"
    phi = np.linspace(a, b, n, endpoint=endpoint)
    spec, _ = sample_tjoint(scene_rng(seed, config.seed_salt, JOINT_KEY), config)
    # seam arc length of each pose → scene groups of scene_span mm
    fine = np.linspace(min(a, b), max(a, b), 20001)
    d = np.linalg.norm(_saddle_derivative(spec, fine), axis=-1) * np.radians(fine[1] - fine[0])
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]))])
    # seam length from the scan's start (the fine grid runs from the lower angle)
    arc_pose = np.interp(phi, fine, arc) if b >= a else arc[-1] - np.interp(phi, fine, arc)
    group = np.floor(arc_pose / s.scene_span).astype(np.int64)
    change = np.flatnonzero(np.diff(group)) + 1
    starts = np.concatenate([[0], change, [n]])
    return Plan("scan", n, starts, phi)


@dataclass(frozen=True)
class SceneDraw:
    """Everything scene ``index`` of a plan draws before rendering (for other backends too).

    Attributes
    ----------
    index : int
    joint : TJointSpec or VGrooveSpec
    prep : GroovePrep or None
    phi_center : float
        Patch centre, degrees (T-joint).
    half_length : float
        Patch half length along the seam, mm.
    materials : dict of str to Material
    poses : ndarray (P, 4, 4)
        All poses of the scene (the plan may keep only the first ``rows``).
    meta : dict of str to ndarray (P,)
    joint_id : int
    rows : int
        Rows of the plan made from this scene.
    """

    index: int
    groove: str
    joint: object
    prep: GroovePrep | None
    phi_center: float
    half_length: float
    seam_step: float
    materials: dict
    poses: np.ndarray
    meta: dict
    joint_id: int
    rows: int

    def build(self):
        """The scene's mesh (:class:`~weldgroove.simulate.scene.Scene`)."""
        if self.groove == "tjoint":
            return build_tjoint_scene(
                self.joint, self.prep, self.phi_center, half_length=self.half_length,
                seam_step=self.seam_step, materials=self.materials,
            )  # fmt: skip
        return build_vgroove_scene(
            self.joint, length=2 * self.half_length, materials=self.materials
        )

    def joint_meta(self) -> dict[str, float]:
        """The joint's meta columns: ``R, r, theta, t_b`` (a V-groove: R = inf, r = theta = 0,
        t_b = t). The eccentricity e is not stored (every shipped config draws e = 0)."""
        j = self.joint
        if self.groove == "tjoint":
            return {"R": j.R, "r": j.r, "theta": j.theta, "t_b": j.t_b}
        return {"R": np.inf, "r": 0.0, "theta": 0.0, "t_b": j.t}


def draw_scene(
    config: GeneratorConfig, seed: int, plan: Plan, k: int
) -> tuple[SceneDraw, np.random.Generator]:
    """The joint, materials and poses of scene ``k``, and the scene's generator positioned for
    the noise model (what :func:`render_scene` renders, draw for draw)."""
    spn = scanner_from(config)
    rng = scene_rng(seed, config.seed_salt, k)
    lo, hi = int(plan.starts[k]), int(plan.starts[k + 1])
    if config.groove == "tjoint":
        if plan.mode == "scan":
            spec, prep = sample_tjoint(scene_rng(seed, config.seed_salt, JOINT_KEY), config)
            phis = plan.phi[lo:hi]
            joint_id = 0
            jit = _jitter(config.scan.jitter)
            center = float(np.mean(phis))
        else:
            spec, prep = sample_tjoint(rng, config)
            center = _u(rng, config.tjoint.phi)
            rate = np.linalg.norm(_saddle_derivative(spec, center)) * np.pi / 180.0
            spread = config.pose_spread / max(rate, 1e-6)
            phis = center + rng.uniform(-spread, spread, config.poses_per_scene)
            joint_id = k
            jit = _jitter(config.jitter)
        mats = _materials(rng, config, ("brace_wall", "bevel", "bead", "leg", "root_face"))
        half = config.patch_half_length
        if plan.mode == "scan":
            half = max(half, 0.5 * config.scan.scene_span + 30.0)
        view = rng.uniform(*config.view_fraction, len(phis))
        T, meta = tjoint_poses(spec, prep, phis, spn, jit, rng, view_fraction=view)
        draw = SceneDraw(
            k, "tjoint", spec, prep, float(center), half, config.seam_step, mats, T, meta,
            joint_id, hi - lo,
        )  # fmt: skip
    else:
        vs = sample_vgroove(rng, config)
        ys = rng.uniform(-config.pose_spread, config.pose_spread, config.poses_per_scene)
        mats = _materials(
            rng, config,
            ("left_surface", "left_bevel", "bead", "right_bevel", "right_surface", "root_face"),
        )  # fmt: skip
        T, meta = vgroove_poses(vs, ys, spn, _jitter(config.jitter), rng)
        draw = SceneDraw(
            k, "vgroove", vs, None, 0.0, config.patch_half_length, config.seam_step, mats, T,
            meta, k, hi - lo,
        )  # fmt: skip
    return draw, rng


def render_scene(
    config: GeneratorConfig, seed: int, plan: Plan, k: int, timings: dict | None = None
) -> dict[str, np.ndarray | dict]:
    """All rows of scene ``k`` of ``plan`` (the scene is rendered in full, then cut to the plan).

    ``timings``, if given, accumulates wall seconds per stage (``scene``, ``bvh``, ``render``,
    ``labels``).
    """
    clock = time.perf_counter
    t0 = clock()
    spn = scanner_from(config)
    groove = get_groove(config.groove)
    draw, rng = draw_scene(config, seed, plan, k)
    scene = draw.build()
    T, meta, joint_id, joint = draw.poses, draw.meta, draw.joint_id, draw.joint_meta()
    lo, hi = 0, draw.rows
    t1 = clock()
    caster = SceneCaster(scene)
    t2 = clock()
    scan = render_profiles(caster, spn, T, scene_reflection(config, rng), rng)
    feats = ground_truth(scene, T)
    t3 = clock()
    take = slice(0, hi - lo)
    deriv = np.stack([derivative_corners(p, groove.name) for p in scan.ideal[take]])
    if timings is not None:
        for name, dt in (
            ("scene", t1 - t0),
            ("bvh", t2 - t1),
            ("render", t3 - t2),
            ("labels", clock() - t3),
        ):
            timings[name] = timings.get(name, 0.0) + dt
    rows = hi - lo
    meta_out = {name: np.asarray(v)[take] for name, v in meta.items()}
    meta_out.update(
        joint_id=np.full(rows, joint_id, dtype=np.int64),
        scene=np.full(rows, k, dtype=np.int64),
        pose_index=np.arange(rows, dtype=np.int64),
        seed=np.full(rows, seed, dtype=np.int64),
        backend=np.array(["raycast"] * rows),
        n_ghost=np.sum(scan.kind[take] == 1, axis=1).astype(np.int64),
        n_spike=np.sum(scan.kind[take] >= 2, axis=1).astype(np.int64),
        **{k2: np.full(rows, v, dtype=float) for k2, v in joint.items()},
    )
    return {
        "profiles": scan.raw[take],
        "ideal": scan.ideal[take],
        "features": feats[take],
        "features_derivative": deriv,
        "pose": T[take],
        "meta": meta_out,
    }


def _concat(parts: list[dict]) -> dict:
    out = {}
    for key in ("profiles", "ideal", "features", "features_derivative", "pose"):
        out[key] = np.concatenate([p[key] for p in parts])
    out["meta"] = {k: np.concatenate([p["meta"][k] for p in parts]) for k in parts[0]["meta"]}
    return out


def _shard_job(args) -> tuple[int, int]:
    """Worker: render the scenes of one shard and write it atomically. Returns (shard, rows)."""
    cfg_json, seed, plan, shard, scene_lo, scene_hi, path = args
    config = GeneratorConfig(**json.loads(cfg_json))
    parts = [render_scene(config, seed, plan, k) for k in range(scene_lo, scene_hi)]
    data = _concat(parts)
    groove = get_groove(config.groove)
    with DatasetWriter(
        path, groove.name, groove.point_names, scanner_from(config), _file_config(config, seed, plan),
        compression=None,
    ) as w:  # fmt: skip
        w.append(
            data["profiles"], data["ideal"], data["features"], data["features_derivative"],
            data["pose"], data["meta"],
        )  # fmt: skip
    return shard, len(data["profiles"])


def _file_config(config: GeneratorConfig, seed: int, plan: Plan) -> dict:
    return {
        "generator": config.to_json_dict(),
        "seed": int(seed),
        "n": int(plan.n),
        "mode": plan.mode,
    }


def _fingerprint(config: GeneratorConfig, seed: int, plan: Plan) -> str:
    blob = json.dumps(_file_config(config, seed, plan), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def generate_dataset(
    config: GeneratorConfig,
    out: str | os.PathLike,
    n: int,
    seed: int = 0,
    workers: int = 1,
    scan: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_parts: bool = False,
    overwrite: bool = False,
) -> Path:
    """Generate N rows into ``out`` (HDF5 schema v1), resuming from shards already made.

    Parameters
    ----------
    config : GeneratorConfig
    out : path-like
        Final file; its shards live in ``<out>.parts/`` until assembly.
    n : int
        Number of rows (profiles).
    seed : int
    workers : int
        Worker processes (1 = in this process). The data do not depend on it.
    scan : {None, "full", "sector"}
        Random scenes (None) or a scan plan of one joint.
    progress : callable(done_rows, total_rows), optional
        Called after each shard.
    keep_parts : bool
        Keep the shard folder after assembly.
    overwrite : bool
        Replace an existing ``out``. Without it, an existing file made by the same arguments is
        up to date (returned as is) and any other existing file is an error.

    Returns
    -------
    Path of the written file.
    """
    out = Path(out)
    if out.is_dir():
        raise GenerationError(f"{out} is a directory; --out names the dataset file to write")
    plan = make_plan(config, n, scan, seed)
    if out.exists() and not overwrite:
        # the same run again is up to date (like make); anything else needs --overwrite
        want = json.loads(json.dumps(_file_config(config, seed, plan), sort_keys=True))
        try:
            have = read_attrs(out)["config"]
        except DatasetError as exc:
            raise GenerationError(
                f"{out} exists and is not a dataset this reader can open ({exc.reason}); "
                "pass --overwrite to replace it"
            ) from None
        if have == want:
            if progress:
                progress(n, n)
            return out
        raise GenerationError(
            f"{out} exists and was made with other arguments; pass --overwrite to replace it"
        )
    parts_dir = out.with_name(out.name + ".parts")
    fp = _fingerprint(config, seed, plan)
    manifest = parts_dir / "manifest.json"
    per = config.scenes_per_shard
    n_shards = int(np.ceil(plan.n_scenes / per))
    if parts_dir.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("fingerprint") != fp:
            if not overwrite:
                raise GenerationError(
                    f"{parts_dir} holds shards of a different run (config, seed, n or scan plan "
                    "differ); use the same arguments to resume, or --overwrite to discard them"
                )
            shutil.rmtree(parts_dir)
    if not parts_dir.exists():
        parts_dir.mkdir(parents=True)
        tmp = manifest.with_suffix(".tmp")
        tmp.write_text(json.dumps({"fingerprint": fp, "n": n, "seed": seed, "shards": n_shards}))
        os.replace(tmp, manifest)
    shard_path = [parts_dir / f"part-{s:05d}.h5" for s in range(n_shards)]
    # temporary files of shards that an interrupted run never finished
    for stale in parts_dir.glob(".part-*.tmp"):
        stale.unlink(missing_ok=True)
    todo = []
    done_rows = 0
    for s in range(n_shards):
        lo, hi = s * per, min((s + 1) * per, plan.n_scenes)
        rows = int(plan.starts[hi] - plan.starts[lo])
        if shard_path[s].exists():
            try:
                if read_attrs(shard_path[s])["n"] == rows:
                    done_rows += rows
                    continue
            except DatasetError:
                pass
            shard_path[s].unlink()
        todo.append((config.model_dump_json(), seed, plan, s, lo, hi, str(shard_path[s])))
    if progress:
        progress(done_rows, n)
    if todo:
        if workers <= 1:
            for job in todo:
                _, rows = _shard_job(job)
                done_rows += rows
                if progress:
                    progress(done_rows, n)
        else:
            import multiprocessing as mp

            with mp.get_context("spawn").Pool(min(workers, len(todo))) as pool:
                for _, rows in pool.imap_unordered(_shard_job, todo):
                    done_rows += rows
                    if progress:
                        progress(done_rows, n)
    groove = get_groove(config.groove)
    with DatasetWriter(
        out, groove.name, groove.point_names, scanner_from(config), _file_config(config, seed, plan)
    ) as w:
        for p in shard_path:
            d = load_dataset(p)
            w.append(d.profiles, d.ideal, d.features, d.features_derivative, d.pose, d.meta)
    if not keep_parts:
        shutil.rmtree(parts_dir, ignore_errors=True)
    return out
