"""CLI of the bifurcation capability: ``fold-locus``, ``parameter-response``, ``operating-map``.
"""

from __future__ import annotations

import contextlib
from enum import StrEnum
from typing import Annotated, Any

import typer

from beamgyro._core.interrupts import raise_if_interrupted
from beamgyro.cli.common import (
    DeviceOpt,
    DriveDcOpt,
    JsonOpt,
    PlotOpt,
    QOpt,
    RateOpt,
    SaveOpt,
    SenseDcOpt,
    app,
    check_limit,
    check_range,
    console,
    emit_json,
    friendly_errors,
    load_rom,
    operating_point,
    parse_number_list,
    print_table,
    save_dataset,
    save_figure,
)
from beamgyro.device import VOLTAGE_RANGE, DeviceError

HELP_PANEL = "Bifurcations"


class Method(StrEnum):
    perturbation = "perturbation"
    shooting = "shooting"


MethodOpt = Annotated[Method, typer.Option(
    "--method", help="perturbation (slow flow, ch. 4) or shooting (full ROM orbits, ch. 5).")]


def _status(as_json: bool, label: str) -> tuple[Any, Any]:
    if as_json:
        return contextlib.nullcontext(), None
    status = console.status(f"{label} ...")

    def cb(i: int, p: float, *_: Any) -> None:
        status.update(f"{label}: point {i}, parameter {p:.6g}")

    return status, cb


def _finish(res: Any, as_json: bool, save: Any, plot: Any, figure: Any, table: Any) -> None:
    if plot is not None:
        save_figure(figure(res), plot, quiet=as_json)
    save_dataset(res, save, quiet=as_json)
    if as_json:
        emit_json(res.to_dict())
    else:
        table(res)
    raise_if_interrupted(res, "the points finished so far were printed / saved")
    if not res.success:
        raise typer.Exit(code=1)


# -------------------------------------------------------------------------------------------
@app.command("fold-locus")
@friendly_errors
def fold_locus_cmd(
    method: MethodOpt = Method.perturbation,
    parameters: Annotated[str, typer.Option(
        "--parameters", help="Parameter pair: 'sigma,vac' (default; locus in the (σ, V_AC) "
        "plane), 'vac,vdc' (V_AC folds vs drive DC at fixed --sigma) or 'sigma,q' (σ folds "
        "vs Q at fixed --vac).")] = "sigma,vac",
    vac_max: Annotated[float | None, typer.Option(
        "--vac-max", help="Largest V_AC [V] (default: 4 x the perturbation onset of "
        "multi-valuedness).")] = None,
    sigma: Annotated[float | None, typer.Option(
        "--sigma", help="Fixed detuning [Hz] of the 'vac,vdc' locus.")] = None,
    vac: Annotated[float | None, typer.Option(
        "--vac", help="Fixed V_AC [V] of the 'sigma,q' locus.")] = None,
    rate: RateOpt = None,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    quality_factor: QOpt = None,
    device: DeviceOpt = None,
    plot: PlotOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """Fold locus: two-parameter continuation of the response's folds (jumps) and its cusp.

    JSON: {"branches": [{"sigma_hz": [...], "vac_v": [...], "drive_max": [...]}],
    "cusps": [{"sigma_hz": ..., "vac_v": ...}], ...} (keys of the chosen parameters).
    """
    from beamgyro.bifurcation import fold_locus, parse_parameters
    from beamgyro.structure.validity import check_forcing_frequency

    pair = parse_parameters(parameters)
    check_range("--vac-max", vac_max, *VOLTAGE_RANGE, unit=" V", low_open=True)
    check_range("--vac", vac, *VOLTAGE_RANGE, unit=" V", low_open=True)
    rom = load_rom(device, operating_point(rate_deg_s=rate, drive_dc=drive_dc,
                                           sense_dc=sense_dc, quality_factor=quality_factor))
    if sigma is not None:
        check_forcing_frequency(rom, sigma, "--sigma")
    status, cb = _status(as_json, "fold locus")
    with status:
        res = fold_locus(rom, method.value, pair, vac_max=vac_max, sigma_hz=sigma, vac=vac,
                         progress=cb)

    def figure(r: Any) -> Any:
        from beamgyro import plots

        return plots.fold_locus(r)

    def table(r: Any) -> None:
        rows: dict[str, Any] = {"method": r.method, "parameters": ", ".join(r.parameters),
                                "curves": len(r.branches), "points": r.n_points}
        for i, c in enumerate(r.cusps):
            rows[f"cusp {i}"] = f"{pair[0]} = {c.p1:.6g}, {pair[1]} = {c.p2:.6g}, " \
                                f"w_c max = {c.drive_max:.4g}"
        rows |= {"success": r.success, "message": r.message, "seconds": r.seconds}
        print_table("fold locus", rows)

    _finish(res, as_json, save, plot, figure, table)


# -------------------------------------------------------------------------------------------
@app.command("parameter-response")
@friendly_errors
def parameter_response_cmd(
    parameter: Annotated[str, typer.Option(
        "--parameter", help="Continuation parameter: rate [deg/s], drive_dc or sense_dc [V], "
        "q (quality factor of both axes).")],
    start: Annotated[float, typer.Option("--from", help="First parameter value.")],
    stop: Annotated[float, typer.Option("--to", help="Last parameter value.")],
    sigma: Annotated[float, typer.Option(
        "--sigma", help="Detuning [Hz] from the effective drive frequency (at each "
        "parameter value).")] = 0.0,
    vac: Annotated[float | None, typer.Option(
        "--vac", help="AC drive amplitude [V] (default: the device's).")] = None,
    method: MethodOpt = Method.shooting,
    rate: RateOpt = None,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    quality_factor: QOpt = None,
    device: DeviceOpt = None,
    plot: PlotOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """A response continued in an operating-point field at fixed σ and V_AC (with folds).

    JSON: the frequency-response shape with the parameter's key: {"kind":
    "parameter-response", "branches": [{"<key>": [...], "drive_amplitude": [...],
    "stable": [...], ...}], "folds": [...], "fixed": {...}, ...}; <key> is rate_deg_s,
    drive_dc_v, sense_dc_v or quality_factor.
    """
    from beamgyro.bifurcation import parameter_response

    check_range("--vac", vac, *VOLTAGE_RANGE, unit=" V")
    rom = load_rom(device, operating_point(rate_deg_s=rate, drive_dc=drive_dc,
                                           sense_dc=sense_dc, quality_factor=quality_factor))
    status, cb = _status(as_json, "parameter response")
    with status:
        res = parameter_response(rom, parameter, start, stop, sigma_hz=sigma, vac=vac,
                                 method=method.value, progress=cb)

    def figure(r: Any) -> Any:
        from beamgyro import plots

        return plots.parameter_response(r)

    def table(r: Any) -> None:
        rows: dict[str, Any] = {"method": r.method, "parameter": parameter,
                                "branches": len(r.branches), "points": r.n_points}
        for i, f in enumerate(r.folds):
            rows[f"fold {i}"] = f"{f.parameter:.6g} (w_c max {f.drive_amplitude:.4g})"
        rows |= {"success": r.success, "message": r.message, "seconds": r.seconds}
        print_table("parameter response", rows)

    _finish(res, as_json, save, plot, figure, table)


# -------------------------------------------------------------------------------------------
@app.command("operating-map")
@friendly_errors
def operating_map_cmd(
    sigma_range: Annotated[str | None, typer.Option(
        "--sigma-range", help="'LO,HI' detuning window [Hz] (default: around the resonance "
        "up to --vac-range's top).")] = None,
    vac_range: Annotated[str | None, typer.Option(
        "--vac-range", help="'LO,HI' V_AC window [V] (default: 0 to 4 x the onset of "
        "multi-valuedness).")] = None,
    grid: Annotated[int, typer.Option("--grid", help="Grid points per axis.")] = 41,
    basin_grid: Annotated[int, typer.Option(
        "--basin-grid", help="Map points per axis of the basin-integrity contours (coarse; "
        "0 skips them; each point is one small basin, seconds each).")] = 2,
    shooting: Annotated[bool, typer.Option(
        "--shooting/--no-shooting", help="Also draw the shooting fold locus.")] = False,
    rate: RateOpt = None,
    drive_dc: DriveDcOpt = None,
    sense_dc: SenseDcOpt = None,
    quality_factor: QOpt = None,
    device: DeviceOpt = None,
    plot: PlotOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """Operating map of the (σ, V_AC) plane: single-valued, bistable, escape, pull-in regions.

    JSON: {"sigma_hz": [...], "vac_v": [...], "labels": [[...]] (rows: V_AC), "regions":
    {...}, "fold_locus": {...}, "cusps": [...], "basin_integrity": {...}, ...}.
    """
    from beamgyro.bifurcation import operating_map

    check_limit("operating-map", "--grid", grid)
    if basin_grid:
        check_limit("operating-map", "--basin-grid", basin_grid)
    srange = tuple(parse_number_list("--sigma-range", sigma_range, 2)) if sigma_range else None
    vrange = tuple(parse_number_list("--vac-range", vac_range, 2)) if vac_range else None
    if srange is not None and not srange[0] < srange[1]:
        raise DeviceError(f"--sigma-range = {sigma_range!r}: must be increasing")
    if vrange is not None and not 0 <= vrange[0] < vrange[1] <= VOLTAGE_RANGE[1]:
        raise DeviceError(f"--vac-range = {vac_range!r}: must be increasing, within 0 .. "
                          f"{VOLTAGE_RANGE[1]:g} V")
    rom = load_rom(device, operating_point(rate_deg_s=rate, drive_dc=drive_dc,
                                           sense_dc=sense_dc, quality_factor=quality_factor))
    if srange is not None:
        from beamgyro.structure.validity import check_forcing_frequency

        for v in srange:
            check_forcing_frequency(rom, v, "--sigma-range")
    if basin_grid or shooting:  # a fresh install: a helper compiles the kernels meanwhile
        from beamgyro.cli.warmup import start_background

        start_background(("shooting", "dynamics") if basin_grid else ("shooting",))
    res = operating_map(rom, sigma_range=srange, vac_range=vrange, grid=grid,
                        basin_grid=basin_grid, basin_cells=8, basin_cycles=20,
                        shooting=shooting)

    def figure(r: Any) -> Any:
        from beamgyro import plots

        return plots.operating_map(r)

    def table(r: Any) -> None:
        rows: dict[str, Any] = {f"{k} (fraction of the map)": v
                                for k, v in r.region_fractions().items()}
        for c in r.cusps:
            rows[f"cusp ({c['method']})"] = (f"σ = {c['sigma_hz']:.6g} Hz, V_AC = "
                                             f"{c['vac_v']:.6g} V")
        rows |= {"success": r.success, "message": r.message, "seconds": r.seconds}
        print_table("operating map", rows)

    _finish(res, as_json, save, plot, figure, table)

