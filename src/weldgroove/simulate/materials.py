"""Surface materials and their reflectance (BRDF): diffuse lobe plus an anisotropic glossy lobe.

Values follow ``docs/reference/tjoint_geometry.md`` §8.5 (proposals, unverified): a ground bevel
is glossy and anisotropic (smooth along the grinding lay, rough across it) with a small diffuse
part; mill-scale on the leg is mostly diffuse; the rippled, oxidised root bead is mostly diffuse
with sparse glints.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Material:
    """Reflectance of one surface.

    Parameters
    ----------
    name : str
        Identifier (``ground_bevel``, ``mill_scale``, ``root_bead``, ...).
    albedo : float
        Diffuse albedo k_d (Lambertian), 0–1.
    specular : float
        Weight k_s of the glossy (microfacet) lobe, 0–1.
    roughness_across : float
        GGX α across the lay (the wider lobe).
    roughness_along : float
        GGX α along the lay (the narrow lobe); the lay is the scene's per-face direction.
    fresnel0 : float
        Normal-incidence Fresnel reflectance (steel at 658 nm ≈ 0.55).
    speckle_sigma : float
        Standard deviation of speckle range jitter on this surface, mm.
    glint_density : float
        Fraction of faces that carry a glint (a facet k_s boost), 0–1 (bead ripples).
    glint_gain : float
        Factor on k_s for glint faces.
    """

    name: str
    albedo: float
    specular: float
    roughness_across: float
    roughness_along: float
    fresnel0: float = 0.55
    speckle_sigma: float = 0.015
    glint_density: float = 0.0
    glint_gain: float = 1.0

    def __post_init__(self) -> None:
        for k in ("albedo", "specular", "fresnel0", "glint_density"):
            v = getattr(self, k)
            if not (0.0 <= v <= 1.0):
                raise ValueError(f"material {self.name!r}: {k} must be in [0, 1], got {v}")
        for k in ("roughness_across", "roughness_along"):
            v = getattr(self, k)
            if not (0.005 <= v <= 2.0):
                raise ValueError(f"material {self.name!r}: {k} must be in [0.005, 2], got {v}")
        if self.speckle_sigma < 0 or self.glint_gain < 0:
            raise ValueError(f"material {self.name!r}: speckle_sigma and glint_gain must be >= 0")

    def scaled(self, **factors: float) -> Material:
        """A copy with the named fields multiplied by the given factors (clipped to valid ranges)."""
        vals = {}
        for k, f in factors.items():
            v = getattr(self, k) * f
            if k in ("albedo", "specular", "fresnel0", "glint_density"):
                v = float(np.clip(v, 0.0, 1.0))
            elif k.startswith("roughness"):
                v = float(np.clip(v, 0.005, 2.0))
            vals[k] = v
        return replace(self, **vals)


GROUND_BEVEL = Material(
    "ground_bevel",
    albedo=0.12,
    specular=0.6,
    roughness_across=0.35,
    roughness_along=0.10,
    speckle_sigma=0.04,
)
MILL_SCALE = Material(
    "mill_scale",
    albedo=0.75,
    specular=0.08,
    roughness_across=0.8,
    roughness_along=0.8,
    speckle_sigma=0.015,
)
ROOT_BEAD = Material(
    "root_bead",
    albedo=0.45,
    specular=0.25,
    roughness_across=0.3,
    roughness_along=0.3,
    speckle_sigma=0.03,
    glint_density=0.03,
    glint_gain=3.0,
)
BRACE_WALL = Material(
    "brace_wall",
    albedo=0.7,
    specular=0.1,
    roughness_across=0.7,
    roughness_along=0.7,
    speckle_sigma=0.015,
)
ROLLED_PLATE = Material(
    "rolled_plate",
    albedo=0.7,
    specular=0.1,
    roughness_across=0.7,
    roughness_along=0.7,
    speckle_sigma=0.015,
)

#: Default material of each surface name used by the scenes.
DEFAULT_MATERIALS: dict[str, Material] = {
    "brace_wall": BRACE_WALL,
    "bevel": GROUND_BEVEL,
    "root_face": GROUND_BEVEL,
    "bead": ROOT_BEAD,
    "leg": MILL_SCALE,
    "left_surface": ROLLED_PLATE,
    "right_surface": ROLLED_PLATE,
    "left_bevel": GROUND_BEVEL,
    "right_bevel": GROUND_BEVEL,
}


def brdf(
    wi: np.ndarray,
    wo: np.ndarray,
    n: np.ndarray,
    lay: np.ndarray,
    albedo: np.ndarray,
    specular: np.ndarray,
    alpha_across: np.ndarray,
    alpha_along: np.ndarray,
    fresnel0: np.ndarray,
) -> np.ndarray:
    """Diffuse + anisotropic GGX reflectance, 1/sr, vectorised over points.

    Parameters
    ----------
    wi, wo : ndarray (N, 3)
        Unit directions from the surface point towards the light and towards the viewer.
    n : ndarray (N, 3)
        Unit surface normals.
    lay : ndarray (N, 3)
        Lay direction (need not be exactly tangent; it is projected onto the surface).
    albedo, specular, alpha_across, alpha_along, fresnel0 : ndarray (N,)
        Per-point material parameters (see :class:`Material`).

    Returns
    -------
    ndarray (N,)
        f = k_d/π + k_s·D(h)·F(wo·h) / (4 (wi·h)²)  (Kelemen's approximation of the
        Cook–Torrance geometry term), 0 where either direction is below the surface.
    """
    ci = np.sum(wi * n, axis=-1)
    co = np.sum(wo * n, axis=-1)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    t = lay - np.sum(lay * n, axis=-1, keepdims=True) * n
    t /= np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
    b = np.cross(n, t)
    ht, hb, hn = np.sum(h * t, -1), np.sum(h * b, -1), np.sum(h * n, -1)
    ax, ay = alpha_along, alpha_across
    d = 1.0 / (np.pi * ax * ay * ((ht / ax) ** 2 + (hb / ay) ** 2 + hn**2) ** 2)
    wh = np.clip(np.sum(wo * h, -1), 0.0, 1.0)
    f = fresnel0 + (1 - fresnel0) * (1 - wh) ** 5
    spec = specular * d * f / (4 * np.maximum(np.sum(wi * h, -1), 1e-3) ** 2)
    out = albedo / np.pi + spec
    return np.where((ci > 0) & (co > 0), out, 0.0)


def sample_ggx_normal(
    n: np.ndarray,
    lay: np.ndarray,
    alpha_across: np.ndarray,
    alpha_along: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Random microfacet normals from the anisotropic GGX distribution around ``n`` (N, 3)."""
    t = lay - np.sum(lay * n, axis=-1, keepdims=True) * n
    t /= np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
    b = np.cross(n, t)
    u1 = rng.random(len(n))
    u2 = rng.random(len(n))
    # slope-space sampling of GGX: tan θ_m along each axis scaled by its α
    phi = 2 * np.pi * u2
    r = np.sqrt(u1 / np.maximum(1 - u1, 1e-9))
    sx = alpha_along * r * np.cos(phi)
    sy = alpha_across * r * np.sin(phi)
    m = n - sx[:, None] * t - sy[:, None] * b
    return m / np.linalg.norm(m, axis=-1, keepdims=True)
