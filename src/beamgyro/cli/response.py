"""CLI: ``frequency-response`` and ``force-response`` (perturbation or shooting method)."""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from beamgyro.cli.common import (
    DeviceOpt,
    DriveDcOpt,
    JsonOpt,
    ModesOpt,
    PlotOpt,
    QOpt,
    RateOpt,
    SaveOpt,
    SenseDcOpt,
    app,
    check_limit,
    check_range,
    console,
    friendly_errors,
    load_rom,
    operating_point,
    print_table,
)
from beamgyro.cli.finish import finish, progress
from beamgyro.cli.tables import Table
from beamgyro.device import VOLTAGE_RANGE


class ResponseMethod(StrEnum):
    perturbation = "perturbation"
    shooting = "shooting"
    harmonic_balance = "harmonic-balance"


MethodOpt = Annotated[ResponseMethod, typer.Option(
    "--method", help="perturbation (multiple scales, ch. 4), shooting (full ROM, ch. 5) or "
    "harmonic-balance (full ROM, H harmonics, AFT).")]
SwitchOpt = Annotated[bool, typer.Option(
    "--switch", help="Branch switching (--method shooting): continue the period-2T branch "
    "born at every period-doubling and the other branch at every simple branch point; the "
    "switched branches are added with their \"period_multiple\" (docs/branch_switching.md).")]
HarmonicsOpt = Annotated[int | None, typer.Option(
    "--harmonics", help="Harmonics H of the harmonic-balance method (default 6, from its "
    "convergence check against shooting).")]


def _harmonic_options(method: ResponseMethod, harmonics: int | None, command: str
                      ) -> dict[str, Any]:
    """``{"harmonics": H}`` for the harmonic-balance method (DeviceError for other methods)."""
    from beamgyro.cli.common import check_limit
    from beamgyro.device import DeviceError

    check_limit(command, "--harmonics", harmonics)
    if harmonics is None:
        return {}
    if method is not ResponseMethod.harmonic_balance:
        raise DeviceError(f"--harmonics = {harmonics}: only with --method harmonic-balance")
    return {"harmonics": harmonics}


def _switch_kwargs(method: ResponseMethod, switch: bool) -> dict[str, Any]:
    """``{"switch": True}`` for the shooting engine; --switch needs --method shooting."""
    if not switch:
        return {}
    if method is not ResponseMethod.shooting:
        from beamgyro.device import DeviceError

        raise DeviceError(f"--switch = true: needs --method shooting (not {method.value})")
    return {"switch": True}


def _rom(device: Path | None, rate: float | None, drive_dc: float | None,
         sense_dc: float | None, q: float | None, n_modes: int | None = None,
         command: str = "frequency-response",
         method: ResponseMethod = ResponseMethod.shooting) -> tuple[Any, Any]:
    from beamgyro.device import DeviceError

    check_limit(command, "--modes", n_modes)
    if n_modes is not None and n_modes > 1 and method is ResponseMethod.perturbation:
        raise DeviceError(f"--modes = {n_modes}: the perturbation method (multiple scales) is "
                          "single-mode; use --method shooting for N modes")
    rom = load_rom(device, operating_point(rate_deg_s=rate, drive_dc=drive_dc,
                                           sense_dc=sense_dc, quality_factor=q), n_modes)
    return rom.device, rom


def _single_mode(rom: Any) -> Any:
    """The single-mode ROM at ``rom``'s operating point: the perturbation estimates of the
    default windows (σ range, V_AC range) are single-mode."""
    if rom.n_dof == 2:
        return rom
    from beamgyro.rom.build import rom_at

    return rom_at(rom.device)


def _check_window(rom: Any, sigma_min: float | None, sigma_max: float | None) -> None:
    """The σ window: finite, forcing frequency f_q + σ > 0, increasing (DeviceError)."""
    from beamgyro.device import DeviceError
    from beamgyro.structure.validity import check_forcing_frequency

    for name, val in (("--sigma-min", sigma_min), ("--sigma-max", sigma_max)):
        if val is not None:
            check_forcing_frequency(rom, val, name)
    if sigma_min is not None and sigma_max is not None and not sigma_min < sigma_max:
        raise DeviceError(f"--sigma-max = {sigma_max:g} Hz: must be above --sigma-min = "
                          f"{sigma_min:g} Hz")


def _engine(method: ResponseMethod, name: str) -> Any:
    """The response function of the method (only that method's package is imported)."""
    import importlib

    pkg = {ResponseMethod.perturbation: "perturbation", ResponseMethod.shooting: "shooting",
           ResponseMethod.harmonic_balance: "harmonic"}[method]
    return getattr(importlib.import_module(f"beamgyro.{pkg}"), name)


def _print(res: Any) -> None:
    pname = res.branches[0].parameter_name if res.branches else "parameter"
    peak_d = max((float(b.drive_amplitude.max()) for b in res.branches if b.parameter.size),
                 default=float("nan"))
    peak_s = max((float(b.sense_amplitude.max()) for b in res.branches if b.parameter.size),
                 default=float("nan"))
    print_table(f"{res.kind} ({res.method})", {
        **{k: v for k, v in res.fixed.items()},
        "branches": len(res.branches),
        "points": res.n_points,
        "largest drive amplitude [gap]": peak_d,
        "largest sense amplitude [gap]": peak_s,
        "success": res.success,
        "message": res.message,
        **{f"warning {i + 1}": w for i, w in enumerate(getattr(res, "warnings", []))},
        "seconds": res.seconds,
    })
    if res.folds:
        t = Table(title="folds (jump points)")
        for h in (pname, "drive amplitude [gap]", "sense amplitude [gap]"):
            t.add_column(h)
        for f in res.folds:
            t.add_row(f"{f.parameter:.6g}", f"{f.drive_amplitude:.6g}",
                      f"{f.sense_amplitude:.6g}")
        console.print(t)
    if res.special_points or any(b.period_multiple != 1 for b in res.branches):
        t = Table(title="special points (period multiple of the branch)")
        for h in ("kind", pname, "drive amplitude [gap]", "period multiple", "θ/2π"):
            t.add_column(h)
        for p in res.special_points:
            ratio = "" if p.frequency_ratio is None else f"{p.frequency_ratio:.5f}"
            t.add_row(p.kind, f"{p.parameter:.6g}", f"{p.drive_amplitude:.6g}",
                      str(p.period_multiple), ratio)
        console.print(t)


def _finish(res: Any, dev: Any, as_json: bool, plot: Path | None,
            save: Path | None = None) -> None:
    def figure() -> Any:
        from beamgyro import plots

        return plots.response_curves(res, device=dev)

    finish(res, as_json=as_json, save=save, plot=plot, figure=figure, table=lambda: _print(res),
           note="the branch points finished so far were printed / saved")


@app.command("frequency-response")
@friendly_errors
def frequency_response_cmd(
    method: MethodOpt = ResponseMethod.perturbation,
    vac: Annotated[float | None, typer.Option(help="AC drive amplitude [V].")] = None,
    sigma_min: Annotated[float | None, typer.Option(
        "--sigma-min", help="Lowest detuning from the effective drive frequency [Hz].")] = None,
    sigma_max: Annotated[float | None, typer.Option(
        "--sigma-max", help="Highest detuning [Hz].")] = None,
    rate: RateOpt = None,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    quality_factor: QOpt = None,
    n_modes: ModesOpt = None,
    device: DeviceOpt = None,
    plot: PlotOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
    switch: SwitchOpt = False,
    harmonics: HarmonicsOpt = None,
) -> None:
    """Frequency-response (σ swept): all branches, stability and folds; amplitudes in gaps.

    ``--modes N`` (shooting only): the N-mode ROM.
    """
    check_range("--vac", vac, 0.0, math.inf, unit=" V")
    extra = {**_switch_kwargs(method, switch),
             **_harmonic_options(method, harmonics, "frequency-response")}
    dev, rom = _rom(device, rate, drive_dc, sense_dc, quality_factor, n_modes,
                    "frequency-response", method)
    _check_window(rom, sigma_min, sigma_max)
    fn = _engine(method, "frequency_response")
    window = None
    if sigma_min is not None and sigma_max is not None:
        window = (sigma_min, sigma_max)  # no default window needed (nothing to derive)
    elif sigma_min is not None or sigma_max is not None or method is not \
            ResponseMethod.perturbation:
        from beamgyro.perturbation import default_sigma_range

        lo, hi = default_sigma_range(_single_mode(rom), vac)
        window = (lo if sigma_min is None else sigma_min, hi if sigma_max is None else sigma_max)
    with progress("frequency-response", quiet=as_json) as cb:
        res = fn(rom, vac=vac, sigma_hz=window, progress=cb, **extra)
    _finish(res, dev, as_json, plot, save)


@app.command("force-response")
@friendly_errors
def force_response_cmd(
    sigma: Annotated[float, typer.Option(
        "--sigma", help="Detuning from the effective drive frequency [Hz].")],
    method: MethodOpt = ResponseMethod.perturbation,
    vac_max: Annotated[float | None, typer.Option(
        "--vac-max", help="Largest AC voltage [V] (default: beyond the last fold).")] = None,
    vac_min: Annotated[float, typer.Option("--vac-min", help="Smallest AC voltage [V].")] = 0.0,
    rate: RateOpt = None,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    quality_factor: QOpt = None,
    n_modes: ModesOpt = None,
    device: DeviceOpt = None,
    plot: PlotOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
    switch: SwitchOpt = False,
    harmonics: HarmonicsOpt = None,
) -> None:
    """Force-response (V_AC swept at fixed σ): all branches, stability and fold voltages.

    ``--modes N`` (shooting only): the N-mode ROM.
    """
    from beamgyro.device import DeviceError
    from beamgyro.structure.validity import check_forcing_frequency

    extra = {**_switch_kwargs(method, switch),
             **_harmonic_options(method, harmonics, "force-response")}
    check_range("--vac-min", vac_min, *VOLTAGE_RANGE, unit=" V")
    check_range("--vac-max", vac_max, *VOLTAGE_RANGE, unit=" V", low_open=True)
    if vac_max is not None and not vac_min < vac_max:
        raise DeviceError(f"--vac-max = {vac_max:g} V: must be above --vac-min = {vac_min:g} V")
    dev, rom = _rom(device, rate, drive_dc, sense_dc, quality_factor, n_modes,
                    "force-response", method)
    check_forcing_frequency(rom, sigma, "--sigma")
    fn = _engine(method, "force_response")
    kwargs: dict[str, Any] = {"vac_min": vac_min, **extra}
    if vac_max is not None:
        kwargs["vac_max"] = vac_max
    elif method is not ResponseMethod.perturbation:
        from beamgyro.perturbation import default_vac_max

        kwargs["vac_max"] = default_vac_max(_single_mode(rom), sigma)
    with progress("force-response", quiet=as_json) as cb:
        res = fn(rom, sigma, progress=cb, **kwargs)
    _finish(res, dev, as_json, plot, save)
