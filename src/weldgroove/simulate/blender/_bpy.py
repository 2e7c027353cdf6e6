"""Everything that touches bpy: build the Blender scene and render one scanner step.

Imported only inside a worker process (``worker.py``); the main package never imports bpy.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import bpy  # type: ignore[import-not-found]
import numpy as np
from mathutils import Matrix  # type: ignore[import-not-found]

from .job import SceneJob
from .looks import SurfaceLook

IDEAL_ALBEDO = 0.8


def _reset() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def _render_settings(scene: bpy.types.Scene, job: SceneJob) -> None:
    r = job.render
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.caustics_reflective = True
    scene.cycles.caustics_refractive = False
    scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.transmission_bounces = 0
    scene.cycles.volume_bounces = 0
    scene.cycles.transparent_max_bounces = 0
    scene.cycles.use_auto_tile = False
    scene.render.resolution_x = r.width
    scene.render.resolution_y = r.height
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = 1.0
    scene.render.pixel_aspect_y = 1.0
    scene.render.threads_mode = "FIXED"
    scene.render.threads = r.threads
    scene.render.use_persistent_data = True
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.display_settings.display_device = "sRGB"
    scene.render.dither_intensity = 0.0
    vl = scene.view_layers[0]
    vl.use_pass_position = True
    vl.use_pass_z = True


def _mesh(job: SceneJob) -> bpy.types.Object:
    v, f = job.vertices, job.faces
    me = bpy.data.meshes.new("joint")
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", v.astype(np.float32).ravel())
    me.loops.add(3 * len(f))
    me.loops.foreach_set("vertex_index", f.astype(np.int32).ravel())
    me.polygons.add(len(f))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(f), 3, dtype=np.int32))
    me.update(calc_edges=True)
    me.polygons.foreach_set("material_index", job.face_surface.astype(np.int32))
    me.polygons.foreach_set("use_smooth", np.ones(len(f), bool))
    # smooth normals on the round bead, sharp corners between the flat faces of plates and walls
    me.set_sharp_from_angle(angle=math.radians(job.render.smooth_angle))
    lay = me.attributes.new("lay", "FLOAT_VECTOR", "FACE")
    lay.data.foreach_set("vector", job.lay.astype(np.float32).ravel())
    me.validate()
    me.update()
    obj = bpy.data.objects.new("joint", me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _principled(look: SurfaceLook, seed: int) -> bpy.types.Material:
    mat = bpy.data.materials.new(look.name)
    mat.use_nodes = True
    nt = mat.node_tree
    nodes, links = nt.nodes, nt.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*look.base_color, 1.0)
    bsdf.inputs["Metallic"].default_value = look.metallic
    bsdf.inputs["Roughness"].default_value = look.roughness
    bsdf.inputs["Anisotropic"].default_value = look.anisotropic
    bsdf.inputs["Specular IOR Level"].default_value = look.specular_ior_level

    geo = nodes.new("ShaderNodeNewGeometry")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_type = "GEOMETRY"
    attr.attribute_name = "lay"
    # tangent across the lay: Cycles stretches the roughness along the tangent (α_T = α/aspect)
    across = nodes.new("ShaderNodeVectorMath")
    across.operation = "CROSS_PRODUCT"
    links.new(geo.outputs["Normal"], across.inputs[0])
    links.new(attr.outputs["Vector"], across.inputs[1])
    if look.anisotropic > 0:
        links.new(across.outputs["Vector"], bsdf.inputs["Tangent"])

    normal_out = None
    if look.ripple_pitch > 0 and look.ripple_strength > 0:
        # ripples: a sine of the coordinate along the lay direction (across the seam for a bead,
        # grinding marks across the lay for a bevel)
        along = nodes.new("ShaderNodeVectorMath")
        along.operation = "DOT_PRODUCT"
        links.new(geo.outputs["Position"], along.inputs[0])
        links.new(
            attr.outputs["Vector"] if look.kind == "bead" else across.outputs["Vector"],
            along.inputs[1],
        )
        phase = nodes.new("ShaderNodeMath")
        phase.operation = "MULTIPLY"
        phase.inputs[1].default_value = 2 * math.pi / look.ripple_pitch
        links.new(along.outputs["Value"], phase.inputs[0])
        sine = nodes.new("ShaderNodeMath")
        sine.operation = "SINE"
        links.new(phase.outputs["Value"], sine.inputs[0])
        bump = nodes.new("ShaderNodeBump")
        bump.inputs["Strength"].default_value = look.ripple_strength
        bump.inputs["Distance"].default_value = 0.05
        links.new(sine.outputs["Value"], bump.inputs["Height"])
        normal_out = bump.outputs["Normal"]

    if look.noise_scale > 0:
        tex = nodes.new("ShaderNodeTexNoise")
        tex.noise_dimensions = "4D"
        tex.inputs["Scale"].default_value = 1.0 / look.noise_scale
        tex.inputs["Detail"].default_value = 4.0
        tex.inputs["W"].default_value = float(seed % 1000)
        links.new(geo.outputs["Position"], tex.inputs["Vector"])
        rmap = nodes.new("ShaderNodeMapRange")
        rmap.inputs["To Min"].default_value = max(0.0, look.roughness - look.noise_roughness)
        rmap.inputs["To Max"].default_value = min(1.0, look.roughness + look.noise_roughness)
        links.new(tex.outputs["Fac"], rmap.inputs["Value"])
        links.new(rmap.outputs["Result"], bsdf.inputs["Roughness"])
        cmap = nodes.new("ShaderNodeMapRange")
        cmap.inputs["To Min"].default_value = 1.0 - look.noise_color
        cmap.inputs["To Max"].default_value = 1.0 + look.noise_color
        links.new(tex.outputs["Fac"], cmap.inputs["Value"])
        mult = nodes.new("ShaderNodeVectorMath")
        mult.operation = "SCALE"
        mult.inputs[0].default_value = look.base_color
        links.new(cmap.outputs["Result"], mult.inputs["Scale"])
        links.new(mult.outputs["Vector"], bsdf.inputs["Base Color"])
    if normal_out is not None:
        links.new(normal_out, bsdf.inputs["Normal"])
    return mat


def _ideal_material() -> bpy.types.Material:
    mat = bpy.data.materials.new("ideal")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    dif = nodes.new("ShaderNodeBsdfDiffuse")
    dif.inputs["Color"].default_value = (IDEAL_ALBEDO, IDEAL_ALBEDO, IDEAL_ALBEDO, 1.0)
    dif.inputs["Roughness"].default_value = 0.0
    mat.node_tree.links.new(dif.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _world(job: SceneJob) -> bpy.types.World:
    world = bpy.data.worlds.new("ambient")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    env = job.look.environment
    bg.inputs["Color"].default_value = (*env.color, 1.0)
    bg.inputs["Strength"].default_value = env.strength
    return world


def _camera(job: SceneJob) -> bpy.types.Object:
    c = job.camera
    cam = bpy.data.cameras.new("scanner_camera")
    cam.type = "PERSP"
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = c.sensor_width
    cam.lens = c.lens
    cam.shift_x = c.shift_x
    cam.shift_y = c.shift_y
    cam.clip_start = 1.0
    cam.clip_end = 5000.0
    obj = bpy.data.objects.new("scanner_camera", cam)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.scene.camera = obj
    return obj


def _laser(job: SceneJob) -> bpy.types.Object:
    lz = job.laser
    light = bpy.data.lights.new("laser", "SPOT")
    light.spot_size = lz.spot_size
    light.spot_blend = lz.spot_blend
    light.shadow_soft_size = 0.0
    light.use_soft_falloff = False
    light.color = job.look.laser.color
    light.energy = job.look.laser.power
    obj = bpy.data.objects.new("laser", light)
    bpy.context.scene.collection.objects.link(obj)
    return obj


class BlenderScene:
    """A built Blender scene that renders scanner steps of one ``SceneJob``."""

    def __init__(self, job: SceneJob) -> None:
        self.job = job
        self.scene = _reset()
        _render_settings(self.scene, job)
        self.obj = _mesh(job)
        for look in job.look.surfaces:
            self.obj.data.materials.append(_principled(look, job.look.seed))
        self.ideal_mat = _ideal_material()
        self.world = _world(job)
        self.black = bpy.data.worlds.new("black")
        self.black.use_nodes = True
        self.black.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
        self.cam = _camera(job)
        self.laser = _laser(job)

    def _pose(self, T_world_sensor: np.ndarray) -> None:
        T = np.asarray(T_world_sensor, float)
        self.cam.matrix_world = Matrix((T @ self.job.camera.T_sensor_camera).tolist())
        self.laser.matrix_world = Matrix((T @ self.job.laser.T_sensor_light).tolist())

    def render(self, T_world_sensor: np.ndarray, prefix: str, seed: int) -> dict[str, float]:
        """Render the photoreal image + EXR and the ideal image of one scanner step.

        Writes ``{prefix}_render.png`` (8-bit sRGB RGB), ``{prefix}.exr`` (multilayer: Combined,
        Depth, Position) and ``{prefix}_ideal.png`` (16-bit grayscale). Returns timings, s.
        """
        r = self.job.render
        sc = self.scene
        vl = sc.view_layers[0]
        self._pose(T_world_sensor)
        Path(prefix).parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        # photoreal
        sc.world = self.world
        vl.material_override = None
        self.laser.data.color = self.job.look.laser.color
        self.laser.data.energy = self.job.look.laser.power
        sc.cycles.samples = r.samples
        sc.cycles.seed = seed
        sc.cycles.max_bounces = r.max_bounces
        sc.cycles.glossy_bounces = r.max_bounces
        sc.cycles.diffuse_bounces = min(2, r.max_bounces)
        vl.use_pass_position = True
        vl.use_pass_z = True
        st = sc.render.image_settings
        st.file_format = "OPEN_EXR_MULTILAYER"
        st.color_depth = "32"
        st.exr_codec = "ZIP"
        sc.render.filepath = prefix + ".exr"
        bpy.ops.render.render(write_still=True)
        st.file_format = "PNG"
        st.color_mode = "RGB"
        st.color_depth = "8"
        st.compression = 15
        bpy.data.images["Render Result"].save_render(prefix + "_render.png", scene=sc)
        t1 = time.perf_counter()
        # ideal: white diffuse everywhere, no ambient light, direct light only
        sc.world = self.black
        vl.material_override = self.ideal_mat
        self.laser.data.color = (1.0, 1.0, 1.0)
        self.laser.data.energy = r.ideal_power
        sc.cycles.samples = r.ideal_samples
        sc.cycles.max_bounces = 0
        sc.cycles.glossy_bounces = 0
        sc.cycles.diffuse_bounces = 0
        vl.use_pass_position = False
        vl.use_pass_z = False
        bpy.ops.render.render(write_still=False)
        st.color_mode = "BW"
        st.color_depth = "16"
        bpy.data.images["Render Result"].save_render(prefix + "_ideal.png", scene=sc)
        t2 = time.perf_counter()
        return {"render_s": t1 - t0, "ideal_s": t2 - t1}
