"""Thesis reproduction table: thesis value · ours · relative difference · explanation.

Each capability contributes one row builder (a function returning rows) to ``ROW_BUILDERS``. Rows
are computed with :meth:`Device.thesis` (the reading that reproduces the printed tables) unless a
row says otherwise. Every difference above 0.5 % carries an explanation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .device import Device
from .modes import natural_frequencies
from .statics import pull_in

__all__ = ["ROW_BUILDERS", "ReproductionRow", "reproduction_rows", "rows_to_markdown"]


@dataclass(frozen=True)
class ReproductionRow:
    """One thesis number and ours."""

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


def _statics_modes_rows() -> list[ReproductionRow]:
    """Table 3.2 (pull-in vs rate) and Table 4.1 (DC-loaded frequencies)."""
    dev = Device.thesis()
    printed = Device.thesis_as_printed()
    rows = []
    thesis_vp = {18: 40.7649, 180: 40.7649, 1800: 40.7649, 18000: 40.7648, 180000: 40.7531}
    vp_printed = pull_in(printed, "drive", 18.0).voltage_v
    for rate, value in thesis_vp.items():
        ours = pull_in(dev, "drive", float(rate)).voltage_v
        rows.append(ReproductionRow(
            "Table 3.2", f"static pull-in V_P, Ω = {rate} °/s (exact, drive)", value,
            round(ours, 5), "V",
            "E = 169 GPa, ε = 8.85e-12 F/m, A = L_M h; Table 3.1 as printed gives "
            f"{vp_printed:.4f} V (docs/errata.md)" if rate == 18 else "",
        ))
    table41 = [("drive", 3.0, 20542.8), ("drive", 10.731, 20340.4),
               ("sense", 3.0, 20340.4), ("sense", 10.731, 20139.9)]
    f_printed = natural_frequencies(printed, "drive", 1, 3.0).frequencies_hz[0]
    for axis, volts, value in table41:
        f = natural_frequencies(dev, axis, 1, volts).frequencies_hz[0]
        note = (f"Table 3.1 as printed (E = 160 GPa) gives {f_printed:.1f} Hz"
                if (axis, volts) == ("drive", 3.0) else "")
        rows.append(ReproductionRow(
            "Table 4.1", f"effective {axis} frequency at {volts:g} V (exact, DC-loaded)", value,
            round(float(f), 2), "Hz", note,
        ))
    return rows


ROW_BUILDERS: list[Callable[[], list[ReproductionRow]]] = [_statics_modes_rows]


def reproduction_rows() -> list[ReproductionRow]:
    """All rows from every registered builder."""
    rows: list[ReproductionRow] = []
    for build in ROW_BUILDERS:
        rows.extend(build())
    return rows


def _fmt(value: float | str) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def rows_to_markdown(rows: list[ReproductionRow]) -> str:
    """Markdown table of reproduction rows."""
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
