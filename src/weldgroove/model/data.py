"""Training data: profiles and labels from a dataset file, and the train / validation split.

Datasets are HDF5 files of schema version 1 (DESIGN.md), read with
:func:`weldgroove.io.dataset.load_dataset`. Pure numpy: nothing here imports torch.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

LabelSource = Literal["geometric", "derivative"]
LABEL_FIELDS: dict[str, str] = {"geometric": "features", "derivative": "features_derivative"}
"""Dataset field holding each label source."""


@dataclass(frozen=True)
class TrainingData:
    """Profiles and their labels, held in memory.

    Attributes
    ----------
    profiles : ndarray of float32, shape (N, M, 2)
        Measured profiles, mm, NaN = invalid.
    labels : ndarray of float32, shape (N, K, 2)
        Feature points of the chosen label source, mm, sensor frame.
    groove_type : str
        The dataset's groove type (``"tjoint"``, ``"vgroove"``).
    point_names : tuple of str
        Names of the K points.
    source : dict
        What the data is, for checkpoints and model cards: path, label source, sizes, the
        generator config, the package version that made it. Data read from several files holds
        one such record per file under ``files`` (and the list of paths under ``path``).
    parts : tuple of int, optional
        Profiles from each file, in order (they are stacked in that order); default: one file.
        The validation split is drawn per file (:func:`split_parts`).
    """

    profiles: np.ndarray
    labels: np.ndarray
    groove_type: str
    point_names: tuple[str, ...]
    source: dict[str, Any] = field(default_factory=dict)
    parts: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.parts is not None and sum(self.parts) != len(self.profiles):
            raise ValueError(f"parts {self.parts} do not add up to {len(self.profiles)} profiles")

    def __len__(self) -> int:
        return len(self.profiles)

    @property
    def part_sizes(self) -> tuple[int, ...]:
        """Profiles from each file (one entry for data from one file)."""
        return self.parts if self.parts is not None else (len(self.profiles),)


def plain(obj: Any) -> Any:
    """Deep copy of ``obj`` with only JSON types (numpy scalars and arrays become Python values),
    so that it can go into a JSON model card and a ``weights_only`` checkpoint."""
    return json.loads(json.dumps(obj, default=_json_default))


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, bytes):
        return o.decode("utf-8", "replace")
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "to_json"):
        return json.loads(o.to_json())
    return str(o)


def load_training_data(
    path: str | Path | Sequence[str | Path],
    labels: LabelSource = "geometric",
    max_profiles: int | None = None,
) -> TrainingData:
    """Read profiles and labels from one dataset file, or several stacked in order.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        HDF5 dataset file(s) (schema version 1). Several files must hold the same groove type,
        point names and points per profile.
    labels : {"geometric", "derivative"}
        ``features`` (geometric ground truth) or ``features_derivative`` (the paper's
        second-derivative labels on the ideal profile).
    max_profiles : int, optional
        Use only the first this many profiles of each file.

    Returns
    -------
    TrainingData
        Profiles whose labels are all finite (others are dropped and counted in
        ``source["dropped_nonfinite_labels"]``); from several files, ``parts`` holds each
        file's count and ``source["files"]`` each file's record.

    Raises
    ------
    weldgroove.io.dataset.DatasetError
        For a missing, truncated or wrong-schema file.
    ValueError
        For an unknown label source, a file without the requested labels, or files that do not
        go together.
    """
    if isinstance(path, (str, Path)):
        return _load_one(path, labels, max_profiles)
    paths = list(path)
    if not paths:
        raise ValueError("no dataset file given")
    if len(paths) == 1:
        return _load_one(paths[0], labels, max_profiles)
    sets = [_load_one(p, labels, max_profiles) for p in paths]
    first = sets[0]
    for p, d in zip(paths[1:], sets[1:], strict=True):
        mine = (d.groove_type, d.point_names, d.profiles.shape[1])
        theirs = (first.groove_type, first.point_names, first.profiles.shape[1])
        if mine != theirs:
            raise ValueError(
                f"{p}: groove type, point names and points per profile {mine} differ from "
                f"{paths[0]}'s {theirs}: these files cannot be trained on together"
            )
    files = [d.source for d in sets]
    source = {
        "path": [str(p) for p in paths],
        "labels": labels,
        "n_profiles": sum(len(d) for d in sets),
        "n_in_file_read": sum(f["n_in_file_read"] for f in files),
        "dropped_nonfinite_labels": sum(f["dropped_nonfinite_labels"] for f in files),
        "points_per_profile": first.source["points_per_profile"],
        "groove_type": first.groove_type,
        "files": files,
    }
    return TrainingData(
        profiles=np.concatenate([d.profiles for d in sets]),
        labels=np.concatenate([d.labels for d in sets]),
        groove_type=first.groove_type,
        point_names=first.point_names,
        source=plain(source),
        parts=tuple(len(d) for d in sets),
    )


def source_files(source: dict[str, Any]) -> list[dict[str, Any]]:
    """The per-file records of a ``TrainingData.source`` (itself, for data from one file)."""
    return list(source["files"]) if "files" in source else [source]


def _load_one(
    path: str | Path,
    labels: LabelSource = "geometric",
    max_profiles: int | None = None,
) -> TrainingData:
    """One file of :func:`load_training_data`."""
    from ..io.dataset import load_dataset

    if labels not in LABEL_FIELDS:
        raise ValueError(f"unknown label source {labels!r}; choose one of {sorted(LABEL_FIELDS)}")
    path = Path(path)
    indices = None
    if max_profiles is not None:
        if max_profiles < 1:
            raise ValueError(f"max_profiles must be at least 1, got {max_profiles}")
        indices = slice(0, max_profiles)  # a slice reads contiguously (a list would not)
    ds = load_dataset(path, indices=indices)
    lab = getattr(ds, LABEL_FIELDS[labels])
    if lab is None:
        raise ValueError(f"{path}: has no {LABEL_FIELDS[labels]!r} (label source {labels!r})")
    profiles = np.asarray(ds.profiles, dtype=np.float32)
    lab = np.asarray(lab, dtype=np.float32)
    good = np.isfinite(lab).all(axis=(1, 2))
    # Profiles whose x falls along the columns (a dataset written by hand from a scanner mounted
    # the other way) run in rising x, as the extractor reads them: the encoding bins by column
    # and the 'cut' augmentation works from the left. The labels keep their order.
    with np.errstate(invalid="ignore"):
        dx = np.diff(profiles[..., 0], axis=1)
        falling = (dx < 0).sum(axis=1) > (dx > 0).sum(axis=1)
    if falling.any():
        profiles[falling] = profiles[falling, ::-1]
    attrs = ds.attrs
    source = {
        "path": str(path),
        "labels": labels,
        "n_profiles": int(good.sum()),
        "n_in_file_read": len(profiles),
        "dropped_nonfinite_labels": int((~good).sum()),
        "reversed_profiles": int(falling[good].sum()),
        "points_per_profile": int(profiles.shape[1]),
        "groove_type": ds.groove_type,
        "schema_version": attrs.get("schema_version"),
        "dataset_version": attrs.get("version"),
        "created": attrs.get("created"),
        "config": attrs.get("config"),
        "scanner": attrs.get("scanner"),
    }
    return TrainingData(
        profiles=profiles[good],
        labels=lab[good],
        groove_type=str(ds.groove_type),
        point_names=tuple(str(s) for s in attrs.get("point_names", ())),
        source=plain(source),
    )


def split_indices(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random split of ``range(n)`` into training and validation indices.

    Parameters
    ----------
    n : int
        Number of profiles.
    val_fraction : float
        Fraction for validation, in (0, 1); at least one profile goes to each side.
    seed : int
        Seed of the permutation.

    Returns
    -------
    train, val : ndarray of int
        Sorted, disjoint index arrays whose union is ``range(n)``.
    """
    if not 0 < val_fraction < 1:
        raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction}")
    if n < 2:
        raise ValueError(f"need at least 2 profiles to split, got {n}")
    perm = np.random.default_rng([seed, 0x5EED]).permutation(n)
    n_val = min(n - 1, max(1, round(n * val_fraction)))
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def split_parts(
    parts: Sequence[int], val_fraction: float, seeds: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`split_indices` per file of stacked data, one seed per file.

    Each file's validation profiles depend only on its size, ``val_fraction`` and its seed, so a
    run on several files validates on the same profiles of a file as a run on that file alone
    with the same seed. One part gives exactly :func:`split_indices`.

    Returns
    -------
    train, val : ndarray of int
        Sorted, disjoint indices into the stacked data whose union is ``range(sum(parts))``.
    """
    if len(seeds) != len(parts):
        raise ValueError(f"need one split seed per file: {len(parts)} files, {len(seeds)} seeds")
    train, val, offset = [], [], 0
    for n, seed in zip(parts, seeds, strict=True):
        t, v = split_indices(int(n), val_fraction, int(seed))
        train.append(t + offset)
        val.append(v + offset)
        offset += int(n)
    return np.concatenate(train), np.concatenate(val)
