"""Report section and reproduction rows of the mechanical-thermal noise capability (ch. 6)."""

from __future__ import annotations

import math

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.noise import (
    linear_mtn,
    mtn_vs_vac,
    nonlinear_mtn,
    periodic_orbit_noise,
    simulate_noise,
    single_valued_vac_max,
)
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at

__all__ = ["ORDER", "ROWS", "SECTIONS", "arw_caption", "curve_caption", "noise_rows",
           "noise_section"]

ORDER = 70

#: Tables 6.1 and 6.2: (where, Q, V_w, V_v, printed V_AC or None, nonlinear, linear)
THESIS_MTN = [
    ("Table 6.1", 400, 10.731, 3.0, 0.43, 19.101, 14.349),
    ("Table 6.1", 600, 10.731, 3.0, 0.23, 15.740, 11.923),
    ("Table 6.1 / 6.2", 800, 10.731, 3.0, 0.15, 13.601, 10.284),
    ("Table 6.2", 800, 11.400, 5.0, None, 14.651, 11.138),
    ("Table 6.2", 800, 12.335, 7.0, 0.11, 15.944, 12.114),
]
#: V_AC read for the unreadable Table 6.2 entry: the printed linear 11.138 °/s is reproduced
#: by 0.1300 V (and our onset of multi-valuedness there is 0.1327 V).
UNREADABLE_VAC = 0.13

_CONV = ("thesis convention: modal damping c = m_p ω_S/Q_S applied as a point force at the body "
         "centre, k_B = 1.38e-23, T = 298.15 K, BW = f_S0/Q_S, and the sense modal mass of "
         "eq. 6.16; physically consistent value {phys} °/s (factor m̂_p χ = {fac:.4g}, "
         "docs/errata_noise.md)")


def _table_point(q: float, vw: float, vv: float, rate_deg_s: float = 0.0) -> OperatingPoint:
    """The operating point of a Table 6.1 / 6.2 entry (both Q equal)."""
    return OperatingPoint(drive_dc=vw, sense_dc=vv, quality_factor=q, rate_deg_s=rate_deg_s)


def _curve(rom, points: int = 8):
    """MTNΩ vs V_AC up to the onset (computed once per operating point, shared with rows)."""
    vmax, _ = memo(single_valued_vac_max, rom)
    return memo(mtn_vs_vac, rom, points=points,
                vac_max_v=vmax if math.isfinite(vmax) else None)


def noise_section(device: Device, values: ReportValues | None = None) -> Section:
    """Linear/nonlinear MTNΩ of the device, Figs. 6.1-6.3 kinds, an Allan deviation plot.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (Q range, matched DC points, rate; default: derived).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    rom = rom_at(device)
    op = device.operation
    lin = linear_mtn(rom)
    nl = nonlinear_mtn(rom)
    orb = periodic_orbit_noise(rom)
    vmax, vnote = single_valued_vac_max(rom)
    blocks: list = [
        "Thermal force with one-sided PSD 4 k_B T c (eq. 1.1, fluctuation-dissipation) on the "
        "sense mode, c the ROM's modal damping referred to the body centre where the force acts "
        "(physically consistent default); T = 298.15 K, BW = f_S0/Q_S (eq. 4.53). MTNΩ is the "
        "rate whose Coriolis-induced sense amplitude equals the rms noise response in BW "
        "(eq. 6.15); the rate-noise density ρ and the angle random walk 60ρ/√2 are "
        "bandwidth-free. The thesis' convention (Tables 6.1/6.2) is larger by m̂_p χ: see "
        "docs/errata_noise.md.",
        Table(["quantity", "value"], [
            ["operating point", f"V_w = {op.drive_dc:g} V, V_v = {op.sense_dc:g} V, "
             f"V_AC = {lin.vac_v:g} V, Q_D = {op.quality_factor_drive:g}, "
             f"Q_S = {op.quality_factor_sense:g}"],
            ["drive amplitude of w_c (linear, eq. 6.13) [gap]", fmt(lin.drive_amplitude, 5)],
            ["noise bandwidth BW [Hz]", fmt(lin.bandwidth_hz, 5)],
            ["thermal force rms at the body centre [N]", fmt(lin.noise_force_rms_n, 4)],
            ["MTNΩ linear [°/s] (physical / thesis convention)",
             f"{fmt(lin.mtn_deg_s, 5)} / {fmt(lin.mtn_thesis_deg_s, 5)}"],
            ["MTNΩ nonlinear, slow flow [°/s] (physical / thesis convention)",
             f"{fmt(nl.mtn_deg_s, 5)} / {fmt(nl.mtn_thesis_deg_s, 5)}" if nl.success
             else nl.message],
            ["rate-noise density ρ [°/s/√Hz]", fmt(lin.rate_noise_density_deg_s_per_sqrt_hz, 4)],
            ["angle random walk, linear analysis [°/√h]", fmt(lin.arw_deg_per_sqrt_h, 4)],
            ["angle random walk, full ROM about its periodic orbit [°/√h] (drive amplitude "
             "w_c)", f"{fmt(orb.arw_deg_per_sqrt_h, 4)} ({fmt(orb.drive_amplitude, 5)})"
             if orb.success else orb.message],
            ["angle random walk implied by the slow-flow MTNΩ [°/√h]",
             fmt(nl.arw_deg_per_sqrt_h, 4) if nl.success else nl.message],
            ["largest single-valued V_AC [V]", fmt(vmax, 4) if math.isfinite(vmax) else vnote],
        ]),
    ]
    # Fig. 6.1: perturbation vs shooting frequency-responses at Ω = 180 °/s
    pairs = values.tuned_pairs or ((op.drive_dc, op.sense_dc),)
    vw0, vv0 = pairs[0]
    blocks += _fig61(device, values, vw0, vv0)
    # Figs. 6.2 / 6.3: MTNΩ vs V_AC up to the onset of multi-valuedness
    c62, c63 = {}, {}
    for q in values.q_values:
        r = rom_at(device, _table_point(q, vw0, vv0))
        c62[f"Q_D = Q_S = {q:g}, V_w = {vw0:g} V, V_v = {vv0:g} V"] = _curve(r)
    q_hi = values.q_values[-1]
    for vw, vv in pairs:
        r = rom_at(device, _table_point(q_hi, vw, vv))
        c63[f"V_w = {vw:g} V, V_v = {vv:g} V, Q = {q_hi:g}"] = _curve(r)
    blocks += [
        "MTNΩ vs V_AC (Figs. 6.2-6.3 kind), physically consistent values; the dotted line is "
        "the onset of multi-valuedness (slow flow), which bounds V_AC. "
        + curve_caption([*c62.values(), *c63.values()]),
        ("fig6_2_mtn_vs_vac_quality_factor", plots.mtn_vs_vac(c62)),
        ("fig6_3_mtn_vs_vac_matched_points", plots.mtn_vs_vac(c63)),
    ]
    # Allan deviation of a short simulated record (linear exact propagator and full ROM)
    sims = [simulate_noise(rom, duration_s=8.0, seed=1, model="linear"),
            simulate_noise(rom, duration_s=4.0, seed=2, model="nonlinear")]
    rows = []
    for s in sims:
        lo, hi = s.allan.ci
        rows.append([s.model, fmt(s.duration_s, 3), fmt(s.arw_deg_per_sqrt_h, 4),
                     f"[{fmt(lo, 4)}, {fmt(hi, 4)}]",
                     f"{fmt(s.arw_analytic_deg_per_sqrt_h, 4)} ({s.analytic_model})",
                     "yes" if s.analytic_within_ci else "no",
                     fmt(s.arw_linear_deg_per_sqrt_h, 4), fmt(s.arw_nonlinear_deg_per_sqrt_h, 4),
                     fmt(s.drive_amplitude, 5), fmt(s.speed, 3)])
    blocks += [
        "Stochastic simulation (beyond the thesis): thermal force on both axes, drive at "
        "f_q, synchronous demodulation, rate from a noise-free calibration, overlapping Allan "
        "deviation (octave τ, allantools' estimator) and ARW read at τ* ≥ 20 τ_c with its 95 % "
        "interval. Each "
        "simulation is compared with the analytic ARW of the model it integrates: the linear "
        "propagator with the linear analysis (linearisation about the static equilibrium), "
        "the full ROM with its linearisation about the periodic orbit (shooting: the drive's "
        "first harmonic sets the scale factor, the sense and its noise are linear). Every "
        "ARW is the rate channel's (in phase with the drive velocity; quadrature rejected). "
        + arw_caption(lin.arw_deg_per_sqrt_h, lin.drive_amplitude,
                      orb.arw_deg_per_sqrt_h if orb.success else math.nan,
                      orb.drive_amplitude if orb.success else math.nan,
                      nl.arw_deg_per_sqrt_h if nl.success else math.nan),
        Table(["model", "record [s]", "ARW [°/√h]", "95 % CI", "analytic, same model",
               "inside CI", "linear analysis", "full ROM (periodic orbit)",
               "drive amplitude w_c", "simulated s / wall s"], rows),
        ("allan_deviation", plots.allan_deviation(sims)),
    ]
    return Section("Mechanical-thermal noise (thesis chapter 6)", blocks)


def _compare(value: float, reference: float) -> str:
    """'12.3 % above', '4.5 % below' or 'equal to' (to 0.05 %)."""
    rel = value / reference - 1.0
    if abs(rel) < 5e-4:
        return "equal to"
    return f"{100 * abs(rel):.3g} % {'above' if rel > 0 else 'below'}"


def curve_caption(curves: list) -> str:
    """The sentence on nonlinear vs linear MTNΩ of the curves, computed from their values.

    Parameters
    ----------
    curves : list of MTNCurve
        The curves of the figures (:func:`beamgyro.noise.mtn_vs_vac`).

    Returns
    -------
    str
        Where the slow-flow MTNΩ lies relative to the linear one (ratio range over all
        points and at each curve's largest V_AC), or a note that there is no nonlinear value.
    """
    import numpy as np

    ratios, tops = [], []
    for c in curves:
        r = np.asarray(c.nonlinear_deg_s, float) / np.asarray(c.linear_deg_s, float)
        r = r[np.isfinite(r)]
        if r.size:
            ratios.append(r)
            tops.append(float(r[-1]))
    if not ratios:
        return "No nonlinear (slow-flow) value: the curves are linear only."
    allr = np.concatenate(ratios)
    lo, hi = float(allr.min()), float(allr.max())
    where = "above" if lo >= 1.0 else "below" if hi <= 1.0 else "on both sides of"
    return (f"Nonlinear (slow flow) / linear MTNΩ: {_span(lo, hi)} over these points "
            f"(nonlinear {where} linear); at the largest V_AC of each curve "
            f"{_span(min(tops), max(tops))}.")


def _span(lo: float, hi: float) -> str:
    """'a to b', or 'a' when both print alike."""
    a, b = f"{lo:.4g}", f"{hi:.4g}"
    return a if a == b else f"{a} to {b}"


def arw_caption(arw_linear: float, drive_linear: float, arw_orbit: float, drive_orbit: float,
                arw_slow_flow: float) -> str:
    """The sentence comparing the analytic ARWs of the device, computed from their values.

    Parameters
    ----------
    arw_linear, drive_linear : float
        ARW [°/√h] and drive amplitude [gap] of the linear analysis.
    arw_orbit, drive_orbit : float
        The same about the full ROM's periodic orbit (NaN when there is none).
    arw_slow_flow : float
        ARW [°/√h] implied by the slow-flow MTNΩ (NaN when there is none).

    Returns
    -------
    str
        The comparison (the noise-equivalent rate scales as 1/drive amplitude).
    """
    if not math.isfinite(arw_orbit):
        return "No periodic orbit of the full ROM: no nonlinear analytic ARW."
    out = (f"The full ROM's ARW {arw_orbit:.4g} °/√h is {_compare(arw_orbit, arw_linear)} the "
           f"linear {arw_linear:.4g} °/√h (drive amplitude {drive_orbit:.4g} vs "
           f"{drive_linear:.4g} gap)")
    if math.isfinite(arw_slow_flow):
        out += (f"; the slow flow's {arw_slow_flow:.4g} °/√h is "
                f"{_compare(arw_slow_flow, arw_orbit)} the full ROM's (third-order multiple "
                "scales, docs/errata_noise.md)")
    return out + "."


def _fig61(device: Device, values: ReportValues, vw: float, vv: float) -> list:
    from beamgyro.perturbation import frequency_response as pert_fr
    from beamgyro.perturbation import onset_of_multivaluedness
    from beamgyro.report.values import onset_of
    from beamgyro.shooting import frequency_response as shoot_fr

    def rounded(v: float) -> float:  # the thesis' 0.01 V; else three digits, rounded down
        if values.thesis:
            return round(v, 2)
        step = 10.0 ** (math.floor(math.log10(v)) - 2)
        return float(f"{math.floor(v / step) * step:.3g}")

    panels = {}
    rate = values.rates[0]
    for q in values.q_values:
        r = rom_at(device, _table_point(q, vw, vv, rate_deg_s=rate))
        onset = onset_of_multivaluedness(r) if values.thesis else onset_of(r)[0]
        if not math.isfinite(onset):
            continue
        for vac in (rounded(onset), rounded(1.6 * onset)):
            from beamgyro.perturbation import default_sigma_range

            lo, hi = default_sigma_range(r, vac)
            p = pert_fr(r, vac, sigma_hz=(lo, hi))
            s = shoot_fr(r, vac, sigma_hz=(lo, hi))
            panels[f"Q = {q:g}, V_AC = {vac:g} V"] = (p, s)
    note = ""
    return [
        f"Frequency-responses at V_w = {vw:g} V, V_v = {vv:g} V, Ω = {rate:g} °/s "
        "(Fig. 6.1 kind): "
        "circles multiple scales, line shooting (dashed unstable)" + note + ". At the first "
        "V_AC of each Q (the onset rounded to "
        + ("0.01 V" if values.thesis else "3 digits, down")
        + ") the response is single-valued; above it an unstable branch appears.",
        ("fig6_1_frequency_response_perturbation_vs_shooting",
         plots.frequency_response_comparison(panels)),
    ]


def noise_rows() -> list[ReproductionRow]:
    """Tables 6.1 and 6.2: MTNΩ (nonlinear and linear) and the V_AC bounds.

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
    dev = Device.thesis()
    rows: list[ReproductionRow] = []
    for where, q, vw, vv, vac, nl_printed, lin_printed in THESIS_MTN:
        rom = rom_at(dev, _table_point(q, vw, vv))
        v = UNREADABLE_VAC if vac is None else vac
        lin = linear_mtn(rom, vac_v=v)
        nl = nonlinear_mtn(rom, vac_v=v)
        onset, _ = memo(single_valued_vac_max, rom)
        label = f"Q = {q}, V_w = {vw:g} V, V_v = {vv:g} V, V_AC = {v:g} V"
        vac_note = (" (V_AC unreadable in the table; 0.13 V reproduces the printed linear "
                    "value)" if vac is None else "")
        rows.append(ReproductionRow(
            where, f"MTNΩ linear, {label}", lin_printed, round(lin.mtn_thesis_deg_s, 4), "°/s",
            _CONV.format(phys=fmt(lin.mtn_deg_s, 5), fac=lin.thesis_factor) + vac_note))
        nl_expl = (_CONV.format(phys=fmt(nl.mtn_deg_s, 5), fac=lin.thesis_factor)
                   + "; slow flow of beamgyro.perturbation with the noise force at third order")
        if nl.success and abs(nl.mtn_thesis_deg_s / nl_printed - 1) > 0.005:
            nl_expl += "; difference > 0.5 % unexplained"
        rows.append(ReproductionRow(
            where, f"MTNΩ nonlinear, {label}", nl_printed,
            round(nl.mtn_thesis_deg_s, 4) if nl.success else nl.message, "°/s", nl_expl))
        if vac is not None and math.isfinite(onset):
            rows.append(ReproductionRow(
                where, f"V_AC at the onset of multi-valuedness, Q = {q}, V_w = {vw:g} V, "
                f"V_v = {vv:g} V", vac, round(onset, 4), "V",
                "the thesis prints the V_AC used, to 0.01 V; ours is the exact cusp of the "
                "slow flow's fold curve; the MTN rows use the printed V_AC"
                if abs(onset / vac - 1) > 0.005 else ""))
    return rows


SECTIONS = [noise_section]
ROWS = [noise_rows]
