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
) -> None:
    """Raise ValueError unless ``value`` is a real number (an integer with ``integer``) within
    the bounds; NaN never passes, ±inf only with ``inf_ok``."""
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, numbers.Integral if integer else numbers.Real) and not isinstance(
        value, bool
    )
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
        what = " and ".join(bounds)
        if integer:
            req = f"an integer {what}".rstrip()
        elif inf_ok:
            req = f"{what or 'a number'} (inf: off)"
        else:
            req = f"finite and {what}" if what else "finite"
        raise ValueError(f"{owner}.{name} must be {req}, got {value!r}")
