"""CLI command of the shooting capability: ``orbit`` (periodic orbits + Floquet multipliers).

The ``frequency-response`` / ``force-response`` commands with ``--method shooting`` live in
``cli/response.py`` and call :func:`beamgyro.shooting.frequency_response` /
:func:`beamgyro.shooting.force_response`.
"""

from __future__ import annotations

from typing import Annotated

import typer

from beamgyro.cli.common import (
    DeviceOpt,
    JsonOpt,
    PlotOpt,
    QOpt,
    SaveOpt,
    app,
    console,
    friendly_errors,
    load_rom,
    operating_point,
    parse_number_list,
)
from beamgyro.cli.finish import finish, progress
from beamgyro.device import DeviceError


@app.command("orbit")
@friendly_errors
def orbit_cmd(
    sigma: Annotated[float, typer.Option(
        "--sigma", help="Detuning σ [Hz] from the effective drive frequency f_q of the ROM's "
        "linearisation: forcing at f_q + σ.")],
    vac: Annotated[float | None, typer.Option(
        "--vac", help="AC drive amplitude V_AC [V] (default: the device's).")] = None,
    initial: Annotated[str | None, typer.Option(
        "--initial", help="Initial guess 'x1,x2,x3,x4' = (w_c, dw_c/dt̂, v_c, dv_c/dt̂) at "
        "forcing phase 0: body-centre displacements as gap fractions, velocities in "
        "NONDIMENSIONAL time t̂ = t/κ (as in thesis §5.6.2). Without it every periodic orbit on "
        "the frequency-response branch at σ is returned.")] = None,
    dc_drive: Annotated[float | None, typer.Option(
        "--drive-dc", help="Drive DC V_w [V] (default: device).")] = None,
    dc_sense: Annotated[float | None, typer.Option(
        "--sense-dc", help="Sense DC V_v [V] (default: device).")] = None,
    rate: Annotated[float | None, typer.Option(
        help="Rotation rate in deg/s (default: device).")] = None,
    quality_factor: QOpt = None,
    method: Annotated[str, typer.Option(
        help="'compiled' (numba, fast) or 'scipy' (plain reference path, slow).")] = "compiled",
    ac_squared: Annotated[bool, typer.Option(
        "--ac-squared/--no-ac-squared",
        help="Keep the V_AC² term of the electrostatic force (exact model, default); "
        "--no-ac-squared is the reading that reproduces the thesis' chapter-5 numbers.")] = True,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    save: SaveOpt = None,
) -> None:
    """Periodic orbits of the full ROM at (σ, V_AC) by shooting, with Floquet multipliers.

    JSON: an "orbits" list; each orbit has "stable", "multipliers" (pairs re, im),
    "drive_max", "sense_max", "t" (nondimensional time), "drive" (w_c), "sense" (v_c), ...
    """
    from beamgyro.shooting import periodic_orbits

    if method not in ("compiled", "scipy"):
        raise DeviceError(f"method = {method!r}: must be 'compiled' or 'scipy'")
    from beamgyro.structure.validity import check_forcing_frequency

    init = parse_number_list("--initial", initial, 4) if initial is not None else None
    rom = load_rom(device, operating_point(drive_dc=dc_drive, sense_dc=dc_sense,
                                           rate_deg_s=rate, drive_ac=vac,
                                           quality_factor=quality_factor))
    check_forcing_frequency(rom, sigma, "--sigma")
    with progress("orbit", quiet=as_json) as cb:
        res = periodic_orbits(rom, sigma, rom.drive_ac, initial_center=init, method=method,
                              ac_squared=ac_squared, progress=cb)

    def figure():
        from beamgyro import plots

        return plots.orbit_portraits({f"σ = {sigma:g} Hz, V_AC = {rom.drive_ac:g} V":
                                      res.orbits}, ncols=1)

    def table() -> None:
        from beamgyro.cli.tables import Table

        t = Table(title=f"periodic orbits at σ = {sigma:g} Hz, V_AC = {rom.drive_ac:g} V")
        for col in ("#", "stable", "w_c max", "w_c (max−min)/2", "v_c max", "max |μ|"):
            t.add_column(col)
        t.add_column("Floquet multipliers", overflow="fold")
        for i, o in enumerate(res.orbits):
            mus = ", ".join(f"{m.real:.5f}{m.imag:+.5f}i" for m in o.multipliers)
            t.add_row(str(i), "yes" if o.stable else "no", f"{o.drive_max:.5f}",
                      f"{o.drive_dynamic_amplitude:.5f}", f"{o.sense_max:.6f}",
                      f"{o.multipliers_abs_max:.6f}", mus)
        console.print(t)
        console.print(res.message, markup=False, highlight=False)

    finish(res, as_json=as_json, save=save, plot=plot, figure=figure, table=table,
           note="the orbits found so far were printed")
