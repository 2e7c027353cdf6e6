"""The ``weldgroove`` command. Each area registers its subcommands from its own module, and every
module imports its heavy dependencies inside the command functions, so ``--help`` stays fast."""

from __future__ import annotations

import typer

from . import _blender, _evaluate, _extract, _model, _sim

app = typer.Typer(
    name="weldgroove",
    help="Feature points of weld grooves in laser line scanner profiles.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(__version__)
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        callback=_print_version,
        is_eager=True,
        help="Print the package version and exit.",
    ),
) -> None:
    """Feature points of weld grooves in laser line scanner profiles."""


for _module in (_sim, _model, _extract, _evaluate, _blender):
    _module.register(app)


def _one_line_summaries(typer_app: typer.Typer) -> None:
    """Give every command the first paragraph of its docstring, joined into one line, as its
    summary in ``weldgroove --help`` (Typer's rich help keeps the docstring's line breaks there,
    which breaks the summaries mid-sentence)."""
    import inspect

    for info in typer_app.registered_commands:
        if info.short_help is None and info.callback is not None:
            doc = inspect.cleandoc(info.callback.__doc__ or "")
            first = doc.split("\n\n")[0]
            info.short_help = " ".join(first.split()) or None


@app.command()
def version() -> None:
    """Print the package version."""
    _print_version(True)


_one_line_summaries(app)


def _terminate(signum: int, frame: object) -> None:
    # SIGTERM (a job scheduler, `kill`) unwinds like Ctrl-C: temporary files are removed and
    # worker pools shut down on the way out, instead of the process vanishing mid-write.
    raise SystemExit(128 + signum)


def main() -> None:
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    app()
