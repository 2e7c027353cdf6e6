"""Dataset files: HDF5 schema version 1 (DESIGN.md, "Dataset files").

| dataset | shape, dtype |
|---|---|
| ``profiles`` | (N, M, 2) float32, NaN = invalid |
| ``ideal`` | (N, M, 2) float32 (synthetic only) |
| ``features`` | (N, K, 2) float32, geometric ground truth |
| ``features_derivative`` | (N, K, 2) float32, the paper's second-derivative labels |
| ``pose`` | (N, 4, 4) float64, T_world_sensor |
| ``meta/<name>`` | (N,) columns |

File attributes: ``schema_version`` (1), ``groove_type``, ``point_names`` (JSON list), ``scanner``
(ScannerSpec JSON), ``config`` (generator config JSON), ``version`` (package), ``created`` (ISO 8601
UTC), ``n`` (number of rows, checked on reading).

Writers write to a temporary name in the same folder and rename on success, so a file under its
final name is always complete; readers check the schema and raise :class:`DatasetError` naming the
file and what is wrong.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..sensor import ScannerSpec
from .paths import output_target

__all__ = [
    "SCHEMA_VERSION",
    "Dataset",
    "DatasetError",
    "DatasetWriter",
    "load_dataset",
    "read_attrs",
]

SCHEMA_VERSION = 1
_ARRAYS = ("profiles", "ideal", "features", "features_derivative", "pose")
_REQUIRED = ("profiles", "features", "pose")
REQUIRED_META = (
    "phi_deg",
    "psi_deg",
    "section",
    "joint_id",
    "root_width",
    "groove_angle",
    "seed",
    "backend",
)


class DatasetError(ValueError):
    """A dataset file is missing, truncated, corrupted or of the wrong schema."""

    def __init__(self, path: str | os.PathLike, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


@dataclass
class Dataset:
    """An in-memory dataset (see the module docstring for the fields)."""

    profiles: np.ndarray
    features: np.ndarray
    pose: np.ndarray
    meta: dict[str, np.ndarray]
    attrs: dict
    ideal: np.ndarray | None = None
    features_derivative: np.ndarray | None = None
    path: str = ""
    indices: np.ndarray | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.profiles)

    @property
    def groove_type(self) -> str:
        return str(self.attrs["groove_type"])

    @property
    def spec(self) -> ScannerSpec:
        return self.attrs["scanner"]

    @property
    def point_names(self) -> tuple[str, ...]:
        return tuple(self.attrs["point_names"])


def _h5py():
    import h5py

    return h5py


def _open(path: Path):
    h5py = _h5py()
    if not path.exists():
        raise DatasetError(path, "no such file")
    if path.is_dir():
        raise DatasetError(path, "is a directory, not a dataset file")
    kind = _not_hdf5(path)
    if kind:
        raise DatasetError(
            path,
            f"{kind}, not an HDF5 file: this needs a dataset file (.h5, made by `weldgroove "
            "simulate`, or by `weldgroove import` from a profile file and its labels)",
        )
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(
            path, f"not a readable HDF5 file (truncated or corrupted?): {exc}"
        ) from None


def _not_hdf5(path: Path) -> str:
    """What a file that is not HDF5 looks like ('' when it is HDF5, or cannot be read: h5py's
    own error says more then)."""
    try:
        if _h5py().is_hdf5(str(path)):
            return ""
        with open(path, "rb") as f:
            head = f.read(512)
    except OSError:
        return ""
    if not head:
        return "an empty file"
    if head.startswith(b"\x93NUMPY"):
        return "a .npy array"
    if head.startswith(b"\x1f\x8b"):
        return "gzip-compressed"
    if head.startswith(b"PK\x03\x04"):
        return "a zip archive (a spreadsheet?)"
    if head.startswith(b"\x89HDF"):
        return "an HDF5 signature but an unreadable file"
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return "binary data of another kind"
    return "a text file (a CSV?)"


def _check(path: Path, f) -> int:
    if "schema_version" not in f.attrs:
        raise DatasetError(path, "no schema_version attribute: not a weldgroove dataset")
    try:
        ver = int(f.attrs["schema_version"])
    except (TypeError, ValueError):
        raise DatasetError(
            path, f"schema_version {f.attrs['schema_version']!r} is not a version number"
        ) from None
    if ver != SCHEMA_VERSION:
        raise DatasetError(
            path, f"schema version {ver}, this reader knows version {SCHEMA_VERSION}"
        )
    for name in _REQUIRED:
        if name not in f:
            raise DatasetError(path, f"missing dataset {name!r}")
    for name in _ARRAYS:
        if name in f and not hasattr(f[name], "dtype"):
            raise DatasetError(path, f"{name!r} is a group, not a dataset")
    for key in ("groove_type", "point_names", "scanner"):
        if key not in f.attrs:
            raise DatasetError(path, f"no {key} attribute: not a weldgroove dataset")
    n = int(f.attrs.get("n", f["profiles"].shape[0]))
    for name in _ARRAYS:
        if name in f and f[name].shape[0] != n:
            raise DatasetError(path, f"dataset {name!r} has {f[name].shape[0]} rows, expected {n}")
    for name in _ARRAYS:
        if name not in f:
            continue
        d = f[name]
        if d.dtype.kind not in "fiu":
            raise DatasetError(path, f"dataset {name!r} holds {d.dtype}, not numbers")
        want = (4, 4) if name == "pose" else (None, 2)
        tail = d.shape[1:]
        if len(tail) != 2 or (want[0] is not None and tail[0] != want[0]) or tail[1] != want[1]:
            shape = (
                "(N, 4, 4)"
                if name == "pose"
                else "(N, M, 2)"
                if "profile" in name or name == "ideal"
                else "(N, K, 2)"
            )
            raise DatasetError(path, f"dataset {name!r} has shape {d.shape}, expected {shape}")
    if "meta" in f:
        for k, v in f["meta"].items():
            if v.shape[0] != n:
                raise DatasetError(path, f"meta column {k!r} has {v.shape[0]} rows, expected {n}")
    return n


@contextlib.contextmanager
def _reading(path: Path):
    """The open file; h5py's errors for a damaged structure inside it (a bad symbol table, a
    misaligned message: RuntimeError, KeyError, …) become a DatasetError."""
    try:
        with _open(path) as f:
            yield f
    except DatasetError:
        raise
    except (RuntimeError, KeyError, ValueError, TypeError) as exc:
        raise DatasetError(path, f"corrupted HDF5 structure ({exc})") from None


def read_attrs(path: str | os.PathLike) -> dict:
    """File attributes, decoded (``scanner`` → ScannerSpec, ``config`` / ``point_names`` → JSON)."""
    path = Path(path)
    with _reading(path) as f:
        _check(path, f)
        return _decode_attrs(path, f)


def _decode_attrs(path: Path, f) -> dict:
    out = {}
    for k, v in f.attrs.items():
        out[k] = v.decode() if isinstance(v, bytes) else v
    try:
        out["point_names"] = tuple(json.loads(out["point_names"]))
        out["scanner"] = ScannerSpec.from_json(out["scanner"])
        out["config"] = json.loads(out.get("config", "{}"))
    except (KeyError, ValueError, TypeError) as exc:
        raise DatasetError(path, f"bad file attributes: {exc}") from None
    k = len(out["point_names"])
    for name in ("features", "features_derivative"):
        if name in f and f[name].shape[1] != k:
            raise DatasetError(
                path, f"dataset {name!r} holds {f[name].shape[1]} points a row, point_names {k}"
            )
    out["schema_version"] = int(out["schema_version"])
    out["n"] = int(out.get("n", f["profiles"].shape[0]))
    return out


def load_dataset(path: str | os.PathLike, indices=None) -> Dataset:
    """Read a dataset file (or the rows ``indices`` of it).

    Parameters
    ----------
    path : path-like
    indices : array_like of int or slice, optional
        Rows to read (default all).

    Raises
    ------
    DatasetError
        For a missing, truncated, corrupted or wrong-schema file.
    """
    path = Path(path)
    with _reading(path) as f:
        n = _check(path, f)
        attrs = _decode_attrs(path, f)
        if indices is None:
            sel = slice(None)
            idx = None
        elif isinstance(indices, slice):
            sel = indices
            idx = np.arange(n)[indices]
        else:
            idx = np.asarray(indices, dtype=np.int64)
            if idx.size and (idx.min() < -n or idx.max() >= n):
                raise DatasetError(path, f"index out of range for {n} rows")
            idx = np.mod(idx, n)
            order = np.argsort(idx)
            uniq, inv = np.unique(idx[order], return_inverse=True)
            sel = uniq
        try:
            arrays = {}
            for name in _ARRAYS:
                if name in f:
                    a = f[name][sel] if not isinstance(sel, np.ndarray) else f[name][sel.tolist()]
                    if isinstance(sel, np.ndarray):
                        a = a[inv][np.argsort(order)]
                    arrays[name] = a
            meta = {}
            if "meta" in f:
                for k, v in f["meta"].items():
                    a = v[sel] if not isinstance(sel, np.ndarray) else v[sel.tolist()]
                    if isinstance(sel, np.ndarray):
                        a = a[inv][np.argsort(order)]
                    if a.dtype.kind in "SO":
                        a = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in a])
                    meta[k] = a
        except OSError as exc:
            raise DatasetError(path, f"cannot read data (truncated or corrupted?): {exc}") from None
    return Dataset(
        profiles=arrays["profiles"],
        features=arrays["features"],
        pose=arrays["pose"],
        meta=meta,
        attrs=attrs,
        ideal=arrays.get("ideal"),
        features_derivative=arrays.get("features_derivative"),
        path=str(path),
        indices=idx,
    )


class DatasetWriter:
    """Append rows to a new dataset file; it appears under its name only when complete.

    Parameters
    ----------
    path : path-like
        Final file name.
    groove_type : str
    point_names : sequence of str
    spec : ScannerSpec
    config : dict
        The full generator config (stored as JSON).
    version : str, optional
        Package version (default the installed one).
    chunk_rows : int
        HDF5 chunk size in rows.
    compression : {"gzip", "lzf", None}
        Filter of the array datasets (gzip is written at level 1 with shuffling).

    Examples
    --------
    >>> with DatasetWriter(path, "tjoint", names, spec, cfg) as w:  # doctest: +SKIP
    ...     w.append(profiles, ideal, features, features_derivative, pose, meta)
    """

    def __init__(
        self,
        path: str | os.PathLike,
        groove_type: str,
        point_names,
        spec: ScannerSpec,
        config: dict,
        version: str | None = None,
        chunk_rows: int = 64,
        compression: str | None = "gzip",
    ) -> None:
        self.path = Path(path)
        self.groove_type = groove_type
        self.point_names = tuple(point_names)
        self.spec = spec
        self.config = config
        if version is None:
            from .. import __version__ as version
        self.version = version
        self.chunk_rows = chunk_rows
        self.compression = compression
        self.n = 0
        self._f = None
        self._tmp: Path | None = None

    def __enter__(self) -> DatasetWriter:
        h5py = _h5py()
        self.path = output_target(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent
        )
        os.close(fd)
        self._tmp = Path(tmp)
        self._f = h5py.File(self._tmp, "w")
        a = self._f.attrs
        a["schema_version"] = SCHEMA_VERSION
        a["groove_type"] = self.groove_type
        a["point_names"] = json.dumps(list(self.point_names))
        a["scanner"] = self.spec.to_json()
        a["config"] = json.dumps(self.config, sort_keys=True, default=_json_default)
        a["version"] = str(self.version)
        a["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        a["n"] = 0
        return self

    def _ds(self, name: str, row_shape: tuple, dtype) -> object:
        f = self._f
        if name in f:
            return f[name]
        # gzip level 1 with byte shuffling: standard HDF5 filters (readable by any HDF5 tool),
        # ~25 % smaller than level 4 without shuffle and several times faster to write
        opts = {"compression_opts": 1, "shuffle": True} if self.compression == "gzip" else {}
        return f.create_dataset(
            name,
            shape=(0, *row_shape),
            maxshape=(None, *row_shape),
            dtype=dtype,
            chunks=(self.chunk_rows, *row_shape),
            compression=self.compression,
            **opts,
        )

    def append(
        self,
        profiles: np.ndarray,
        ideal: np.ndarray | None,
        features: np.ndarray,
        features_derivative: np.ndarray | None,
        pose: np.ndarray,
        meta: dict[str, np.ndarray],
    ) -> None:
        """Append N rows (arrays as in the schema; ``meta`` columns of length N)."""
        if self._f is None:
            raise RuntimeError("DatasetWriter.append outside its 'with' block")
        n = len(profiles)
        rows = {
            "profiles": (profiles, np.float32),
            "ideal": (ideal, np.float32),
            "features": (features, np.float32),
            "features_derivative": (features_derivative, np.float32),
            "pose": (pose, np.float64),
        }
        for name, (arr, dt) in rows.items():
            if arr is None:
                if self.n == 0 or name not in self._f:
                    continue
                raise ValueError(f"{name} given for earlier rows but not for these")
            arr = np.asarray(arr, dtype=dt)
            if len(arr) != n:
                raise ValueError(f"{name} has {len(arr)} rows, profiles has {n}")
            ds = self._ds(name, arr.shape[1:], dt)
            ds.resize(self.n + n, axis=0)
            ds[self.n :] = arr
        g = self._f.require_group("meta")
        for k, v in meta.items():
            v = np.asarray(v)
            if len(v) != n:
                raise ValueError(f"meta column {k!r} has {len(v)} rows, profiles has {n}")
            if v.dtype.kind in "UO":
                h5py = _h5py()
                dt = h5py.string_dtype()
                v = v.astype(object)
            else:
                dt = v.dtype
            if k not in g:
                g.create_dataset(k, shape=(0,), maxshape=(None,), dtype=dt, chunks=(1024,))
            ds = g[k]
            ds.resize(self.n + n, axis=0)
            ds[self.n :] = v
        self.n += n
        self._f.attrs["n"] = self.n

    def __exit__(self, exc_type, exc, tb) -> None:
        f, tmp = self._f, self._tmp
        self._f = None
        try:
            f.close()
        finally:
            try:
                if exc_type is None:
                    # mkstemp creates 0600; give the finished file the usual umask permissions
                    mask = os.umask(0)
                    os.umask(mask)
                    os.chmod(tmp, 0o666 & ~mask)
                    os.replace(tmp, self.path)
            finally:
                tmp.unlink(missing_ok=True)  # gone after the rename; after a failure, never left


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
