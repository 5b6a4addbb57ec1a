"""Report building blocks: sections, tables and thesis-reproduction rows."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from matplotlib.figure import Figure

__all__ = ["ReproductionRow", "Section", "Table", "contact_criterion", "fmt",
           "is_thesis_device", "rows_to_markdown"]


def fmt(x: float, digits: int = 6) -> str:
    """Compact number formatting for report tables.

    Parameters
    ----------
    x : float
        The number.
    digits : int, optional
        Significant digits.

    Returns
    -------
    str
        ``x`` in the ``g`` format with ``digits`` significant digits.
    """
    return f"{x:.{digits}g}"


@dataclass
class Table:
    """A simple table: header and rows of strings.

    Attributes
    ----------
    header : list of str
        Column titles.
    rows : list of list of str
        The rows, each as long as ``header``.
    """

    header: list[str]
    rows: list[list[str]]


@dataclass
class Section:
    """One report section: ordered blocks (str paragraph, Table, or (name, Figure)).

    Attributes
    ----------
    title : str
        The section heading.
    blocks : list
        Paragraphs (Markdown text), :class:`Table` objects and ``(file stem, Figure)`` pairs,
        in order.
    """

    title: str
    blocks: list[str | Table | tuple[str, Figure]] = field(default_factory=list)


@dataclass(frozen=True)
class ReproductionRow:
    """One thesis number and ours.

    Attributes
    ----------
    where : str
        Figure, table, equation or section of the thesis.
    quantity : str
        What is compared.
    thesis, ours : float or str
        The thesis' value and ours (text for qualitative rows).
    unit : str
        Unit of both values.
    explanation : str
        Why they differ (required beyond 0.5 %).
    """

    where: str
    quantity: str
    thesis: float | str
    ours: float | str
    unit: str
    explanation: str = ""

    @property
    def relative_difference(self) -> float | None:
        """(ours − thesis)/thesis, or None for non-numeric rows."""
        if isinstance(self.thesis, int | float) and isinstance(self.ours, int | float):
            if self.thesis == 0 or not math.isfinite(self.ours):
                return None
            return (self.ours - self.thesis) / abs(self.thesis)
        return None

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "where": self.where,
            "quantity": self.quantity,
            "thesis": self.thesis,
            "ours": self.ours,
            "unit": self.unit,
            "relative_difference": self.relative_difference,
            "explanation": self.explanation,
        }


def _fmt(value: float | str) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def rows_to_markdown(rows: list[ReproductionRow]) -> str:
    """Markdown table of reproduction rows.

    Parameters
    ----------
    rows : list of ReproductionRow
        The rows.

    Returns
    -------
    str
        The Markdown table (thesis value, ours, difference, explanation).
    """
    out = [
        "| where | quantity | thesis | ours | unit | rel. diff. | explanation |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rd = r.relative_difference
        rd_s = "—" if rd is None else f"{100 * rd:+.4f} %"
        out.append(
            f"| {r.where} | {r.quantity} | {_fmt(r.thesis)} | {_fmt(r.ours)} | {r.unit} | "
            f"{rd_s} | {r.explanation} |"
        )
    return "\n".join(out)


def contact_criterion(device: object) -> str:
    """Contact point of the report's dynamic runs on ``device`` (:mod:`beamgyro.structure.contact`).

    The thesis' chapter 5 counts pull-in when the body *centre* reaches the gap: its safe
    basin reaches the saddle w_S = 0.893 and its shooting branches the period-doubling near
    dynamic pull-in, beyond the centre deflection 0.881 at which the body edge touches. Its
    reproduction (the thesis device) keeps that criterion deliberately, so its rows keep their
    numbers (docs/robustness.md); every other device gets the one criterion, the body's far
    edge.

    Parameters
    ----------
    device : Device
        The report's device.

    Returns
    -------
    str
        ``"centre"`` for the thesis device, ``"edge"`` otherwise.
    """
    return "centre" if is_thesis_device(device) else "edge"


def is_thesis_device(device: object) -> bool:
    """Whether ``device`` is the thesis device (:meth:`Device.thesis`; the name may differ).

    Parameters
    ----------
    device : Device
        The device.

    Returns
    -------
    bool
        True when every field but the name equals the thesis device's.
    """
    from beamgyro.device import Device

    return (device.model_dump(exclude={"name"})
            == Device.thesis().model_dump(exclude={"name"}))
