"""Thesis reproduction table: thesis value · ours · relative difference · explanation.

Every capability's report module contributes row builders (``ROWS``); rows are computed with
:meth:`Device.thesis` (the reading that reproduces the printed tables) unless a row says
otherwise, and every difference above 0.5 % carries an explanation.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from ..device import Device
from .base import ReproductionRow, Section, Table, rows_to_markdown

__all__ = ["reproduction_rows", "reproduction_section", "rows_to_markdown"]


def reproduction_rows(
    builders: Iterable[Callable[[], list[ReproductionRow]]] | None = None,
) -> list[ReproductionRow]:
    """All rows from every registered builder (default: every topic's ``ROWS``)."""
    if builders is None:
        from . import ROW_BUILDERS as builders  # the registry lives in the package
    rows: list[ReproductionRow] = []
    for build in builders:
        rows.extend(build())
    return rows


def reproduction_section(device: Device) -> Section:
    """Thesis reproduction table (always computed with Device.thesis())."""
    rows = reproduction_rows()
    table = Table(
        ["where", "quantity", "thesis", "ours", "unit", "rel. diff.", "explanation"],
        [[r.where, r.quantity, str(r.thesis), str(r.ours), r.unit,
          "—" if r.relative_difference is None else f"{100 * r.relative_difference:+.4f} %",
          r.explanation] for r in rows],
    )
    return Section(
        "Thesis reproduction",
        ["Computed with `Device.thesis()` (E = 169 GPa, ε = 8.85e-12 F/m, A = L_M h); see "
         "docs/errata.md for why Table 3.1 as printed does not reproduce the tables.", table],
    )


