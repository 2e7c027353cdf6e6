"""Appearance of a Blender scene: Principled BSDF parameters, the ambient environment and the laser.

Pure Python (no bpy). Every scene draws its parameters from the documented ranges below with an
explicit ``numpy.random.Generator``; the worker maps them onto Blender nodes.

Ranges (``tjoint_geometry.md`` §8.5, proposals there; Blender's GGX α = roughness²):

========================  ==========================================================================
surface kind              Principled BSDF
========================  ==========================================================================
``ground`` (bevel)        metallic 1 − k_d with k_d ∈ [0.05, 0.2] (a small diffuse lobe); base colour
                          grey 0.50–0.62 (iron's normal-incidence reflectance ≈ 0.55); α across the
                          grinding lay 0.25–0.5 and along it 0.05–0.15, i.e. roughness √(α_x α_y)^½
                          and anisotropy from the ratio (tangent across the lay); grinding marks as
                          a fine bump across the lay (pitch 0.3–1 mm, strength 0.05–0.2).
``mill_scale`` (leg,      metallic 0–0.2, dark blue-grey base colour (value 0.12–0.3), roughness
brace wall)               0.75–0.95, a noise texture varying roughness (±0.1) and colour (±15 %).
``bead`` (root pass)      metallic 0.3–0.6, dark oxidised colour (value 0.18–0.35, straw or blue
                          tint), roughness 0.3–0.55; ripples across the seam (pitch 1–2.5 mm,
                          bump strength 0.2–0.5) plus noise, so glints are sparse.
========================  ==========================================================================

Environment: a uniform grey-white world (colour temperature varied ±10 %) of strength
0.002–0.03, i.e. a dim workshop seen through the scanner's short exposure. Laser: pure red,
power 0.6–1.6 × ``NOMINAL_LASER_POWER`` (the stripe on the leg near 70 % of full scale at 1×),
so that bright glints saturate in some scenes and not in others.

The ideal render (``IDEAL``) is fixed: every surface white diffuse (albedo 0.8), no world light,
direct light only.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from typing import Protocol

import numpy as np

__all__ = [
    "KINDS",
    "SURFACE_KINDS",
    "EnvironmentLook",
    "LaserLook",
    "SceneLook",
    "SurfaceLook",
    "ground_steel",
    "look_from_material",
    "mill_scale",
    "rippled_bead",
    "sample_look_for_materials",
    "sample_scene_look",
    "surface_kind",
]

KINDS = ("ground", "mill_scale", "bead")


@dataclass(frozen=True)
class SurfaceLook:
    """Principled BSDF parameters of one surface.

    Parameters
    ----------
    name : str
        Surface name (the scene's ``surface_names`` entry).
    kind : str
        One of ``KINDS``.
    base_color : tuple of 3 floats
        Linear RGB, 0–1.
    metallic, roughness, anisotropic : float
        Principled inputs, 0–1 (roughness² is GGX α).
    specular_ior_level : float
        Principled "Specular IOR Level" (0.5 = the IOR's own Fresnel).
    ripple_pitch : float
        Period of the bump ripples across the lay direction, mm (0 = none).
    ripple_strength : float
        Bump strength of the ripples, 0–1.
    noise_scale : float
        Size of the noise variation, mm (0 = none).
    noise_roughness : float
        Roughness variation by the noise, ±.
    noise_color : float
        Relative colour variation by the noise, ±.
    """

    name: str
    kind: str
    base_color: tuple[float, float, float]
    metallic: float
    roughness: float
    anisotropic: float = 0.0
    specular_ior_level: float = 0.5
    ripple_pitch: float = 0.0
    ripple_strength: float = 0.0
    noise_scale: float = 0.0
    noise_roughness: float = 0.0
    noise_color: float = 0.0


@dataclass(frozen=True)
class EnvironmentLook:
    """Uniform ambient world light: linear RGB colour and strength."""

    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    strength: float = 0.0


@dataclass(frozen=True)
class LaserLook:
    """Laser colour (linear RGB) and the spot light's power, W (scene units are mm)."""

    color: tuple[float, float, float] = (1.0, 0.0, 0.0)
    power: float = 3.0e6


@dataclass(frozen=True)
class SceneLook:
    """Everything about a scene's appearance that is sampled per scene."""

    surfaces: tuple[SurfaceLook, ...]
    environment: EnvironmentLook = field(default_factory=EnvironmentLook)
    laser: LaserLook = field(default_factory=LaserLook)
    seed: int = 0

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> SceneLook:
        d = json.loads(text)
        return cls(
            surfaces=tuple(
                SurfaceLook(**{**s, "base_color": tuple(s["base_color"])}) for s in d["surfaces"]
            ),
            environment=EnvironmentLook(
                **{**d["environment"], "color": tuple(d["environment"]["color"])}
            ),
            laser=LaserLook(**{**d["laser"], "color": tuple(d["laser"]["color"])}),
            seed=int(d["seed"]),
        )


NOMINAL_LASER_POWER = 3.0e6
"""Spot power, W, that puts the stripe on the simulator's mill-scale leg (albedo 0.75) at
midrange near 70 % of full scale in the 8-bit render (measured: 8e6 W saturated 58 % of the stripe
columns of a T-joint frame). The spot scaled into a fan keeps the point-light convention:
radiant intensity P / 4π per steradian)."""


def _anisotropy(alpha_across: float, alpha_along: float) -> tuple[float, float]:
    """Principled (roughness, anisotropic) for GGX α across (tangent) and along the lay.

    Cycles 4.x: α = roughness², aspect = √(1 − 0.9·anisotropic), α_T = α / aspect,
    α_B = α · aspect. Solving: α = √(α_T α_B), aspect = √(α_B / α_T).
    """
    alpha = np.sqrt(alpha_across * alpha_along)
    aspect2 = alpha_along / alpha_across
    aniso = float(np.clip((1.0 - aspect2) / 0.9, 0.0, 1.0))
    return float(np.sqrt(alpha)), aniso


def ground_steel(name: str, rng: np.random.Generator) -> SurfaceLook:
    """A freshly ground bevel (angle grinder, 40–80 grit): anisotropic metal with a little diffuse."""
    k_d = rng.uniform(0.05, 0.2)
    grey = rng.uniform(0.50, 0.62)
    rough, aniso = _anisotropy(rng.uniform(0.25, 0.5), rng.uniform(0.05, 0.15))
    return SurfaceLook(
        name=name,
        kind="ground",
        base_color=(grey, grey * 0.99, grey * 0.97),
        metallic=1.0 - k_d,
        roughness=rough,
        anisotropic=aniso,
        ripple_pitch=rng.uniform(0.3, 1.0),
        ripple_strength=rng.uniform(0.05, 0.2),
        noise_scale=rng.uniform(2.0, 8.0),
        noise_roughness=0.05,
        noise_color=0.05,
    )


def mill_scale(name: str, rng: np.random.Generator) -> SurfaceLook:
    """Hot-rolled plate or tube surface with mill scale: dark, mostly diffuse."""
    v = rng.uniform(0.12, 0.3)
    return SurfaceLook(
        name=name,
        kind="mill_scale",
        base_color=(v * 0.92, v * 0.96, v * 1.05),
        metallic=rng.uniform(0.0, 0.2),
        roughness=rng.uniform(0.75, 0.95),
        noise_scale=rng.uniform(3.0, 15.0),
        noise_roughness=0.1,
        noise_color=0.15,
    )


def rippled_bead(name: str, rng: np.random.Generator) -> SurfaceLook:
    """A root pass: rippled, oxidised weld metal with sparse glints."""
    v = rng.uniform(0.18, 0.35)
    tint = (1.05, 1.0, 0.85) if rng.random() < 0.5 else (0.9, 0.95, 1.1)
    return SurfaceLook(
        name=name,
        kind="bead",
        base_color=(v * tint[0], v * tint[1], v * tint[2]),
        metallic=rng.uniform(0.3, 0.6),
        roughness=rng.uniform(0.3, 0.55),
        ripple_pitch=rng.uniform(1.0, 2.5),
        ripple_strength=rng.uniform(0.2, 0.5),
        noise_scale=rng.uniform(0.5, 2.0),
        noise_roughness=0.1,
        noise_color=0.1,
    )


_MAKERS = {"ground": ground_steel, "mill_scale": mill_scale, "bead": rippled_bead}


def sample_scene_look(
    surface_kinds: dict[str, str], rng: np.random.Generator, seed: int = 0
) -> SceneLook:
    """Draw one scene's appearance.

    Parameters
    ----------
    surface_kinds : dict of str to str
        Surface name → kind (one of ``KINDS``), in the scene's surface order.
    rng : numpy.random.Generator
    seed : int
        Stored with the look (Cycles' sampling seed is derived from it per frame).

    Returns
    -------
    SceneLook
    """
    surfaces = []
    for name, kind in surface_kinds.items():
        if kind not in _MAKERS:
            raise ValueError(f"surface {name!r}: unknown kind {kind!r}, expected one of {KINDS}")
        surfaces.append(_MAKERS[kind](name, rng))
    warm = rng.uniform(-0.1, 0.1)
    env = EnvironmentLook(
        color=(1.0 + warm, 1.0, 1.0 - warm),
        strength=float(np.exp(rng.uniform(np.log(0.002), np.log(0.03)))),
    )
    laser = LaserLook(power=float(NOMINAL_LASER_POWER * rng.uniform(0.6, 1.6)))
    return SceneLook(surfaces=tuple(surfaces), environment=env, laser=laser, seed=int(seed))


SURFACE_KINDS = {
    "bevel": "ground",
    "root_face": "ground",
    "left_bevel": "ground",
    "right_bevel": "ground",
    "bead": "bead",
    "brace_wall": "mill_scale",
    "leg": "mill_scale",
    "left_surface": "mill_scale",
    "right_surface": "mill_scale",
    "left_plate": "mill_scale",
    "right_plate": "mill_scale",
}
"""Appearance kind of each surface name used by the simulator's scenes."""


def surface_kind(name: str) -> str:
    """The appearance kind (``KINDS``) of a surface name; unknown names count as mill scale."""
    return SURFACE_KINDS.get(name, "mill_scale")


class MaterialLike(Protocol):
    """The reflectance parameters of ``weldgroove.simulate.materials.Material``."""

    albedo: float
    specular: float
    roughness_across: float
    roughness_along: float
    fresnel0: float


def look_from_material(name: str, material: MaterialLike, rng: np.random.Generator) -> SurfaceLook:
    """Map the fast backend's reflectance model onto Principled BSDF, plus per-scene textures.

    The fast backend's BRDF is k_d/π + k_s·GGX(α_along, α_across)·F(F0). Principled with one base
    colour c and metallic m gives a metal lobe of reflectance ≈ m·c and a diffuse lobe (1 − m)·c
    (its small dielectric specular is kept at F0 = 0.04). Matching both lobes:
    c = k_s·F0 + k_d and m = k_s·F0 / c. The GGX α's map exactly (``_anisotropy``), the tangent
    running across the lay. The surface's kind adds its textures (grinding marks, ripples, noise)
    drawn from the ranges of the module docstring; they change shading normals only, never
    positions.

    Parameters
    ----------
    name : str
        Surface name.
    material : Material
        ``weldgroove.simulate.materials.Material`` (or anything with its fields).
    rng : numpy.random.Generator

    Returns
    -------
    SurfaceLook
    """
    kind = surface_kind(name)
    base = _MAKERS[kind](name, rng)
    metal = material.specular * material.fresnel0
    c = float(np.clip(metal + material.albedo, 1e-3, 1.0))
    m = float(np.clip(metal / c, 0.0, 1.0))
    rough, aniso = _anisotropy(material.roughness_across, material.roughness_along)
    tint = np.asarray(base.base_color) / max(float(np.mean(base.base_color)), 1e-6)
    color = tuple(float(v) for v in np.clip(c * tint, 0.0, 1.0))
    return replace(base, base_color=color, metallic=m, roughness=min(rough, 1.0), anisotropic=aniso)


def sample_look_for_materials(
    surface_names: tuple[str, ...],
    materials: dict[str, MaterialLike],
    rng: np.random.Generator,
    seed: int = 0,
) -> SceneLook:
    """One scene's appearance from the simulator's per-surface materials.

    Parameters
    ----------
    surface_names : tuple of str
        The scene's surfaces, in ``face_surface`` order.
    materials : dict of str to Material
    rng : numpy.random.Generator
    seed : int

    Returns
    -------
    SceneLook
        Surfaces from ``look_from_material``; environment and laser power drawn as in
        ``sample_scene_look``.
    """
    surfaces = tuple(look_from_material(n, materials[n], rng) for n in surface_names)
    base = sample_scene_look({}, rng, seed=seed)
    return SceneLook(
        surfaces=surfaces, environment=base.environment, laser=base.laser, seed=int(seed)
    )
