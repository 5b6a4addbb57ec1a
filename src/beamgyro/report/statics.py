"""Report sections and reproduction rows of the statics / modes capability (chapter 3.2)."""

from __future__ import annotations

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.statics import contact_limit, pull_in, static_curve, static_deflection
from beamgyro.structure.modes import frequency_vs_dc, natural_frequencies

__all__ = ["ROWS", "SECTIONS", "statics_modes_rows", "statics_section", "summary_section"]

_fmt = fmt


def _with_delta(device: Device, delta: float) -> Device:
    beam = device.beam.model_dump()
    beam["width"] = delta * device.beam.thickness
    return device.model_copy(update={"beam": beam})


def _values_table(v: ReportValues) -> Table:
    """The report's operating values and where each comes from."""
    def volts(xs: tuple[float, ...]) -> str:
        return ", ".join(f"{x:.4g}" for x in xs)

    onset = (f"{v.onset_vac_v:.4g} V at σ = {v.onset_sigma_hz:.4g} Hz, max w_c "
             f"{v.onset_drive_amplitude:.3g} gap" if v.onset_vac_v == v.onset_vac_v
             else "not found")
    folds = "; ".join(f"{x:.4g} V: " + (f"{f[0]:.4g} … {f[1]:.4g} Hz" if f else "no fold")
                      for x, f in zip(v.vacs, v.fold_ranges, strict=True))
    tuned = (f"{v.tuned_drive_dc_v:.6g} V" if v.tuned_drive_dc_v is not None
             else f"not tunable: {v.tuning_note}")
    return Table(["operating value", "value", "from"], [
        ["onset of multi-valuedness (cusp)", onset, "slow flow (perturbation.onset)"],
        ["contact limit of the drive (body edge)", f"{v.contact_limit:.4g} gap",
         "statics.contact_limit"],
        ["V_AC of the response families", f"{volts(v.vacs)} V", v.vac_basis],
        ["fold range in σ at each V_AC", folds, "slow-flow frequency-response"],
        ["σ of the force-responses", f"{volts(v.sigmas)} Hz", v.sigma_basis],
        ["quality factors Q_D, Q_S (figures: Q)",
         f"{v.quality_factor_drive:g}, {v.quality_factor_sense:g} ({volts(v.q_values)})",
         "device file"],
        ["static pull-in drive / sense", f"{v.drive_pull_in_v:.6g} / {v.sense_pull_in_v:.6g} V",
         "statics.pull_in"],
        ["matched-DC drive voltage at the file's sense DC", tuned, "tuning.tune_drive_dc"],
        ["rotation stability limit Ω_c", f"{v.rotation_limit_deg_s:.5g} °/s",
         "validity.rotation_limit"],
        ["rates of the response families", ", ".join(f"{x:.6g}" for x in v.rates) + " °/s",
         "the thesis' rates (thesis device)" if v.thesis else
         "10⁻⁵, 10⁻⁴, 10⁻³ × Ω_c"],
    ])


def summary_section(device: Device, values: ReportValues | None = None) -> Section:
    """Frequencies, mismatch, pull-in, contact limit and the report's operating values.

    The operating values come from :mod:`beamgyro.report.values` (derived from the device).

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (default: derived from ``device``).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    op = device.operation
    rows = []
    freq = {}
    for axis, dc in (("drive", op.drive_dc), ("sense", op.sense_dc)):
        m0 = natural_frequencies(device, axis, 3, 0.0)
        m1 = natural_frequencies(device, axis, 1, dc)
        vp = pull_in(device, axis, op.rotation_rate_deg_s)
        cl = contact_limit(device, axis)
        st = static_deflection(device, axis, dc)
        freq[axis] = m1.frequencies_hz[0] if m1.success else float("nan")
        rows.append([
            axis,
            ", ".join(_fmt(f, 7) for f in m0.frequencies_hz),
            f"{_fmt(dc, 5)} V → {_fmt(freq[axis], 7)}",
            _fmt(st.center_deflection, 5),
            _fmt(vp.voltage_v, 7),
            f"{_fmt(cl.center_deflection, 4)} (at {_fmt(cl.voltage_v, 5)} V, unstable branch)",
        ])
    table = Table(
        ["axis", "unloaded f₁, f₂, f₃ [Hz]", "DC-loaded f₁ [Hz]", "static w_c [gap]",
         "pull-in V_P [V]", "contact limit w_c [gap]"],
        rows,
    )
    mismatch = freq["drive"] - freq["sense"]
    return Section(
        f"Summary: {device.name}",
        [
            "Exact eigenproblem of the Rayleigh beam with the eccentric rigid body "
            "(eqs. 3.34-3.39), "
            "linearised about the exact static equilibrium; pull-in from the exact stationary "
            f"solution at Ω = {op.rotation_rate_deg_s:g} °/s (eqs. 3.40-3.43).",
            table,
            f"Drive − sense frequency mismatch at the operating DC voltages: "
            f"**{_fmt(mismatch, 5)} Hz**.",
            "Operating values of this report, derived from this device "
            "(`beamgyro report --vac/--sigma` override them"
            + (f"; overridden here: {', '.join(values.overrides)}" if values.overrides else "")
            + "):",
            _values_table(values),
        ],
    )


def statics_section(device: Device, values: ReportValues | None = None) -> Section:
    """Fig. 3.1 (with 0.9, 1, 1.1 × the device's Δ), Fig. 3.2 and Fig. 3.3 kinds.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (the rates of Fig. 3.3; default: derived).

    Returns
    -------
    Section
        The report section.
    """
    d0 = device.beam.width / device.beam.thickness  # this device's Δ, and ±10 %
    deltas = tuple(round(m * d0, 4) for m in (0.9, 1.0, 1.1))
    devs = {f"Δ = {d:g}": _with_delta(device, d) for d in deltas}
    curves = {ax: {lab: static_curve(dv, ax) for lab, dv in devs.items()}
              for ax in ("drive", "sense")}
    fig31 = plots.static_deflection(curves)
    fcurves = {ax: {lab: frequency_vs_dc(dv, ax) for lab, dv in devs.items()}
               for ax in ("drive", "sense")}
    fig32 = plots.frequency_vs_dc(fcurves)
    rates = (values or report_values(device)).static_rates
    exact = {r: static_curve(device, "drive", 120, r, "exact") for r in rates}
    single = {r: static_curve(device, "drive", 120, r, "single-mode") for r in rates}
    fig33 = plots.stationary_comparison(exact, single)
    vp_rows = [[_fmt(r, 6), _fmt(exact[r].pull_in_v, 8), _fmt(single[r].pull_in_v, 8),
                f"{100 * (single[r].pull_in_v / exact[r].pull_in_v - 1):+.3f} %"] for r in rates]
    return Section(
        "Statics and natural frequencies (thesis chapter 3.2-3.3.1)",
        [
            "Static deflection of the body centre vs DC voltage: solid stable, dashed unstable "
            "branch; dash-dotted: physical contact limit (structure tip w(1) + 2ê w'(1) = 1). "
            f"The width of the beam is varied about this device's Δ = a/b = {d0:.4g}.",
            ("fig3_1_static_deflection", fig31),
            "First natural frequency vs DC voltage up to pull-in, where it vanishes.",
            ("fig3_2_frequency_vs_dc", fig32),
            "Stationary solution with rotation: exact (filled) vs single-mode (open) model.",
            ("fig3_3_stationary", fig33),
            Table(["Ω [°/s]", "V_P exact [V]", "V_P single-mode [V]", "difference"], vp_rows),
        ],
    )



def statics_modes_rows() -> list[ReproductionRow]:
    """Table 3.2 (pull-in vs rate) and Table 4.1 (DC-loaded frequencies).

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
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
    vp_exact = pull_in(dev, "drive", 180000.0).voltage_v
    vp_single = pull_in(dev, "drive", 180000.0, "single-mode").voltage_v
    rows.append(ReproductionRow(
        "§3.3.1 (Fig. 3.3)", "single-mode vs exact stationary pull-in at Ω = 180 000 °/s",
        "fully agree", f"{100 * (vp_single / vp_exact - 1):+.4f} %", "",
        f"single-mode {vp_single:.5f} V vs exact {vp_exact:.5f} V; the single-mode model is "
        "slightly stiffer (Rayleigh quotient), as it must be",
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



ORDER = 10
SECTIONS = [summary_section, statics_section]
ROWS = [statics_modes_rows]
