"""Thesis reproduction table: thesis value · ours · relative difference · explanation.

Every capability's report module contributes row builders (``ROWS``); rows are computed with
:meth:`Device.thesis` (the reading that reproduces the printed tables) unless a row says
otherwise, and every difference above 0.5 % carries an explanation.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from beamgyro.device import Device
from beamgyro.report.base import ReproductionRow, Section, Table, rows_to_markdown

__all__ = ["reproduction_rows", "reproduction_section", "rows_to_markdown", "rows_to_xarray"]


def reproduction_rows(
    builders: Iterable[Callable[[], list[ReproductionRow]]] | None = None,
) -> list[ReproductionRow]:
    """All rows from every registered builder (default: every topic's ``ROWS``).

    Parameters
    ----------
    builders : list of callable, optional
        The builders to run (default: every registered one).

    Returns
    -------
    list of ReproductionRow
        The rows, in builder order.
    """
    if builders is None:
        from beamgyro.report.topics import ROW_BUILDERS as builders  # imports every topic
    rows: list[ReproductionRow] = []
    for build in builders:
        rows.extend(build())
    return rows


def rows_to_xarray(rows: list[ReproductionRow]):  # -> xarray.Dataset
    """The reproduction table as a labelled dataset along ``row``.

    Numeric ``thesis`` / ``ours`` (NaN for text rows, whose text is in ``thesis_text`` /
    ``ours_text``), ``relative_difference``, and the text columns as coordinates. Each row has
    its own unit: the ``unit`` coordinate.

    Parameters
    ----------
    rows : list of ReproductionRow
        The rows.

    Returns
    -------
    xarray.Dataset
        The table along the dimension ``row``.
    """
    import math

    from beamgyro._core.serialize import dataset, label, var

    def num(v: float | str) -> float:
        return float(v) if isinstance(v, int | float) else math.nan

    mixed = "mixed: see coordinate 'unit'"
    rd = [r.relative_difference for r in rows]
    return dataset(
        {"thesis": var("row", [num(r.thesis) for r in rows], mixed, "value printed in the thesis"),
         "ours": var("row", [num(r.ours) for r in rows], mixed, "value computed here"),
         "thesis_text": label("row", [str(r.thesis) for r in rows], "thesis value as text"),
         "ours_text": label("row", [str(r.ours) for r in rows], "our value as text"),
         "relative_difference": var("row", [math.nan if v is None else v for v in rd], "1",
                                    "(ours - thesis)/|thesis|")},
        coords={"row": var("row", list(range(len(rows))), "1", "row number"),
                "where": label("row", [r.where for r in rows], "place in the thesis"),
                "quantity": label("row", [r.quantity for r in rows], "quantity"),
                "unit": label("row", [r.unit for r in rows], "unit of thesis and ours"),
                "explanation": label("row", [r.explanation for r in rows],
                                     "explanation of the difference")},
        attrs={"title": "beamgyro thesis reproduction"})


def reproduction_section(device: Device) -> Section:
    """Build the thesis reproduction table (always computed with Device.thesis()).

    Parameters
    ----------
    device : Device
        The device.

    Returns
    -------
    Section
        The report section.
    """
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


