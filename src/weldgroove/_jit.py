"""numba's ``njit``, with its on-disk cache kept working on read-only installs.

numba caches compiled kernels beside their source (``__pycache__``) or, failing that, in the
user's cache directory (``~/.cache/numba``); ``NUMBA_CACHE_DIR`` overrides both. Where none of
them can be written — a read-only root filesystem, a service user without a home — numba raises
``RuntimeError: cannot cache function ...`` when a cached function is *defined*, so the package
could not even be imported. :func:`njit` catches that and caches in a private per-user directory
under the system's temporary directory instead (created mode 0700 and used only if this user owns
it and no one else can write to it), or, failing that too, compiles without a cache (every process
then compiles the kernels once, 20–45 s). Either way a warning on the ``weldgroove`` logger says
so and names ``NUMBA_CACHE_DIR``, which a deployment should point at a writable directory.
"""

from __future__ import annotations

import logging
import os
import stat
import tempfile
from collections.abc import Callable
from typing import Any

import numba
from numba.core import config

__all__ = ["fallback_cache_dir", "is_cached", "njit"]

_log = logging.getLogger("weldgroove")
_warned: set[str] = set()


def fallback_cache_dir() -> str | None:
    """The private cache directory used when numba has no writable one, or None if unsafe."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    path = os.path.join(
        tempfile.gettempdir(), f"weldgroove-numba-{uid if uid is not None else 'u'}"
    )
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.lstat(path)
        if not stat.S_ISDIR(st.st_mode):
            return None
        # Someone else's directory, or one others can write to, could hold planted machine code.
        if uid is not None and st.st_uid != uid:
            return None
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return None
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return None
    return path


def _warn_once(key: str, msg: str) -> None:
    if key not in _warned:
        _warned.add(key)
        _log.warning(msg)


def _compile(func: Callable[..., Any], options: dict[str, Any]) -> Any:
    if not options.get("cache"):
        return numba.njit(**options)(func)
    try:
        return numba.njit(**options)(func)
    except RuntimeError as exc:
        if "cannot cache" not in str(exc):
            raise
    path = fallback_cache_dir()
    if path is None:
        _warn_once(
            "nocache",
            "numba has no writable cache directory; the kernels are compiled in "
            "every process (20-45 s). Set NUMBA_CACHE_DIR to a writable directory.",
        )
        return numba.njit(**dict(options, cache=False))(func)
    _warn_once(
        "fallback",
        f"numba cannot write its cache beside the package or in the user's cache "
        f"directory; caching in {path}. Set NUMBA_CACHE_DIR to a writable directory that "
        f"outlives a reboot.",
    )
    # numba >= 0.62 may be told which locators to try (NUMBA_CACHE_LOCATOR_CLASSES); older ones
    # always try the user-provided CACHE_DIR first.
    has_classes = hasattr(config, "CACHE_LOCATOR_CLASSES")
    saved_dir = config.CACHE_DIR
    saved_classes = getattr(config, "CACHE_LOCATOR_CLASSES", None)
    config.CACHE_DIR = path
    if has_classes:
        config.CACHE_LOCATOR_CLASSES = "UserProvidedCacheLocator"
    try:
        return numba.njit(**options)(func)
    finally:
        config.CACHE_DIR = saved_dir
        if has_classes:
            config.CACHE_LOCATOR_CLASSES = saved_classes


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` (as a bare decorator or with options); see the module docstring."""
    if len(args) == 1 and callable(args[0]) and not options:
        return _compile(args[0], {})
    if args:
        raise TypeError("njit takes keyword options only (signatures are not used here)")
    return lambda func: _compile(func, options)


def is_cached(func: Any) -> bool | None:
    """Whether numba's on-disk cache holds a compiled ``func`` (an ``njit(cache=True)`` kernel):
    True / False, or None where that cannot be told (no cache, another numba layout)."""
    try:
        return bool(os.path.exists(func._cache._cache_file._index_path))
    except Exception:  # numba internals: a hint only, never an error
        return None
