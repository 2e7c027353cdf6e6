"""Checks of settings' fields, with one-line messages that name the class and the field."""

from __future__ import annotations

import math
import numbers
from typing import Any


def check_number(
    owner: str,
    name: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    integer: bool = False,
    inf_ok: bool = False,
    ref: str | None = None,
) -> None:
    """Raise ValueError unless ``value`` is a real number (with ``integer`` a whole one: an int,
    or a float such as 50.0) within the bounds; NaN never passes, ±inf only with ``inf_ok``.
    ``ref`` names the field a bound comes from, for the message."""
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok_type and integer and not isinstance(value, numbers.Integral):
        ok_type = math.isfinite(float(value)) and float(value).is_integer()
    if not ok_type:
        raise ValueError(f"{owner}.{name} must be {kind}, got {value!r}")
    v = float(value)
    bounds = []
    if gt is not None:
        bounds.append(f"> {gt:g}")
    if ge is not None:
        bounds.append(f">= {ge:g}")
    if lt is not None:
        bounds.append(f"< {lt:g}")
    if le is not None:
        bounds.append(f"<= {le:g}")
    ok = not math.isnan(v) and (inf_ok or math.isfinite(v))
    ok = ok and (gt is None or v > gt) and (ge is None or v >= ge)
    ok = ok and (lt is None or v < lt) and (le is None or v <= le)
    if not ok:
        what = " and ".join(bounds) + (f" ({ref})" if ref else "")
        if integer:
            req = f"an integer {what}".rstrip()
        elif inf_ok:
            req = f"{what or 'a number'} (inf: off)"
        else:
            req = f"finite and {what}" if what else "finite"
        raise ValueError(f"{owner}.{name} must be {req}, got {value!r}")


def store_int(obj: object, name: str) -> None:
    """Store a checked whole number (50.0, numpy.int64(50)) as a Python int on a frozen
    dataclass, so that compiled kernels see one type."""
    object.__setattr__(obj, name, int(getattr(obj, name)))
