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

from ..features import Status
from ..grooves import get_groove
from .profiles import (
    _MAX_ABS,
    FeatureTable,
    ProfileFileError,
    ProfileSet,
    apply_conventions,
)

__all__ = ["ImportSummary", "check_scan_order", "import_labelled", "read_poses"]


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
    n_status : dict of str to int
        Label rows left out for their ``status`` (an extractor verdict other than ``ok``: not
        reviewed points), by status.
    n_far_points : int
        Profile points beyond ±1e4 mm (a vendor's "no point" value) stored as invalid.
    label_units : str
        ``"mm"`` or ``"m"``: the units the labels were taken to be in.
    max_gap_mm : float
        Largest distance of a written label point from the nearest valid point of its profile.
    """

    path: Path
    n_written: int
    n_unlabelled: int
    n_incomplete: int
    n_status: dict
    n_far_points: int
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
    with open(path, "rb") as f:
        magic = f.read(6)
    if magic != b"\x93NUMPY":
        raise ProfileFileError(
            f"{path}: not a .npy file: poses are read from an (N, 4, 4) array saved with "
            "numpy.save (np.save('poses.npy', poses))"
        )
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
    t = np.abs(arr[:, :3, 3])
    if n > 1 and t.max() < 1.5 and np.ptp(arr[:, :3, 3], axis=0).max() > 0:
        raise ProfileFileError(
            f"{path}: every translation is below 1.5 in size ({t.max():.3g} at most): in metres? "
            "poses are mm, as the profiles"
        )
    return arr


def check_scan_order(names: tuple[str, ...], source: str) -> None:
    """Refuse profile ids that are all whole numbers but not increasing in file order: rows
    sorted as text (0, 1, 10, 100, …) would pair profiles with the wrong poses, which are
    taken in file order."""
    try:
        ids = [int(n) for n in names]
    except ValueError:
        return
    back = next((i for i in range(1, len(ids)) if ids[i] <= ids[i - 1]), None)
    if back is not None:
        raise ProfileFileError(
            f"{source}: profile ids are numbers but not increasing in the file ({names[back - 1]!r} "
            f"then {names[back]!r}; sorted as text?): poses are taken in file order, one per "
            "profile; sort the rows by profile id"
        )


def _nearest_gap(profile: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (K,) of each point from the nearest valid point of ``profile`` (M, 2)."""
    with np.errstate(invalid="ignore"):
        valid = profile[
            np.isfinite(profile).all(axis=1) & (np.abs(profile) <= _MAX_ABS).all(axis=1)
        ]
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
    any_status: bool = False,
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
    label_units : {"auto", "mm", "m", "um"}
        Units of the labels; ``"auto"`` as for profiles (all |value| < 1.5 → metres).
    max_gap_mm : float
        Refuse a label point farther than this from every valid point of its profile.
    any_status : bool
        Import every row, whatever its ``status`` column says (default: a row whose status is
        an extractor verdict other than ``ok`` is left out — extract's output, not points a
        person reviewed; clear the cell of a row you corrected).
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
    if label_units not in ("auto", "mm", "m", "um"):
        raise ValueError(f"label_units must be 'auto', 'mm', 'm' or 'um', got {label_units!r}")
    if not (math.isfinite(max_gap_mm) and max_gap_mm > 0):
        raise ValueError(f"max_gap_mm must be a positive distance, got {max_gap_mm}")
    n_prof = len(profiles.profiles)
    if poses is not None and np.shape(poses) != (n_prof, 4, 4):
        raise ValueError(f"poses of shape {np.shape(poses)}, expected ({n_prof}, 4, 4)")
    if poses is not None:
        check_scan_order(profiles.names, profiles.source)
    index = {name: i for i, name in enumerate(profiles.names)}
    pts, units = apply_conventions(labels.points, units=label_units)
    verdicts = {st.value for st in Status} - {Status.OK.value}  # extract's, not reviewed
    rows: list[int] = []  # label row of each written profile
    src: list[int] = []  # its profile's index in the profile file
    incomplete = 0
    by_status: dict[str, int] = {}
    worst = 0.0
    for r, name in enumerate(labels.names):
        line = f"{labels.source}:{labels.lines[r]}"
        i = index.get(name)
        if i is None:
            raise ProfileFileError(
                f"{line}: profile {name!r} is not in {profiles.source} (ids there: "
                f"{_id_hint(profiles.names)})"
            )
        status = labels.status[r].strip().lower() if labels.status is not None else ""
        if status in verdicts and not any_status:
            by_status[status] = by_status.get(status, 0) + 1
            continue
        if not np.isfinite(pts[r]).all():
            incomplete += 1
            continue
        gap = _nearest_gap(profiles.profiles[i], pts[r])
        j = int(np.argmax(gap))
        if not gap[j] <= max_gap_mm:
            far = np.abs(pts[r]).max(axis=1) > _MAX_ABS
            if far[j] and not far.all():
                raise ProfileFileError(
                    f"{line}: {groove.point_names[j]} of profile {name!r} is "
                    f"{labels.points[r, j].tolist()}: a 'no value' mark? Leave the cells of a "
                    "point you cannot place empty (the row is then left out)"
                )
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
        left = f" ({_status_note(by_status)})" if by_status else ""
        raise ProfileFileError(
            f"{labels.source}: no label row gives all {k} points of a profile in "
            f"{profiles.source}{left}"
        )
    _check_id_shift(profiles, labels, pts, rows, src, max_gap_mm)
    order = np.argsort(src, kind="stable")  # the profile file's order
    rows_a, src_a = np.asarray(rows)[order], np.asarray(src)[order]
    prof = profiles.profiles[src_a].copy()
    # a vendor's "no point" value (|v| > 1e4 mm) the extractor ignores is invalid here too:
    # training reads every finite point as a surface point
    far = np.isfinite(prof).all(axis=-1) & (np.abs(prof) > _MAX_ABS).any(axis=-1)
    prof[far] = np.nan
    feats = pts[rows_a].copy()
    pose = (
        np.broadcast_to(np.eye(4), (len(src_a), 4, 4)).copy()
        if poses is None
        else np.asarray(poses, np.float64)[src_a].copy()
    )
    if mirror:
        prof[..., 0] *= -1.0
        feats[..., 0] *= -1.0
        # the scanner turned half a turn about its optical axis: x and y negated, a rigid pose
        # that maps the stored (−x, 0, z) to the same world point
        pose[:, :, :2] *= -1.0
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
        "any_status": any_status,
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
        n_status=by_status,
        n_far_points=int(far.sum()),
        label_units=units,
        max_gap_mm=worst,
    )


def _check_id_shift(profiles, labels, pts, rows, src, max_gap_mm) -> None:
    """Refuse numeric label ids that are off by one from the profile ids (numbered from 1
    against 0): the labels then lie much nearer the neighbouring profiles than their own."""
    try:
        pid = {int(n): i for i, n in enumerate(profiles.names)}
    except ValueError:
        return
    sample = list(zip(rows, src, strict=True))[:: max(1, len(rows) // 50)]

    def median_gap(shift: int) -> float:
        gaps = []
        for r, i in sample:
            j = pid.get(int(profiles.names[i]) + shift)
            if j is not None:
                gaps.append(float(np.max(_nearest_gap(profiles.profiles[j], pts[r]))))
        return float(np.median(gaps)) if len(gaps) >= 5 else math.inf

    own = median_gap(0)
    for shift in (-1, 1):
        other = median_gap(shift)
        if own > 0.5 and other < own / 3:
            raise ProfileFileError(
                f"{labels.source}: the labels lie {own:.2f} mm (median) from their profiles but "
                f"{other:.2f} mm from the profiles {shift:+d} in id: label ids off by one (numbered "
                "from 1, the profiles from 0?)"
            )


def _status_note(by_status: dict) -> str:
    """'3 low_confidence, 1 correction_rejected rows left out for their status'."""
    parts = ", ".join(f"{n} {s}" for s, n in sorted(by_status.items(), key=lambda kv: -kv[1]))
    return f"{parts} rows left out for their status (--any-status imports them)"


def _id_hint(names: tuple[str, ...]) -> str:
    shown = ", ".join(repr(n) for n in names[:3])
    return shown + (f", … ({len(names)} in all)" if len(names) > 3 else "")
