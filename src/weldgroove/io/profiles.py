"""Profile files in, feature files out (DESIGN.md, "Profile files for extract").

Readers return a :class:`ProfileSet`: profiles (N, M, 2) float64 in mm in the project convention
(NaN in both columns = invalid), with a name per profile and notes on what the reader assumed.
docs/extractor.md, "Profile files", is the user's description; in short:

- **CSV long**: a header naming the columns ``profile``, ``x`` and ``z`` (in any position, other
  columns ignored; a name may carry its unit, ``X [mm]``), one row a point. The rows of one
  profile are contiguous: an id that comes back after other ids is refused (two exports
  appended). Profiles of different lengths are padded with invalid points at the end, with a
  note (an exporter that leaves invalid points out shifts the columns).
- **CSV wide**: one profile a row of z values, at least 16 a row. x is made from ``x_pitch`` (mm,
  whatever the units of z; negative when x falls along the columns): x_j = (j − (M − 1)/2)·pitch,
  so z must lie on a uniform x grid centred on the optical axis. Or the first row holds the x of
  every column (a strictly monotonic row without gaps, and no ``x_pitch``). A header row names
  numbered z columns (``Z0;Z1;…``, ``0,1,…``); leading columns that are not z values
  (timestamp, encoder) must be skipped by count (``skip_columns``). A delimiter closing every
  row is not a column (unless a header names it, or the row count without it is no scanner's
  and with it is). A row of empty cells is a profile without valid points.
- Both CSVs: ``#`` comment lines anywhere and an Excel ``sep=;`` first line are skipped; the
  delimiter is the ``sep=`` one, else the first other line's ``;`` or tab (``,`` otherwise;
  ``.tsv`` is tab); with ``;`` or tab a decimal comma reads as a decimal point. UTF-8 with or
  without a byte-order mark, CRLF or CR-only line ends, quoted cells; ``.gz`` compressed; comment
  lines above the header and the header may be Windows-1252 (a note says so), later lines must be
  UTF-8.
- **NumPy** ``.npy``: (M, 2) or (N, M, 2).
- **HDF5** dataset files (:func:`weldgroove.io.dataset.load_dataset`), the ``profiles`` dataset,
  always mm with NaN for invalid (so the conventions below do not apply and are refused).

Vendor conventions, converted on the way in (:func:`apply_conventions`):

- empty cells, ``nan``, ``#N/A``, ``+inf``/``-inf`` → invalid (ROS drivers publish +Inf);
- ``zero_invalid=True`` → z = 0 is invalid (the scanCONTROL SDK reports "no reflection" as
  x = z = 0); off by default, because z = 0 is a valid height in a reference-plane frame;
- ``invalid_values`` → z equal to one of them is invalid (in-range sentinels, ``-999.9999``);
- ``units="m"``/``"um"`` scale metres/micrometres to mm; ``units="auto"`` (default) takes a header's
  unit, else a file as metres when every finite coordinate with |value| ≤ 1e4 (beyond that a value
  is a sentinel such as -99999, as for the extractor's ``max_abs_mm``) has |value| < 1.5 — a profile
  in mm that small would be under 3 mm wide, while the 26xx-100's field in metres is |x| < 0.08,
  z < 0.4 — and otherwise as mm. Micrometres are never guessed.

A file that cannot be read raises :class:`ProfileFileError` whose message is one line,
``file:line: reason`` (``file: reason`` where no line applies).
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import json
import math
import re
import zlib
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..features import GrooveFeatures
from .paths import output_target

__all__ = [
    "FORMATS",
    "UNITS",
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
UNITS = ("auto", "mm", "m", "um")
_SCALE = {"mm": 1.0, "m": 1000.0, "um": 0.001}
_METRE_LIMIT = 1.5
_MAX_ABS = 1.0e4  # |value| beyond this is no coordinate (the extractor's max_abs_mm default)
# Points per profile of common line scanners (scanCONTROL 640/1024/1280/2048, Keyence LJ-V 800,
# LJ-X 3200, …): only used to tell a closing delimiter from an edge column no row saw.
_SCANNER_POINTS = (640, 800, 1024, 1280, 1600, 2048, 3200, 4096)
_MIN_WIDE = 16  # fewer values a row is no profile (a long CSV read as wide)
_TEXT_SUFFIXES = (".csv", ".txt", ".tsv")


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
        index of the profile in the file (a wide CSV's x row is no profile).
    source : str
        The file read.
    fmt : str
        The format it was read as.
    units : str
        ``"mm"``, ``"m"`` or ``"um"`` (as read; the profiles are always mm).
    features : ndarray, shape (N, K, 2), optional
        Ground-truth points when the file carries them (HDF5 datasets).
    groove_type : str, optional
        From an HDF5 dataset's attributes.
    notes : tuple of str
        One line each on what the reader assumed or could not check (padded profiles, an x row,
        a closing delimiter, a header that is not UTF-8), for the user to see.
    """

    profiles: np.ndarray
    names: tuple[str, ...]
    source: str
    fmt: str
    units: str = "mm"
    features: np.ndarray | None = None
    groove_type: str | None = None
    notes: tuple[str, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.profiles)


def _unit_name(units: str) -> str:
    return "um" if units in ("µm", "μm") else units


def apply_conventions(
    profiles: np.ndarray,
    zero_invalid: bool = False,
    units: str = "auto",
    *,
    invalid_values: Iterable[float] = (),
) -> tuple[np.ndarray, str]:
    """Bring raw profiles to the project convention: float64 mm, NaN in both columns = invalid.

    Parameters
    ----------
    profiles : ndarray, shape (..., M, 2)
        Raw [x, z] values.
    zero_invalid : bool
        Treat z = 0 as "no reflection".
    units : {"auto", "mm", "m", "um"}
        Input units (see the module docstring for ``"auto"``).
    invalid_values : iterable of float
        z values that mark an invalid point (matched to 1e-6 relative, so that a float32 file's
        rounding of the value matches too).

    Returns
    -------
    profiles : ndarray of float64, same shape
    units : str
        The units the input was taken to be in.
    """
    units = _unit_name(units)
    if units not in UNITS:
        raise ValueError(f"units must be 'auto', 'mm', 'm' or 'um', got {units!r}")
    sentinels = [float(v) for v in invalid_values]
    if not all(math.isfinite(v) for v in sentinels):
        raise ValueError(f"invalid values must be finite numbers, got {sentinels}")
    p = np.array(profiles, dtype=np.float64)
    bad = ~np.isfinite(p).all(axis=-1)
    if zero_invalid:
        bad |= p[..., 1] == 0
    for v in sentinels:
        bad |= np.abs(p[..., 1] - v) <= 1e-6 * abs(v)
    p[bad] = np.nan
    if units == "auto":
        finite = np.abs(p[~bad])
        finite = finite[finite <= _MAX_ABS]  # -99999 and the like are sentinels, not metres
        units = "m" if finite.size and float(finite.max()) < _METRE_LIMIT else "mm"
    if units != "mm":
        p *= _SCALE[units]
    return p, units


_TEXT = {"encoding": "utf-8-sig", "newline": ""}  # a spreadsheet's byte-order mark is dropped


def _delimiter(first: str, path: Path) -> str:
    """The CSV delimiter of a file whose first line is ``first``: ``;`` or tab when that line has
    one (tab for ``.tsv``), else ``,``."""
    if _text_suffix(path) == ".tsv" or ("\t" in first and ";" not in first):
        return "\t"
    return ";" if ";" in first else ","


def _csv_reader(fh, path: Path):
    """A csv reader over the open text file ``fh`` with its delimiter; whether decimal commas
    are read (with ``;`` or tab). (Feature files; profile files go through :func:`_open_text`.)"""
    delim = _delimiter(next((line for line in fh if line.strip()), ""), path)
    fh.seek(0)
    return csv.reader(fh, delimiter=delim), delim != ","


def _text_suffix(path: Path) -> str:
    """The suffix that names the format: ``.csv`` for ``scan.csv`` and ``scan.csv.gz``."""
    sfx = [s.lower() for s in path.suffixes]
    if sfx and sfx[-1] == ".gz":
        return sfx[-2] if len(sfx) >= 2 else ".gz"
    return sfx[-1] if sfx else ""


# Excel's error values (English and German) start a data line with '#' too: not comments.
_EXCEL_ERROR = re.compile(r"#(?:N/A|NV|[A-Z]+[A-Z/0]*[!?])(?=[,;\t\"\s]|$)")
_SEP_LINE = re.compile(r'"?sep=(.)"?[,;\t]*')
_NA = ("", "nan", "-nan", "#n/a", "#nv")


def _is_comment(line: str) -> bool:
    s = line.lstrip(" \t")
    return s[:1] == "#" and not _EXCEL_ERROR.match(s)


@dataclass
class _Text:
    """A profile text file, opened: its non-comment lines and how to split them."""

    path: Path
    lines: Iterator[str]  # every line but comments (blank ones included), from the first
    pos: list[int]  # pos[0]: line number (1-based) of the last line ``lines`` gave
    delim: str
    comma: bool  # decimal commas
    first: str  # the first line that is no comment, blank or sep= line ('' for none)
    first_no: int
    notes: list[str]

    def rows(self) -> Iterator[list[str]]:
        return csv.reader(self.lines, delimiter=self.delim)

    def first_cells(self) -> list[str]:
        return next(csv.reader([self.first], delimiter=self.delim), [])


@contextlib.contextmanager
def _open_text(path: Path) -> Iterator[_Text]:
    """Open a CSV profile file (gzip-compressed or not) as a :class:`_Text`."""
    pos = [1]
    with contextlib.ExitStack() as stack:
        try:
            raw = stack.enter_context(path.open("rb"))
            start = raw.peek(4)[:4]
            if start[:2] == b"\x1f\x8b":
                raw = stack.enter_context(gzip.GzipFile(fileobj=raw, mode="rb"))
                start = raw.peek(4)[:4]
            head = raw.peek(1 << 16)
            if b"\r" in head and b"\n" not in head:
                # CR-only line ends (classic Mac Excel): made LF for the line reader
                raw = io.BufferedReader(io.BytesIO(raw.read().replace(b"\r", b"\n")))
            text = _preamble(path, raw, start, pos)
            yield text
        except UnicodeDecodeError:
            raise ProfileFileError(_bad_utf8(path)) from None
        except csv.Error as exc:
            raise ProfileFileError(f"{path}:{pos[0]}: malformed CSV ({exc})") from None
        except (EOFError, zlib.error, gzip.BadGzipFile) as exc:
            raise ProfileFileError(f"{path}: not a readable gzip file ({exc})") from None


def _preamble(path: Path, raw, start: bytes, pos: list[int]) -> _Text:
    """Read the comment, ``sep=`` and blank lines before the first other line of ``raw``."""
    if start.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ProfileFileError(f"{path}:1: UTF-16 text; save the file as UTF-8")
    if start == b"PK\x03\x04":
        raise ProfileFileError(
            f"{path}: a ZIP archive (an Excel workbook?), not a text file; save it as CSV"
        )
    for magic, what in ((b"\x89HDF", "an HDF5 file"), (b"\x93NUM", "a .npy array")):
        if start == magic:
            raise ProfileFileError(f"{path}: {what}, not a CSV text file")
    notes: list[str] = []
    n = 0
    sep = None
    first, first_no = "", 0
    while True:
        b = raw.readline()
        if not b:
            break
        n += 1
        if n == 1 and b.startswith(b"\xef\xbb\xbf"):
            b = b[3:]
        if b"\x00" in b:
            raise ProfileFileError(f"{path}:{n}: not a text file (NUL bytes)")
        try:
            s = b.decode("utf-8")
        except UnicodeDecodeError:
            s = b.decode("cp1252", errors="replace")
            notes.append(f"line {n} is not UTF-8: read as Windows-1252")
        t = s.rstrip("\r\n").strip(" ")
        if not t.strip() or _is_comment(s):
            continue
        if n == 1 and (m := _SEP_LINE.fullmatch(t)):
            sep = m.group(1)
            continue
        first, first_no = s, n
        break
    delim = sep or _delimiter(first, path)
    pos[0] = first_no
    body = io.TextIOWrapper(raw, encoding="utf-8", errors="strict", newline="")

    def lines() -> Iterator[str]:
        if not first:
            return
        yield first
        k = first_no
        for line in body:
            k += 1
            pos[0] = k
            c = line[:1]
            if (c == "#" or c == " " or c == "\t") and _is_comment(line):
                continue
            yield line

    return _Text(path, lines(), pos, delim, delim != ",", first.rstrip("\r\n"), first_no, notes)


def _bad_utf8(path: Path) -> str:
    """``file:line: reason`` for the first line of ``path`` that is not UTF-8."""
    with contextlib.ExitStack() as stack:
        raw = stack.enter_context(path.open("rb"))
        if raw.peek(2)[:2] == b"\x1f\x8b":
            raw = stack.enter_context(gzip.GzipFile(fileobj=raw, mode="rb"))
        for n, b in enumerate(raw, start=1):
            try:
                b.decode("utf-8")
            except UnicodeDecodeError as exc:
                return (
                    f"{path}:{n}: not UTF-8 text (byte 0x{b[exc.start]:02x} at column "
                    f"{exc.start + 1}); save the file as UTF-8 (Excel: 'CSV UTF-8')"
                )
    return f"{path}: not UTF-8 text; save the file as UTF-8"


def _show(text: str, limit: int = 60) -> str:
    """A header line as written, cut for a one-line message."""
    text = text.strip()
    return repr(text if len(text) <= limit else text[: limit - 1] + "…")


def _float(cell: str, path: Path, line: int, col: str, decimal_comma: bool = False) -> float:
    if not cell:
        return math.nan
    try:  # float() takes surrounding blanks, nan, inf, Infinity
        return float(cell.replace(",", ".") if decimal_comma else cell)
    except ValueError:
        pass
    if cell.strip().lower() in _NA:
        return math.nan
    raise ProfileFileError(f"{path}:{line}: {col} value {cell!r} is not a number")


# A column name with its unit: 'X [mm]', 'z (m)', 'X / mm', 'x_mm'.
_NAMED_UNIT = re.compile(
    r"(?P<base>.*?)\s*(?:\[(?P<u1>[^\]]*)\]|\((?P<u2>[^)]*)\)|/\s*(?P<u3>[^\s/]+)|"
    r"_(?P<u4>mm|m|um|µm|μm))",
    re.IGNORECASE,
)
_UNITS = {"mm": "mm", "m": "m", "um": "um", "µm": "um", "μm": "um", "micron": "um"}


def _split_name(name: str) -> tuple[str, str | None]:
    """(lower-case base name, unit text or None) of a header cell."""
    s = name.strip().strip('"').strip()
    m = _NAMED_UNIT.fullmatch(s)
    if m and m.group("base"):
        unit = next(u for u in m.group("u1", "u2", "u3", "u4") if u is not None)
        return m.group("base").strip().lower(), unit.strip()
    return s.lower(), None


def _header_units(path: Path, line: int, header: list[str], cols: Sequence[int]) -> str | None:
    """The unit the header names for the coordinate columns ``cols`` (None when it names none)."""
    found: dict[str, str] = {}
    for j in cols:
        unit = _split_name(header[j])[1]
        if unit is None:
            continue
        if not unit:
            continue
        u = _UNITS.get(unit.lower())
        if u is None:
            raise ProfileFileError(
                f"{path}:{line}: column {header[j].strip()!r}: unit {unit!r} is not mm, m or µm"
            )
        found[u] = header[j].strip()
    if len(found) > 1:
        raise ProfileFileError(
            f"{path}:{line}: the header names different units ({', '.join(map(repr, found.values()))})"
        )
    return next(iter(found), None)


def _take_units(path: Path, line: int, declared: str | None, given: str) -> str:
    if declared is None or given in ("auto", declared):
        return declared or given
    raise ProfileFileError(
        f"{path}:{line}: the header gives the coordinates in {declared}, --units says {given}"
    )


def _blank(row: list[str]) -> bool:
    """A blank line (a row of empty cells between delimiters is not: it is a row of no points)."""
    return not row or (len(row) == 1 and not row[0].strip())


def _read_long(text: _Text, units: str) -> tuple[np.ndarray, tuple[str, ...], str, list[str]]:
    """Points (N, M, 2) of a long CSV, the profile ids, the units to read them in, notes."""
    path = text.path
    reader = text.rows()
    header = next((row for row in reader if not _blank(row)), None)
    if header is None:
        raise ProfileFileError(f"{path}:1: empty file")
    hline = text.first_no
    if len(header) > 1 and not header[-1].strip():
        header = header[:-1]  # a delimiter closing the header line
    cols = [_split_name(h)[0] for h in header]
    where = {}
    for need in ("profile", "x", "z"):
        hits = [j for j, c in enumerate(cols) if c == need]
        if not hits:
            raise ProfileFileError(
                f"{path}:{hline}: header {_show(text.first)} lacks the column {need!r} "
                "(a long CSV names its columns profile, x, z)"
            )
        if len(hits) > 1:
            raise ProfileFileError(
                f"{path}:{hline}: header {_show(text.first)} has {len(hits)} columns {need!r} "
                f"({', '.join(repr(header[j].strip()) for j in hits)})"
            )
        where[need] = hits[0]
    ip, ix, iz = where["profile"], where["x"], where["z"]
    units = _take_units(path, hline, _header_units(path, hline, header, (ix, iz)), units)
    width = len(header)
    comma = text.comma
    pos = text.pos
    xs: list[float] = []
    zs: list[float] = []
    names: list[str] = []
    starts: list[int] = []
    seen: dict[str, int] = {}  # id → line of its last row, for ids done with
    current = None
    last_line = 0
    for row in reader:
        line = pos[0]
        if len(row) != width:
            if not row or all(not c.strip() for c in row):
                continue
            if not (len(row) == width + 1 and not row[-1].strip()):
                raise ProfileFileError(f"{path}:{line}: {len(row)} fields, the header has {width}")
        name = row[ip].strip()
        if name != current:
            if not name:
                if all(not c.strip() for c in row):
                    continue
                raise ProfileFileError(f"{path}:{line}: empty profile id")
            if name in seen:
                raise ProfileFileError(
                    f"{path}:{line}: profile {name!r} again after other profiles (its rows "
                    f"ended on line {seen[name]}): a profile's rows must be contiguous (two "
                    "exports appended?)"
                )
            if current is not None:
                seen[current] = last_line
            current = name
            names.append(name)
            starts.append(len(xs))
        xs.append(_float(row[ix], path, line, "x", comma))
        zs.append(_float(row[iz], path, line, "z", comma))
        last_line = line
    if not names:
        raise ProfileFileError(f"{path}:{hline + 1}: no data rows after the header")
    bounds = np.array([*starts, len(xs)])
    lengths = np.diff(bounds)
    m = int(lengths.max())
    pts = np.stack([np.array(xs), np.array(zs)], axis=-1)
    out = np.full((len(names), m, 2), np.nan)
    row = np.repeat(np.arange(len(names)), lengths)
    out[row, np.arange(len(xs)) - bounds[:-1][row]] = pts
    notes = []
    short = int((lengths < m).sum())
    if short:
        notes.append(
            f"{short} of {len(names)} profiles hold fewer points than the longest ({m}): a long "
            "CSV should list invalid points too (empty or nan); their columns are padded at "
            "the end"
        )
    return out, tuple(names), units, notes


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


def _column_numbers(row: list[str]) -> bool:
    """A first row that numbers the columns (0, 1, …, or 1, 2, …; after leading cells that are
    no whole numbers, as pandas writes an index column's header): a header, not a profile or an
    x row."""
    cells = [c.strip() for c in row]
    if cells and not cells[-1]:
        cells = cells[:-1]
    k = 0
    while k < len(cells) and not cells[k].isdigit():
        k += 1
    nums = cells[k:]
    if len(nums) < 2 or not all(c.isdigit() for c in nums):
        return False
    first = int(nums[0])
    return first in (0, 1) and all(int(c) == first + i for i, c in enumerate(nums))


_NUMBERED = re.compile(
    r"(?P<pre>.*?)(?P<num>\d+)\s*[\])]?\s*(?P<unit>\[[^\]\d]*\]|\([^)\d]*\))?", re.DOTALL
)


def _z_block(names: list[str]) -> tuple[int, int]:
    """[start, end) of the longest run of numbered z column names (one prefix, numbers rising by
    one: ``Z0, Z1, …``, ``Point 1, Point 2, …``, ``0, 1, …``), or all names when they are all
    the same (``z, z, …``); (0, 0) when there is none."""
    parsed = []
    for n in names:
        m = _NUMBERED.fullmatch(n.strip())
        parsed.append((m.group("pre").strip().lower(), int(m.group("num"))) if m else None)
    best = (0, 0)
    j = 0
    while j < len(parsed):
        if parsed[j] is None:
            j += 1
            continue
        k = j + 1
        while (
            k < len(parsed)
            and parsed[k] is not None
            and parsed[k][0] == parsed[j][0]  # type: ignore[index]
            and parsed[k][1] == parsed[k - 1][1] + 1  # type: ignore[index]
        ):
            k += 1
        if k - j > best[1] - best[0]:
            best = (j, k)
        j = k
    if best[1] - best[0] < 2 and names and len({n.strip().lower() for n in names}) == 1:
        return 0, len(names)
    return best if best[1] - best[0] >= 2 else (0, 0)


def _narrow(path: Path, line: int, m: int) -> str:
    return (
        f"{path}:{line}: {m} values a row, too few for a wide CSV (one profile a row of z values, "
        f"at least {_MIN_WIDE}); it looks like a long CSV (one point a row): give it a header "
        "line naming its columns profile, x, z"
    )


def _wide_header(path: Path, line: int, header: list[str], skip: int) -> tuple[int, str | None]:
    """Check a wide CSV's header: its z columns must follow the ``skip`` skipped ones and run to
    the end. Returns the number of z columns it names and the unit the names carry."""
    if len(header) <= skip:
        raise ProfileFileError(
            f"{path}:{line}: the header has {len(header)} columns, --skip-columns {skip} leaves none"
        )
    names = [h.strip() for h in header[skip:]]
    if len(names) < _MIN_WIDE:
        raise ProfileFileError(_narrow(path, line, len(names)))
    if not names[-1]:
        names = names[:-1]  # a delimiter closing the header line
    a, b = _z_block(names)
    if b == 0:
        some = ", ".join(repr(n) for n in names[:3])
        raise ProfileFileError(
            f"{path}:{line}: cannot tell the z columns from the header ({some}, …): a wide CSV's "
            "header names one z column each, numbered (Z0, Z1, …)"
        )
    if a > 0:
        lead = [h.strip() for h in header[: skip + a]]
        shown = ", ".join(repr(n) for n in lead[:4]) + (", …" if len(lead) > 4 else "")
        raise ProfileFileError(
            f"{path}:{line}: the header's first {skip + a} column(s) ({shown}) are not z columns "
            f"(those are {names[a]!r} … {names[b - 1]!r}); leave them out with "
            f"--skip-columns {skip + a}"
        )
    if b < len(names):
        rest = ", ".join(repr(n) for n in names[b : b + 3])
        raise ProfileFileError(
            f"{path}:{line}: the header's columns after {names[b - 1]!r} ({rest}) are not z "
            "columns: a wide CSV ends with its z columns"
        )
    units = _header_units(path, line, [*header[:skip], *names], range(skip, skip + len(names)))
    return len(names), units


def _read_wide(
    text: _Text, x_pitch: float | None, skip: int, units: str
) -> tuple[np.ndarray | None, np.ndarray, tuple[str, ...], str, list[str]]:
    """x of every column from an x row (M,) or None, z values (N, M), the profile ids, the units
    to read them in, notes. x comes from the pitch later when there is no x row."""
    path = text.path
    if x_pitch is not None and not (math.isfinite(x_pitch) and x_pitch != 0):
        raise ProfileFileError(
            f"{path}: x pitch must be a non-zero number of mm (negative: x falls along the "
            f"columns), got {x_pitch}"
        )
    comma = text.comma
    pos = text.pos
    notes: list[str] = []
    reader = text.rows()
    header: list[str] | None = None
    hz = 0  # z columns the header names
    rows: list[list[float]] = []
    x_row: list[float] | None = None
    width = 0
    first_line = 0
    trailing_empty = True  # every row ends in a delimiter
    x_line = 0
    for row in reader:
        line = pos[0]
        if _blank(row):
            continue
        if width == 0 and header is None:
            if _is_header(row, comma) or _column_numbers(row[skip:]):
                hz, declared = _wide_header(path, line, row, skip)
                units = _take_units(path, line, declared, units)
                header = row
                continue
        cells = row[skip:]
        first = width == 0
        if first:
            if skip and len(row) <= skip:
                raise ProfileFileError(
                    f"{path}:{line}: {len(row)} values, --skip-columns {skip} leaves none"
                )
            width, first_line = len(row), line
            if len(cells) < _MIN_WIDE:
                raise ProfileFileError(_narrow(path, line, len(cells)))
            if header is not None and len(cells) not in (hz, hz + 1):
                raise ProfileFileError(
                    f"{path}:{line}: {len(cells)} values, the header names {hz} z columns"
                )
        elif len(row) != width:
            raise ProfileFileError(
                f"{path}:{line}: {len(row)} values, the first profile row has {width}"
            )
        closed = not cells[-1].strip()
        trailing_empty = trailing_empty and closed
        try:
            vals = [float(c.replace(",", ".")) for c in cells] if comma else list(map(float, cells))
        except ValueError:
            vals = [
                _float(c, path, line, f"column {j + skip + 1}", comma) for j, c in enumerate(cells)
            ]
        if first:
            if (header is None or x_pitch is None) and _x_row(vals[:-1] if closed else vals):
                if x_pitch is not None:
                    rising = vals[1] > vals[0]
                    raise ProfileFileError(
                        f"{path}:{line}: the first row holds {len(vals) - closed} strictly "
                        f"{'increasing' if rising else 'decreasing'} values without a gap: the x "
                        "of every column (an x row)? Leave out --x-pitch to read it so, or put a "
                        "header line above it if it is a profile"
                    )
                x_row, x_line = vals, line
                continue
            if x_pitch is None:
                raise ProfileFileError(
                    f"{path}: a wide CSV (one profile a row of z values) needs the x pitch "
                    "(--x-pitch MM) or a first row of x positions"
                )
        rows.append(vals)
    if not rows:
        raise ProfileFileError(
            f"{path}:{max(first_line, text.first_no, 1)}: no profile rows"
            + (" (only the x row)" if x_row is not None else "")
        )
    z = np.array(rows)
    mw = z.shape[1]
    if trailing_empty and mw > 1:
        # A delimiter closing every row (some exporters write one) adds an empty column. An
        # empty last column could also be an edge point no row saw: a header naming that
        # column says so, and without a header the scanner's point counts decide.
        if header is not None:
            drop = mw == hz + 1
        else:
            drop = not (mw in _SCANNER_POINTS and mw - 1 not in _SCANNER_POINTS)
            if drop and mw - 1 not in _SCANNER_POINTS:
                notes.append(
                    f"every row ends in a delimiter: read as closing the row, not as an empty "
                    f"{mw}th column ({mw - 1} values a row)"
                )
        if drop:
            z = z[:, :-1]
            if x_row is not None:
                x_row = x_row[:-1]
    elif header is not None and mw != hz:
        raise ProfileFileError(f"{path}:{first_line}: {mw} values, the header names {hz} z columns")
    if x_row is not None:
        if not math.isfinite(x_row[-1]):
            raise ProfileFileError(
                f"{path}:{x_line}: the x row ends in an empty cell, the profile rows do not"
            )
        notes.append(
            f"line {x_line}: {len(x_row)} strictly "
            f"monotonic values read as the x of every column ({x_row[0]:g} … {x_row[-1]:g})"
        )
    elif header is None and skip == 0 and len(z) >= 10:
        c0 = z[:, 0]
        if np.isfinite(c0).all() and (np.diff(c0) > 0).all():
            notes.append(
                f"column 1 rises from row to row ({c0[0]:g} … {c0[-1]:g}): a timestamp or "
                "counter? If it holds no z values, leave it out with --skip-columns 1"
            )
    x = None if x_row is None else np.array(x_row)
    return x, z, tuple(str(i) for i in range(len(z))), units, notes


def _x_row(vals: list[float]) -> bool:
    """A row of x positions: every value finite and strictly monotonic."""
    if len(vals) < _MIN_WIDE or not all(math.isfinite(v) for v in vals):
        return False
    d = np.diff(vals)
    return bool((d > 0).all() or (d < 0).all())


def _pitch_x(z: np.ndarray, x_pitch: float) -> np.ndarray:
    """x_j = (j − (M − 1)/2) · pitch beside z (N, M): profiles (N, M, 2), invalid where z is.
    A negative pitch makes x fall along the columns (the extractor reads the profile reversed)."""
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


def _format_of(path: Path) -> str:
    suf = _text_suffix(path)
    if suf == ".npy" and path.suffix.lower() == ".npy":
        return "npy"
    if suf in (".h5", ".hdf5") and path.suffix.lower() == suf:
        return "h5"
    if suf in _TEXT_SUFFIXES:
        return "csv"
    name = "".join(path.suffixes[-2:]) if path.suffix.lower() == ".gz" else path.suffix
    raise ProfileFileError(
        f"{path}: cannot tell the format from the suffix {name.lower() or '(none)'!r}; use .csv, "
        ".tsv, .txt (also .gz compressed), .npy, .h5 or name the format"
    )


def read_profiles(
    path: str | Path,
    fmt: str = "auto",
    x_pitch: float | None = None,
    zero_invalid: bool = False,
    units: str = "auto",
    *,
    invalid_values: Iterable[float] = (),
    skip_columns: int = 0,
) -> ProfileSet:
    """Read profiles from a CSV (long or wide), NPY or HDF5 dataset file.

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : {"auto", "csv-long", "csv-wide", "npy", "h5"}
        ``"auto"``: by suffix (``.csv``, ``.tsv``, ``.txt``, also ``.gz``; ``.npy``; ``.h5``); a
        CSV whose first line (after comments) has a column ``profile`` is long, else wide.
    x_pitch : float, optional
        Column pitch of a wide CSV, mm; negative when x falls along the columns. Required for a
        wide CSV without an x row, refused for every other file.
    zero_invalid : bool
        z = 0 marks an invalid point (scanCONTROL SDK convention).
    units : {"auto", "mm", "m", "um"}
        Units of the file's coordinates; HDF5 datasets are always mm (only "auto" and "mm").
    invalid_values : iterable of float
        z values that mark an invalid point, in the file's units.
    skip_columns : int
        Leading columns of a wide CSV that hold no z values (timestamp, encoder).

    Returns
    -------
    ProfileSet

    Raises
    ------
    ProfileFileError
        Missing, unreadable or malformed file, or an option that does not apply to it, with
        ``file:line: reason``.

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
    units = _unit_name(units)
    if units not in UNITS:
        raise ValueError(f"units must be one of {', '.join(UNITS)}, got {units!r}")
    sentinels = tuple(float(v) for v in invalid_values)
    if not all(math.isfinite(v) for v in sentinels):
        raise ValueError(f"invalid values must be finite numbers, got {sentinels}")
    if not (isinstance(skip_columns, int) and skip_columns >= 0):
        raise ValueError(f"skip_columns must be a whole number ≥ 0, got {skip_columns!r}")
    if not path.exists():
        raise ProfileFileError(f"{path}: no such file")
    if path.is_dir():
        raise ProfileFileError(f"{path}: is a directory, not a profile file")
    kind = _format_of(path) if fmt == "auto" else fmt

    def conventions(raw: np.ndarray, units: str) -> tuple[np.ndarray, str]:
        return apply_conventions(raw, zero_invalid, units, invalid_values=sentinels)

    if kind in ("npy", "h5"):
        _refuse_options(path, kind, x_pitch, skip_columns)
        features = None
        groove_type = None
        if kind == "npy":
            raw, names = _read_npy(path)
        else:
            given = [
                opt
                for opt, on in (
                    (f"--units {units}", units not in ("auto", "mm")),
                    ("--zero-invalid", zero_invalid),
                    ("--invalid-value", bool(sentinels)),
                )
                if on
            ]
            if given:
                raise ProfileFileError(
                    f"{path}: {' and '.join(given)} "
                    f"{'do' if len(given) > 1 else 'does'} not apply to an HDF5 dataset (always "
                    "mm, NaN = invalid)"
                )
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
        profiles, units = conventions(raw, units)
        return ProfileSet(profiles, names, str(path), kind, units, features, groove_type)
    try:
        with _open_text(path) as text:
            if not text.first:
                raise ProfileFileError(f"{path}:1: empty file")
            if kind == "csv":
                cells = [_split_name(c)[0] for c in text.first_cells()]
                kind = "csv-long" if "profile" in cells else "csv-wide"
            if kind == "csv-long":
                _refuse_options(path, kind, x_pitch, skip_columns)
                raw, names, units, notes = _read_long(text, units)
                x_row = None
            else:
                x_row, z, names, units, notes = _read_wide(text, x_pitch, skip_columns, units)
            notes = [*text.notes, *notes]
    except OSError as exc:
        raise ProfileFileError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if kind == "csv-long":
        profiles, units = conventions(raw, units)
    elif x_row is not None:
        profiles, units = conventions(np.stack([np.broadcast_to(x_row, z.shape), z], -1), units)
    else:
        # Only z is in the file's units (the pitch is mm): convert z alone (in both columns, so
        # that "auto" looks at z alone), then add x.
        zp, units = conventions(np.stack([z, z], axis=-1), units)
        profiles = _pitch_x(zp[..., 1], float(x_pitch))  # type: ignore[arg-type]
    return ProfileSet(profiles, names, str(path), kind, units, notes=tuple(notes))


def _refuse_options(path: Path, kind: str, x_pitch: float | None, skip_columns: int) -> None:
    """The wide-CSV options on a file of another format: refused, not ignored."""
    given = [
        opt
        for opt, on in (("--x-pitch", x_pitch is not None), ("--skip-columns", skip_columns > 0))
        if on
    ]
    if given:
        raise ProfileFileError(
            f"{path}: {' and '.join(given)} {'apply' if len(given) > 1 else 'applies'} to a wide "
            f"CSV only; this file is read as {kind}"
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


def _json_records(
    path: Path, fh, suffix: str
) -> tuple[list[tuple[int, dict[str, object]]], bool, int]:
    """(line, record) pairs of a JSON-lines (one object a line) or JSON-array feature file."""
    if suffix != ".json":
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
    try:
        arr = json.load(fh)
    except json.JSONDecodeError as exc:
        raise ProfileFileError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    if not isinstance(arr, list) or not all(isinstance(o, dict) for o in arr):
        raise ProfileFileError(f"{path}: a JSON feature file is an array of objects")
    return [(i + 1, o) for i, o in enumerate(arr)], False, 1


def _feature_records(path: Path) -> tuple[list[tuple[int, dict[str, object]]], bool, int]:
    """(line, record) pairs of a CSV, JSON-lines or JSON-array feature file; whether string
    cells use a decimal comma; the line that names the columns (a CSV's header, else the first
    record's)."""
    suffix = path.suffix.lower()
    if suffix in (".jsonl", ".ndjson", ".json"):
        with path.open("r", **_TEXT) as fh:
            return _json_records(path, fh, suffix)

    # A CSV as the profile reader opens one: gzip, `#` comment and `sep=` lines, a
    # Windows-1252 header (a spreadsheet's save), CR-only line ends.
    with _open_text(path) as text:
        reader = text.rows()
        header = next((row for row in reader if not _blank(row)), None)
        if header is None:
            raise ProfileFileError(f"{path}:1: empty file")
        cols = [h.strip().lower() for h in header]
        head_line = text.pos[0]
        recs = []
        for row in reader:
            if _blank(row) or all(not c.strip() for c in row):
                continue
            if len(row) != len(cols):
                raise ProfileFileError(
                    f"{path}:{text.pos[0]}: {len(row)} fields, the header has {len(cols)}"
                )
            recs.append((text.pos[0], dict(zip(cols, row, strict=True))))
        return recs, text.comma, head_line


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
            later = sorted(c for c in keys if re.fullmatch(r"p\d+_[xz]", c) and int(c[1:-2]) > k)
            if later:
                raise ProfileFileError(
                    f"{path}:{head_line}: column {later[0]!r} without 'p{k + 1}_x' (the point "
                    "columns run p1_x, p1_z, p2_x, … without a gap)"
                )
    if k < 1:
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
        if suffix not in (".csv", ".txt", ".tsv", ".json", ".jsonl", ".ndjson"):
            raise ValueError(
                f"{path}: cannot tell the feature format from the suffix {suffix or '(none)'!r}; "
                "name a .csv, .jsonl or .json file (or give the format)"
            )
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
    path = output_target(path)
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
