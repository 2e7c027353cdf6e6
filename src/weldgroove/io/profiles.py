"""Profile files in, feature files out (DESIGN.md, "Profile files for extract").

Readers return a :class:`ProfileSet`: profiles (N, M, 2) float64 in mm in the project convention
(NaN in both columns = invalid), with a name per profile. Formats:

- **CSV long**: header ``profile,x,z`` (optional ``intensity``), one row a point, profile ids in
  any text; rows of one profile need not be contiguous, points keep their file order; profiles of
  different lengths are padded with invalid points to the longest.
- Either CSV as spreadsheets write it too: a UTF-8 byte-order mark and CRLF line ends are accepted,
  and the delimiter is the first line's ``;`` or tab when it has one (``,`` otherwise); with ``;``
  or tab, a decimal comma (``12,5``) reads as a decimal point. ``.tsv`` files are tab-separated.
- **CSV wide**: one profile a row of z values; x is made from ``x_pitch`` (mm, whatever the
  units of z): x_j = (j − (M − 1)/2)·pitch, centred on the optical axis. A first row whose cells
  are mostly not numbers is a header and skipped; a row of empty cells is a profile without valid
  points (blank lines are skipped); a delimiter closing every row of 641, 1025, 1281 or 2049
  cells is not a column.
- **NumPy** ``.npy``: (M, 2) or (N, M, 2).
- **HDF5** dataset files (:func:`weldgroove.io.dataset.load_dataset`), the ``profiles`` dataset.

Vendor conventions, converted on the way in:

- empty cells, ``nan``, ``+inf``/``-inf`` → invalid (ROS drivers publish +Inf for "no point");
- ``zero_invalid=True`` → z = 0 is invalid (the scanCONTROL SDK reports "no reflection" as
  x = z = 0); off by default, because z = 0 is a valid height in a reference-plane frame;
- ``units="m"`` scales metres to mm; ``units="auto"`` (default) takes a file as metres when every
  finite coordinate has |value| < 1.5 — a profile in mm that small would be under 3 mm wide, while
  the 26xx-100's field in metres is |x| < 0.08, z < 0.4 — and otherwise as mm.

A file that cannot be read raises :class:`ProfileFileError` whose message is one line,
``file:line: reason`` (``file: reason`` where no line applies).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..features import GrooveFeatures

__all__ = [
    "FORMATS",
    "FeatureTable",
    "ProfileFileError",
    "ProfileSet",
    "apply_conventions",
    "feature_columns",
    "read_features",
    "read_profiles",
    "write_features",
]

FORMATS = ("auto", "csv-long", "csv-wide", "npy", "h5")
_METRE_LIMIT = 1.5
_SCANNER_POINTS = (640, 1024, 1280, 2048)  # points per profile of the scanCONTROL families


class ProfileFileError(ValueError):
    """A profile file that cannot be read; the message is ``file:line: reason``."""


@dataclass(frozen=True, eq=False)
class ProfileSet:
    """Profiles read from a file.

    Attributes
    ----------
    profiles : ndarray of float64, shape (N, M, 2)
        [x, z] mm, NaN = invalid.
    names : tuple of str
        One id per profile: a long CSV's ``profile`` value as written; otherwise the 0-based
        index of the profile in the file.
    source : str
        The file read.
    fmt : str
        The format it was read as.
    units : str
        ``"mm"`` or ``"m"`` (as read; the profiles are always mm).
    features : ndarray, shape (N, K, 2), optional
        Ground-truth points when the file carries them (HDF5 datasets).
    groove_type : str, optional
        From an HDF5 dataset's attributes.
    """

    profiles: np.ndarray
    names: tuple[str, ...]
    source: str
    fmt: str
    units: str = "mm"
    features: np.ndarray | None = None
    groove_type: str | None = None

    def __len__(self) -> int:
        return len(self.profiles)


def apply_conventions(
    profiles: np.ndarray, zero_invalid: bool = False, units: str = "auto"
) -> tuple[np.ndarray, str]:
    """Bring raw profiles to the project convention: float64 mm, NaN in both columns = invalid.

    Parameters
    ----------
    profiles : ndarray, shape (..., M, 2)
        Raw [x, z] values.
    zero_invalid : bool
        Treat z = 0 as "no reflection".
    units : {"auto", "mm", "m"}
        Input units (see the module docstring for ``"auto"``).

    Returns
    -------
    profiles : ndarray of float64, same shape
    units : str
        The units the input was taken to be in.
    """
    if units not in ("auto", "mm", "m"):
        raise ValueError(f"units must be 'auto', 'mm' or 'm', got {units!r}")
    p = np.array(profiles, dtype=np.float64)
    bad = ~np.isfinite(p).all(axis=-1)
    if zero_invalid:
        bad |= p[..., 1] == 0
    p[bad] = np.nan
    if units == "auto":
        finite = p[~bad]
        units = "m" if finite.size and float(np.abs(finite).max()) < _METRE_LIMIT else "mm"
    if units == "m":
        p *= 1000.0
    return p, units


_TEXT = {"encoding": "utf-8-sig", "newline": ""}  # a spreadsheet's byte-order mark is dropped


def _delimiter(first: str, path: Path) -> str:
    """The CSV delimiter of a file whose first line is ``first``: ``;`` or tab when that line has
    one (tab for ``.tsv``), else ``,``."""
    if path.suffix.lower() == ".tsv" or ("\t" in first and ";" not in first):
        return "\t"
    return ";" if ";" in first else ","


def _csv_reader(fh, path: Path):
    """A csv reader over the open text file ``fh`` with its delimiter; whether decimal commas
    are read (with ``;`` or tab)."""
    delim = _delimiter(next((line for line in fh if line.strip()), ""), path)
    fh.seek(0)
    return csv.reader(fh, delimiter=delim), delim != ","


def _sniff(path: Path) -> str:
    suf = path.suffix.lower()
    if suf == ".npy":
        return "npy"
    if suf in (".h5", ".hdf5"):
        return "h5"
    if suf in (".csv", ".txt", ".tsv"):
        with path.open("r", errors="replace", **_TEXT) as fh:
            first = next((line for line in fh if line.strip()), "")
        if not first:
            raise ProfileFileError(f"{path}:1: empty file")
        cells = [c.strip().strip('"').lower() for c in first.split(_delimiter(first, path))]
        return "csv-long" if cells[:1] == ["profile"] else "csv-wide"
    raise ProfileFileError(
        f"{path}: cannot tell the format from the suffix {suf or '(none)'!r}; "
        "use .csv, .tsv, .npy, .h5 or name the format"
    )


def _float(cell: str, path: Path, line: int, col: str, decimal_comma: bool = False) -> float:
    c = cell.strip()
    if c == "" or c.lower() in ("nan", "-nan"):
        return math.nan
    if decimal_comma:
        c = c.replace(",", ".")
    try:
        return float(c)
    except ValueError:
        raise ProfileFileError(f"{path}:{line}: {col} value {cell!r} is not a number") from None


def _read_long(path: Path) -> tuple[np.ndarray, tuple[str, ...]]:
    with path.open("r", **_TEXT) as fh:
        reader, comma = _csv_reader(fh, path)
        header = next((row for row in reader if not _blank(row)), None)
        if header is None:
            raise ProfileFileError(f"{path}:1: empty file")
        cols = [h.strip().lower() for h in header]
        for need in ("profile", "x", "z"):
            if need not in cols:
                raise ProfileFileError(
                    f"{path}:1: header {','.join(header)!r} lacks the column {need!r} "
                    "(CSV long needs profile,x,z[,intensity])"
                )
        ip, ix, iz = cols.index("profile"), cols.index("x"), cols.index("z")
        width = len(cols)
        order: dict[str, list[tuple[float, float]]] = {}
        for row in reader:
            line = reader.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != width:
                raise ProfileFileError(f"{path}:{line}: {len(row)} fields, the header has {width}")
            name = row[ip].strip()
            if not name:
                raise ProfileFileError(f"{path}:{line}: empty profile id")
            x = _float(row[ix], path, line, "x", comma)
            z = _float(row[iz], path, line, "z", comma)
            order.setdefault(name, []).append((x, z))
    if not order:
        raise ProfileFileError(f"{path}:2: no data rows after the header")
    m = max(len(v) for v in order.values())
    out = np.full((len(order), m, 2), np.nan)
    for i, pts in enumerate(order.values()):
        out[i, : len(pts)] = pts
    return out, tuple(order)


def _blank(row: list[str]) -> bool:
    """A blank line (a row of empty cells between delimiters is not: it is a row of no points)."""
    return not row or (len(row) == 1 and not row[0].strip())


def _is_header(row: list[str], comma: bool) -> bool:
    """A wide CSV's first row is a header when most of its non-empty cells are not numbers (one
    mistyped value among 640 is a data row, and its error is reported)."""
    cells = [c.strip() for c in row if c.strip()]
    words = 0
    for c in cells:
        try:
            float(c.replace(",", ".") if comma else c)
        except ValueError:
            words += 1
    return words > len(cells) / 2


def _read_wide(path: Path, x_pitch: float | None) -> tuple[np.ndarray, tuple[str, ...]]:
    """z values (N, M) of a wide CSV, one row a profile; x comes from the pitch later."""
    if x_pitch is None:
        raise ProfileFileError(
            f"{path}: a wide CSV (one profile a row of z values) needs the x pitch (--x-pitch MM)"
        )
    if not (math.isfinite(x_pitch) and x_pitch > 0):
        raise ProfileFileError(f"{path}: x pitch must be a positive number of mm, got {x_pitch}")
    rows: list[list[float]] = []
    trailing_empty = True  # every row ends in a delimiter: not a column
    with path.open("r", **_TEXT) as fh:
        reader, comma = _csv_reader(fh, path)
        width = None
        for row in reader:
            line = reader.line_num
            if _blank(row):
                continue
            if width is None and not rows and _is_header(row, comma):
                continue
            if width is None:
                width = len(row)
            elif len(row) != width:
                raise ProfileFileError(
                    f"{path}:{line}: {len(row)} values, the first profile row has {width}"
                )
            trailing_empty &= not row[-1].strip()
            rows.append(
                [_float(c, path, line, f"column {j + 1}", comma) for j, c in enumerate(row)]
            )
    if not rows:
        raise ProfileFileError(f"{path}:1: no profile rows")
    z = np.array(rows)
    # A delimiter at the end of every row (some exporters write one) adds an empty column; an
    # empty last column is also an edge point no row saw, so only a column count one above a
    # scanner's points per profile is taken for the delimiter.
    if trailing_empty and z.shape[1] - 1 in _SCANNER_POINTS and z.shape[1] not in _SCANNER_POINTS:
        z = z[:, :-1]
    return z, tuple(str(i) for i in range(len(z)))


def _pitch_x(z: np.ndarray, x_pitch: float) -> np.ndarray:
    """x_j = (j − (M − 1)/2) · pitch beside z (N, M): profiles (N, M, 2), invalid where z is."""
    m = z.shape[1]
    x = np.broadcast_to((np.arange(m) - (m - 1) / 2) * x_pitch, z.shape)
    return np.stack([np.where(np.isnan(z), np.nan, x), z], axis=-1)


def _read_npy(path: Path) -> tuple[np.ndarray, tuple[str, ...]]:
    try:
        with path.open("rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        raise ProfileFileError(f"{path}: cannot read ({exc})") from None
    if not magic:
        raise ProfileFileError(f"{path}: empty file")
    if magic.startswith(b"PK"):
        raise ProfileFileError(
            f"{path}: a .npz archive (np.savez), not a .npy array; save one array with np.save"
        )
    if magic != b"\x93NUMPY":
        raise ProfileFileError(f"{path}: not a .npy file (no NumPy header)")
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, EOFError) as exc:
        raise ProfileFileError(f"{path}: not a readable .npy array ({exc})") from None
    except OSError as exc:
        raise ProfileFileError(f"{path}: cannot read ({exc})") from None
    if arr.dtype.kind not in "iuf":
        raise ProfileFileError(f"{path}: dtype {arr.dtype} is not numeric")
    if arr.ndim == 2 and arr.shape[1] == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise ProfileFileError(f"{path}: shape {arr.shape}, expected (M, 2) or (N, M, 2)")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ProfileFileError(f"{path}: shape {arr.shape} holds no profile points")
    return arr, tuple(str(i) for i in range(len(arr)))


def read_profiles(
    path: str | Path,
    fmt: str = "auto",
    x_pitch: float | None = None,
    zero_invalid: bool = False,
    units: str = "auto",
) -> ProfileSet:
    """Read profiles from a CSV (long or wide), NPY or HDF5 dataset file.

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : {"auto", "csv-long", "csv-wide", "npy", "h5"}
        ``"auto"``: by suffix; a CSV whose header starts with ``profile`` is long, else wide.
    x_pitch : float, optional
        Column pitch of a wide CSV, mm (required for it).
    zero_invalid : bool
        z = 0 marks an invalid point (scanCONTROL SDK convention).
    units : {"auto", "mm", "m"}
        Units of the file's coordinates; HDF5 datasets are always mm.

    Returns
    -------
    ProfileSet

    Raises
    ------
    ProfileFileError
        Missing, unreadable or malformed file, with ``file:line: reason``.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "p.csv").write_text("profile,x,z\\na,0,250\\na,1,inf\\nb,0,0.25\\nb,1,0.26\\n")
    >>> ps = read_profiles(d / "p.csv", units="mm")
    >>> ps.names, ps.profiles.shape, bool(np.isnan(ps.profiles[0, 1]).all())
    (('a', 'b'), (2, 2, 2), True)
    """
    path = Path(path)
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if not path.exists():
        raise ProfileFileError(f"{path}: no such file")
    if path.is_dir():
        raise ProfileFileError(f"{path}: is a directory, not a profile file")
    if fmt == "auto":
        fmt = _sniff(path)
    features = None
    groove_type = None
    try:
        if fmt == "csv-long":
            raw, names = _read_long(path)
        elif fmt == "csv-wide":
            # Only z is in the file's units (the pitch is mm): convert z alone, then add x.
            z, names = _read_wide(path, x_pitch)
            zp, units = apply_conventions(
                np.stack([np.zeros_like(z), z], axis=-1), zero_invalid=zero_invalid, units=units
            )
            return ProfileSet(
                profiles=_pitch_x(zp[..., 1], float(x_pitch)),  # type: ignore[arg-type]
                names=names,
                source=str(path),
                fmt=fmt,
                units=units,
            )
        elif fmt == "npy":
            raw, names = _read_npy(path)
        else:
            from .dataset import DatasetError, load_dataset

            try:
                ds = load_dataset(path)
            except DatasetError as exc:
                raise ProfileFileError(str(exc).splitlines()[0]) from None
            raw = np.asarray(ds.profiles, dtype=np.float64)
            if len(raw) == 0:
                raise ProfileFileError(f"{path}: the dataset holds no profiles")
            names = tuple(str(i) for i in range(len(raw)))
            features = np.asarray(ds.features, dtype=np.float64)
            groove_type = ds.groove_type
            units = "mm"
    except UnicodeDecodeError as exc:
        raise ProfileFileError(f"{path}: not a text file ({exc.reason})") from None
    except csv.Error as exc:
        raise ProfileFileError(f"{path}: malformed CSV ({exc})") from None
    profiles, units = apply_conventions(raw, zero_invalid=zero_invalid, units=units)
    return ProfileSet(
        profiles=profiles,
        names=names,
        source=str(path),
        fmt=fmt,
        units=units,
        features=features,
        groove_type=groove_type,
    )


def feature_columns(num_points: int = 5) -> list[str]:
    """Columns of a feature file: ``profile, status, p1_x, p1_z, …, rms_mm, n_noise, message``."""
    cols = ["profile", "status"]
    for k in range(1, num_points + 1):
        cols += [f"p{k}_x", f"p{k}_z"]
    return [*cols, "rms_mm", "n_noise", "message"]


@dataclass(frozen=True, eq=False)
class FeatureTable:
    """Feature points read from a feature file (:func:`read_features`).

    Attributes
    ----------
    names : tuple of str
        The ``profile`` id of each row.
    points : ndarray of float64, shape (N, K, 2)
        ``p1_x, p1_z, …`` per row, mm as written; NaN where a cell is empty (or ``null``).
    lines : tuple of int
        Line of each row in the file (1-based; for a JSON array, the element's index + 1).
    columns : dict of str to ndarray
        The numeric columns ``section``, ``phi_deg`` and ``joint_id`` when the file has them
        (float64, NaN for an empty cell).
    status : tuple of str or None
        The ``status`` column when present.
    source : str
        The file read.
    """

    names: tuple[str, ...]
    points: np.ndarray
    lines: tuple[int, ...]
    columns: dict[str, np.ndarray]
    status: tuple[str, ...] | None
    source: str

    def __len__(self) -> int:
        return len(self.names)


#: Extra numeric columns a feature (label) file may carry into a dataset's ``meta``.
LABEL_META = ("section", "phi_deg", "joint_id")


def _feature_number(v: object, path: Path, line: int, col: str, comma: bool) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ProfileFileError(f"{path}:{line}: {col} value {v!r} is not a number")
    if isinstance(v, str):
        return _float(v, path, line, col, comma)
    return float(v)


def _feature_records(path: Path) -> tuple[list[tuple[int, dict[str, object]]], bool, int]:
    """(line, record) pairs of a CSV, JSON-lines or JSON-array feature file; whether string
    cells use a decimal comma; the line that names the columns (a CSV's header, else the first
    record's)."""
    suffix = path.suffix.lower()
    with path.open("r", **_TEXT) as fh:
        if suffix in (".jsonl", ".ndjson"):
            recs = []
            for i, text in enumerate(fh, start=1):
                if not text.strip():
                    continue
                try:
                    obj = json.loads(text)
                except json.JSONDecodeError as exc:
                    raise ProfileFileError(f"{path}:{i}: not a JSON object ({exc.msg})") from None
                if not isinstance(obj, dict):
                    raise ProfileFileError(f"{path}:{i}: not a JSON object")
                recs.append((i, obj))
            return recs, False, recs[0][0] if recs else 1
        if suffix == ".json":
            try:
                arr = json.load(fh)
            except json.JSONDecodeError as exc:
                raise ProfileFileError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
            if not isinstance(arr, list) or not all(isinstance(o, dict) for o in arr):
                raise ProfileFileError(f"{path}: a JSON feature file is an array of objects")
            return [(i + 1, o) for i, o in enumerate(arr)], False, 1
        reader, comma = _csv_reader(fh, path)
        header = next((row for row in reader if not _blank(row)), None)
        if header is None:
            raise ProfileFileError(f"{path}:1: empty file")
        cols = [h.strip().lower() for h in header]
        head_line = reader.line_num
        recs = []
        for row in reader:
            if _blank(row) or all(not c.strip() for c in row):
                continue
            if len(row) != len(cols):
                raise ProfileFileError(
                    f"{path}:{reader.line_num}: {len(row)} fields, the header has {len(cols)}"
                )
            recs.append((reader.line_num, dict(zip(cols, row, strict=True))))
        return recs, comma, head_line


def read_features(path: str | Path, num_points: int | None = None) -> FeatureTable:
    """Read a feature file: what :func:`write_features` writes, or labels in the same columns.

    Parameters
    ----------
    path : str or Path
        CSV (``,``, ``;`` or tab; decimal commas with ``;`` or tab), JSON lines (``.jsonl``,
        ``.ndjson``) or a JSON array (``.json``) with the columns ``profile, p1_x, p1_z, …,
        pK_x, pK_z``; other columns are ignored but for ``status`` and :data:`LABEL_META`.
        A JSON record may give ``points`` as a list of [x, z] instead (``GrooveFeatures.to_dict``).
    num_points : int, optional
        K the file must have (default: as many as its columns name).

    Raises
    ------
    ProfileFileError
        ``file:line: reason`` for a missing or malformed file, missing columns, a cell that is
        not a number, a repeated profile id.
    """
    path = Path(path)
    if not path.exists():
        raise ProfileFileError(f"{path}: no such file")
    if path.is_dir():
        raise ProfileFileError(f"{path}: is a directory, not a feature file")
    try:
        recs, comma, head_line = _feature_records(path)
    except UnicodeDecodeError as exc:
        raise ProfileFileError(f"{path}: not a text file ({exc.reason})") from None
    except csv.Error as exc:
        raise ProfileFileError(f"{path}: malformed CSV ({exc})") from None
    if not recs:
        raise ProfileFileError(f"{path}: no feature rows")
    first = recs[0][1]
    keys = {str(k).strip().lower() for k in first}
    if "profile" not in keys:
        raise ProfileFileError(f"{path}:{head_line}: no 'profile' column (the profile's id)")
    k = num_points
    if k is None:
        if "points" in keys and isinstance(first.get("points"), list):
            k = len(first["points"])  # type: ignore[arg-type]
        else:
            k = 0
            while f"p{k + 1}_x" in keys:
                k += 1
    if k is None or k < 1:
        raise ProfileFileError(f"{path}:{head_line}: no point columns (p1_x, p1_z, …)")
    names: list[str] = []
    lines: list[int] = []
    seen: dict[str, int] = {}
    pts = np.full((len(recs), k, 2), np.nan)
    extra = {c: np.full(len(recs), np.nan) for c in LABEL_META if c in keys}
    status: list[str] | None = [] if "status" in keys else None
    for i, (line, raw) in enumerate(recs):
        rec = {str(key).strip().lower(): v for key, v in raw.items()}
        name = rec.get("profile")
        name = "" if name is None else str(name).strip()
        if not name:
            raise ProfileFileError(f"{path}:{line}: empty profile id")
        if name in seen:
            raise ProfileFileError(
                f"{path}:{line}: profile {name!r} again (first on line {seen[name]})"
            )
        seen[name] = line
        names.append(name)
        lines.append(line)
        listed = rec.get("points")
        if isinstance(listed, list):
            if len(listed) != k or not all(isinstance(q, list) and len(q) == 2 for q in listed):
                raise ProfileFileError(f"{path}:{line}: 'points' is not a list of {k} [x, z]")
            for j, (x, z) in enumerate(listed):
                pts[i, j, 0] = _feature_number(x, path, line, f"p{j + 1}_x", comma)
                pts[i, j, 1] = _feature_number(z, path, line, f"p{j + 1}_z", comma)
        else:
            for j in range(k):
                for a, axis in enumerate("xz"):
                    col = f"p{j + 1}_{axis}"
                    if col not in rec:
                        raise ProfileFileError(f"{path}:{line}: no column {col!r}")
                    pts[i, j, a] = _feature_number(rec[col], path, line, col, comma)
        for c, arr in extra.items():
            arr[i] = _feature_number(rec.get(c), path, line, c, comma)
        if status is not None:
            status.append(str(rec.get("status") or ""))
    return FeatureTable(
        names=tuple(names),
        points=pts,
        lines=tuple(lines),
        columns=extra,
        status=None if status is None else tuple(status),
        source=str(path),
    )


def _json_value(v: object) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_features(
    path: str | Path,
    results: Sequence[GrooveFeatures],
    names: Iterable[str] | None = None,
    fmt: str = "auto",
) -> Path:
    """Write feature results as CSV or JSON lines (DESIGN.md columns, plus ``message``).

    Parameters
    ----------
    path : str or Path
        Output file; written to a temporary name and renamed when complete.
    results : sequence of GrooveFeatures
        One per profile.
    names : iterable of str, optional
        Profile ids (default 0, 1, …).
    fmt : {"auto", "csv", "jsonl", "json"}
        ``"auto"``: ``.jsonl``/``.ndjson`` suffix → JSON lines (one object a profile), ``.json``
        → one JSON array of those objects, otherwise CSV. NaN is an empty CSV cell and ``null``
        in JSON.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if fmt == "auto":
        suffix = path.suffix.lower()
        fmt = "json" if suffix == ".json" else "jsonl" if suffix in (".jsonl", ".ndjson") else "csv"
    if fmt not in ("csv", "jsonl", "json"):
        raise ValueError(f"feature format must be 'csv', 'jsonl' or 'json', got {fmt!r}")
    results = list(results)
    names = [str(i) for i in range(len(results))] if names is None else [str(n) for n in names]
    if len(names) != len(results):
        raise ValueError(f"{len(names)} names for {len(results)} results")
    k = len(results[0].points) if results else 5
    if any(len(r.points) != k for r in results):
        raise ValueError("results with different numbers of points cannot share a feature file")
    cols = feature_columns(k)
    tmp = path.with_name(path.name + ".part")
    try:
        _write_rows(tmp, fmt, cols, names, results)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _write_rows(
    tmp: Path, fmt: str, cols: list[str], names: list[str], results: list[GrooveFeatures]
) -> None:
    with tmp.open("w", encoding="utf-8", newline="") as fh:
        if fmt == "csv":
            w = csv.writer(fh)
            w.writerow(cols)
            for name, r in zip(names, results, strict=True):
                row = {"profile": name, **r.as_row()}
                w.writerow(
                    ""
                    if isinstance(row[c], float) and not math.isfinite(row[c])  # type: ignore[arg-type]
                    else (f"{row[c]:.4f}" if isinstance(row[c], float) else row[c])
                    for c in cols
                )
        else:
            rows = (
                {c: _json_value(row[c]) for c in cols}
                for name, r in zip(names, results, strict=True)
                for row in [{"profile": name, **r.as_row()}]
            )
            if fmt == "jsonl":
                fh.writelines(json.dumps(row) + "\n" for row in rows)
            else:
                json.dump(list(rows), fh, indent=1)
                fh.write("\n")
