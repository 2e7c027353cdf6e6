"""Input encoding: a scanner profile (M points, NaN = invalid) to the network's (3, 128) input.

A compiled (numba) kernel encodes one profile after the other, for any batch size: at batch 1 (the
real-time path) and at batch 256 it is 4–7× faster than the vectorised numpy it replaced. It
repeats numpy's summation order and ``np.interp``, so it equals a plain numpy implementation of the
steps below bit for bit (``tests/test_fast_paths.py``; see :func:`_encode_rows`).

The encoding, step by step (all constants are fields of :class:`EncodingConfig` and go into the
model card, so inference reproduces training exactly):

1. **Bins by column.** Column ``j`` of ``M`` falls into bin ``floor(j * L / M)`` (``L = 128``): 5
   columns a bin for the 640-point scanCONTROL 26xx, 8, 10 and 16 for 1024, 1280 and 2048 points.
   Binning by column (not by x) keeps steep groove walls, whose points crowd into a few x-intervals.
2. **Valid mean per bin.** Each bin holds the mean [x, z] of its valid points and the fraction of its
   columns that are valid (the third channel). A bin without valid points takes [x, z] linearly
   interpolated between its nearest valid neighbours (the nearest one at the ends); its validity
   stays 0, so the network sees the gap.
3. **Frame.** The frame's centre ``c`` is the median of the valid points' x and of their z (a
   robust centre: a few spikes or ghosts do not move it); its scale ``s`` is a fixed length in mm.
   The channels are ``(x - c_x) / s``, ``(z - c_z) / s`` and the validity fraction. Standoff and
   lateral offset therefore do not change the input at all: translating a profile translates ``c``.
4. **Outputs.** The network predicts ``(p - c) / s`` for each feature point ``p``; :func:`decode`
   returns ``c + s * y`` in mm, the exact inverse of :func:`encode_points`.

A profile with fewer than ``min_valid_bins`` bins holding a valid point cannot be encoded: its
frame is marked invalid, its input is all zeros and :func:`decode` returns NaN rows for it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from .._jit import njit

CHANNELS = ("x", "z", "valid")
"""Names of the input channels, in order."""


@dataclass(frozen=True)
class EncodingConfig:
    """The constants of the input encoding (written into checkpoints and model cards).

    Parameters
    ----------
    length : int
        Number of bins, the network's sequence length (Table I: 128).
    scale_mm : float
        Fixed length that divides centred coordinates, mm.
    min_valid_bins : int
        Fewest bins with a valid point for a profile to be encoded; fewer gives NaN outputs.
    centre : str
        How the frame's centre is found; only ``"median"`` (of valid x and of valid z) is defined.
    binning : str
        How columns map to bins; only ``"column"`` (``floor(j * length / M)``) is defined.
    """

    length: int = 128
    scale_mm: float = 20.0
    min_valid_bins: int = 16
    centre: str = "median"
    binning: str = "column"
    channels: tuple[str, ...] = field(default=CHANNELS)

    def __post_init__(self) -> None:
        if self.length < 8:
            raise ValueError(f"length must be at least 8, got {self.length}")
        if not self.scale_mm > 0:
            raise ValueError(f"scale_mm must be positive, got {self.scale_mm}")
        if not 1 <= self.min_valid_bins <= self.length:
            raise ValueError(
                f"min_valid_bins must be in [1, length={self.length}], got {self.min_valid_bins}"
            )
        if self.centre != "median":
            raise ValueError(f"unknown centre {self.centre!r}; only 'median' is defined")
        if self.binning != "column":
            raise ValueError(f"unknown binning {self.binning!r}; only 'column' is defined")
        if tuple(self.channels) != CHANNELS:
            raise ValueError(f"channels must be {CHANNELS}, got {tuple(self.channels)}")

    @property
    def in_channels(self) -> int:
        return len(self.channels)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EncodingConfig:
        d = dict(d)
        if "channels" in d:
            d["channels"] = tuple(d["channels"])
        return cls(**d)


DEFAULT_ENCODING = EncodingConfig()


@dataclass(frozen=True)
class Frames:
    """Where each encoded profile's normalised frame sits in the sensor frame.

    Attributes
    ----------
    centre : ndarray, shape (N, 2)
        [x, z] of each frame's origin, mm (NaN where ``ok`` is False).
    scale : float
        The frame's unit, mm.
    ok : ndarray of bool, shape (N,)
        False for a profile with too few valid points; its outputs decode to NaN.
    """

    centre: np.ndarray
    scale: float
    ok: np.ndarray

    def __len__(self) -> int:
        return len(self.ok)


def _as_batch(profiles: np.ndarray) -> np.ndarray:
    p = np.asarray(profiles)
    if p.dtype.kind != "f":
        p = p.astype(np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[2] != 2:
        raise ValueError(f"profiles must be (M, 2) or (N, M, 2), got shape {np.shape(profiles)}")
    return p


def encode(
    profiles: np.ndarray, config: EncodingConfig = DEFAULT_ENCODING
) -> tuple[np.ndarray, Frames]:
    """Encode profiles for the network.

    Parameters
    ----------
    profiles : ndarray, shape (N, M, 2) or (M, 2)
        [x, z] in mm in column order, NaN (in either column) = invalid. Any M ≥ ``config.length``
        (128) works.
    config : EncodingConfig
        The encoding's constants.

    Returns
    -------
    x : ndarray of float32, shape (N, 3, length)
        Channels x, z (centred, divided by ``scale_mm``) and the validity fraction per bin.
    frames : Frames
        The per-profile centre for :func:`decode`; ``ok`` is False (and x all zeros) for profiles
        with fewer than ``min_valid_bins`` bins holding a valid point.

    Examples
    --------
    >>> p = np.stack([np.linspace(-50, 50, 640), np.full(640, 250.0)], axis=1)
    >>> x, frames = encode(p)
    >>> x.shape, frames.centre.round(6).tolist()
    ((1, 3, 128), [[0.0, 250.0]])
    """
    p = _as_batch(profiles)
    m = p.shape[1]
    length = config.length
    if m < length:
        raise ValueError(f"profiles need at least {length} points (columns), got {m}")
    starts, cols_per_bin = _bin_layout(m, length)
    q = np.ascontiguousarray(p, dtype=np.float64)
    if not q.flags.writeable:
        q = q.copy()  # one compiled signature: C-contiguous, writeable float64
    x, centre, ok = _encode_new(
        q, starts, cols_per_bin, 1.0 / config.scale_mm, config.min_valid_bins
    )
    return x, Frames(centre=centre, scale=float(config.scale_mm), ok=ok)


@lru_cache(maxsize=16)
def _bin_layout(m: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """First column of each bin and the number of columns per bin, for M columns in L bins."""
    col_bin = (np.arange(m) * length) // m
    starts = np.searchsorted(col_bin, np.arange(length))
    counts = np.bincount(col_bin, minlength=length).astype(np.float64)
    starts.flags.writeable = False
    counts.flags.writeable = False
    return starts, counts


@njit(cache=True, nogil=True)
def _pairwise_sum(a, lo, hi):
    """Sum of ``a[lo:hi]`` in numpy's pairwise order (``pairwise_sum`` in its ``add`` loops)."""
    n = hi - lo
    if n < 8:
        res = -0.0
        for i in range(lo, hi):
            res += a[i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = lo + 8
        while i < hi - n % 8:
            r0 += a[i]
            r1 += a[i + 1]
            r2 += a[i + 2]
            r3 += a[i + 3]
            r4 += a[i + 4]
            r5 += a[i + 5]
            r6 += a[i + 6]
            r7 += a[i + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < hi:
            res += a[i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise_sum(a, lo, lo + n2) + _pairwise_sum(a, lo + n2, hi)


@njit(cache=True, nogil=True)
def _select(a, k, n):
    """The k-th smallest of ``a[:n]`` (no NaN), reordering ``a`` in place: quickselect with
    Hoare's partition around a median of three. (Kept here rather than shared with the correction
    kernel: numba's on-disk cache does not notice changes to functions in other modules.)"""
    lo = 0
    hi = n - 1
    while hi > lo:
        mid = (lo + hi) >> 1
        if a[mid] < a[lo]:
            a[lo], a[mid] = a[mid], a[lo]
        if a[hi] < a[mid]:
            a[hi], a[mid] = a[mid], a[hi]
            if a[mid] < a[lo]:
                a[lo], a[mid] = a[mid], a[lo]
        pivot = a[mid]
        i = lo
        j = hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while pivot < a[j]:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return a[k]


@njit(cache=True, nogil=True)
def _median(v, n):
    """Median of ``v[:n]`` (n > 0, no NaN), reordering ``v``: the mean of its order statistics
    (n - 1) // 2 and n // 2."""
    k = (n - 1) // 2
    lo = _select(v, k, n)
    hi = lo
    if n % 2 == 0:
        hi = v[k + 1]
        for j in range(k + 2, n):
            hi = min(hi, v[j])
    return 0.5 * (lo + hi)


@njit(cache=True, nogil=True)
def _interp_gap(k, j, xp, fp, n):
    """``np.interp(k, xp[:n], fp[:n])`` for an empty bin k after filled bin ``xp[j]`` (j = −1:
    none), with numpy's formula and its fallbacks for non-finite values."""
    if j < 0:
        return fp[0]
    if j >= n - 1:
        return fp[n - 1]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    res = slope * (k - xp[j]) + fp[j]
    if math.isnan(res):
        res = slope * (k - xp[j + 1]) + fp[j + 1]
        if math.isnan(res) and fp[j] == fp[j + 1]:
            res = fp[j]
    return res


@njit(cache=True, nogil=True)
def _encode_new(p, starts, cols_per_bin, inv_scale, min_valid_bins):
    """:func:`_encode_rows` into new arrays (allocated here: fewer calls into numpy per profile)."""
    n = p.shape[0]
    x = np.empty((n, 3, starts.shape[0]), dtype=np.float32)
    centre = np.empty((n, 2))
    ok = np.empty(n, dtype=np.bool_)
    _encode_rows(p, starts, cols_per_bin, inv_scale, min_valid_bins, x, centre, ok)
    return x, centre, ok


@njit(cache=True, nogil=True)
def _encode_rows(p, starts, cols_per_bin, inv_scale, min_valid_bins, x, centre, ok):
    """:func:`encode` one profile at a time into ``x`` (N, 3, L), ``centre`` (N, 2), ``ok`` (N,).

    The same arithmetic as the vectorised numpy code, in the same order: bin sums as
    ``np.add.reduceat`` forms them (first element plus the pairwise sum of the rest, invalid points
    as zeros), gaps filled as ``np.interp`` fills them (:func:`_interp_gap`) — so the result is
    the same as numpy's (up to the sign of a zero median, which no value depends on).
    """
    n, m = p.shape[0], p.shape[1]
    length = starts.shape[0]
    vx = np.empty(m)
    vz = np.empty(m)
    valid = np.empty(m, np.bool_)
    rel = np.empty((2, m))
    means = np.empty((2, length))
    count = np.empty(length)
    known = np.empty(length)
    kv = np.empty(length)
    for i in range(n):
        nv = 0
        for j in range(m):
            a = p[i, j, 0]
            b = p[i, j, 1]
            v = math.isfinite(a) and math.isfinite(b)
            valid[j] = v
            if v:
                vx[nv] = a
                vz[nv] = b
                nv += 1
        x[i] = 0.0
        centre[i] = np.nan
        ok[i] = False
        if nv == 0:
            continue
        cx = _median(vx, nv)
        cz = _median(vz, nv)
        for j in range(m):
            if valid[j]:
                rel[0, j] = p[i, j, 0] - cx
                rel[1, j] = p[i, j, 1] - cz
            else:
                rel[0, j] = 0.0
                rel[1, j] = 0.0
        n_has = 0
        for k in range(length):
            lo = starts[k]
            hi = starts[k + 1] if k + 1 < length else m
            c = 0
            for j in range(lo, hi):
                c += valid[j]
            count[k] = c
            d = max(float(c), 1.0)
            means[0, k] = (rel[0, lo] + _pairwise_sum(rel[0], lo + 1, hi)) / d
            means[1, k] = (rel[1, lo] + _pairwise_sum(rel[1], lo + 1, hi)) / d
            if c > 0:
                known[n_has] = k
                n_has += 1
        if n_has < min_valid_bins:
            continue
        for ch in range(2):
            if n_has < length:
                for q in range(n_has):
                    kv[q] = means[ch, int(known[q])]
            j = -1  # the last filled bin before k
            for k in range(length):
                if count[k] > 0:
                    j += 1
                    x[i, ch, k] = means[ch, k] * inv_scale
                else:
                    x[i, ch, k] = _interp_gap(k, j, known, kv, n_has) * inv_scale
        for k in range(length):
            x[i, 2, k] = count[k] / cols_per_bin[k]
        centre[i, 0] = cx
        centre[i, 1] = cz
        ok[i] = True


def encode_points(points: np.ndarray, frames: Frames) -> np.ndarray:
    """Feature points in mm to the network's normalised targets (the inverse of :func:`decode`).

    Parameters
    ----------
    points : ndarray, shape (N, K, 2)
        [x, z] per point, mm, sensor frame.
    frames : Frames
        From :func:`encode` on the same profiles.

    Returns
    -------
    ndarray of float64, shape (N, 2K)
        ``[(x1 - c_x) / s, (z1 - c_z) / s, …]``; NaN rows where ``frames.ok`` is False.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[2] != 2 or len(pts) != len(frames):
        raise ValueError(
            f"points must be (N={len(frames)}, K, 2) to match the frames, got {pts.shape}"
        )
    y = (pts - frames.centre[:, None, :]) / frames.scale
    return y.reshape(len(pts), -1)


def decode(y: np.ndarray, frames: Frames) -> np.ndarray:
    """Network outputs to feature points in mm, sensor frame.

    Parameters
    ----------
    y : ndarray, shape (N, 2K)
        Network outputs ``[x1, z1, x2, z2, …]`` in normalised units.
    frames : Frames
        From :func:`encode` on the same profiles.

    Returns
    -------
    ndarray of float64, shape (N, K, 2)
        ``centre + scale * y`` per point, mm; NaN rows where ``frames.ok`` is False.
    """
    y = np.asarray(y)
    if y.ndim != 2 or y.shape[1] % 2 or len(y) != len(frames):
        raise ValueError(f"y must be (N={len(frames)}, 2K), got shape {y.shape}")
    if y.dtype != np.float32:
        y = y.astype(np.float64)
    return _decode_rows(
        np.ascontiguousarray(y),
        np.ascontiguousarray(frames.centre, dtype=np.float64),
        float(frames.scale),
        np.ascontiguousarray(frames.ok, dtype=np.bool_),
    )


@njit(cache=True, nogil=True)
def _decode_rows(y, centre, scale, ok):
    """``centre + scale * y`` per point (y widened to float64 first), NaN rows where not ``ok``."""
    n = y.shape[0]
    k = y.shape[1] // 2
    pts = np.empty((n, k, 2))
    for i in range(n):
        for j in range(k):
            if ok[i]:
                pts[i, j, 0] = centre[i, 0] + scale * np.float64(y[i, 2 * j])
                pts[i, j, 1] = centre[i, 1] + scale * np.float64(y[i, 2 * j + 1])
            else:
                pts[i, j, 0] = np.nan
                pts[i, j, 1] = np.nan
    return pts
