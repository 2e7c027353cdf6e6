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


@app.callback()
def _root() -> None:
    """Feature points of weld grooves in laser line scanner profiles."""


for _module in (_sim, _model, _extract, _evaluate, _blender):
    _module.register(app)


@app.command()
def version() -> None:
    """Print the package version."""
    from .. import __version__

    typer.echo(__version__)


def _terminate(signum: int, frame: object) -> None:
    # SIGTERM (a job scheduler, `kill`) unwinds like Ctrl-C: temporary files are removed and
    # worker pools shut down on the way out, instead of the process vanishing mid-write.
    raise SystemExit(128 + signum)


def main() -> None:
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    app()
