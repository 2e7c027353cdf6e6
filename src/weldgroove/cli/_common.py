"""Helpers shared by the CLI modules: user errors end with one line and exit code 2."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

import typer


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
