"""Helpers shared by the CLI modules: user errors end with one line and exit code 2."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import typer

from ..io.paths import output_target


def say(message: str) -> None:
    """One line of information on stderr, as written: no wrapping (a path stays whole, to copy)
    and no markup (a file named ``[draft].csv`` keeps its brackets)."""
    typer.echo(message, err=True)


class UserError(Exception):
    """A mistake in the user's input (file, option, value): reported as one line, exit code 2."""


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn UserError (and file-not-found / bad-value errors raised on user input) into one line
    on stderr and exit code 2, without a traceback."""
    try:
        yield
    except (
        UserError,
        FileNotFoundError,
        FileExistsError,
        IsADirectoryError,
        NotADirectoryError,
        PermissionError,
    ) as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)


def check_output_file(out: Path, source: Path | None, what: str, option: str = "--out") -> None:
    """Refuse an output path (``option``) that is the input file (``source``, if any), a
    directory, a path below a file, or an existing name that is not a regular file (a device or
    pipe, which the writers' rename into place would replace; ``what``: the file to write). A
    symbolic link is fine: the writers write its target."""
    if (
        source is not None
        and out.exists()
        and source.exists()
        and out.resolve() == source.resolve()
    ):
        raise UserError(f"{option} {out} is the input file; name another file for the {what}")
    if out.is_dir():
        raise UserError(f"{option} {out} is a directory; name the {what} file to write")
    _refuse_below_a_file(out, option)
    try:
        output_target(out)
    except (ValueError, IsADirectoryError) as exc:
        raise UserError(f"{option} {exc}") from None


def check_output_dir(out: Path, option: str = "--out") -> None:
    """Refuse an output folder (``option``) that is a file or lies below one."""
    if out.exists() and not out.is_dir():
        raise UserError(f"{option} {out} is a file; name a folder to write into")
    _refuse_below_a_file(out, option)


def _refuse_below_a_file(out: Path, option: str) -> None:
    above = next((a for a in out.parents if a.exists()), None)
    if above is not None and not above.is_dir():
        raise UserError(f"{option} {out}: {above} is a file, not a folder")


_NOTED: set[str] = set()


def compile_note() -> None:
    """Say once, before the first extraction of a fresh install, that the corner-correction
    kernels are being compiled (20-45 s, cached on disk afterwards) — else the first progress bar
    sits still that long without a word."""
    if "compile" in _NOTED:
        return
    _NOTED.add("compile")
    from .._jit import is_cached
    from ..correct import _correct_profile

    if is_cached(_correct_profile) is False:
        typer.echo(
            "compiling the corner-correction kernels (the first run of this install: 20-45 s; "
            "cached on disk after that) …",
            err=True,
        )
