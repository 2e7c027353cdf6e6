"""On-the-fly augmentation of training profiles: the paper's "extensive regime".

Every transform works on a batch of raw profiles (N, M, 2) in mm before the input encoding, is
vectorised over profiles and columns, and draws all of its randomness from the
``numpy.random.Generator`` passed in. Only the affine transform moves points, and it moves the
labels with them (the same matrix and offset for both), so labels always stay consistent with the
geometry; the noise transforms leave the labels where the surfaces really are.

==============  =====================================================================================
transform       what it does (each profile draws whether it applies with its probability ``p_*``)
==============  =====================================================================================
affine          rotation, isotropic scale, anisotropic (x-vs-z) scale, shear and translation about the
                labels' centroid; points and labels alike
jitter          Gaussian noise on z of every valid point (sensor noise)
noise           Gaussian noise on z of a few random column segments (rough, glossy patches)
gaps            a few random column segments set invalid (dropouts, occlusion)
dropout         single random points set invalid
ghosts          a few column segments replaced by a displaced, tilted copy (reflections seen as
                surfaces behind or in front of the true one)
spikes          single points displaced far along z (scattered reflections)
cut             the field of view cut at one side, stopping short of the outermost label
==============  =====================================================================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class AugmentConfig:
    """Probabilities and magnitudes of the augmentations (written into checkpoints and cards).

    Ranges are uniform ``[lo, hi]``; lengths are in mm, angles in degrees, segment lengths in
    columns of a 640-point profile (scaled by M / 640 for other point counts).
    """

    p_affine: float = 0.9
    rotation_deg: float = 6.0
    scale: float = 0.06
    aspect: float = 0.03
    shear: float = 0.05
    translate_mm: float = 10.0

    p_jitter: float = 0.7
    jitter_mm: tuple[float, float] = (0.0, 0.05)

    p_noise: float = 0.4
    noise_segments: int = 3
    noise_length: tuple[int, int] = (5, 80)
    noise_mm: tuple[float, float] = (0.05, 0.6)

    p_gaps: float = 0.4
    gap_segments: int = 3
    gap_length: tuple[int, int] = (2, 50)

    p_dropout: float = 0.3
    dropout_rate: tuple[float, float] = (0.0, 0.08)

    p_ghosts: float = 0.35
    ghost_segments: int = 2
    ghost_length: tuple[int, int] = (5, 60)
    ghost_offset_mm: tuple[float, float] = (1.0, 15.0)
    ghost_slope: float = 0.6
    p_ghost_behind: float = 0.75

    p_spikes: float = 0.35
    spikes_max: int = 12
    spike_mm: tuple[float, float] = (1.0, 30.0)

    p_cut: float = 0.3
    cut_margin_mm: float = 3.0

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> AugmentConfig:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


NO_AUGMENT = AugmentConfig(
    p_affine=0.0,
    p_jitter=0.0,
    p_noise=0.0,
    p_gaps=0.0,
    p_dropout=0.0,
    p_ghosts=0.0,
    p_spikes=0.0,
    p_cut=0.0,
)
"""A config that leaves profiles unchanged."""


def affine_matrices(n: int, rng: np.random.Generator, config: AugmentConfig) -> np.ndarray:
    """Random 2x2 linear parts of the affine transform, shape (N, 2, 2).

    ``A = R(θ) · diag(s·(1+a), s·(1-a)) · [[1, h], [0, 1]]`` with θ, s, a, h drawn from the config's
    rotation, scale, aspect and shear ranges; profiles not drawn for the affine get the identity.
    """
    on = rng.random(n) < config.p_affine
    th = np.radians(rng.uniform(-config.rotation_deg, config.rotation_deg, n))
    s = 1.0 + rng.uniform(-config.scale, config.scale, n)
    a = rng.uniform(-config.aspect, config.aspect, n)
    h = rng.uniform(-config.shear, config.shear, n)
    c, si = np.cos(th), np.sin(th)
    sx, sz = s * (1 + a), s * (1 - a)
    m = np.empty((n, 2, 2))
    # R · S · H written out: S·H = [[sx, sx·h], [0, sz]].
    m[:, 0, 0] = c * sx
    m[:, 0, 1] = c * sx * h - si * sz
    m[:, 1, 0] = si * sx
    m[:, 1, 1] = si * sx * h + c * sz
    m[~on] = np.eye(2)
    return m


def apply_affine(
    profiles: np.ndarray,
    labels: np.ndarray,
    matrices: np.ndarray,
    offsets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Apply ``p' = c + A (p - c) + t`` to points and labels alike, c the labels' centroid.

    Parameters
    ----------
    profiles : ndarray, shape (N, M, 2)
        Points, mm; NaN stays NaN.
    labels : ndarray, shape (N, K, 2)
        Feature points, mm.
    matrices : ndarray, shape (N, 2, 2)
        Linear parts A.
    offsets : ndarray, shape (N, 2)
        Translations t, mm.

    Returns
    -------
    profiles, labels : ndarray
        Transformed copies, same shapes and dtypes.
    """
    dtype = profiles.dtype
    c = labels.mean(axis=1, keepdims=True).astype(dtype)  # (N, 1, 2)
    a = matrices.astype(dtype)
    shift = (c + offsets[:, None, :]).astype(dtype)

    def move(pts: np.ndarray) -> np.ndarray:
        # Written out rather than einsum: two multiply-adds per coordinate are several times faster.
        dx = pts[..., 0] - c[..., 0]
        dz = pts[..., 1] - c[..., 1]
        out = np.empty(pts.shape, dtype=pts.dtype)
        out[..., 0] = a[:, 0, 0, None] * dx + a[:, 0, 1, None] * dz + shift[..., 0]
        out[..., 1] = a[:, 1, 0, None] * dx + a[:, 1, 1, None] * dz + shift[..., 1]
        return out

    return move(profiles), move(labels)


def _segments(
    n: int,
    m: int,
    count: int,
    length: tuple[int, int],
    p: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Union of up to ``count`` random column segments per profile, as a mask (N, M).

    Each profile draws with probability ``p`` whether it gets segments at all, then 1 … count of
    them, each with a length uniform in ``length`` (640-point columns, scaled to M).
    """
    scale = m / 640.0
    lo, hi = max(1, round(length[0] * scale)), max(1, round(length[1] * scale))
    on = rng.random(n) < p
    k = rng.integers(1, count + 1, n)
    cols = np.arange(m)
    mask = np.zeros((n, m), dtype=bool)
    for slot in range(count):
        use = on & (k > slot)
        ln = rng.integers(lo, hi + 1, n)
        start = rng.integers(0, m, n)
        seg = (cols[None, :] >= start[:, None]) & (cols[None, :] < (start + ln)[:, None])
        mask |= seg & use[:, None]
    return mask


def augment(
    profiles: np.ndarray,
    labels: np.ndarray,
    rng: np.random.Generator,
    config: AugmentConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Augment a batch of profiles and their feature points.

    Parameters
    ----------
    profiles : ndarray, shape (N, M, 2)
        [x, z] in mm, column order, NaN = invalid. Not modified.
    labels : ndarray, shape (N, K, 2)
        Feature points in mm. Not modified.
    rng : numpy.random.Generator
        The only source of randomness: the same generator state gives the same batch.
    config : AugmentConfig, optional
        Probabilities and magnitudes (default :class:`AugmentConfig()`).

    Returns
    -------
    profiles : ndarray, shape (N, M, 2)
        Augmented copy, same dtype.
    labels : ndarray, shape (N, K, 2)
        Labels moved by the same affine transform as the points.
    """
    cfg = config or AugmentConfig()
    p = np.array(profiles, copy=True)
    lab = np.array(labels, copy=True)
    if p.ndim != 3 or p.shape[2] != 2 or lab.ndim != 3 or len(lab) != len(p):
        raise ValueError(
            f"need profiles (N, M, 2) and labels (N, K, 2), got {p.shape}, {lab.shape}"
        )
    n, m, _ = p.shape
    cols = np.arange(m)

    if cfg.p_affine > 0:
        mats = affine_matrices(n, rng, cfg)
        off = rng.uniform(-cfg.translate_mm, cfg.translate_mm, (n, 2))
        p, lab = apply_affine(p, lab, mats, off)

    z = p[..., 1]  # a view: the noise transforms below edit z in place
    if cfg.p_jitter > 0:
        on = rng.random(n) < cfg.p_jitter
        sigma = (rng.uniform(*cfg.jitter_mm, n) * on).astype(p.dtype)
        z += rng.standard_normal((n, m), dtype=np.float32).astype(p.dtype) * sigma[:, None]

    if cfg.p_noise > 0:
        mask = _segments(n, m, cfg.noise_segments, cfg.noise_length, cfg.p_noise, rng)
        sigma = rng.uniform(*cfg.noise_mm, n)
        rows, cols_ = np.nonzero(mask)
        z[rows, cols_] += (rng.standard_normal(len(rows)) * sigma[rows]).astype(p.dtype)

    if cfg.p_ghosts > 0:
        # A ghost copies the segment's own points, shifted along z (mostly away from the sensor:
        # a mirror image behind a glossy wall) and tilted about the segment's first column.
        for _ in range(cfg.ghost_segments):
            mask = _segments(n, m, 1, cfg.ghost_length, cfg.p_ghosts / cfg.ghost_segments, rng)
            sign = np.where(rng.random(n) < cfg.p_ghost_behind, 1.0, -1.0)
            off = sign * rng.uniform(*cfg.ghost_offset_mm, n)
            slope = rng.uniform(-cfg.ghost_slope, cfg.ghost_slope, n)
            # the tilt's pivot: the segment's first valid column (its first column may be NaN)
            first = np.where(mask & np.isfinite(p[..., 0]), cols, m).min(axis=1)
            x0 = p[np.arange(n), np.minimum(first, m - 1), 0]
            rows, cols_ = np.nonzero(mask)
            dz = off[rows] + slope[rows] * (p[rows, cols_, 0] - x0[rows])
            z[rows, cols_] += dz.astype(p.dtype)

    if cfg.p_spikes > 0:
        on = rng.random(n) < cfg.p_spikes
        k = rng.integers(1, cfg.spikes_max + 1, n) * on
        for slot in range(cfg.spikes_max):
            use = k > slot
            col = rng.integers(0, m, n)
            dz = rng.uniform(*cfg.spike_mm, n) * np.where(rng.random(n) < 0.5, -1.0, 1.0)
            rows = np.nonzero(use)[0]
            z[rows, col[rows]] += dz[rows].astype(p.dtype)

    invalid = np.zeros((n, m), dtype=bool)
    if cfg.p_gaps > 0:
        invalid |= _segments(n, m, cfg.gap_segments, cfg.gap_length, cfg.p_gaps, rng)
    if cfg.p_dropout > 0:
        on = rng.random(n) < cfg.p_dropout
        rate = rng.uniform(*cfg.dropout_rate, n) * on
        invalid |= rng.random((n, m), dtype=np.float32) < rate[:, None]
    if cfg.p_cut > 0:
        # Cut one side of the field short of the first column (from that side) whose x comes
        # within cut_margin_mm of the outermost label, so every feature point keeps its
        # neighbourhood. (Not the last column beyond the margin: a mirror ghost a few mm to the
        # side, among the groove's points, would let the cut run past a label.)
        on = rng.random(n) < cfg.p_cut
        left = rng.random(n) < 0.5
        x = p[..., 0]
        with np.errstate(invalid="ignore"):
            lim_left = lab[..., 0].min(axis=1) - cfg.cut_margin_mm
            lim_right = lab[..., 0].max(axis=1) + cfg.cut_margin_mm
            reach_l = np.where(x >= lim_left[:, None], cols, m).min(axis=1)
            reach_r = np.where(x <= lim_right[:, None], cols, -1).max(axis=1)
        frac = rng.random(n)
        cut_l = (frac * reach_l).astype(int)  # columns [0, cut_l) go, all short of reach_l
        cut_r = m - (frac * (m - 1 - reach_r)).astype(int)  # columns [cut_r, m) go
        cut = np.where(
            left[:, None], cols[None, :] < cut_l[:, None], cols[None, :] >= cut_r[:, None]
        )
        invalid |= cut & on[:, None]
    p[invalid] = np.nan
    return p, lab
