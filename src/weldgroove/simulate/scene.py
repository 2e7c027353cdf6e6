"""World-frame triangle meshes of joint patches, with surface ids, materials and feature curves.

A T-joint scene is a patch of the joint around an angle φ₀: consecutive normal sections Π(φ_j)
of the saddle curve, spaced ``seam_step`` mm along the seam, each sampled with the same number of
vertices per surface and swept into grid triangulations (leg, bevel, root face, bead). The brace
outer wall is the exact brace cylinder, meshed along its generator lines from each section's outer
bevel edge W. Every vertex lies on its analytic surface; the facets' chord error stays below
0.01 mm: leg samples every √(8·0.004·R/c²) mm (2–8 mm) across the seam, 1.5 mm along it; the bevel
step adapts to its waviness (≤ 0.004 mm sag, 1 mm when flat); 32 samples on the bead arc and 10 on
each toe fillet.

``feature_curves`` (K, S, 3) are the five feature points of every section, in world coordinates;
:func:`ground_truth` intersects them with a pose's laser plane, which is the geometric ground truth
in the sensor frame. P1, P2 and P4 are edges of the 3D surfaces, so their crossing with any laser
plane is exact for a tilted or rolled sensor (up to the linear interpolation between sections,
< 0.005 mm, tested). P3 and P5 are defined in the normal section Π (half way along the bead arc;
the wall tangent line ∩ leg); for a laser plane tilted out of Π their crossing is the
section-defined point, not a re-derivation inside the tilted plane. For P5 that differs by
≤ 0.04 mm at ±5° tilt (checked by intersecting a wall line fitted in the tilted plane with the leg
hits).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.tjoint import GroovePrep, TJointSpec, _saddle_derivative, tjoint_sections
from ..geometry.vgroove import SURFACES as VGROOVE_SURFACES
from ..geometry.vgroove import VGrooveSpec, vgroove_section
from .materials import DEFAULT_MATERIALS, Material

__all__ = [
    "TJOINT_SURFACES",
    "Scene",
    "build_scene",
    "build_tjoint_scene",
    "build_vgroove_scene",
    "ground_truth",
    "seam_phis",
]

TJOINT_SURFACES = ("brace_wall", "bevel", "bead", "leg", "root_face")


@dataclass(frozen=True)
class Scene:
    """A triangle mesh in the world frame with everything the renderers need.

    Attributes
    ----------
    vertices : ndarray (V, 3) float64
        mm.
    faces : ndarray (F, 3) int64
        Counter-clockwise seen from the air side (normals point out of the metal).
    face_surface : ndarray (F,) int
        Index into ``surface_names``.
    surface_names : tuple of str
    materials : dict of str to Material
        Material of each surface name.
    feature_curves : ndarray (K, S, 3)
        Feature points of S sections (T-joint) or of the prism ends (V-groove), world mm.
    face_lay : ndarray (F, 3)
        Unit lay (grinding / rolling) direction per face, for anisotropic reflectance.
    groove_type : str
        ``"tjoint"`` or ``"vgroove"``.
    info : dict
        Construction parameters (joint spec, prep, patch centre) for metadata.
    section_phi, section_psi, section_groove_angle, section_root_width : ndarray (S,)
        Per-section values (T-joint); length-1 arrays for a V-groove.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_surface: np.ndarray
    surface_names: tuple[str, ...]
    materials: dict[str, Material]
    feature_curves: np.ndarray
    face_lay: np.ndarray
    groove_type: str
    info: dict = field(default_factory=dict)
    section_phi: np.ndarray = field(default_factory=lambda: np.zeros(1))
    section_psi: np.ndarray = field(default_factory=lambda: np.zeros(1))
    section_groove_angle: np.ndarray = field(default_factory=lambda: np.zeros(1))
    section_root_width: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @property
    def face_normals(self) -> np.ndarray:
        """Unit normals (F, 3), pointing into the air."""
        v = self.vertices[self.faces]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def surface_id(self, name: str) -> int:
        try:
            return self.surface_names.index(name)
        except ValueError:
            raise ValueError(
                f"scene has no surface {name!r}; it has {self.surface_names}"
            ) from None

    def material_arrays(self) -> dict[str, np.ndarray]:
        """Per-surface material parameters as arrays indexed by surface id."""
        mats = [self.materials[s] for s in self.surface_names]
        keys = (
            "albedo", "specular", "roughness_across", "roughness_along", "fresnel0",
            "speckle_sigma", "glint_density", "glint_gain",
        )  # fmt: skip
        return {k: np.array([getattr(m, k) for m in mats], float) for k in keys}


def _grid_faces(n_rows: int, n_cols: int, offset: int) -> np.ndarray:
    """Two triangles per quad of an (n_rows, n_cols) vertex grid stored row-major."""
    j, i = np.meshgrid(np.arange(n_rows - 1), np.arange(n_cols - 1), indexing="ij")
    a = (j * n_cols + i).ravel() + offset
    b = a + n_cols
    return np.concatenate(
        [np.stack([a, b, b + 1], axis=1), np.stack([a, b + 1, a + 1], axis=1)], axis=0
    )


class _MeshBuilder:
    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.surf: list[np.ndarray] = []
        self.lay: list[np.ndarray] = []
        self.n = 0

    def add_grid(self, grid: np.ndarray, surface: int, air_ref: np.ndarray, lay: np.ndarray):
        """Add an (R, C, 3) vertex grid; ``air_ref`` (R-1, C-1, 3) or broadcastable points to the
        air side of each quad; ``lay`` likewise gives each quad's lay direction."""
        r, c = grid.shape[:2]
        f = _grid_faces(r, c, self.n)
        v = grid.reshape(-1, 3)
        tri = np.concatenate([v, np.zeros((0, 3))])[f - self.n]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        ref = np.broadcast_to(air_ref, (r - 1, c - 1, 3)).reshape(-1, 3)
        ref = np.concatenate([ref, ref])
        flip = np.sum(nrm * ref, axis=1) < 0
        f[flip] = f[flip][:, [0, 2, 1]]
        lay_q = np.broadcast_to(lay, (r - 1, c - 1, 3)).reshape(-1, 3)
        self.verts.append(v)
        self.faces.append(f)
        self.surf.append(np.full(len(f), surface, dtype=np.int64))
        self.lay.append(np.concatenate([lay_q, lay_q]))
        self.n += len(v)

    def build(self):
        verts = np.concatenate(self.verts)
        faces = np.concatenate(self.faces)
        v = verts[faces]
        area2 = np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        keep = area2 > 1e-12  # drop degenerate triangles (e.g. where a strip pinches)
        lay = np.concatenate(self.lay)
        lay = lay / np.linalg.norm(lay, axis=1, keepdims=True)
        return verts, faces[keep], np.concatenate(self.surf)[keep], lay[keep]


def seam_phis(spec: TJointSpec, phi_center: float, half_length: float, step: float) -> np.ndarray:
    """Angles φ (degrees) spaced ``step`` mm of saddle-curve arc length over ±``half_length`` mm
    around ``phi_center``."""
    # arc length from a fine φ grid; the curve length per degree varies by < a factor 3
    rate = np.linalg.norm(_saddle_derivative(spec, phi_center), axis=-1) * np.pi / 180.0
    span = 1.5 * half_length / max(rate, 1e-6)
    fine = np.linspace(phi_center - span, phi_center + span, 4001)
    d = np.linalg.norm(_saddle_derivative(spec, fine), axis=-1) * np.radians(fine[1] - fine[0])
    s = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]))])
    s -= np.interp(phi_center, fine, s)
    n = int(np.ceil(half_length / step))
    targets = np.arange(-n, n + 1) * step
    targets = targets[(targets >= s[0]) & (targets <= s[-1])]
    return np.interp(targets, s, fine)


def _lift(frame, j_pts: np.ndarray) -> np.ndarray:
    """(S, N, 2) section points → (S, N, 3) world points."""
    return (
        frame.origin[:, None, :]
        + j_pts[..., 0:1] * frame.u[:, None, :]
        + j_pts[..., 1:2] * frame.n[:, None, :]
    )


def _rot90(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _quad_mean(a: np.ndarray) -> np.ndarray:
    """Mean of the four corners of each quad of an (R, C, D) grid → (R-1, C-1, D)."""
    return 0.25 * (a[:-1, :-1] + a[1:, :-1] + a[:-1, 1:] + a[1:, 1:])


def build_tjoint_scene(
    spec: TJointSpec,
    prep: GroovePrep,
    phi_center: float,
    half_length: float = 50.0,
    seam_step: float = 1.5,
    wall_length: float = 150.0,
    leg_length: float = 260.0,
    leg_step: float | None = None,
    bevel_step: float | None = None,
    materials: dict[str, Material] | None = None,
    info: dict | None = None,
) -> Scene:
    """Mesh a patch of a T/Y joint around ``phi_center`` (degrees).

    Parameters
    ----------
    spec, prep : TJointSpec, GroovePrep
    phi_center : float
        Centre of the patch, degrees.
    half_length : float
        Half length of the patch along the seam, mm.
    seam_step : float
        Spacing of the sections along the seam, mm.
    wall_length : float
        Length of brace outer wall above the bevel, mm.
    leg_length : float
        Extent of the leg surface from the section origin along u_c, mm.
    leg_step : float, optional
        Spacing of leg samples across the seam, mm (default: chord error ≤ 0.004 mm on the leg
        ellipse, sqrt(8·0.004·R/c²), between 2 and 8 mm).
    bevel_step : float, optional
        Spacing of bevel samples, mm (default: adaptive to the waviness, chord error ≤ 0.004 mm).
    materials : dict, optional
        Material per surface name (defaults from :data:`DEFAULT_MATERIALS`).
    info : dict, optional
        Extra metadata stored on the scene.

    Returns
    -------
    Scene
    """
    phis = seam_phis(spec, phi_center, half_length, seam_step)
    sec = tjoint_sections(spec, prep, phis, bevel_step=bevel_step, n_arc=32)
    fr = sec.frame
    S = len(phis)
    mb = _MeshBuilder()
    t_q = 0.5 * (fr.t[:-1] + fr.t[1:])[:, None, :]
    # brace outer wall: generator lines of the brace cylinder from W
    a = spec.brace_axis
    w3 = _lift(fr, sec.points[:, 0:1])[:, 0]
    lam = np.linspace(0.0, wall_length, 3)
    wall = w3[:, None, :] + lam[None, :, None] * a
    mb.add_grid(wall, 0, _quad_mean(np.broadcast_to(sec.wall_normal_3d[:, None], wall.shape)), t_q)
    # bevel (O_f → W); air on the groove side: −90° from the bevel direction
    bev3 = _lift(fr, sec.bevel)
    ref2 = -_rot90(np.diff(sec.bevel, axis=1))
    ref3 = ref2[..., 0:1] * fr.u[:, None] + ref2[..., 1:2] * fr.n[:, None]
    mb.add_grid(bev3, 1, 0.5 * (ref3[:-1] + ref3[1:]), t_q)
    # bead (B-side skirt → C-side skirt); air to the left of its direction
    bead3 = _lift(fr, sec.bead)
    ref2 = _rot90(np.diff(sec.bead, axis=1))
    ref3 = ref2[..., 0:1] * fr.u[:, None] + ref2[..., 1:2] * fr.n[:, None]
    mb.add_grid(bead3, 2, 0.5 * (ref3[:-1] + ref3[1:]), t_q)
    # leg: exact ellipse samples from under the brace root to leg_length
    s0 = sec.root[:, 0] - 2.0
    if leg_step is None:
        c2 = max(float(np.max(sec.c2)), 1e-6)
        leg_step = float(np.clip(np.sqrt(8 * 0.004 * spec.R / c2), 2.0, 8.0))
    n_leg = int(np.ceil((leg_length - float(s0.min())) / leg_step)) + 1
    s = s0[:, None] + (leg_length - s0)[:, None] * np.linspace(0.0, 1.0, n_leg)[None, :]
    leg2 = np.stack([s, sec.leg_h(s)], axis=-1)
    leg3 = _lift(fr, leg2)
    nrm = leg3.copy()
    nrm[..., 0] = 0.0
    x_axis = np.array([1.0, 0.0, 0.0])
    mb.add_grid(leg3, 3, _quad_mean(nrm), x_axis)
    # root face (O_b → O_f), facing the leg
    rf2 = np.stack([sec.root, sec.root_face_end], axis=1)
    rf3 = _lift(fr, rf2)
    ref2 = -_rot90(np.diff(rf2, axis=1))
    ref3 = ref2[..., 0:1] * fr.u[:, None] + ref2[..., 1:2] * fr.n[:, None]
    mb.add_grid(rf3, 4, 0.5 * (ref3[:-1] + ref3[1:]), t_q)
    verts, faces, surf, lay = mb.build()
    curves = np.transpose(_lift(fr, sec.points), (1, 0, 2))  # (K, S, 3)
    mats = dict(DEFAULT_MATERIALS)
    if materials:
        mats.update(materials)
    meta = {"spec": spec, "prep": prep, "phi_center": float(phi_center)}
    meta.update(info or {})
    del S
    return Scene(
        vertices=verts,
        faces=faces,
        face_surface=surf,
        surface_names=TJOINT_SURFACES,
        materials={k: mats[k] for k in TJOINT_SURFACES},
        feature_curves=curves,
        face_lay=lay,
        groove_type="tjoint",
        info=meta,
        section_phi=phis,
        section_psi=sec.psi,
        section_groove_angle=sec.groove_angle,
        section_root_width=sec.bead_width,
    )


def build_vgroove_scene(
    spec: VGrooveSpec,
    length: float = 120.0,
    materials: dict[str, Material] | None = None,
    info: dict | None = None,
) -> Scene:
    """Extrude a V-groove section along world y over ±``length``/2 mm (a prism).

    The section's [X, Z] becomes world (x, z); the seam runs along y.
    """
    sec = vgroove_section(spec)
    mb = _MeshBuilder()
    y = np.array([-0.5 * length, 0.5 * length])
    lay = np.array([0.0, 1.0, 0.0])
    for verts2, surf in sec.pieces():
        for k in range(len(verts2) - 1):
            p, q = verts2[k], verts2[k + 1]
            grid = np.empty((2, 2, 3))
            for r, yy in enumerate(y):
                grid[r, 0] = [p[0], yy, p[1]]
                grid[r, 1] = [q[0], yy, q[1]]
            d = q - p
            air = np.array([-d[1], 0.0, d[0]])  # +90° in (x, z): the outline keeps air on its left
            mb.add_grid(grid, int(surf[k]), air, lay)
    verts, faces, surf, lay_f = mb.build()
    pts = sec.points
    curves = np.stack([np.stack([[p[0], yy, p[1]] for yy in y]) for p in pts])  # (5, 2, 3)
    mats = dict(DEFAULT_MATERIALS)
    if materials:
        mats.update(materials)
    meta = {"spec": spec}
    meta.update(info or {})
    return Scene(
        vertices=verts,
        faces=faces,
        face_surface=surf,
        surface_names=VGROOVE_SURFACES,
        materials={k: mats.get(k, mats["left_bevel"]) for k in VGROOVE_SURFACES},
        feature_curves=curves,
        face_lay=lay_f,
        groove_type="vgroove",
        info=meta,
        section_phi=np.zeros(1),
        section_psi=np.array([180.0]),
        section_groove_angle=np.array([spec.groove_angle]),
        section_root_width=np.array([sec.root_width]),
    )


def build_scene(joint: TJointSpec | VGrooveSpec, prep: GroovePrep | None = None, **kwargs) -> Scene:
    """Mesh a joint: a T/Y-joint patch (``prep`` and ``phi_center`` required, see
    :func:`build_tjoint_scene`) or a V-groove prism (:func:`build_vgroove_scene`)."""
    if isinstance(joint, TJointSpec):
        if prep is None or "phi_center" not in kwargs:
            raise ValueError("a T-joint scene needs prep= and phi_center=")
        return build_tjoint_scene(joint, prep, **kwargs)
    if isinstance(joint, VGrooveSpec):
        return build_vgroove_scene(joint, **kwargs)
    raise TypeError(
        f"unknown joint type {type(joint).__name__}; expected TJointSpec or VGrooveSpec"
    )


def ground_truth(scene: Scene, T_world_sensor: np.ndarray) -> np.ndarray:
    """Feature points in the sensor frame: the feature curves ∩ the pose's laser plane (y = 0).

    Parameters
    ----------
    scene : Scene
    T_world_sensor : ndarray (4, 4) or (P, 4, 4)

    Returns
    -------
    ndarray (K, 2) or (P, K, 2)
        [x, z] in mm; NaN where a curve does not cross the laser plane inside the patch.
    """
    T = np.asarray(T_world_sensor, float)
    single = T.ndim == 2
    T = T[None] if single else T
    curves = scene.feature_curves  # (K, S, 3)
    Rm = T[:, :3, :3]
    t = T[:, :3, 3]
    # p_s = Rᵀ (p_w − t): (P, K, S, 3)
    ps = np.einsum("pji,pksj->pksi", Rm, curves[None] - t[:, None, None, :])
    y = ps[..., 1]
    P, K, S = y.shape
    out = np.full((P, K, 2), np.nan)
    if S < 2:
        return out[0] if single else out
    y0, y1 = y[..., :-1], y[..., 1:]
    cross = (y0 <= 0) & (y1 > 0) | (y0 >= 0) & (y1 < 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = y0 / (y0 - y1)
    pts = ps[..., :-1, :] + w[..., None] * (ps[..., 1:, :] - ps[..., :-1, :])
    # one crossing per curve: the one nearest the optical axis (|x| smallest)
    score = np.where(cross, np.abs(pts[..., 0]), np.inf)
    k = np.argmin(score, axis=-1)
    ok = np.isfinite(np.take_along_axis(score, k[..., None], -1)[..., 0])
    sel = np.take_along_axis(pts, k[..., None, None], axis=-2)[..., 0, :]
    out[ok] = sel[ok][:, [0, 2]]
    return out[0] if single else out
