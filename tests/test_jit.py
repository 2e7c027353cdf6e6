"""The package's njit keeps numba's cache working where numba finds no writable directory."""

import importlib.util
import logging
import os
import stat

import pytest
from numba.core import config

from weldgroove import _jit

SOURCE = """
from weldgroove._jit import njit

@njit(cache=True)
def twice(a):
    return 2.0 * a
"""


def _load(tmp_path, name):
    src = tmp_path / f"{name}.py"
    src.write_text(SOURCE)
    spec = importlib.util.spec_from_file_location(name, src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def no_locator(monkeypatch, tmp_path):
    """numba with no usable cache locator (as on a read-only install without a home): the zip
    locator serves only code inside zip files, so numba.njit(cache=True) raises."""
    monkeypatch.setattr(config, "CACHE_LOCATOR_CLASSES", "ZipCacheLocator")
    monkeypatch.setattr(_jit.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(_jit, "_warned", set())
    import numba

    with pytest.raises(RuntimeError, match="cannot cache"):
        numba.njit(cache=True)(lambda a: a)


def test_falls_back_to_a_private_cache_and_restores_numba_config(no_locator, tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="weldgroove"):
        mod = _load(tmp_path, "kern_a")
    assert mod.twice(2.5) == 5.0
    cache = tmp_path / "tmp" / f"weldgroove-numba-{os.getuid()}"
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert any(p.suffix == ".nbi" for p in cache.rglob("*"))  # compiled and saved there
    assert "NUMBA_CACHE_DIR" in caplog.text and str(cache) in caplog.text
    assert config.CACHE_LOCATOR_CLASSES == "ZipCacheLocator"  # the caller's setting is back


def test_an_unsafe_fallback_directory_means_no_cache(no_locator, tmp_path, caplog):
    cache = tmp_path / "tmp" / f"weldgroove-numba-{os.getuid()}"
    cache.mkdir()
    cache.chmod(0o777)  # writable by anyone: machine code there could be planted
    assert _jit.fallback_cache_dir() is None
    with caplog.at_level(logging.WARNING, logger="weldgroove"):
        mod = _load(tmp_path, "kern_b")
    assert mod.twice(1.5) == 3.0
    assert not any(cache.rglob("*.nbi"))
    assert "compiled in every process" in caplog.text


def test_bare_decorator_and_options():
    @_jit.njit
    def f(a):
        return a + 1

    @_jit.njit(inline="always")
    def g(a):
        return a - 1

    assert f(1) == 2 and g(1) == 0
    with pytest.raises(TypeError, match="keyword options"):
        _jit.njit("float64(float64)")


def test_is_cached_tells_a_fresh_cache_from_a_filled_one(tmp_path):
    """is_cached: False in a process whose NUMBA_CACHE_DIR is empty (so the CLI can say the
    kernels are being compiled), True once a kernel has been compiled and saved there."""
    import subprocess
    import sys

    code = (
        "from weldgroove._jit import is_cached\n"
        "from weldgroove.correct import _row_dist\n"
        "import numpy as np\n"
        "before = is_cached(_row_dist)\n"
        "_row_dist(np.zeros((2, 2)), np.ones((2, 2)))\n"
        "print(before, is_cached(_row_dist))\n"
    )
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "True"]


def test_compile_note_is_said_once_and_only_for_a_cold_cache(monkeypatch, capsys):
    from weldgroove import _jit
    from weldgroove.cli import _common

    for cached, says in ((True, False), (False, True)):
        monkeypatch.setattr(_common, "_NOTED", set())
        monkeypatch.setattr(_jit, "is_cached", lambda f, c=cached: c)
        _common.compile_note()
        _common.compile_note()
        err = capsys.readouterr().err
        assert err.count("compiling the corner-correction kernels") == (1 if says else 0)
