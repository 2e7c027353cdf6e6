"""The root command: --version, and one-line command summaries in --help."""

import re

from typer.testing import CliRunner

import weldgroove
from weldgroove.cli import app

runner = CliRunner()


def test_version_flag_and_command_print_the_package_version():
    for args in (["--version"], ["version"]):
        r = runner.invoke(app, args)
        assert r.exit_code == 0, r.output
        assert r.output.strip() == weldgroove.__version__


def test_every_command_summary_is_its_docstring_first_paragraph_on_one_line():
    infos = [i for i in app.registered_commands if i.callback is not None]
    assert len(infos) >= 14
    for info in infos:
        assert info.short_help, info.callback.__name__
        assert "\n" not in info.short_help
        first_words = " ".join(info.callback.__doc__.split()[:4])
        assert info.short_help.startswith(first_words), (info.short_help, first_words)


def test_help_lists_commands_without_mid_sentence_breaks():
    r = runner.invoke(app, ["--help"], env={"COLUMNS": "200"}, terminal_width=200)
    assert r.exit_code == 0, r.output
    # at 200 columns the evaluate summary (about 190 characters) fits on one table row
    row = next(line for line in r.output.splitlines() if re.search(r"\bevaluate\b", line))
    assert "DIR/metrics.json" in row, r.output
