"""Fixtures shared by every test package."""

from __future__ import annotations

import numpy as np
import pytest


def _write_dataset(
    path,
    profiles,
    features,
    groove_type="tjoint",
    *,
    ideal="same",
    derivative="same",
    pose=None,
    meta=None,
    spec=None,
    config=None,
):
    """A schema-v1 dataset file of known profiles and true points. ``ideal`` / ``derivative``:
    arrays, ``"same"`` (the profiles / the features) or None; ``meta`` overrides the default
    columns (zeros, ``backend`` "test"); ``pose`` defaults to the identity."""
    from weldgroove.io.dataset import DatasetWriter
    from weldgroove.sensor import ScannerSpec

    profiles = np.asarray(profiles, np.float32)
    features = np.asarray(features, np.float32)
    n = len(profiles)
    columns = {
        "phi_deg": np.zeros(n),
        "psi_deg": np.zeros(n),
        "section": np.zeros(n, np.int64),
        "joint_id": np.zeros(n, np.int64),
        "root_width": np.zeros(n),
        "groove_angle": np.zeros(n),
        "seed": np.zeros(n, np.int64),
        "backend": np.array(["test"] * n),
        **(meta or {}),
    }
    with DatasetWriter(
        path,
        groove_type,
        ("P1", "P2", "P3", "P4", "P5"),
        spec or ScannerSpec(),
        config if config is not None else {"source": "test"},
    ) as w:
        w.append(
            profiles=profiles,
            ideal=profiles if isinstance(ideal, str) and ideal == "same" else ideal,
            features=features,
            features_derivative=(
                features if isinstance(derivative, str) and derivative == "same" else derivative
            ),
            pose=np.tile(np.eye(4), (n, 1, 1)) if pose is None else pose,
            meta=columns,
        )
    return path


@pytest.fixture(scope="session")
def write_dataset():
    """``write_dataset(path, profiles, features, groove_type="tjoint", **kw) -> path``."""
    return _write_dataset
