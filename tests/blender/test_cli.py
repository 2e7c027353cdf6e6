"""``weldgroove render`` end to end (tiny), and the rule that the main package never imports bpy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def test_main_package_never_imports_bpy() -> None:
    code = (
        "import sys\n"
        "import weldgroove.cli, weldgroove.stripe\n"
        "import weldgroove.simulate.blender.render, weldgroove.simulate.blender.calibrate\n"
        "import weldgroove.simulate.blender.frames, weldgroove.simulate.blender.pool\n"
        "assert 'bpy' not in sys.modules, 'bpy was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_render_without_bpy_fails_with_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.simulate.blender import pool

    monkeypatch.setattr(pool, "bpy_available", lambda python=None: False)
    res = CliRunner().invoke(
        app, ["render", "--n", "1", "--out", str(tmp_path / "x.h5"), "--no-progress"]
    )
    assert res.exit_code == 2
    assert "bpy is not installed" in res.output
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.blender
def test_render_writes_a_blender_dataset(tmp_path: Path) -> None:
    pytest.importorskip("bpy")
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.io.dataset import load_dataset

    out = tmp_path / "b.h5"
    keep = tmp_path / "images"
    args = ["render", "--n", "2", "--out", str(out), "--samples", "4", "--resolution", "160x120"]
    args += ["--poses-per-scene", "2", "--keep-images", str(keep), "--no-progress", "--seed", "3"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    d = load_dataset(out)
    assert len(d) == 2
    assert d.profiles.shape == (2, 640, 2)
    assert d.ideal is not None and d.features_derivative is not None
    assert list(d.meta["backend"]) == ["blender", "blender"]
    assert d.attrs["config"]["render"]["samples"] == 4
    # the raw profile is close to the ideal one where both are valid (most columns)
    both = np.isfinite(d.profiles[..., 0]) & np.isfinite(d.ideal[..., 0])
    assert both.mean() > 0.5
    err = np.linalg.norm(d.profiles[both] - d.ideal[both], axis=-1)
    assert np.median(err) < 0.1  # mm
    off = np.linalg.norm(d.profiles - d.ideal, axis=-1)
    np.testing.assert_array_equal(d.meta["n_ghost"], np.sum(off > 0.5, axis=1))
    assert len(list(keep.glob("*_render.png"))) == 2
    assert len(list(keep.glob("*.exr"))) == 2


def test_render_checks_its_output_before_rendering(tmp_path: Path) -> None:
    """No frame is rendered for an output it could not write or must not replace."""
    from typer.testing import CliRunner

    from weldgroove.cli import app

    existing = tmp_path / "old.h5"
    existing.write_bytes(b"an earlier dataset")
    (tmp_path / "dir.h5").mkdir()
    base = ["render", "--n", "1", "--no-progress"]
    for out, says in (
        (existing, "exists; pass --overwrite to replace it"),
        (tmp_path / "dir.h5", "is a directory"),
        (existing / "x.h5", "is a file, not a folder"),
    ):
        res = CliRunner().invoke(app, [*base, "--out", str(out)])
        assert res.exit_code == 2 and says in res.output, res.output
    assert existing.read_bytes() == b"an earlier dataset"
    res = CliRunner().invoke(app, [*base, "--out", str(tmp_path / "s.h5"), "--seed", "-1"])
    assert res.exit_code == 2 and "--seed" in res.output


@pytest.mark.blender
def test_a_frame_that_cannot_be_read_is_left_out(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """An unreadable EXR (OpenEXR raises RuntimeError) costs its frame; when every frame fails,
    one line and exit 2, and no file."""
    pytest.importorskip("bpy")
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.simulate.blender import render as render_mod

    real = render_mod.profiles_from_files
    bad = {"p01"}

    def flaky(prefix, *a, **k):
        if Path(prefix).name.split("_")[-1] in bad:
            raise RuntimeError(f"Unable to open '{prefix}.exr' for read")
        return real(prefix, *a, **k)

    monkeypatch.setattr(render_mod, "profiles_from_files", flaky)
    args = ["render", "--n", "2", "--samples", "2", "--resolution", "160x120", "--no-progress"]
    args += ["--poses-per-scene", "2", "--seed", "3"]
    out = tmp_path / "b.h5"
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "wrote 1 profiles" in res.output and "(1 frames failed)" in res.output
    bad.add("p00")
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "none.h5")])
    assert res.exit_code == 2 and "all 2 frames failed to render; nothing written" in res.output
    assert "Traceback" not in res.output and not (tmp_path / "none.h5").exists()
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.blender
def test_an_interrupted_render_resumes_where_it_stopped(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """Finished frames wait in OUT.parts/; the same command finishes the run and gives the file
    an uninterrupted run gives; other arguments are refused unless --overwrite."""
    pytest.importorskip("bpy")
    from typer.testing import CliRunner

    from weldgroove.cli import app
    from weldgroove.io.dataset import load_dataset
    from weldgroove.simulate.blender import render as render_mod

    args = ["render", "--n", "3", "--samples", "2", "--resolution", "160x120", "--no-progress"]
    args += ["--poses-per-scene", "3", "--seed", "4"]
    whole = tmp_path / "whole.h5"
    assert CliRunner().invoke(app, [*args, "--out", str(whole)]).exit_code == 0
    assert not (tmp_path / "whole.h5.parts").exists()

    real = render_mod.profiles_from_files
    seen: list[str] = []

    def interrupt_third(prefix, *a, **k):
        seen.append(prefix)
        if len(seen) == 3:
            raise KeyboardInterrupt
        return real(prefix, *a, **k)

    out = tmp_path / "b.h5"
    monkeypatch.setattr(render_mod, "profiles_from_files", interrupt_third)
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 130 and "2 finished frames are kept" in res.output, res.output
    assert not out.exists() and len(list((tmp_path / "b.h5.parts").glob("*.npz"))) == 2
    monkeypatch.setattr(render_mod, "profiles_from_files", real)

    other = CliRunner().invoke(app, [*args[:-1], "5", "--out", str(out)])
    assert other.exit_code == 2 and "other arguments" in other.output and not out.exists()
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0 and "2 of them from an earlier run" in res.output, res.output
    assert not (tmp_path / "b.h5.parts").exists()
    a, b = load_dataset(whole), load_dataset(out)
    for key in ("profiles", "ideal", "features", "pose"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    np.testing.assert_array_equal(a.meta["pose_index"], b.meta["pose_index"])
