"""What a real scanner reports: reflections, multi-peak selection, speckle, dropouts and spikes.

The model follows the physics of ``docs/reference/tjoint_geometry.md`` §8 and the parametric
ranges of §10; every parameter is a named field of :class:`ReflectionConfig`.

Per column the sensor sees one or more intensity peaks (*candidates*):

1. **Primary**: the laser's first hit, if the camera sees it. Its intensity is the BRDF of the hit
   surface (:func:`~weldgroove.simulate.materials.brdf`: diffuse + anisotropic GGX) for the
   laser → point → camera directions, times cos θ_i, times the exposure. Below ``threshold`` it is no
   peak: a dropout, angle dependent through the BRDF (grazing incidence, or a glossy bevel whose lobe
   misses the camera).
2. **Ghosts** (glossy inter-reflection): the camera sees the stripe on surface B mirrored in a glossy
   surface A. Each stripe point on B is reflected across A's tangent plane (A's mean plane in the
   laser plane, then refined at the actual reflection point); the camera ray C → mirror image is cast
   with Embree, and the candidate is kept if that ray really hits A first and the path A → B is clear.
   The sensor triangulates it as the camera ray ∩ laser plane (y = 0), usually behind wall A, and
   files it in the column of that point. Its intensity is B's diffuse brightness × A's Fresnel × A's
   glossy lobe at the actual reflection geometry × ``ghost_gain``.
3. **Secondary bounces** (out of plane): the laser reflects specularly off glossy A (a microfacet
   normal drawn from A's GGX lobe), lights a spot S on the first surface it meets, and the camera
   (if it sees S) triangulates S through its camera ray ∩ laser plane: a scattered spike when S is out
   of the plane, a brighter true point when it is in it.
4. **Rare random spikes**: a primary displaced along its laser ray by ±``spike_range`` mm with
   probability ``spike_rate`` (unmodelled paths, electronics).

One candidate per column is kept by the scanner's multi-reflection selection (``selection``:
``max_intensity`` (default), ``first`` (nearest the sensor), ``last`` (farthest), ``largest_area``
(intensity × peak width)). The kept primaries then get speckle jitter along their laser ray,
Gaussian with the hit material's σ, correlated over ``speckle_corr`` columns, and a bias of up to
``glint_bias_max`` mm near saturated glints; primaries on the bead are pushed away from the sensor
by an exponential offset of mean ``bead_glow_mm`` (the glow of the lit walls around it); random
single dropouts (``dropout_rate``) and runs
(``dropout_run_rate``, lengths 1–``dropout_run_max``) remove points; finally x and z are quantised.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import gaussian_filter1d

from ..sensor import ScannerSpec
from .materials import brdf, sample_ggx_normal
from .raycast import FanHits, SceneCaster, cast_fan, ideal_profiles, to_sensor

__all__ = [
    "PRESETS",
    "ReflectionConfig",
    "SimulatedScan",
    "render_profiles",
    "select_candidates",
]

Selection = Literal["max_intensity", "first", "last", "largest_area"]


class ReflectionConfig(BaseModel):
    """Parameters of the reflection and noise model (defaults: a typical ground groove)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    exposure_target: float = Field(
        1.0, gt=0, description="auto-exposure maps this quantile of primary intensities to 1"
    )
    exposure_quantile: float = Field(0.9, gt=0, le=1, description="quantile used by auto-exposure")
    exposure_jitter: float = Field(
        0.3, ge=0, description="log-normal σ of the exposure error per profile"
    )
    saturation: float = Field(1.5, gt=0, description="intensity at which pixels saturate")
    threshold: float = Field(0.04, gt=0, description="smallest intensity that is a peak")
    selection: Selection = Field("max_intensity", description="multi-reflection selection mode")
    ghosts: bool = Field(True, description="model glossy inter-reflection ghosts")
    ghost_gain: float = Field(4.0, ge=0, description="brightness of a perfectly aligned ghost")
    mirror_min_specular: float = Field(
        0.15, ge=0, description="surfaces with specular weight k_s above this act as mirrors"
    )
    ghost_refine: int = Field(1, ge=0, le=3, description="tangent-plane refinements of a ghost")
    bounces: bool = Field(True, description="model out-of-plane secondary laser bounces")
    bounce_gain: float = Field(1.0, ge=0, description="brightness factor of secondary spots")
    laser_line_width: float = Field(0.5, gt=0, description="laser line width, mm")
    ghost_peak_width: float = Field(2.0, gt=0, description="peak width of a ghost / line width")
    speckle_scale: float = Field(2.0, ge=0, description="factor on every material's speckle σ")
    speckle_corr: float = Field(3.0, ge=0, description="speckle correlation length, columns")
    glint_bias_max: float = Field(0.1, ge=0, description="largest bias near a glint, mm")
    glint_bias_gain: float = Field(0.05, ge=0, description="bias per unit log over-saturation, mm")
    bead_glow_mm: float = Field(
        0.0,
        ge=0,
        description="mean exponential offset of bead primaries away from the sensor, mm (glow)",
    )
    dropout_rate: float = Field(0.003, ge=0, le=1, description="random single dropouts per point")
    dropout_run_rate: float = Field(0.2, ge=0, description="expected dropout runs per profile")
    dropout_run_max: int = Field(30, ge=1, description="longest random dropout run, points")
    spike_rate: float = Field(0.003, ge=0, le=1, description="random spikes per point")
    spike_range: tuple[float, float] = Field(
        (1.0, 20.0), description="spike displacement range along the laser ray, mm"
    )
    quantise: bool = Field(True, description="round x and z to the scanner's resolution")


#: Named presets: ``default`` and ``heavy-reflection`` (a hard evaluation set: strong ghosts and
#: spikes, more dropouts, larger exposure errors).
PRESETS: dict[str, ReflectionConfig] = {
    "default": ReflectionConfig(),
    "heavy-reflection": ReflectionConfig(
        exposure_jitter=0.6,
        ghost_gain=12.0,
        bounce_gain=5.0,
        mirror_min_specular=0.1,
        speckle_scale=3.0,
        bead_glow_mm=0.4,
        dropout_rate=0.02,
        dropout_run_rate=1.5,
        spike_rate=0.02,
        glint_bias_max=0.2,
    ),
}


@dataclass(frozen=True)
class SimulatedScan:
    """Profiles of P poses of one scene.

    Attributes
    ----------
    raw : ndarray (P, M, 2)
        What the scanner reports (NaN = invalid).
    ideal : ndarray (P, M, 2)
        First visible hits without noise or reflections.
    kind : ndarray (P, M) int8
        Source of each raw point: 0 primary, 1 ghost, 2 bounce, 3 spike, −1 none.
    hits : FanHits
    """

    raw: np.ndarray
    ideal: np.ndarray
    kind: np.ndarray
    hits: FanHits


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _glint_mask(tri: np.ndarray, density: np.ndarray) -> np.ndarray:
    """Deterministic sparse glint faces: a hash of the face index below the density."""
    h = (tri.astype(np.uint64) * np.uint64(2654435761)) % np.uint64(2**32)
    return (h.astype(np.float64) / 2**32) < density


def _triangulate(camera_s: np.ndarray, target_s: np.ndarray) -> np.ndarray:
    """Camera ray (sensor frame, C → target) ∩ laser plane y = 0 → [x, z] (N, 2), NaN if parallel."""
    dy = target_s[:, 1] - camera_s[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = -camera_s[:, 1] / dy
    p = camera_s + tau[:, None] * (target_s - camera_s)
    bad = ~np.isfinite(tau) | (tau <= 0)
    out = p[:, [0, 2]]
    out[bad] = np.nan
    return out


def select_candidates(
    pose: np.ndarray,
    col: np.ndarray,
    key: np.ndarray,
    n_poses: int,
    n_cols: int,
) -> np.ndarray:
    """Index of the winning candidate per (pose, column): the largest ``key``; −1 where none.

    Parameters
    ----------
    pose, col : ndarray (C,) int
    key : ndarray (C,) float
        Larger wins (negate a distance for "first").
    """
    out = np.full(n_poses * n_cols, -1, dtype=np.int64)
    if len(key) == 0:
        return out.reshape(n_poses, n_cols)
    cell = pose * n_cols + col
    order = np.lexsort((-key, cell))
    cs = cell[order]
    first = np.ones(len(cs), dtype=bool)
    first[1:] = cs[1:] != cs[:-1]
    out[cs[first]] = order[first]
    return out.reshape(n_poses, n_cols)


@dataclass(frozen=True)
class _Lit:
    """Per lit hit (laser hit inside the field), flattened over (pose, column)."""

    pi: np.ndarray  # pose index
    mi: np.ndarray  # column
    tri: np.ndarray
    surf: np.ndarray
    p_w: np.ndarray  # (N, 3) world point
    n_w: np.ndarray  # (N, 3) face normal
    lay: np.ndarray  # (N, 3) lay direction
    ks: np.ndarray  # specular weight incl. glints
    ax: np.ndarray  # roughness along the lay
    ay: np.ndarray  # roughness across the lay
    f0: np.ndarray
    falloff: np.ndarray
    inten: np.ndarray  # peak intensity seen by the camera (after exposure)
    diffuse: np.ndarray  # Lambertian brightness as a light source (after exposure)
    visible: np.ndarray
    expo: np.ndarray  # (P,) exposure


class _Candidates:
    """Accumulates intensity peaks (candidates) per (pose, column)."""

    def __init__(self, spec: ScannerSpec, threshold: float) -> None:
        self.spec = spec
        self.threshold = threshold
        self.parts: list[tuple] = []

    def add(self, pose, col, xz, intensity, width, kind: int) -> None:
        col = np.asarray(col)
        M = self.spec.n_points
        ok = (
            (col >= 0)
            & (col < M)
            & np.isfinite(xz[:, 0])
            & self.spec.in_field(xz[:, 0], xz[:, 1])
            & (intensity >= self.threshold)
        )
        origin = np.array([0.0, self.spec.fan_origin_z])
        self.parts.append(
            (
                pose[ok],
                col[ok],
                xz[ok],
                intensity[ok],
                width[ok],
                np.full(int(ok.sum()), kind, dtype=np.int8),
                np.linalg.norm(xz[ok] - origin, axis=1),
            )
        )

    def arrays(self) -> list[np.ndarray]:
        return [np.concatenate(c) for c in zip(*self.parts, strict=True)]


def _columns(spec: ScannerSpec, xz: np.ndarray) -> np.ndarray:
    """Nearest column of laser-plane points (N, 2); −1 for NaN."""
    return np.rint(np.nan_to_num(spec.column_of(xz[:, 0], xz[:, 1]), nan=-1.0)).astype(np.int64)


def _shade(caster, spec, hits: FanHits, config: ReflectionConfig, rng) -> _Lit:
    """BRDF intensities of every lit hit, and the per-pose auto-exposure."""
    scene = caster.scene
    P = len(hits.tri)
    mat = scene.material_arrays()
    pi, mi = np.nonzero(hits.in_field)
    tri = hits.tri[pi, mi]
    surf = scene.face_surface[tri]
    p_w = hits.world[pi, mi]
    n_w = caster.normals[tri]
    lay = scene.face_lay[tri]
    to_laser = _unit(hits.laser[pi] - p_w)
    to_cam = _unit(hits.camera[pi] - p_w)
    d_laser = np.linalg.norm(hits.laser[pi] - p_w, axis=1)
    falloff = spec.z_mid / np.maximum(d_laser, 1.0)
    glint = _glint_mask(tri, mat["glint_density"][surf])
    ks = np.minimum(mat["specular"][surf] * np.where(glint, mat["glint_gain"][surf], 1.0), 1.0)
    ax = mat["roughness_along"][surf]
    ay = mat["roughness_across"][surf]
    f0 = mat["fresnel0"][surf]
    cos_i = np.clip(np.sum(to_laser * n_w, axis=1), 0.0, 1.0)
    f = brdf(to_laser, to_cam, n_w, lay, mat["albedo"][surf], ks, ay, ax, f0)
    inten = np.pi * f * cos_i * falloff
    diffuse = mat["albedo"][surf] * cos_i * falloff
    visible = hits.visible[pi, mi]
    # auto-exposure per pose on the visible primaries, with a log-normal error
    expo = np.ones(P)
    for p in range(P):
        v = inten[(pi == p) & visible]
        if len(v):
            q = np.quantile(v, config.exposure_quantile)
            if q > 0:
                expo[p] = config.exposure_target / q
    expo *= np.exp(config.exposure_jitter * rng.standard_normal(P))
    return _Lit(
        pi, mi, tri, surf, p_w, n_w, lay, ks, ax, ay, f0, falloff,
        inten * expo[pi], diffuse * expo[pi], visible, expo,
    )  # fmt: skip


def _primaries(caster, spec, hits, lit: _Lit, config, rng, cands: _Candidates) -> None:
    """Visible first hits with speckle and glint bias along their laser ray; random spikes."""
    P, M = hits.tri.shape
    mat = caster.scene.material_arrays()
    pi, mi, sel = lit.pi, lit.mi, lit.visible
    xz_p = hits.sensor[pi, mi][:, [0, 2]]
    dirs2 = spec.ray_directions()[:, [0, 2]]
    noise = rng.standard_normal((P, M))
    if config.speckle_corr > 0:
        noise = gaussian_filter1d(noise, config.speckle_corr, axis=1, mode="nearest")
        # a Gaussian filter of σ columns leaves white noise with variance 1/(2√π σ)
        noise /= np.sqrt(1.0 / (2.0 * np.sqrt(np.pi) * config.speckle_corr))
    sigma = config.speckle_scale * mat["speckle_sigma"][lit.surf]
    over = np.log(np.maximum(lit.inten / config.saturation, 1.0))
    bias = np.minimum(config.glint_bias_max, config.glint_bias_gain * over)
    bias_grid = np.zeros((P, M))
    bias_grid[pi, mi] = bias
    # blooming spreads the bias of a saturated peak over its neighbours (±2 columns)
    bias_grid = np.maximum(bias_grid, gaussian_filter1d(bias_grid, 1.5, axis=1) * 2.5)
    bias_grid = np.minimum(bias_grid, config.glint_bias_max)
    shift = sigma * noise[pi, mi] + bias_grid[pi, mi]
    if config.bead_glow_mm > 0 and "bead" in caster.scene.surface_names:
        # The glow of the lit walls around the bead pulls its stripe centres away from the sensor
        # (docs/blender.md, calibration): an exponential offset along the laser ray.
        on_bead = lit.surf == caster.scene.surface_names.index("bead")
        shift[on_bead] += rng.exponential(config.bead_glow_mm, int(on_bead.sum()))
    xz_noisy = xz_p + shift[:, None] * dirs2[mi]
    width_p = config.laser_line_width * (1.0 + over)
    cands.add(pi[sel], mi[sel], xz_noisy[sel], lit.inten[sel], width_p[sel], 0)
    if config.spike_rate > 0:
        sp = sel & (rng.random(len(pi)) < config.spike_rate)
        k = int(sp.sum())
        lo, hi = config.spike_range
        disp = rng.uniform(lo, hi, k) * rng.choice([-1.0, 1.0], k)
        cands.add(
            pi[sp],
            mi[sp],
            xz_p[sp] + disp[:, None] * dirs2[mi[sp]],
            lit.inten[sp] * rng.uniform(1.0, 3.0, k) + config.threshold,
            np.full(k, config.laser_line_width),
            3,
        )


def _ghosts(caster, spec, T, hits, lit: _Lit, config, cands: _Candidates) -> None:
    """The camera sees the stripe on B mirrored in glossy A (see the module docstring)."""
    scene = caster.scene
    mat = scene.material_arrays()
    P = len(T)
    pi, surf, p_w, n_w, visible = lit.pi, lit.surf, lit.p_w, lit.n_w, lit.visible
    mirror = lit.ks >= config.mirror_min_specular
    src = visible & (lit.diffuse >= config.threshold)
    n_surf = len(scene.surface_names)
    # A's plane per (pose, surface): mean point and mean normal of its visible hits
    on = visible & mirror
    cell = pi * n_surf + surf
    nc = P * n_surf
    cnt = np.bincount(cell[on], minlength=nc)
    psum = np.stack([np.bincount(cell[on], p_w[on, k], minlength=nc) for k in range(3)], 1)
    nsum = np.stack([np.bincount(cell[on], n_w[on, k], minlength=nc) for k in range(3)], 1)
    good_plane = cnt >= 5
    plane_pt = psum / np.maximum(cnt, 1)[:, None]
    plane_n = _unit(nsum)
    # A's extent along the laser line (sensor x), to prune pairs that cannot reflect via A
    xs = hits.sensor[pi, lit.mi, 0]
    order = np.lexsort((xs[on], cell[on]))
    c_sorted = cell[on][order]
    x_sorted = xs[on][order]
    xmin = np.full(nc, np.inf)
    xmax = np.full(nc, -np.inf)
    if len(c_sorted):
        firsts = np.flatnonzero(np.r_[True, c_sorted[1:] != c_sorted[:-1]])
        lasts = np.r_[firsts[1:] - 1, len(c_sorted) - 1]
        xmin[c_sorted[firsts]] = x_sorted[firsts]
        xmax[c_sorted[lasts]] = x_sorted[lasts]
    # every (source point B, mirror surface A) pair of the same pose, A ≠ B's surface
    b_all = np.flatnonzero(src)
    a_ids = np.unique(surf[on])
    pairs_b = np.repeat(b_all, len(a_ids))
    pairs_a = np.tile(a_ids, len(b_all))
    keep = (surf[pairs_b] != pairs_a) & good_plane[pi[pairs_b] * n_surf + pairs_a]
    g_b = pairs_b[keep]
    g_a = pairs_a[keep]
    g_pose = pi[g_b]
    if len(g_b) == 0:
        return
    ca = g_pose * n_surf + g_a
    pb = p_w[g_b]
    q0 = plane_pt[ca]
    nq = plane_n[ca]
    cam = hits.camera[g_pose]
    # geometric pre-check with A's mean plane: B in front of A, the camera in front of A, the
    # reflection point inside A's extent along the line (±1 mm)
    d_b = np.sum((pb - q0) * nq, axis=1)
    d_c = np.sum((cam - q0) * nq, axis=1)
    img = pb - 2.0 * d_b[:, None] * nq
    s_q = d_c / np.maximum(d_c + d_b, 1e-9)
    q_est = cam + s_q[:, None] * (img - cam)
    qx = np.einsum("ni,ni->n", T[g_pose, :3, 0], q_est - T[g_pose, :3, 3])
    pre = (d_b > 0.05) & (d_c > 0) & (qx >= xmin[ca] - 1.0) & (qx <= xmax[ca] + 1.0)
    g_b, g_a, g_pose = g_b[pre], g_a[pre], g_pose[pre]
    pb, q0, nq, cam = pb[pre], q0[pre], nq[pre], cam[pre]
    ok = np.ones(len(g_b), dtype=bool)
    for it in range(config.ghost_refine + 1):
        img = pb - 2.0 * np.sum((pb - q0) * nq, axis=1, keepdims=True) * nq
        dirc = _unit(img - cam)
        gtri, gdist = caster.first_hit(cam, dirc)
        ok = (gtri >= 0) & (gdist < np.linalg.norm(img - cam, axis=1))
        hit_surf = np.where(gtri >= 0, scene.face_surface[np.maximum(gtri, 0)], -1)
        ok &= hit_surf == g_a
        q = cam + np.where(np.isfinite(gdist), gdist, 0.0)[:, None] * dirc
        if it < config.ghost_refine:  # re-mirror across the tangent plane where the ray hit A
            q0 = np.where(ok[:, None], q, q0)
            nq = np.where(ok[:, None], caster.normals[np.maximum(gtri, 0)], nq)
    idx = np.flatnonzero(ok)
    if len(idx):
        q = q[idx]
        gt = gtri[idx]
        clear = ~caster.blocked(q, pb[idx], eps=2e-3)
        idx, q, gt = idx[clear], q[clear], gt[clear]
    if len(idx) == 0:
        return
    nA = caster.normals[gt]
    wi = _unit(pb[idx] - q)
    wo = _unit(cam[idx] - q)
    a_s = g_a[idx]
    axA = mat["roughness_along"][a_s]
    ayA = mat["roughness_across"][a_s]
    h = _unit(wi + wo)
    lay_q = scene.face_lay[gt]
    t = _unit(lay_q - np.sum(lay_q * nA, 1, keepdims=True) * nA)
    b = np.cross(nA, t)
    ht, hb, hn = np.sum(h * t, 1), np.sum(h * b, 1), np.sum(h * nA, 1)
    # A's GGX lobe normalised to 1 at the exact mirror direction
    lobe = np.where(hn > 0, 1.0 / ((ht / axA) ** 2 + (hb / ayA) ** 2 + hn**2) ** 2, 0.0)
    wh = np.clip(np.sum(wo * h, 1), 0, 1)
    fres = mat["fresnel0"][a_s] + (1 - mat["fresnel0"][a_s]) * (1 - wh) ** 5
    gi = config.ghost_gain * lit.diffuse[g_b[idx]] * fres * mat["specular"][a_s] * lobe
    pose_g = g_pose[idx]
    mirrored = pb[idx] - 2.0 * np.sum((pb[idx] - q) * nA, 1, keepdims=True) * nA
    img_s = to_sensor(T[pose_g], mirrored[:, None])[:, 0]
    xz_g = _triangulate(np.broadcast_to(spec.camera_center, img_s.shape), img_s)
    width = config.laser_line_width * config.ghost_peak_width * (1 + ayA)
    cands.add(pose_g, _columns(spec, xz_g), xz_g, gi, width, 1)


def _bounces(caster, spec, T, hits, lit: _Lit, config, rng, cands: _Candidates) -> None:
    """Out-of-plane secondary spots: the laser reflected off a glossy hit (a GGX microfacet)."""
    scene = caster.scene
    mat = scene.material_arrays()
    mirror = lit.ks >= config.mirror_min_specular
    if not np.any(mirror):
        return
    bi = np.flatnonzero(mirror)
    n_w, pi, mi = lit.n_w, lit.pi, lit.mi
    d_in = hits.laser_dir[pi[bi], mi[bi]]
    m = sample_ggx_normal(n_w[bi], lit.lay[bi], lit.ay[bi], lit.ax[bi], rng)
    r = d_in - 2.0 * np.sum(d_in * m, 1, keepdims=True) * m
    up = np.sum(r * n_w[bi], 1) > 1e-3
    bi, r = bi[up], r[up]
    if len(bi) == 0:
        return
    start = lit.p_w[bi] + 2e-3 * r
    s_tri, s_dist = caster.first_hit(start, r)
    hit2 = s_tri >= 0
    bi, r, s_tri, s_dist, start = bi[hit2], r[hit2], s_tri[hit2], s_dist[hit2], start[hit2]
    if len(bi) == 0:
        return
    s_pt = start + s_dist[:, None] * r
    pose_b = pi[bi]
    seen = ~caster.blocked(s_pt, hits.camera[pose_b], eps=2e-3)
    bi, r, s_tri, s_dist, s_pt, pose_b = (
        bi[seen], r[seen], s_tri[seen], s_dist[seen], s_pt[seen], pose_b[seen],
    )  # fmt: skip
    if len(bi) == 0:
        return
    sB = scene.face_surface[s_tri]
    nB = caster.normals[s_tri]
    cosB = np.clip(-np.sum(r * nB, 1), 0, 1)
    cosI = np.clip(np.sum(-hits.laser_dir[pi[bi], mi[bi]] * n_w[bi], 1), 0, 1)
    f0 = lit.f0[bi]
    fres = f0 + (1 - f0) * (1 - cosI) ** 5
    # the reflected beam spreads over the lobe: the spot's brightness falls with distance
    spread = config.laser_line_width / (
        config.laser_line_width + s_dist * (lit.ax[bi] + lit.ay[bi])
    )
    ib = (
        config.bounce_gain * lit.expo[pose_b] * lit.ks[bi] * fres
        * mat["albedo"][sB] * cosB * spread * lit.falloff[bi]
    )  # fmt: skip
    s_s = to_sensor(T[pose_b], s_pt[:, None])[:, 0]
    xz_b = _triangulate(np.broadcast_to(spec.camera_center, s_s.shape), s_s)
    cands.add(pose_b, _columns(spec, xz_b), xz_b, ib, np.full(len(bi), config.laser_line_width), 2)


def _select(cands: _Candidates, config: ReflectionConfig, P: int, M: int):
    """One peak per column by the selection mode → raw (P, M, 2), kind (P, M)."""
    pose_c, col_c, xz_c, int_c, w_c, kind_c, dist_c = cands.arrays()
    clipped = np.minimum(int_c, config.saturation)
    if config.selection == "max_intensity":
        key = clipped + 1e-6 * int_c  # saturated peaks tie; the brighter raw signal wins
    elif config.selection == "first":
        key = -dist_c
    elif config.selection == "last":
        key = dist_c
    else:
        key = clipped * w_c
    win = select_candidates(pose_c, col_c, key, P, M)
    raw = np.full((P, M, 2), np.nan)
    kind = np.full((P, M), -1, dtype=np.int8)
    has = win >= 0
    raw[has] = xz_c[win[has]]
    kind[has] = kind_c[win[has]]
    return raw, kind


def _dropouts(raw, kind, config: ReflectionConfig, rng) -> None:
    """Random single dropouts and runs, in place."""
    P, M = kind.shape
    drop = rng.random((P, M)) < config.dropout_rate
    n_runs = rng.poisson(config.dropout_run_rate, P)
    for p in range(P):
        for _ in range(n_runs[p]):
            length = int(rng.integers(1, config.dropout_run_max + 1))
            start = int(rng.integers(0, M))
            drop[p, start : start + length] = True
    raw[drop] = np.nan
    kind[drop] = -1


def render_profiles(
    caster: SceneCaster,
    spec: ScannerSpec,
    T_world_sensor: np.ndarray,
    config: ReflectionConfig,
    rng: np.random.Generator,
) -> SimulatedScan:
    """Raw and ideal profiles of every pose of one scene.

    Parameters
    ----------
    caster : SceneCaster
    spec : ScannerSpec
    T_world_sensor : ndarray (P, 4, 4)
    config : ReflectionConfig
    rng : numpy.random.Generator
        The only source of randomness.

    Returns
    -------
    SimulatedScan
    """
    T = np.asarray(T_world_sensor, float)
    T = T[None] if T.ndim == 2 else T
    P, M = len(T), spec.n_points
    hits = cast_fan(caster, spec, T)
    ideal = ideal_profiles(hits)
    lit = _shade(caster, spec, hits, config, rng)
    cands = _Candidates(spec, config.threshold)
    _primaries(caster, spec, hits, lit, config, rng, cands)
    if config.ghosts and config.ghost_gain > 0:
        _ghosts(caster, spec, T, hits, lit, config, cands)
    if config.bounces and config.bounce_gain > 0:
        _bounces(caster, spec, T, hits, lit, config, rng, cands)
    raw, kind = _select(cands, config, P, M)
    _dropouts(raw, kind, config, rng)
    if config.quantise:
        raw = spec.quantise(raw)
    return SimulatedScan(raw=raw, ideal=ideal, kind=kind, hits=hits)
