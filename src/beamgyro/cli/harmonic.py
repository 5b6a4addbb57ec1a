"""CLI command of the harmonic-balance capability: ``backbone`` (the response methods are
``frequency-response`` / ``force-response --method harmonic-balance``)."""

from __future__ import annotations

from typing import Annotated

import typer

from beamgyro.cli.common import (
    AxisChoice,
    DeviceOpt,
    DriveDcOpt,
    JsonOpt,
    PlotOpt,
    RateOpt,
    SaveOpt,
    SenseDcOpt,
    app,
    check_limit,
    friendly_errors,
    load_rom,
    operating_point,
    print_table,
)
from beamgyro.cli.finish import finish, progress

HELP_PANEL = "Forced response"


@app.command("backbone")
@friendly_errors
def backbone_cmd(
    axis: Annotated[AxisChoice, typer.Option(help="drive or sense.")] = AxisChoice.drive,
    points: Annotated[int, typer.Option(help="Points of the curve (uniform in amplitude).")] = 60,
    harmonics: Annotated[int, typer.Option(
        help="Harmonics H of the harmonic balance of the conservative orbits.")] = 24,
    energy_fraction: Annotated[float, typer.Option(
        "--energy-fraction", help="Stop at this fraction of the energy from the centre to "
        "the homoclinic orbit (the separatrix), < 1.")] = 0.999,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    rate: RateOpt = None,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    save: SaveOpt = None,
) -> None:
    """Backbone curve: frequency vs amplitude of the undamped, unforced nonlinear normal mode
    of one axis (conservative periodic orbits by harmonic balance, continued from the linear
    mode at the DC equilibrium towards the homoclinic limit).

    JSON: {"drive_dynamic_amplitude": [...], "frequency_hz": [...], ...} (sense:
    "sense_dynamic_amplitude"); amplitude = (max − min)/2 of w_c (v_c) in gaps.
    """
    from beamgyro.device import DeviceError
    from beamgyro.harmonic.backbone import backbone

    check_limit("backbone", "--points", points)
    check_limit("backbone", "--harmonics", harmonics)
    if not 0.0 < energy_fraction < 1.0:
        raise DeviceError(f"--energy-fraction = {energy_fraction!r}: must be in (0, 1)")
    rom = load_rom(device, operating_point(rate_deg_s=rate, drive_dc=drive_dc,
                                           sense_dc=sense_dc))
    with progress(f"{axis.value} backbone", quiet=as_json) as cb:
        res = backbone(rom, axis.value, points=points, harmonics=harmonics,
                       energy_fraction=energy_fraction, progress=cb)

    def figure():
        from beamgyro.harmonic import frequency_response
        from beamgyro.perturbation import default_sigma_range
        from beamgyro.plots.harmonic import backbone_overlay

        fr = frequency_response(rom, None, default_sigma_range(rom, None))
        return backbone_overlay(res, fr, rom.device)

    def table() -> None:
        amp = res.dynamic_amplitude
        print_table(f"{axis.value} backbone (harmonic balance, H = {res.harmonics})", {
            "linear frequency [Hz]": res.linear_frequency_hz,
            "points": int(amp.size),
            "largest amplitude [gap]": float(amp[-1]) if amp.size else float("nan"),
            "frequency there [Hz]": float(res.frequency_hz[-1]) if amp.size else float("nan"),
            "success": res.success, "message": res.message, "seconds": res.seconds})

    finish(res, as_json=as_json, save=save, plot=plot, figure=figure, table=table,
           note="the backbone points finished so far were printed / saved")

