"""Training data: profiles and labels from a dataset file, and the train / validation split.

Datasets are HDF5 files of schema version 1 (DESIGN.md), read with
:func:`weldgroove.io.dataset.load_dataset`. Pure numpy: nothing here imports torch.
"""

from __future__ import annotations

import json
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
        generator config, the package version that made it.
    """

    profiles: np.ndarray
    labels: np.ndarray
    groove_type: str
    point_names: tuple[str, ...]
    source: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.profiles)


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
    path: str | Path,
    labels: LabelSource = "geometric",
    max_profiles: int | None = None,
) -> TrainingData:
    """Read profiles and labels from a dataset file.

    Parameters
    ----------
    path : str or Path
        HDF5 dataset file (schema version 1).
    labels : {"geometric", "derivative"}
        ``features`` (geometric ground truth) or ``features_derivative`` (the paper's
        second-derivative labels on the ideal profile).
    max_profiles : int, optional
        Use only the first this many profiles.

    Returns
    -------
    TrainingData
        Profiles whose labels are all finite (others are dropped and counted in
        ``source["dropped_nonfinite_labels"]``).

    Raises
    ------
    weldgroove.io.dataset.DatasetError
        For a missing, truncated or wrong-schema file.
    ValueError
        For an unknown label source, or a file without the requested labels.
    """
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
    attrs = ds.attrs
    source = {
        "path": str(path),
        "labels": labels,
        "n_profiles": int(good.sum()),
        "n_in_file_read": len(profiles),
        "dropped_nonfinite_labels": int((~good).sum()),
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
