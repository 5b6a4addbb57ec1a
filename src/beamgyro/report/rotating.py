"""Report sections and reproduction rows of the rotating-frame / FM capability (chapter 3.3)."""

from __future__ import annotations

import numpy as np

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at
from beamgyro.rotating import (
    frequency_sweep,
    instability_band,
    modal_frequencies,
    scale_factor,
    tune_drive_dc,
)

__all__ = ["ORDER", "ROWS", "SECTIONS", "rotating_rows", "rotating_section"]

ORDER = 30


def _variant(device: Device, width_ratio: float | None = None,
             eccentricity: float | None = None) -> Device:
    if device.body is None:
        return device
    body = device.body.model_dump()
    if width_ratio is not None:
        body["width"] = width_ratio * device.beam.width
    if eccentricity is not None:
        body["length"] = 2.0 * eccentricity * device.beam.length
    return device.model_copy(update={"body": body})


_UNLOADED = OperatingPoint(drive_dc=0.0, sense_dc=0.0)


def rotating_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 3.4-3.8: modal frequencies, instability band, split, DC loading; FM numbers.

    Body width ratios 1/3, 2/3 and 1 × the device's, eccentricities 0.5, 1 and 1.5 × its
    own (for the thesis device the thesis' 5, 10, 15 and 0.05, 0.1, 0.15).

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (the rate range; default: derived from ``device``).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    rates = np.linspace(0.0, values.rate_sweep_max, 41)
    ratio = device.body.width / device.beam.width if device.body else 1.0
    ecc = device.eccentricity / device.beam.length
    widths = {f"a_M/a = {r:g}": rom_at(_variant(device, width_ratio=r), _UNLOADED)
              for r in sorted({round(m * ratio, 6) for m in (1 / 3, 2 / 3, 1.0)})
              } if device.body else {}
    eccs = {f"ê = {e:g}": rom_at(_variant(device, eccentricity=e), _UNLOADED)
            for e in sorted({round(m * ecc, 6) for m in (0.5, 1.0, 1.5)})} if device.body else {}
    fam = {}
    if widths:
        fam[f"width ratio (ê = {ecc:g}, 0 V)"] = {k: frequency_sweep(r, rates)
                                                 for k, r in widths.items()}
        fam[f"eccentricity (a_M/a = {ratio:g}, 0 V)"] = {k: frequency_sweep(r, rates)
                                                       for k, r in eccs.items()}
    blocks: list = []
    if fam:
        blocks += [
            "Rotating-frame modal frequencies of the single-mode ROM (eq. 3.54 re-derived) at "
            "zero DC voltage, for body width ratios and eccentricities (Fig. 3.4 kind) and their "
            "split (Fig. 3.6 kind).",
            ("fig3_4_modal_frequencies", plots.modal_frequencies_vs_rate(fam)),
            ("fig3_6_split", plots.split_vs_rate(fam)),
        ]
    rom0 = rom_at(device, _UNLOADED)
    band = memo(instability_band, rom0)
    if band.lower_rate_deg_s is not None:
        hi = 1.45 * band.upper_rate_deg_s
        sw = frequency_sweep(rom0, np.linspace(0.0, hi, 200))
        blocks += [
            f"Rotation-rate instability band (eqs. 3.60-3.61): "
            f"{fmt(band.lower_rate_deg_s, 6)} – {fmt(band.upper_rate_deg_s, 6)} °/s "
            "(Fig. 3.5 kind).",
            ("fig3_5_instability", plots.instability_band_plot(
                sw, (band.lower_rate_deg_s, band.upper_rate_deg_s))),
        ]
    op = device.operation
    dcs = {
        "V_w = V_v = 0 V": (0.0, 0.0),
        f"V_w = V_v = {op.sense_dc:g} V": (op.sense_dc, op.sense_dc),
    }
    tuned = values.tuned_drive_dc_v
    if tuned is not None:
        dcs[f"V_w = {tuned:.5g} V, V_v = {op.sense_dc:g} V (matched)"] = (tuned, op.sense_dc)
    else:
        blocks.append(f"No matched DC loading: {values.tuning_note}.")
    dc_roms = {k: rom_at(device, OperatingPoint(drive_dc=a, sense_dc=b))
               for k, (a, b) in dcs.items()}
    dc_sweeps = {"DC loading": {k: frequency_sweep(r, rates) for k, r in dc_roms.items()}}
    rows = []
    for k, r in dc_roms.items():
        sf = scale_factor(r)
        rows.append([k, fmt(sf.mismatch_hz, 5), fmt(sf.scale_factor_hz_per_deg_s, 5),
                     fmt(sf.split_at_1_deg_s_hz, 5), fmt(sf.split_change_at_1_deg_s_hz, 5)])
    blocks += [
        "Modal frequencies and split under DC loading (Figs. 3.7, 3.8 kinds). Matching the "
        "drive frequency to the sense frequency by DC tuning makes the split linear in Ω.",
        ("fig3_7_dc_modal_frequencies", plots.modal_frequencies_vs_rate(dc_sweeps)),
        ("fig3_8_dc_split", plots.split_vs_rate(dc_sweeps)),
        Table(["DC loading", "mismatch [Hz]", "scale factor k [Hz/(°/s)]",
               "split at 1 °/s [Hz]", "split(1 °/s) − split(0) [Hz]"], rows),
        "split² = mismatch² + (k Ω)²: k is the Coriolis slope reached once k Ω exceeds the "
        "mismatch. The thesis defines the scale factor as the split at 1 °/s (section 3.3.4); "
        "for mismatched frequencies that number is essentially the mismatch itself, and what "
        "1 °/s changes (last column) is tiny — matching the frequencies is what makes the FM "
        "output linear and sensitive.",
    ]
    fr = modal_frequencies(rom_at(device), op.rotation_rate_deg_s)
    blocks.append(f"At the operating point ({op.rotation_rate_deg_s:g} °/s): lower "
                  f"{fr.lower_hz:.6f} Hz, upper {fr.upper_hz:.6f} Hz, split "
                  f"{fr.split_hz:.6g} Hz.")
    return Section("Rotating-frame frequencies and FM rate sensing (thesis 3.3)", blocks)


def rotating_rows() -> list[ReproductionRow]:
    """Matched DC voltages (§4.4.1, Table 6.2) and the chapter-3.3 rate ranges.

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
    dev = Device.thesis()
    rows = []
    for sense_dc, printed in ((3.0, 10.731), (5.0, 11.400), (7.0, 12.335)):
        t = memo(tune_drive_dc, dev, sense_dc)
        rows.append(ReproductionRow(
            "§4.4.1, Table 6.2", f"drive DC matching the sense frequency at V_v = {sense_dc:g} V",
            printed, round(t.drive_dc_v, 4), "V",
            "exact DC-loaded frequencies matched to 1e-12 Hz",
        ))
    t = memo(tune_drive_dc, dev, 3.0)
    rows.append(ReproductionRow("§4.4.1", "matched frequency (V_w = 10.731 V, V_v = 3 V)",
                                20340.4, round(t.frequency_hz, 2), "Hz", ""))
    band = memo(instability_band, rom_at(dev, _UNLOADED))
    rows.append(ReproductionRow(
        "§3.3.3 (Fig. 3.5)", "instability band lies below the plotted 10 800 000 °/s",
        "inside 0–1.08e7 °/s",
        f"{band.lower_rate_deg_s:.4g}–{band.upper_rate_deg_s:.4g} °/s", "°/s",
        "the thesis prints no band limits; ours lies inside the plotted range",
    ))
    return rows


SECTIONS = [rotating_section]
ROWS = [rotating_rows]
