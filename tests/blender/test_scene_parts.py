"""Camera, laser fan, looks and job files of the Blender backend (pure numpy, no bpy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from weldgroove.sensor import ScannerSpec
from weldgroove.simulate.blender.camera import blender_camera, laser_fan, scanner_camera
from weldgroove.simulate.blender.job import RenderSettings, SceneJob, make_job
from weldgroove.simulate.blender.looks import (
    _anisotropy,
    look_from_material,
    sample_scene_look,
)
from weldgroove.simulate.blender.prism import vgroove_prism
from weldgroove.simulate.materials import DEFAULT_MATERIALS


def test_camera_sees_the_field_and_sits_on_the_baseline() -> None:
    spec = ScannerSpec()
    cam = scanner_camera(spec, 640, 480)
    np.testing.assert_allclose(cam.center, spec.camera_center)
    z = np.array([140.0, 320.0])
    half = np.tan(spec.fan_half_angle) * (z - spec.fan_origin_z)
    corners = np.array([[s * h, 0.0, zz] for zz, h in zip(z, half, strict=True) for s in (-1, 1)])
    uv = cam.project(corners)
    assert np.all(uv[:, 0] > -0.5) and np.all(uv[:, 0] < 639.5)
    assert np.all(uv[:, 1] > -0.5) and np.all(uv[:, 1] < 479.5)
    # the optical axis passes through the midrange point; depth moves the line down the image
    mid = cam.project(np.array([[0.0, 0.0, spec.z_mid], [0.0, 0.0, spec.z_mid + 10]]))
    assert mid[0, 0] == pytest.approx(319.5)
    assert mid[1, 1] > mid[0, 1]
    # angle between the camera's line of sight and the laser plane at midrange
    d = np.array([0.0, 0.0, spec.z_mid]) - cam.center
    assert np.degrees(np.arcsin(abs(d[1]) / np.linalg.norm(d))) == pytest.approx(20.0)


def test_blender_camera_round_trip() -> None:
    cam = scanner_camera(ScannerSpec(), 320, 240)
    b = blender_camera(cam)
    f = b.lens / b.sensor_width * 320
    assert f == pytest.approx(cam.K[0, 0])
    assert 320 / 2 - b.shift_x * 320 - 0.5 == pytest.approx(cam.K[0, 2])
    assert 240 / 2 + b.shift_y * 320 - 0.5 == pytest.approx(cam.K[1, 2])
    R = b.T_sensor_camera[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(-R[:, 2], cam.R[:, 2])  # Blender cameras look down their −Z


def test_laser_fan_thickness_in_pixels() -> None:
    spec = ScannerSpec()
    cam = scanner_camera(spec, 640, 480)
    fan = laser_fan(spec, cam, line_px=7.0)
    p = np.array([0.0, 0.0, spec.z_mid])
    h = fan.thickness_mid / 2
    dy = np.array([0.0, h, 0.0])
    v = cam.project(np.stack([p - dy, p + dy]))[:, 1]
    assert abs(v[1] - v[0]) == pytest.approx(7.0, rel=1e-3)
    assert fan.spot_size == pytest.approx(2 * 1.08 * spec.fan_half_angle)
    np.testing.assert_allclose(fan.T_sensor_light[:3, 3], spec.laser_origin)
    np.testing.assert_allclose(fan.T_sensor_light[:3, 2], [0, 0, -1])  # spot shines along +z


@pytest.mark.parametrize(("a_across", "a_along"), [(0.35, 0.10), (0.5, 0.05), (0.8, 0.8)])
def test_anisotropy_maps_the_two_alphas_exactly(a_across: float, a_along: float) -> None:
    rough, aniso = _anisotropy(a_across, a_along)
    aspect = np.sqrt(1 - 0.9 * aniso)
    alpha = rough**2
    assert alpha / aspect == pytest.approx(a_across)
    assert alpha * aspect == pytest.approx(a_along)


def test_material_mapping_keeps_both_lobes() -> None:
    m = DEFAULT_MATERIALS["bevel"]
    look = look_from_material("bevel", m, np.random.default_rng(0))
    c = np.mean(look.base_color)
    assert look.kind == "ground"
    assert look.metallic * c == pytest.approx(m.specular * m.fresnel0, rel=0.02)
    assert (1 - look.metallic) * c == pytest.approx(m.albedo, rel=0.02)
    assert look.anisotropic > 0.5
    leg = look_from_material("leg", DEFAULT_MATERIALS["leg"], np.random.default_rng(0))
    assert leg.kind == "mill_scale" and leg.metallic < 0.1


def test_job_file_round_trip(tmp_path: Path) -> None:
    spec = ScannerSpec()
    prism = vgroove_prism()
    look = sample_scene_look(prism.surface_kinds, np.random.default_rng(2), seed=2)
    job = make_job(
        prism.vertices, prism.faces, prism.face_surface, prism.lay, look, spec, RenderSettings()
    )
    back = SceneJob.load(job.save(tmp_path / "j.npz"))
    np.testing.assert_array_equal(back.faces, job.faces)
    np.testing.assert_allclose(back.camera.T_sensor_camera, job.camera.T_sensor_camera)
    assert back.look == job.look
    assert back.render == job.render
    with pytest.raises(ValueError, match="face_surface"):
        make_job(
            prism.vertices,
            prism.faces,
            prism.face_surface[:-1],
            prism.lay,
            look,
            spec,
            RenderSettings(),
        )
