"""Terminal output wraps instead of cutting names off (issue 22: ``drive_frequenc…``).

Every command's ``--help`` is rendered in an 80- and a 120-column terminal and the table of
``metrics`` in a 60-column one; no cell may end in rich's ellipsis, and every option name must
appear whole on its line.
"""

import pytest
from rich.console import Console
from typer.main import get_command
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.cli.tables import Table

runner = CliRunner()


def _commands():
    root = get_command(app)
    out = []
    for name, cmd in root.commands.items():
        if hasattr(cmd, "commands"):
            out += [([name, sub], c) for sub, c in cmd.commands.items()]
        else:
            out.append(([name], cmd))
    return out


COMMANDS = _commands()


@pytest.mark.parametrize("width", [80, 120])
def test_every_help_page_wraps_instead_of_truncating(width):
    assert len(COMMANDS) > 30
    for args, cmd in COMMANDS:
        res = runner.invoke(app, [*args, "--help"], env={"COLUMNS": str(width)})
        assert res.exit_code == 0, (args, res.output)
        assert "…" not in res.output, (args, [ln for ln in res.output.splitlines()
                                              if "…" in ln])
        # every option name is there whole, on one line
        for param in (p for p in cmd.params if not getattr(p, "hidden", False)):
            for opt in param.opts:
                if opt.startswith("--"):
                    assert opt in res.output, (args, opt)


def test_table_folds_a_long_cell_that_rich_would_cut():
    long = "drive_frequency_dc_loaded_first_mode"
    for cls, cut in ((Table, False), (__import__("rich.table").table.Table, True)):
        t = cls()
        t.add_column("metric")
        t.add_row(long)
        console = Console(width=24, record=True, color_system=None)
        console.print(t)
        text = console.export_text()
        assert ("…" in text) is cut
        if not cut:
            assert long == "".join(_cells(text, 0))


def _cells(text, column):
    """The stripped cell ``column`` of each body line of a boxed rich table."""
    return [ln.split("│")[column + 1].strip() for ln in text.splitlines()
            if ln.count("│") >= column + 2]


def test_metrics_table_whole_in_a_narrow_terminal():
    from beamgyro.design.metrics import METRICS

    res = runner.invoke(app, ["metrics"], env={"COLUMNS": "60"})
    assert res.exit_code == 0, res.output
    assert "…" not in res.output
    names, value_cells = _cells(res.output, 0), _cells(res.output, 1)
    rows, current = [], ""
    for name, value in zip(names, value_cells, strict=True):  # a row starts with its value
        if value and current:
            rows.append(current)
            current = ""
        current += name
    rows.append(current)
    assert "drive_frequency_dc" in rows and "pull_in_margin" in rows
    assert set(rows) <= set(METRICS)
