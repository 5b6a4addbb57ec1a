"""Report sections and reproduction rows of the multiple-scales analysis (thesis chapter 4)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.device.operating_point import OperatingPoint, device_at
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at

__all__ = ["ORDER", "ROWS", "SECTIONS", "perturbation_rows"]

ORDER = 40


def _peaks(res: Any) -> tuple[float, float]:
    d = max((float(np.max(b.drive_amplitude)) for b in res.branches if b.parameter.size),
            default=math.nan)
    s = max((float(np.max(b.sense_amplitude)) for b in res.branches if b.parameter.size),
            default=math.nan)
    return d, s


def _validity_text(res: Any) -> str:
    """The response's validity flags in words (``ResponseResult.validity``)."""
    v = res.validity
    if v.get("beyond_contact"):
        return f"invalid: past edge contact (edge {100 * v['max_drive_edge']:.3g} % gap)"
    if v.get("beyond_weak_nonlinearity"):
        return "beyond the multiple-scales amplitude bound"
    return "ok"


def _fold_text(res: Any, unit: str) -> str:
    if not res.folds:
        return "none"
    return ", ".join(f"{f.parameter:.5g} {unit} ({100 * f.drive_amplitude:.3g} %)"
                     for f in res.folds)


def slow_flow_section(device: Device, values: ReportValues | None = None) -> Section:
    """Derivation summary, normal-form coefficients, τ check against eq. 4.52, Fig. 4.1."""
    from beamgyro import plots
    from beamgyro.perturbation import (
        effective_nonlinearity_curve,
        multivaluedness_onset,
        printed_effective_nonlinearity,
        slow_flow,
    )

    rom = rom_at(device)
    sf = slow_flow(rom)
    nf = sf.normal_form(1.0)
    hz = rom.groups.hz_from_nondim(1.0)
    tau = sf.tau()
    tau_printed = printed_effective_nonlinearity(rom)
    w2 = (sf.omega_ref + sf.values["delta_q"]) ** 2
    kappa = tau / (sf.gamma[0] ** 2 * w2)
    onset = memo(multivaluedness_onset, rom)
    rows = [
        ["effective drive frequency ω_q", fmt(sf.frequency_hz, 8), "Hz"],
        ["sense detuning δ = ω_p − ω_q", fmt(sf.detuning_hz[1], 6), "Hz"],
        ["drive half-bandwidth h = c/(2m)", fmt(abs(nf["lambda"][0].real) * hz, 6), "Hz"],
        ["sense half-bandwidth", fmt(abs(nf["lambda"][1].real) * hz, 6), "Hz"],
        ["Coriolis coupling |κ_qp|, |κ_pq| (A_q' ∋ κ_qp A_p)",
         f"{fmt(abs(nf['kappa'][0]) * hz, 5)}, {fmt(abs(nf['kappa'][1]) * hz, 5)}", "Hz"],
        ["τ (eq. 4.52, modal q, derived)", fmt(tau, 8), "-"],
        ["τ from the printed eqs. 4.6, 4.24, 4.25, 4.52", fmt(tau_printed, 8), "-"],
        ["κ_gap = τ/(γ² ω_q²): ω_NL/ω_q = 1 + κ_gap a_w²", fmt(kappa, 6), "-"],
        ["backbone shift at a_w = 0.1 gap", fmt(kappa * 0.01 * sf.frequency_hz, 5), "Hz"],
        ["onset of multi-valuedness (cusp) V_AC", fmt(onset.vac_v, 6), "V"],
        ["cusp detuning, drive amplitude", f"{fmt(onset.sigma_hz, 5)} Hz, "
         f"{fmt(100 * onset.drive_amplitude, 4)} % of the gap", ""],
    ]
    values = values or report_values(device)
    if not math.isclose(values.onset_vac_v, onset.vac_v, rel_tol=1e-6):
        rows.append(["onset used by this report (first folds of the responses)",
                     f"{fmt(values.onset_vac_v, 6)} V at σ = {fmt(values.onset_sigma_hz, 5)} Hz",
                     ""])
    curve = effective_nonlinearity_curve(rom, points=45)
    fig = plots.effective_nonlinearity_vs_dc(curve, device.operation.drive_dc)
    return Section(
        "Multiple scales: slow flow and effective nonlinearity (thesis 4.2–4.4)",
        [
            "The single-mode ROM is expanded about its static equilibrium to cubic order (the "
            "exact electrostatic force expanded symbolically) and the method of multiple scales "
            "is applied to second order by our sympy engine (beamgyro.perturbation.mms) with the "
            "thesis' scaling: damping, Coriolis and AC forcing at third order, detunings σ "
            "(Ω_e − ω_q) and δ (ω_p − ω_q). The modulation equations reduce to the normal form "
            "A_i' = λ_i A_i + ν_i A_i²Ā_i + κ_ij A_j + F_i e^{iσT₂}; all steady states at a "
            "given σ and V_AC are the roots of one polynomial, and every branch is continued "
            "with the project's continuation engine (stability from the Jacobian, eq. 4.51). "
            "The thesis' own route (multiplying through by the electrostatic denominator, "
            "eqs. 4.1–4.7, with inertial u ü, u² ü terms) gives the same slow flow (tests). "
            "The PyPI package OSCILATE was tried first; it handles these terms but is too "
            "slow for a CLI (12–19 s per derivation) and prints on stdout (module docstring).",
            Table(["quantity", "value", "unit"], rows),
            "τ vs drive DC voltage (Fig. 4.1): negative (softening) and growing in magnitude "
            "towards pull-in, where ω_q → 0. Left: the thesis' τ, which depends on the mode "
            "normalisation; right: the normalisation-free κ_gap.",
            ("fig4_1_effective_nonlinearity", fig),
        ],
    )


def frequency_response_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 4.2–4.5: frequency-response for increasing V_AC and Ω, equal DC voltages.

    V_AC, rates and DC voltages from ``values`` (default: derived from ``device``).
    """
    from beamgyro import plots
    from beamgyro.perturbation import frequency_response

    values = values or report_values(device)
    op = device.operation
    blocks: list[Any] = []
    table = []

    def family(point: OperatingPoint, values: list[float], key: str, unit: str,
               fig_name: str, title: str) -> None:
        res = {}
        for val in values:
            if key == "vac":
                r = rom_at(device, point)
                out = memo(frequency_response, r, vac=val)
            else:
                r = rom_at(device, OperatingPoint(rate_deg_s=val))
                out = memo(frequency_response, r, vac=r.drive_ac)
            res[f"{key} = {val:g} {unit}"] = out
            d, s = _peaks(out)
            table.append(["Fig. " + ".".join(fig_name[3:].split("_")[:2]) + " kind",
                          f"{key} = {val:g} {unit}", fmt(100 * d, 4),
                          fmt(100 * s, 4), _fold_text(out, "Hz"), _validity_text(out)])
        blocks.append((fig_name, plots.frequency_response(res, device=device_at(device, point),
                                                          title=title)))

    vacs = list(values.vacs)
    family(OperatingPoint(), vacs, "vac", "V", "fig4_2_frequency_response_vac",
           f"V_w = {op.drive_dc:g} V, V_v = {op.sense_dc:g} V, Ω = {op.rotation_rate_deg_s:g} °/s")
    family(OperatingPoint(), list(values.rates), "Ω", "°/s",
           "fig4_3_frequency_response_rate", f"V_AC = {op.drive_ac:g} V, increasing Ω")
    for vdc, name in ((op.sense_dc, f"fig4_4_matched_dc_{op.sense_dc:g}V"),
                      (op.drive_dc, "fig4_5_matched_dc")):
        family(OperatingPoint(drive_dc=vdc, sense_dc=vdc), vacs, "vac", "V", name,
               f"matched DC V_w = V_v = {vdc:g} V, Ω = {op.rotation_rate_deg_s:g} °/s")
    head = "Frequency-response curves (solid: stable, dashed: unstable, ×: folds), " \
        "amplitudes = maximum over a period of the body-centre deflection (static included). " \
        "Red: physical limit (the structure's tip touches); dash-dotted: static saddle."
    return Section(
        "Frequency-response by multiple scales (thesis 4.4, Figs. 4.2–4.5)",
        [head, Table(["figure", "case", "peak drive [% gap]", "peak sense [% gap]",
                      "folds σ (drive amplitude)", "validity"], table)] + blocks,
    )


def force_response_section(device: Device, values: ReportValues | None = None) -> Section:
    """Fig. 4.6: force-response at the report's σ (the thesis device: −147 Hz, the caption,
    and −245 Hz, the text)."""
    from beamgyro import plots
    from beamgyro.perturbation import force_response

    values = values or report_values(device)
    op = device.operation
    rows, blocks = [], []
    for sigma in values.sigmas:
        res = {}
        for label, r in (("matched frequencies", rom_at(device)),
                         ("matched DC", rom_at(device, OperatingPoint(sense_dc=op.drive_dc)))):
            out = memo(force_response, r, sigma)
            res[label] = out
            rows.append([f"{sigma:g}", label, _fold_text(out, "V")])
        blocks.append((f"fig4_6_force_response_sigma{abs(round(sigma))}"
                       + ("p" if sigma > 0 else ""),
                       plots.force_response(res, device=device,
                                            title=f"force-response, σ = {sigma:g} Hz")))
    text = (f"V_AC swept at fixed σ = {', '.join(f'{x:g}' for x in values.sigmas)} Hz, "
            f"{values.sigma_basis}; matched DC: V_v = V_w = {op.drive_dc:g} V.")
    if values.thesis:
        text += (" The thesis prints σ = −0.245 kHz in the text and −0.147 kHz in the caption "
                 "of Fig. 4.6; its fold voltages 1.888 V and 0.822 V are reproduced at "
                 "σ = −147 Hz (for both matched frequencies and matched DC, as the thesis "
                 "says).")
    return Section(
        "Force-response (thesis 4.5, Fig. 4.6)",
        [text, Table(["σ [Hz]", "case", "fold voltages (drive amplitude)"], rows)] + blocks,
    )


def vac_quality_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 4.7 and 4.8: effect of V_AC (about the device's onset) and of Q (about its Q)."""
    from beamgyro import plots
    from beamgyro.perturbation import frequency_response, multivaluedness_onset

    values = values or report_values(device)
    rom = rom_at(device)
    op = device.operation
    res = {f"V_AC = {v:g} V": memo(frequency_response, rom, vac=v) for v in values.vac_sweep}
    fig47 = plots.frequency_response(res, device=device, title="effect of V_AC (Fig. 4.7)")
    mdev = device_at(device, OperatingPoint(sense_dc=op.drive_dc))
    resq = {}
    for q in values.q_sweep:
        r = rom_at(device, OperatingPoint(sense_dc=op.drive_dc, quality_factor=q))
        resq[f"Q = {q:g}"] = memo(frequency_response, r, vac=values.vac_q)
    fig48 = plots.frequency_response(
        resq, device=mdev,
        title=f"effect of Q at V_AC = {values.vac_q:g} V, matched DC (Fig. 4.8)")
    rows = [[k, fmt(100 * _peaks(v)[0], 4), _fold_text(v, "Hz"), _validity_text(v)]
            for k, v in (res | resq).items()]
    onset = memo(multivaluedness_onset, rom)
    text = (f"The frequency-response becomes multi-valued above V_AC = {onset.vac_v:.4g} V "
            f"(cusp at σ = {onset.sigma_hz:.4g} Hz, max w_c {onset.drive_amplitude:.3g} gap"
            + ("; thesis: near 0.43 V)." if values.thesis else ")."))
    if onset.drive_amplitude >= values.contact_limit:
        text += (f" That is beyond the contact limit w_c = {values.contact_limit:.3g}: the "
                 "response of this device stays single-valued up to contact.")
    return Section(
        "Effect of the AC voltage and the quality factor (thesis 4.6, Figs. 4.7–4.8)",
        [text, Table(["case", "peak drive [% gap]", "folds σ (drive amplitude)", "validity"],
                     rows),
         ("fig4_7_vac_effect", fig47), ("fig4_8_quality_factor", fig48)],
    )


def perturbation_rows() -> list[ReproductionRow]:
    """Chapter-4 numbers of the text: sense peaks, folds, onset, 35 %, bandwidth.

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
    from beamgyro.perturbation import (
        force_response,
        frequency_response,
        multivaluedness_onset,
        printed_effective_nonlinearity,
        slow_flow,
    )

    dev = Device.thesis()
    rom = rom_at(dev)
    rows = []
    static_v = slow_flow(rom).gamma[1] * slow_flow(rom).static[1]
    sense = {}
    for rate, value in ((180, 0.442), (1800, 3.617)):
        out = memo(frequency_response, rom_at(dev, OperatingPoint(rate_deg_s=float(rate))),
                   vac=0.3)
        tot = _peaks(out)[1]
        dyn = max(float(np.max(b.sense_dynamic_amplitude)) for b in out.branches)
        sense[rate] = (tot, dyn)
        rows.append(ReproductionRow(
            "§4.4.1", f"sense peak, Ω = {rate} °/s, V_AC = 0.3 V (max v_c, static included)",
            value, round(100 * tot, 4), "% of gap",
            f"dynamic part alone {100 * dyn:.4g} %, static v_c = {100 * static_v:.3g} %. "
            + (f"Subtracting our static v_c from the thesis values leaves dynamic parts "
               f"{100 * (0.00442 - static_v):.4g} % and {100 * (0.03617 - static_v):.4g} %, whose "
               f"ratio {(0.03617 - static_v) / (0.00442 - static_v):.4g} equals ours "
               f"({dyn / sense[180][1]:.4g}): the rate dependence and the static offset agree, "
               f"and the thesis' Coriolis-driven amplitude is a constant "
               f"{(0.03617 - static_v) / dyn:.4g} × ours at both rates (shooting gives the "
               "same as multiple scales, so it is the model's scale, not the method). Not "
               "identified: the gyroscopic coefficient agrees with the thesis "
               "(docs/errata_rom.md); candidates are the V_AC or damping actually used for "
               "Fig. 4.3, which the text does not state" if rate == 1800 else
               "see the 1800 °/s row"),
        ))
    for sigma in (-147.0, -245.0):
        out = memo(force_response, rom, sigma)
        fv = [f.parameter for f in out.folds]
        if sigma == -147.0:
            first = max(fv) if fv else math.nan
            second = min(fv) if fv else math.nan
            rows.append(ReproductionRow(
                "§4.5 / Fig. 4.6", "force-response first fold (loss of stability), "
                "σ = −147 Hz (caption)", 1.888, round(first, 4), "V",
                "fold located by the continuation to 1e-9; the thesis' 3 digits were read "
                f"from a V_AC sweep ({100 * (first / 1.888 - 1):+.2f} %). The text's σ = −245 Hz "
                "does not reproduce it (row below). Matched DC gives the same folds, as the "
                "thesis states"))
            rows.append(ReproductionRow(
                "§4.5 / Fig. 4.6", "force-response second fold, σ = −147 Hz", 0.822,
                round(second, 4), "V", "σ = −147 Hz (caption) reproduces; −245 Hz does not"))
        else:
            rows.append(ReproductionRow(
                "§4.5 (text σ)", "force-response folds at σ = −245 Hz (text)",
                "1.888 / 0.822", " / ".join(f"{v:.4g}" for v in sorted(fv, reverse=True)), "V",
                "the text's σ = −0.245 kHz is not the σ of the printed folds; with −245 Hz the "
                "first fold is the chapter-5 multiple-scales value (thesis §5.4: 4.096 V at "
                "50.2 %)"))
    onset = memo(multivaluedness_onset, rom)
    rows.append(ReproductionRow(
        "§4.6", "onset of multi-valuedness (V_w = 10.731 V, V_v = 3 V)", 0.43,
        round(onset.vac_v, 4), "V",
        "the thesis tried 0.13, 0.43, 0.73, 1.03 V and calls 0.43 V the onset; our cusp of the "
        f"fold curve is located exactly ({100 * (onset.vac_v / 0.43 - 1):+.2f} %)"))
    md = rom_at(dev, OperatingPoint(sense_dc=10.731))
    on_md = memo(multivaluedness_onset, md)
    fr = memo(frequency_response, md, vac=on_md.vac_v)
    peak = _peaks(fr)[0]
    rows.append(ReproductionRow(
        "§4.4.2", "matched DC 10.731 V: response multi-valued above (peak drive amplitude at "
        "the onset)", 35.0, round(100 * peak, 3), "% of gap",
        f"peak of the frequency-response at the onset V_AC = {on_md.vac_v:.4g} V; the fold pair "
        f"is born lower on the curve, at {100 * on_md.drive_amplitude:.3g} % (the cusp); the "
        "thesis reads 35 % off Figs. 4.5"))
    sf = slow_flow(rom)
    f_p = sf.frequency_hz + sf.detuning_hz[1]
    rows.append(ReproductionRow(
        "§4.4.1 (eq. 4.53)", "quality factor for a 50 Hz sense bandwidth, BW = f_p/Q", 400.0,
        round(f_p / 50.0, 1), "-",
        f"f_p = {f_p:.1f} Hz; 'about 400' in the text. Our ROM damping c = m ω₀/Q uses the "
        "zero-DC frequency, so its half-power bandwidth at Q = 400 is "
        f"{2 * abs(sf.normal_form(1.0)['lambda'][1].real) * rom.groups.hz_from_nondim(1.0):.2f} "
        "Hz"))
    tau_d, tau_p = sf.tau(), printed_effective_nonlinearity(rom)
    rows.append(ReproductionRow(
        "eq. 4.52", "effective nonlinearity τ: printed formula (4.6, 4.24–4.25, 4.52) vs our "
        "derivation, thesis device", "printed form", f"{tau_d:.6g} (printed: {tau_p:.6g})", "-",
        "the printed τ is correct; eq. 4.39 has a sign slip (docs/errata_perturbation.md)"))
    return rows


SECTIONS = [slow_flow_section, frequency_response_section, force_response_section,
            vac_quality_section]
ROWS = [perturbation_rows]
