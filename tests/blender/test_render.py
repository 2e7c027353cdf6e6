"""Small Blender renders (160 × 120, 4 samples): the paper's pipeline against the ray-cast ideal.

Needs the ``blender`` extra; skipped cleanly where bpy is not installed.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bpy")
pytest.importorskip("OpenEXR")

import trimesh

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.blender.camera import scanner_camera
from weldgroove.simulate.blender.exr import read_position_exr
from weldgroove.simulate.blender.frames import profiles_from_files
from weldgroove.simulate.blender.job import RenderSettings, make_job
from weldgroove.simulate.blender.looks import sample_scene_look
from weldgroove.simulate.blender.pool import Frame, WorkerPool
from weldgroove.simulate.blender.prism import looking_down, vgroove_prism

pytestmark = pytest.mark.blender

W, H = 160, 120


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Two frames of a V-groove prism: level, and rolled 8° about the seam."""
    out = tmp_path_factory.mktemp("render")
    spec = ScannerSpec()
    prism = vgroove_prism()
    look = sample_scene_look(prism.surface_kinds, np.random.default_rng(5), seed=5)
    rs = RenderSettings(width=W, height=H, samples=4, ideal_samples=4, threads=2, line_px=5.0)
    job = make_job(prism.vertices, prism.faces, prism.face_surface, prism.lay, look, spec, rs)
    scene = str(job.save(out / "scene.npz"))
    poses = [looking_down(y=0.0), looking_down(y=5.0, x=3.0, tilt_deg=8.0)]
    frames = [Frame(i, scene, T, str(out / f"frame{i}"), seed=100 + i) for i, T in enumerate(poses)]
    with WorkerPool(1, out / "logs") as pool:
        results = sorted(pool.render(frames), key=lambda r: r.frame.index)
    return {"out": out, "spec": spec, "prism": prism, "poses": poses, "results": results}


def raycast_ideal(prism, T_world_sensor: np.ndarray, spec: ScannerSpec):
    """First hits of the scanner's rays on the prism mesh (trimesh + Embree), sensor frame."""
    mesh = trimesh.Trimesh(prism.vertices, prism.faces, process=False)
    R, t = T_world_sensor[:3, :3], T_world_sensor[:3, 3]
    d = spec.ray_directions() @ R.T
    o = np.tile(spec.laser_origin @ R.T + t, (spec.n_points, 1))
    loc, ray, tri = mesh.ray.intersects_location(o, d, multiple_hits=False)
    prof = np.full((spec.n_points, 2), np.nan)
    surf = np.full(spec.n_points, -1)
    ps = (loc - t) @ R
    prof[ray] = ps[:, [0, 2]]
    surf[ray] = prism.face_surface[tri]
    return prof, surf


def test_frames_render(rendered: dict) -> None:
    for r in rendered["results"]:
        assert r.ok, r.error
        for suffix in ("_render.png", "_ideal.png", ".exr"):
            assert Path(r.frame.prefix + suffix).is_file()


@pytest.mark.parametrize("index", [0, 1])
def test_stripe_points_match_the_raycast_ideal_on_flat_surfaces(rendered: dict, index: int) -> None:
    spec, prism = rendered["spec"], rendered["prism"]
    T = rendered["poses"][index]
    cam = scanner_camera(spec, W, H)
    fp = profiles_from_files(rendered["results"][index].frame.prefix, T, spec, cam)
    ideal, surf = raycast_ideal(prism, T, spec)
    # flat surfaces: the plates, away from the groove edge and the plate ends (3 mm)
    xw = (ideal[:, [0]] * T[:3, 0] + ideal[:, [1]] * T[:3, 2] + T[:3, 3])[:, 0]
    flat = np.isin(surf, [0, 4]) & (np.abs(xw) > 13.0) & (np.abs(xw) < 42.0)
    for prof in (fp.profile, fp.ideal):
        ok = flat & np.isfinite(prof[:, 1])
        assert ok.sum() > 0.9 * flat.sum()
        err = np.linalg.norm(prof[ok] - ideal[ok], axis=1)
        assert err.max() < 0.05, err.max()  # mm


def test_position_pass_matches_the_camera_model(rendered: dict) -> None:
    """Pixels that see a plate: the EXR position equals camera ray ∩ plane z = 0 (world)."""
    spec = rendered["spec"]
    T = rendered["poses"][0]
    cam = scanner_camera(spec, W, H)
    pp = read_position_exr(rendered["results"][0].frame.prefix + ".exr")
    assert pp.position.shape == (H, W, 3)
    v, u = np.mgrid[0:H, 0:W]
    d = cam.rays(u.ravel().astype(float), v.ravel().astype(float)) @ T[:3, :3].T
    c = cam.center @ T[:3, :3].T + T[:3, 3]
    s = -c[2] / d[:, 2]
    hit = c + s[:, None] * d
    on_plate = (np.abs(hit[:, 0]) > 12) & (np.abs(hit[:, 0]) < 43) & (np.abs(hit[:, 1]) < 28)
    pos = pp.position.reshape(-1, 3)[on_plate]
    err = np.linalg.norm(pos - hit[on_plate], axis=1)
    assert on_plate.sum() > 1000
    assert np.all(pp.valid.reshape(-1)[on_plate])
    assert np.median(err) < 0.01  # mm
    assert np.percentile(err, 99) < 0.05  # mm


def test_ideal_image_is_noise_free_and_the_render_is_red(rendered: dict) -> None:
    import cv2

    prefix = rendered["results"][0].frame.prefix
    ideal = cv2.imread(prefix + "_ideal.png", cv2.IMREAD_UNCHANGED)
    render = cv2.imread(prefix + "_render.png", cv2.IMREAD_COLOR)
    assert ideal.ndim == 2 and ideal.dtype == np.uint16
    # away from the stripe the ideal image is black: no ambient light, no inter-reflection
    rows = np.nonzero(ideal.max(axis=1) > 0)[0]
    assert rows.size > 0
    assert ideal[: max(rows.min() - 2, 0)].max() == 0
    stripe = render[ideal > 0.3 * ideal.max()]
    assert np.median(stripe[:, 2]) > 3 * np.median(stripe[:, 1])  # red dominates on the stripe


def test_failed_frames_cost_one_frame_and_the_worker_restarts(
    rendered: dict, tmp_path: Path
) -> None:
    good = rendered["results"][0].frame
    frames = [
        Frame(0, str(tmp_path / "missing.npz"), good.pose, str(tmp_path / "a"), 1),
        Frame(1, good.scene, good.pose, str(tmp_path / "b"), 1),
    ]
    with WorkerPool(1, tmp_path / "logs") as pool:
        res = sorted(pool.render(frames), key=lambda r: r.frame.index)
        assert not res[0].ok and "missing.npz" in res[0].error
        assert res[1].ok
        pool._workers[0].proc.kill()  # a crashed worker
        pool._workers[0].proc.wait()
        again = list(pool.render([Frame(2, good.scene, good.pose, str(tmp_path / "c"), 1)]))
        assert again[0].ok


def test_an_abandoned_render_leaves_no_worker_running(rendered: dict, tmp_path: Path) -> None:
    """Leaving ``render`` early (an interrupt, an error in the caller) kills the workers at once,
    and no worker starts after the pool is closed (a Ctrl-C used to leave an orphan)."""
    import weldgroove.simulate.blender.pool as pool_mod

    good = rendered["results"][0].frame
    started: list = []
    real = pool_mod._Worker.__init__

    def track(self, *a, **k):
        real(self, *a, **k)
        started.append(self)

    pool_mod._Worker.__init__ = track
    try:
        frames = [Frame(i, good.scene, good.pose, str(tmp_path / f"f{i}"), 1) for i in range(6)]
        with WorkerPool(2, tmp_path / "logs") as pool:
            it = pool.render(frames)
            next(it)
            with pytest.raises(KeyboardInterrupt):
                it.throw(KeyboardInterrupt)  # a Ctrl-C while the caller waits for a frame
            assert pool._closed and all(w is None for w in pool._workers)
            with pytest.raises(RuntimeError, match="closed"):
                pool._get(0)
        time.sleep(0.5)
        assert started and all(w.proc.poll() is not None for w in started)
    finally:
        pool_mod._Worker.__init__ = real


def test_a_timed_out_frame_costs_that_frame_only(rendered: dict, tmp_path: Path) -> None:
    good = rendered["results"][0].frame
    frames = [Frame(i, good.scene, good.pose, str(tmp_path / f"t{i}"), 1) for i in range(2)]
    with WorkerPool(1, tmp_path / "logs", frame_timeout=0.5) as pool:
        [first] = pool.render(frames[:1])
        assert not first.ok and "in 0.5 s" in first.error
        pool.timeout = 600.0
        again = list(pool.render(frames[1:]))
        assert again[0].ok, again[0].error
        # Leaving a render early skips its other frames; the pool goes on serving.
        it = pool.render(frames * 3)
        assert next(it).ok
        it.close()
        assert [r.ok for r in pool.render(frames[:1])] == [True]
