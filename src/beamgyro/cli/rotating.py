"""CLI commands of the rotating-frame / FM capability: frequencies, fm-rate, scale-factor,
instability, tune."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from beamgyro.cli.common import (
    DeviceOpt,
    DriveDcOpt,
    JsonOpt,
    ModesOpt,
    PlotOpt,
    SaveOpt,
    SenseDcOpt,
    app,
    check_limit,
    check_range,
    console,
    friendly_errors,
    load_device,
    load_rom,
    operating_point,
    print_table,
)
from beamgyro.cli.finish import finish
from beamgyro.device import DeviceError


def _rom(device_path: Path | None, dc_drive: float | None = None,
         dc_sense: float | None = None, n_modes: int | None = None):
    return load_rom(device_path, operating_point(drive_dc=dc_drive, sense_dc=dc_sense),
                    n_modes)


@app.command()
@friendly_errors
def frequencies(
    rate: Annotated[float, typer.Option(help="Rotation rate [deg/s].")] = 0.0,
    dc_drive: Annotated[float | None, typer.Option(
        "--drive-dc", help="Drive DC [V] (default: device).")] = None,
    dc_sense: Annotated[float | None, typer.Option(
        "--sense-dc", help="Sense DC [V] (default: device).")] = None,
    rate_max: Annotated[float | None, typer.Option(
        help="With --plot: sweep the rate from 0 to this value [deg/s] (may cross the "
        "instability band: the plot shows it).")] = None,
    n_modes: ModesOpt = None,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    save: SaveOpt = None,
) -> None:
    """Rotating-frame modal frequencies (eq. 3.54) and the inertial-frame ones (λ ± Ω).

    ``--modes N``: of the N-mode ROM (the two fundamental ones of its quadratic eigenproblem).
    """
    import numpy as np

    from beamgyro.device.operating_point import OperatingPoint
    from beamgyro.rotating import frequency_sweep, modal_frequencies
    from beamgyro.structure.validity import check_operating_point

    check_range("--rate-max", rate_max, 0.0, 1e12, unit=" deg/s", low_open=True)
    check_limit("frequencies", "--modes", n_modes)
    rom = _rom(device, dc_drive, dc_sense, n_modes)
    # the rate analysed must itself be a valid operating point (stability limit, pull-in)
    check_operating_point(rom.device, OperatingPoint(rate_deg_s=rate))
    res = modal_frequencies(rom, rate)

    def figure():
        from beamgyro import plots

        top = rate_max if rate_max is not None else max(abs(rate), 36000.0)
        sw = frequency_sweep(rom, np.linspace(0.0, top, 60))
        return plots.modal_frequencies_vs_rate({"modal frequencies": {"ROM": sw}})

    finish(res, as_json=as_json, save=save, plot=plot, figure=figure,
           table=f"modal frequencies at {rate:g} °/s")


@app.command("fm-rate")
@friendly_errors
def fm_rate(
    split_hz: Annotated[float, typer.Option("--split-hz", help="Measured modal split [Hz].")],
    dc_drive: DriveDcOpt = None,
    dc_sense: SenseDcOpt = None,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """Rotation rate from a measured modal frequency split (FM calibration, eq. 3.66)."""
    from beamgyro.rotating import rate_from_split

    rate = rate_from_split(_rom(device, dc_drive, dc_sense), split_hz)
    out = {"rate_deg_s": rate, "split_hz": split_hz}

    def dataset():
        from beamgyro._core.serialize import scalar_dataset

        return scalar_dataset(out, {"rate_deg_s": "deg/s", "split_hz": "Hz"}, {
            "rate_deg_s": "rotation rate", "split_hz": "measured modal frequency split"})

    finish(out, as_json=as_json, save=save, dataset=dataset, table="FM rate")


@app.command("scale-factor")
@friendly_errors
def scale_factor_cmd(device: DeviceOpt = None, as_json: JsonOpt = False,
                     save: SaveOpt = None, dc_drive: DriveDcOpt = None,
                     dc_sense: SenseDcOpt = None) -> None:
    """Mechanical scale factor of the modal split (Hz per deg/s)."""
    from beamgyro.rotating import scale_factor

    sf = scale_factor(_rom(device, dc_drive, dc_sense))
    finish(sf, as_json=as_json, save=save, table="scale factor")


@app.command()
@friendly_errors
def instability(device: DeviceOpt = None, as_json: JsonOpt = False,
                save: SaveOpt = None, dc_drive: DriveDcOpt = None,
                dc_sense: SenseDcOpt = None) -> None:
    """Rotation-rate instability band (eqs. 3.60-3.61); null when there is none."""
    from beamgyro.rotating import instability_band

    band = instability_band(_rom(device, dc_drive, dc_sense))
    finish(band, as_json=as_json, save=save, table="instability band [deg/s]")


@app.command()
@friendly_errors
def tune(
    sense_dc: Annotated[float | None, typer.Option("--sense-dc", help="Sense DC [V]: find the "
                                                   "drive DC that matches the frequencies.")] =
    None,
    drive_dc: Annotated[float | None, typer.Option("--drive-dc", help="Drive DC [V]: find the "
                                                   "sense DC instead.")] = None,
    amplitude: Annotated[float | None, typer.Option(
        "--amplitude", help="Drive dynamic amplitude (max - min)/2 of w_c [gap fraction]: "
        "match the sense frequency to the drive backbone at this amplitude instead of the "
        "linear drive frequency (default: linear tuning).")] = None,
    max_fraction: Annotated[float, typer.Option(
        "--max-pull-in-fraction", help="Flag (exit 1) a tuned voltage above this fraction "
        "of the tuned axis' static pull-in.")] = 0.9,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """DC tuning: the voltage that matches the effective drive and sense frequencies.

    JSON: "drive_dc_v", "sense_dc_v", "frequency_hz", "tuned_axis", "tuned_voltage_v",
    "pull_in_v" (static pull-in of the tuned axis), "pull_in_margin" (pull_in_v /
    tuned_voltage_v), "max_pull_in_fraction", with --amplitude "amplitude",
    "backbone_frequency_hz", "linear_tuning_v", "linear_phase_error_deg" (the sense phase
    error the linear tuning leaves at that amplitude; null without --amplitude), "warnings",
    "success", "message". Exit 1 when the tuned voltage is above --max-pull-in-fraction of
    its pull-in (default 0.9: margin below 1.11).
    """
    from beamgyro.rotating import tune_drive_dc, tune_sense_dc

    dev = load_device(device)
    if (sense_dc is None) == (drive_dc is None):
        raise DeviceError("tune: give exactly one of --sense-dc or --drive-dc")
    check_range("--max-pull-in-fraction", max_fraction, 0.0, 1.0, low_open=True)
    if amplitude is None:
        res = (tune_drive_dc(dev, sense_dc, max_fraction) if sense_dc is not None
               else tune_sense_dc(dev, drive_dc, max_fraction))
        note = "frequencies matched with the exact DC-loaded eigenproblem"
    else:
        from beamgyro.harmonic.backbone_tuning import (
            tune_drive_dc_at_amplitude,
            tune_sense_dc_at_amplitude,
        )

        check_range("--amplitude", amplitude, 0.0, 0.99)
        res = (tune_drive_dc_at_amplitude(dev, sense_dc, amplitude,
                                          max_pull_in_fraction=max_fraction)
               if sense_dc is not None else
               tune_sense_dc_at_amplitude(dev, drive_dc, amplitude,
                                          max_pull_in_fraction=max_fraction))
        note = (f"sense frequency matched to the drive backbone at amplitude {amplitude:g} "
                "(harmonic balance); the linear tuning would leave a sense phase error of "
                f"{res.linear_phase_error_deg:.3g} deg")

    def table() -> None:
        rows = {k: v for k, v in res.to_dict().items() if v is not None and k not in (
            "warnings", "success", "message")}
        print_table("matched DC voltages", rows)
        console.print(note, markup=False, highlight=False)
        for w in res.warnings:
            console.print(f"warning: {w}", markup=False, highlight=False)

    finish(res, as_json=as_json, save=save, table=table)
