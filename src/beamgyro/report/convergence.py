"""Report section of the multi-mode Galerkin capability: convergence with N (issue 14)."""

from __future__ import annotations

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.statics.convergence import galerkin_convergence

__all__ = ["ORDER", "ROWS", "SECTIONS", "convergence_rows", "convergence_section"]

ORDER = 85


def convergence_section(device: Device) -> Section:
    """Static pull-in and DC-loaded f₁ of the N-mode ROM, N = 1..5, against the exact ones.

    Parameters
    ----------
    device : Device
        The device of the report.

    Returns
    -------
    Section
        The report section: the N-mode convergence table and figure.
    """
    conv = memo(galerkin_convergence, device,
                rate_deg_s=device.operation.rotation_rate_deg_s)
    rows = []
    for i, n in enumerate(conv.n_modes):
        row = [str(int(n))]
        for axis in ("drive", "sense"):
            row += [fmt(conv.pull_in_v[axis][i], 10),
                    f"{conv.relative_error('pull_in_v', axis)[i]:.2e}"]
        for axis in ("drive", "sense"):
            row += [fmt(conv.frequency_hz[axis][i], 12),
                    f"{conv.relative_error('frequency_hz', axis)[i]:.2e}"]
        rows.append(row)
    rows.append(["exact", fmt(conv.exact_pull_in_v["drive"], 10), "",
                 fmt(conv.exact_pull_in_v["sense"], 10), "",
                 fmt(conv.exact_frequency_hz["drive"], 12), "",
                 fmt(conv.exact_frequency_hz["sense"], 12), ""])
    table = Table(["N", "drive V_PI [V]", "rel. err.", "sense V_PI [V]", "rel. err.",
                   f"drive f₁ at {fmt(conv.dc_voltage_v['drive'], 5)} V [Hz]", "rel. err.",
                   f"sense f₁ at {fmt(conv.dc_voltage_v['sense'], 5)} V [Hz]", "rel. err."],
                  rows)
    err1 = max(abs(conv.relative_error(q, a)[0]) for q in ("pull_in_v", "frequency_hz")
               for a in ("drive", "sense"))
    return Section(
        "Multi-mode Galerkin convergence (N assumed modes per axis)",
        [
            "The ROM with the first N unloaded exact modes per axis (`--modes N`) against the "
            "exact linear structure: static pull-in (`pull-in --method galerkin`) at "
            f"Ω = {conv.rate_deg_s:g} °/s and the DC-loaded fundamental frequencies at the "
            "operating DC voltages. Rayleigh-Ritz: both converge monotonically from above "
            f"({'confirmed' if conv.monotone else 'NOT confirmed'} here: {conv.message}). "
            f"The single-mode model's largest error is {err1:.1e}; see docs/multimode.md for "
            "how many modes each question needs.",
            table,
            ("galerkin_convergence", plots.galerkin_convergence(conv)),
        ],
    )


def convergence_rows() -> list[ReproductionRow]:
    """Table 3.2's exact pull-in against the 5-mode Galerkin ROM (the thesis' ROM has one).

    Returns
    -------
    list of ReproductionRow
        One row: the Table 3.2 pull-in by the 5-mode Galerkin ROM of the thesis device.
    """
    dev = Device.thesis()
    conv = memo(galerkin_convergence, dev, rate_deg_s=dev.operation.rotation_rate_deg_s)
    v1, v5 = conv.pull_in_v["drive"][0], conv.pull_in_v["drive"][-1]
    return [ReproductionRow(
        "Table 3.2", f"static pull-in V_P, Ω = {conv.rate_deg_s:g} °/s (5-mode Galerkin ROM, "
        "drive)", 40.7649, round(float(v5), 5), "V",
        f"the thesis prints the exact value; the N-mode ROM converges to it from above "
        f"(N = 1: {v1:.5f} V, N = 5: {v5:.7f} V, exact {conv.exact_pull_in_v['drive']:.7f} V; "
        "docs/multimode.md)")]


SECTIONS = [convergence_section]
ROWS = [convergence_rows]
