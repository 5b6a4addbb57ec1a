"""Report section of the gyroscope in operation: start-up, rate step, Allan deviation, datasheet.

The start-up figure shows the rate step 0 → 100 °/s in its last panel. The step comes after
the drive has locked: at the lock time estimated from the device
(:func:`beamgyro.gyro.settling.settling_estimate`) plus two of its slowest time constants,
moved later (once) when the run shows a later lock; the run lasts until the output has
settled after the step. The figure marks and labels the lock time.

Everything runs on the envelope model (a few tenths of a second): the carrier-resolved model
gives the same figures (tests/test_gyro.py) at a hundred times the cost. No thesis numbers
exist for the closed loop; its one row is Table 4.1's drive frequency as the drive PLL locks
on it.
"""

from __future__ import annotations

import math

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.gyro.characterize import DatasheetOptions, datasheet
from beamgyro.gyro.loops import LoopOptions
from beamgyro.gyro.plant import gyro_plant
from beamgyro.gyro.settling import settling_estimate
from beamgyro.gyro.simulate import DEFAULT_DRIVE_AMPLITUDE, GyroOptions, simulate_gyro
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.rom.build import rom_at

__all__ = ["ORDER", "ROWS", "SECTIONS", "gyro_rows", "gyro_section"]

ORDER = 75

_QUICK = dict(sf_fidelity="envelope", sf_points=5, bw_points=7, noise_duration_s=60.0)


def _run(rom, readout: str, rate: str, duration: float):
    return simulate_gyro(rom, GyroOptions(readout=readout, rate=rate, duration_s=duration,
                                          fidelity="envelope", record_rate_hz=2000.0))


def _step_run(rom, readout: str):
    """(run, step time [s]) of the 0 → 100 °/s rate step after the drive's lock."""
    plant = memo(gyro_plant, rom)
    est = settling_estimate(plant, LoopOptions(), readout, DEFAULT_DRIVE_AMPLITUDE, 1e-4,
                            "envelope")
    t_step = float(f"{est.lock_s + 2.0 * est.time_constant_s:.3g}")
    for _ in range(2):
        run = memo(_run, rom, readout, f"step:0:100:{t_step!r}",
                   t_step + est.settle_s + est.window_s)
        t_lock = run.figures["lock_time_s"]
        if run.figures["locked"] and t_lock < t_step:
            break
        later = t_lock if math.isfinite(t_lock) else 2.0 * t_step
        t_step = float(f"{later + 2.0 * est.time_constant_s:.3g}")
    return run, t_step


def _val(x: object, digits: int = 5) -> str:
    if isinstance(x, float):
        return fmt(x, digits) if math.isfinite(x) else "—"
    return "—" if x is None else str(x)


def gyro_section(device: Device) -> Section:
    """Closed-loop operation of the device (AM and rebalance readouts) and its datasheet.

    Envelope model: a rate step 0 → 100 °/s after the drive's lock with each readout (module
    doc), and the quick datasheet test set of the AM readout.

    Parameters
    ----------
    device : Device
        The device, at its operating point.

    Returns
    -------
    Section
        The report section: the loop figures (locked drive frequency, lock time, V_AC,
        bandwidths, phase margins, rate after the step), the start-up figure, the datasheet
        beside its analytic predictions and the datasheet curves.
    """
    rom = rom_at(device)
    am, t_step = _step_run(rom, "am")
    reb, t_step_reb = _step_run(rom, "rebalance")
    ds = memo(datasheet, rom, DatasheetOptions(**_QUICK))
    f, d = am.figures, am.design
    lock_est = ds.conditions["lock"]["estimate"]["lock_s"]
    rows = []
    for key, label in (("scale_factor", "scale factor"),
                       ("scale_factor_nonlinearity_ppm", "scale-factor nonlinearity [ppm]"),
                       ("input_range_deg_s", "input range [°/s]"),
                       ("bias_deg_s", "bias [°/s]"), ("quadrature_deg_s", "quadrature [°/s]"),
                       ("bandwidth_hz", "bandwidth (−3 dB) [Hz]"),
                       ("arw_deg_per_sqrt_h", "angle random walk [°/√h]"),
                       ("bias_instability_deg_per_h", "bias instability [°/h]")):
        c = ds.comparison.get(key, {})
        rows.append([label, _val(ds.figures.get(key)), _val(ds.predictions.get(key)),
                     {True: "yes", False: "NO"}.get(c.get("agrees"), "—")])
    rows[0][0] = f"scale factor [{ds.figures['scale_factor_units']}]"
    rows[2][2] += f" ({ds.figures['input_range_limited_by']})"
    if not ds.figures.get("bias_instability_resolved", False):
        rows[-1][1] += " (upper bound: white noise over the record)"
    blocks: list = [
        "The drive is held at its nonlinear resonance by a PLL (90° between force and "
        "displacement) and at a dynamic amplitude A of the body centre by an AGC on V_AC; the "
        "sense motion is read open loop (AM, synchronous demodulation against the drive) or "
        "nulled by force-to-rebalance. Loop bandwidths are fractions of the half-bandwidths "
        "f/(2Q); gains and margins from python-control (docs/gyro.md). Envelope model, A = "
        f"{am.options.drive_amplitude:g} gap, rate step 0 → 100 °/s at {t_step:.3g} s "
        f"(rebalance: {t_step_reb:.3g} s), after the drive locked"
        f"{'' if am.figures['locked'] else ' — the AM run did NOT lock'}.",
        Table(["quantity", "value"], [
            ["locked drive frequency [Hz] (backbone prediction)",
             f"{fmt(f['drive_frequency_hz'], 8)} ({fmt(ds.predictions['drive_frequency_hz'], 8)})"],
            ["lock time [s] (estimate from the loop bandwidths)",
             f"{_val(f['lock_time_s'], 4)} ({_val(lock_est, 3)})"],
            ["V_AC held by the AGC [V]", _val(f["vac_v"], 5)],
            ["PLL / AGC / rebalance bandwidth [Hz]",
             f"{fmt(d.pll_bandwidth_hz, 4)} / {fmt(d.agc_bandwidth_hz, 4)} / "
             f"{fmt(d.rebalance_bandwidth_hz, 4)}"],
            ["PLL / AGC / rebalance phase margin [°]",
             f"{fmt(d.pll_phase_margin_deg, 4)} / {fmt(d.agc_phase_margin_deg, 4)} / "
             f"{fmt(d.rebalance_phase_margin_deg, 4)}"],
            ["rate after the step, AM / rebalance [°/s]",
             f"{fmt(f['rate_estimate_deg_s'], 7)} / "
             f"{fmt(reb.figures['rate_estimate_deg_s'], 7)}"],
        ]),
        ("gyro_startup_am", plots.gyro_run(am)),
        f"Datasheet (AM readout, IEEE 1431 procedure of docs/gyro.md; quick test set: "
        f"envelope model, {_QUICK['sf_points']} scale-factor rates, {_QUICK['bw_points']} "
        f"sine frequencies, a {_QUICK['noise_duration_s']:g} s zero-rate record at 298.15 K, "
        "electronics noise off) beside the analytic predictions (linear 2-DOF closed forms, "
        "linear noise theory scaled to A). `beamgyro datasheet` runs the full test set.",
        Table(["figure", "measured", "predicted", "agrees (docs/gyro.md)"], rows),
        ("gyro_datasheet", plots.datasheet_curves(ds)),
    ]
    return Section("Gyroscope in operation (closed loop)", blocks)


def gyro_rows() -> list[ReproductionRow]:
    """Table 4.1's drive frequency at V_w = 10.731 V as the PLL of the closed loop finds it.

    Carrier-resolved model at a small drive amplitude (0.005 gap): the backbone shift κA² is
    negligible.

    Returns
    -------
    list of ReproductionRow
        One row: the drive frequency the PLL locks on [Hz] against Table 4.1's 20340.4 Hz.
    """
    rom = rom_at(Device.thesis())
    amp = 0.005
    run = memo(simulate_gyro, rom, GyroOptions(rate="0", duration_s=0.2, drive_amplitude=amp))
    kap = run.plant_summary["backbone_kappa"]
    return [ReproductionRow(
        "Table 4.1", "drive frequency at 10.731 V locked by the drive PLL (closed loop)",
        20340.4, round(run.figures["drive_frequency_hz"], 2), "Hz",
        f"carrier-resolved closed loop (PLL + AGC from rest) at A = {amp:g} gap: the PLL locks "
        f"on the backbone f_q(1 + κA²), κA² = {kap * amp**2:.2g}; locked "
        f"{'yes' if run.figures['locked'] else 'no'} at {run.figures['lock_time_s']:.3g} s")]


SECTIONS = [gyro_section]
ROWS = [gyro_rows]
