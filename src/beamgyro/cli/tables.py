"""Terminal tables that wrap long cells instead of cutting them off with an ellipsis.

rich's default column overflow is ``"ellipsis"``: in an 80-column terminal a metric name such as
``drive_frequency_dc`` became ``drive_frequenc…`` and typer's option names ``--drive-amplitu…``
(issue 22). Every table the CLI prints is a :class:`Table` of this module, and the option
tables of ``--help`` are too (:func:`fold_help_tables`): a cell that does not fit folds onto
the next line, so nothing the user needs is hidden at any width.
"""

from __future__ import annotations

from typing import Any

from rich.table import Table as RichTable

__all__ = ["HelpTable", "Table", "fold_help_tables"]


class Table(RichTable):
    """A :class:`rich.table.Table` whose columns fold (wrap) long cells.

    Columns added with :meth:`add_column` and the ones :meth:`add_row` creates implicitly get
    ``overflow="fold"`` unless another overflow is asked for.
    """

    def add_column(self, *args: Any, overflow: str = "fold", **kwargs: Any) -> None:
        """Add a column (rich's signature; ``overflow`` defaults to ``"fold"``)."""
        super().add_column(*args, overflow=overflow, **kwargs)

    def add_row(self, *renderables: Any, **kwargs: Any) -> None:
        """Add a row (rich's signature); implicitly created columns fold too."""
        known = len(self.columns)
        super().add_row(*renderables, **kwargs)
        for column in self.columns[known:]:
            column.overflow = "fold"


class HelpTable(Table):
    """typer's table of options: names and types kept whole on their line, the help folds."""

    def add_row(self, *renderables: Any, **kwargs: Any) -> None:
        """Add a row; every column but the last (the help text) is ``no_wrap``."""
        super().add_row(*renderables, **kwargs)
        for column in self.columns[:-1]:
            column.no_wrap = True


def fold_help_tables() -> None:
    """Make typer's ``--help`` option tables :class:`Table` s (cells wrap, never cut).

    Imports :mod:`typer.rich_utils` (about 0.12 s), so it is called only when help is printed.
    """
    import rich.columns
    import typer.rich_utils as rich_utils

    rich_utils.Table = HelpTable  # typer builds its option and command tables by this name
    rich.columns.Table = Table  # and lays out each option's help text as rich Columns
