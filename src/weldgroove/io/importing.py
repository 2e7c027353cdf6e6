"""Labelled scans → dataset file: real profiles with hand-placed (or corrected) feature points.

The simulator writes schema-v1 dataset files with exact labels. A cell's own scans, labelled by
hand — or the output of ``weldgroove extract`` corrected in a spreadsheet — go into the same
schema with :func:`import_labelled` (``weldgroove import``), and from there into ``weldgroove
evaluate`` (accuracy of every method against the labels, per section when the labels name one)
and ``weldgroove train --data`` (fine-tuning on real data beside simulated data).

Profiles and labels are matched by profile id: a long CSV's ``profile`` value, otherwise the
0-based index of the profile in its file (as ``weldgroove extract`` writes them). A profile
without a label row, or whose row leaves a point empty, is left out and counted; a label row
whose profile is not in the profile file is an error, as is a label point farther than
``max_gap_mm`` from every valid point of its profile (ids that do not match, or labels in other
units than the profiles).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..grooves import get_groove
from .profiles import (
    _METRE_LIMIT,
    FeatureTable,
    ProfileFileError,
    ProfileSet,
)

__all__ = ["ImportSummary", "import_labelled", "read_poses"]


@dataclass(frozen=True)
class ImportSummary:
    """What :func:`import_labelled` wrote.

    Attributes
    ----------
    path : Path
        The dataset file.
    n_written : int
        Profiles written (each with all its points labelled).
    n_unlabelled : int
        Profiles of the profile file without a label row.
    n_incomplete : int
        Label rows that leave some point empty.
    label_units : str
        ``"mm"`` or ``"m"``: the units the labels were taken to be in.
    max_gap_mm : float
        Largest distance of a written label point from the nearest valid point of its profile.
    """

    path: Path
    n_written: int
    n_unlabelled: int
    n_incomplete: int
    label_units: str
    max_gap_mm: float


def read_poses(path: str | os.PathLike, n: int) -> np.ndarray:
    """Scanner poses T_world_sensor (N, 4, 4) from a ``.npy`` file, one per profile of the file.

    Raises
    ------
    ProfileFileError
        Not a readable array of shape (n, 4, 4) of finite rigid transforms.
    """
    path = Path(path)
    if not path.is_file():
        raise ProfileFileError(f"{path}: no such file")
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, OSError) as exc:
        raise ProfileFileError(f"{path}: not a readable .npy array ({exc})") from None
    if arr.dtype.kind not in "iuf" or arr.shape != (n, 4, 4):
        raise ProfileFileError(
            f"{path}: poses of shape {arr.shape} ({arr.dtype}), expected ({n}, 4, 4) numbers: "
            "one T_world_sensor per profile of the profile file"
        )
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise ProfileFileError(f"{path}: poses hold NaN or infinite values")
    rot = arr[:, :3, :3]
    err = np.abs(rot @ np.swapaxes(rot, 1, 2) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(rot)
    bad = np.flatnonzero(
        (err > 1e-4) | (det < 0) | (np.abs(arr[:, 3] - [0, 0, 0, 1]).max(1) > 1e-9)
    )
    if bad.size:
        raise ProfileFileError(
            f"{path}: pose {int(bad[0])} is not a rigid transform (rotation and translation, "
            "last row 0 0 0 1)"
        )
    return arr


def _label_units(points: np.ndarray, units: str) -> str:
    if units != "auto":
        return units
    finite = points[np.isfinite(points)]
    return "m" if finite.size and float(np.abs(finite).max()) < _METRE_LIMIT else "mm"


def _nearest_gap(profile: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (K,) of each point from the nearest valid point of ``profile`` (M, 2)."""
    valid = profile[np.isfinite(profile).all(axis=1)]
    if not len(valid):
        return np.full(len(points), np.inf)
    d = np.hypot(valid[None, :, 0] - points[:, None, 0], valid[None, :, 1] - points[:, None, 1])
    return d.min(axis=1)


def import_labelled(
    profiles: ProfileSet,
    labels: FeatureTable,
    out: str | os.PathLike,
    groove_type: str,
    *,
    poses: np.ndarray | None = None,
    mirror: bool = False,
    label_units: str = "auto",
    max_gap_mm: float = 25.0,
    config: dict | None = None,
) -> ImportSummary:
    """Write the labelled profiles as a dataset file (HDF5 schema v1).

    Parameters
    ----------
    profiles : ProfileSet
        From :func:`weldgroove.io.profiles.read_profiles` (mm, NaN = invalid).
    labels : FeatureTable
        From :func:`weldgroove.io.profiles.read_features`, with the groove type's K points.
    out : path-like
        Dataset file to write (written to a temporary name, renamed when complete).
    groove_type : str
        ``"tjoint"`` or ``"vgroove"``: fixes K and the point names.
    poses : ndarray (N, 4, 4), optional
        T_world_sensor per profile of ``profiles`` (default: identity, no world frame).
    mirror : bool
        The scanner was mounted the other way round (brace on +x): x → −x of profiles and labels
        (and the poses' x axis), so the file holds them as the extractor reads them.
    label_units : {"auto", "mm", "m"}
        Units of the labels; ``"auto"`` as for profiles (all |value| < 1.5 → metres).
    max_gap_mm : float
        Refuse a label point farther than this from every valid point of its profile.
    config : dict, optional
        Recorded as the file's ``config`` (what was imported, and how).

    Returns
    -------
    ImportSummary

    Raises
    ------
    ProfileFileError
        ``file:line: reason`` for a label row that does not fit its profiles.
    ValueError
        Bad arguments (groove type, shapes).
    """
    from ..sensor import ScannerSpec
    from .dataset import DatasetWriter

    groove = get_groove(groove_type)
    k = groove.num_points
    if labels.points.shape[1] != k:
        raise ProfileFileError(
            f"{labels.source}: {labels.points.shape[1]} points per row, a {groove.name} has {k}"
        )
    if label_units not in ("auto", "mm", "m"):
        raise ValueError(f"label_units must be 'auto', 'mm' or 'm', got {label_units!r}")
    if not (math.isfinite(max_gap_mm) and max_gap_mm > 0):
        raise ValueError(f"max_gap_mm must be a positive distance, got {max_gap_mm}")
    n_prof = len(profiles.profiles)
    if poses is not None and np.shape(poses) != (n_prof, 4, 4):
        raise ValueError(f"poses of shape {np.shape(poses)}, expected ({n_prof}, 4, 4)")
    index = {name: i for i, name in enumerate(profiles.names)}
    units = _label_units(labels.points, label_units)
    pts = labels.points * (1000.0 if units == "m" else 1.0)
    rows: list[int] = []  # label row of each written profile
    src: list[int] = []  # its profile's index in the profile file
    incomplete = 0
    worst = 0.0
    for r, name in enumerate(labels.names):
        line = f"{labels.source}:{labels.lines[r]}"
        i = index.get(name)
        if i is None:
            raise ProfileFileError(
                f"{line}: profile {name!r} is not in {profiles.source} (ids there: "
                f"{_id_hint(profiles.names)})"
            )
        if not np.isfinite(pts[r]).all():
            incomplete += 1
            continue
        gap = _nearest_gap(profiles.profiles[i], pts[r])
        j = int(np.argmax(gap))
        if not gap[j] <= max_gap_mm:
            raise ProfileFileError(
                f"{line}: {groove.point_names[j]} of profile {name!r} lies {gap[j]:.1f} mm from "
                f"the nearest valid point of its profile (> {max_gap_mm:g} mm): ids that do not "
                f"match, or labels in other units than the profiles ({profiles.units}; labels "
                f"read as {units})"
            )
        worst = max(worst, float(gap[j]))
        rows.append(r)
        src.append(i)
    if not rows:
        raise ProfileFileError(
            f"{labels.source}: no label row gives all {k} points of a profile in {profiles.source}"
        )
    order = np.argsort(src, kind="stable")  # the profile file's order
    rows_a, src_a = np.asarray(rows)[order], np.asarray(src)[order]
    prof = profiles.profiles[src_a].copy()
    feats = pts[rows_a].copy()
    pose = (
        np.broadcast_to(np.eye(4), (len(src_a), 4, 4)).copy()
        if poses is None
        else np.asarray(poses, np.float64)[src_a].copy()
    )
    if mirror:
        prof[..., 0] *= -1.0
        feats[..., 0] *= -1.0
        pose[:, :, 0] *= -1.0  # the stored x axis is the scanner's −x
    meta: dict[str, np.ndarray] = {
        "profile_id": np.array([labels.names[r] for r in rows_a], dtype=object),
        "source_index": src_a.astype(np.int64),
        "backend": np.array(["import"] * len(src_a), dtype=object),
    }
    for c, col in labels.columns.items():
        v = col[rows_a]
        if c in ("section", "joint_id"):
            bad = ~(np.isfinite(v) & (v == np.round(v)) & (v >= 0))
            if bad.any():
                r = int(rows_a[np.flatnonzero(bad)[0]])
                raise ProfileFileError(
                    f"{labels.source}:{labels.lines[r]}: {c} {col[r]!r} is not a whole number >= 0"
                )
            meta[c] = v.astype(np.int64)
        else:
            meta[c] = v
    m = prof.shape[1]
    spec = ScannerSpec(name=f"imported ({m} points per profile)", n_points=m)
    cfg = {
        "source": "weldgroove import",
        "profiles": profiles.source,
        "profile_units": profiles.units,
        "labels": labels.source,
        "label_units": units,
        "mirror": mirror,
        "poses": poses is not None,
        **(config or {}),
    }
    path = Path(out)
    with DatasetWriter(path, groove.name, groove.point_names, spec, cfg) as w:
        w.append(
            profiles=prof,
            ideal=None,
            features=feats,
            features_derivative=None,
            pose=pose,
            meta=meta,
        )
    return ImportSummary(
        path=path,
        n_written=len(src_a),
        n_unlabelled=n_prof - len(set(index[n] for n in labels.names)),
        n_incomplete=incomplete,
        label_units=units,
        max_gap_mm=worst,
    )


def _id_hint(names: tuple[str, ...]) -> str:
    shown = ", ".join(repr(n) for n in names[:3])
    return shown + (f", … ({len(names)} in all)" if len(names) > 3 else "")
